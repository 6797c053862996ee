//! The diffuse lobes: a Lambertian blended with the irradiance of the tilted ply patch.
//!
//! ```text
//! f_rd = w k_rd ⟨wi·np⟩ / (π ⟨wi·ns⟩) + (1 − w) k_rd / π        (wi on the viewer's side)
//! f_td = w k_td ⟨−wi·np⟩ / (π ⟨−wi·ns⟩) + (1 − w) k_td / π      (wi on the other side)
//! ```
//!
//! `⟨x⟩ = max(x, 0)`. `ns` is the macro normal of the viewer's side (`+z` for `wo.z > 0`,
//! `−z` otherwise) and `np` the ply normal flipped onto that side
//! ([`side_normal`]); `w ∈ [0, 1]` blends between a flat Lambertian (`w = 0`) and a patch
//! that sees the light as a surface with normal `np` would (`w = 1`).
//!
//! Times the cosine `⟨wi·ns⟩` the first term is `w k ⟨wi·np⟩ / π`: the directional albedo
//! over `wi` is `k (w ∫⟨wi·np⟩/π + 1 − w) ≤ k`, with equality for `np = ns`. The blend is
//! **not reciprocal** (`⟨wi·np⟩/⟨wi·ns⟩` depends on `wi` alone); see the crate docs.
//! `f` excludes the cosine.
//!
//! ## Sampling
//! The lobe is sampled on its hemisphere as the mixture its two terms suggest: with
//! probability `1 − w` cosine-weighted around `ns`, with probability `w` cosine-weighted
//! around `np` and *folded*: a direction that lands below the horizon is mirrored through
//! the tangent plane (`z → −z`). The folded density is `(⟨l·np⟩ + ⟨l̄·np⟩) / π` (`l̄` the
//! mirror image), so
//!
//! ```text
//! pdf(l) = w (⟨l·np⟩ + ⟨l̄·np⟩) / π + (1 − w) ⟨l·ns⟩ / π
//! ```
//!
//! and the weight `f ⟨l·ns⟩ / pdf = k (w ⟨l·np⟩ + (1 − w) ⟨l·ns⟩) / (π pdf) ≤ k` is bounded,
//! where plain cosine sampling around `ns` would give `w k ⟨l·np⟩ / ⟨l·ns⟩`, unbounded (and
//! of infinite variance) at the horizon of a tilted ply. For `np = ns` both are the plain
//! cosine lobe. The directional albedo is exact: `k (w (1 + |np·ns|) / 2 + 1 − w)`
//! ([`albedo`]; the sky-view factor of a tilted patch).

use crate::Spectrum;
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// `np` flipped onto the side whose outward normal is `side * z` (`side = ±1`).
#[inline]
pub fn side_normal(np: Vec3, side: f32) -> Vec3 {
    if np.z * side >= 0.0 {
        np
    } else {
        -np
    }
}

/// The blended lobe for a light direction `l` on the lobe's own side, i.e. `l = wi` for
/// reflection and `l = −wi` for transmission: `w k ⟨l·np⟩ / (π ⟨l·ns⟩) + (1 − w) k / π`.
/// `cos_ns = l·ns` must be `>= GRAZING`.
#[inline]
pub fn blend(k: Spectrum, w: f32, np_side: Vec3, l: Vec3, cos_ns: f32) -> Spectrum {
    let cos_np = l.dot(np_side).max(0.0);
    k * (FRAC_1_PI * (w * cos_np / cos_ns + (1.0 - w)))
}

/// `f_rd` for `wi` on the viewer's side (`side * wi.z >= GRAZING`).
#[inline]
pub fn f_rd(k_rd: Spectrum, w: f32, np_side: Vec3, wi: Vec3, side: f32) -> Spectrum {
    blend(k_rd, w, np_side, wi, side * wi.z)
}

/// `f_td` for `wi` on the other side (`−side * wi.z >= GRAZING`).
#[inline]
pub fn f_td(k_td: Spectrum, w: f32, np_side: Vec3, wi: Vec3, side: f32) -> Spectrum {
    blend(k_td, w, np_side, -wi, -side * wi.z)
}

/// `f cos` of the blended lobe: `k (w ⟨l·np⟩ + (1 − w) ⟨l·ns⟩) / π` (`cos_ns = l·ns`).
#[inline]
pub fn blend_cos(k: Spectrum, w: f32, np_side: Vec3, l: Vec3, cos_ns: f32) -> Spectrum {
    let cos_np = l.dot(np_side).max(0.0);
    k * (FRAC_1_PI * (w * cos_np + (1.0 - w) * cos_ns.max(0.0)))
}

/// The directional albedo `k (w (1 + |np·ns|) / 2 + 1 − w)` of the blended lobe; the same
/// for every `wo` (the lobe does not depend on `wo`).
#[inline]
pub fn albedo(k: Spectrum, w: f32, np: Vec3) -> Spectrum {
    k * (w * 0.5 * (1.0 + np.z.abs()) + (1.0 - w))
}

/// A cosine-weighted direction on the hemisphere around `n`, `u` in `[0,1)²`.
#[inline]
pub fn sample_cosine_around(u: Vec2, n: Vec3) -> Vec3 {
    let r = u.x.sqrt();
    let (s, c) = (2.0 * PI * u.y).sin_cos();
    let z = (1.0 - u.x).max(0.0).sqrt();
    let (a, b) = n.any_orthonormal_pair();
    r * c * a + r * s * b + z * n
}

/// A cosine-weighted direction on the hemisphere around `side * z`, `u` in `[0,1)²`.
#[inline]
pub fn sample_cosine(u: Vec2, side: f32) -> Vec3 {
    let r = u.x.sqrt();
    let (s, c) = (2.0 * PI * u.y).sin_cos();
    let z = (1.0 - u.x).max(0.0).sqrt();
    Vec3::new(r * c, r * s, side * z)
}

/// Samples the blended lobe's own-side direction `l` (on the `side * z` hemisphere):
/// `uc` in `[0,1)` picks the term, `u` the direction (see module docs).
#[inline]
pub fn sample_blend(u: Vec2, uc: f32, w: f32, np_side: Vec3, side: f32) -> Vec3 {
    if uc < w {
        let l = sample_cosine_around(u, np_side);
        if l.z * side < 0.0 {
            Vec3::new(l.x, l.y, -l.z)
        } else {
            l
        }
    } else {
        sample_cosine(u, side)
    }
}

/// The density (solid angle) of [`sample_blend`] at `l`, `cos_ns = l·ns > 0`.
#[inline]
pub fn pdf_blend(w: f32, np_side: Vec3, l: Vec3, cos_ns: f32) -> f32 {
    let mirrored = Vec3::new(l.x, l.y, -l.z);
    let folded = l.dot(np_side).max(0.0) + mirrored.dot(np_side).max(0.0);
    FRAC_1_PI * (w * folded + (1.0 - w) * cos_ns.max(0.0))
}

/// The density of [`sample_cosine`] at `w` (0 on the other hemisphere).
#[inline]
pub fn pdf_cosine(w: Vec3, side: f32) -> f32 {
    (side * w.z).max(0.0) * FRAC_1_PI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_patch_is_lambertian() {
        let k = Spectrum::new(0.2, 0.5, 0.9);
        let wi = Vec3::new(0.3, 0.4, 0.866).normalize();
        for &w in &[0.0f32, 0.5, 1.0] {
            let f = f_rd(k, w, Vec3::Z, wi, 1.0);
            assert!((f - k / PI).abs().max_element() < 1e-6, "w={w}: {f}");
        }
    }

    #[test]
    fn against_f64_reference() {
        let np = Vec3::new(0.4, -0.2, 0.9).normalize();
        let wi = Vec3::new(-0.5, 0.1, 0.3).normalize();
        let (k, w) = (0.7f64, 0.6f64);
        let (np64, wi64) = (np.as_dvec3(), wi.as_dvec3());
        let want = w * k * wi64.dot(np64).max(0.0) / (std::f64::consts::PI * wi64.z)
            + (1.0 - w) * k / std::f64::consts::PI;
        let got = f_rd(Spectrum::splat(0.7), 0.6, np, wi, 1.0).x as f64;
        assert!((got - want).abs() < 1e-6 * want, "{got} {want}");
        // Transmission: wi below, the patch seen from behind.
        let wt = Vec3::new(wi.x, wi.y, -wi.z);
        let want = w * k * (-wt.as_dvec3()).dot(np64).max(0.0)
            / (std::f64::consts::PI * -wt.as_dvec3().z)
            + (1.0 - w) * k / std::f64::consts::PI;
        let got = f_td(Spectrum::splat(0.7), 0.6, np, wt, 1.0).x as f64;
        assert!((got - want).abs() < 1e-6 * want, "{got} {want}");
    }

    #[test]
    fn back_side_mirrors_front() {
        let np = Vec3::new(0.4, -0.2, 0.9).normalize();
        let wi = Vec3::new(-0.5, 0.1, 0.3).normalize();
        let mirror = |v: Vec3| Vec3::new(v.x, v.y, -v.z);
        let front = f_rd(Spectrum::ONE, 0.8, np, wi, 1.0);
        let back_np = side_normal(mirror(np), -1.0);
        let back = f_rd(Spectrum::ONE, 0.8, back_np, mirror(wi), -1.0);
        assert!((front - back).abs().max_element() < 1e-6);
        assert_eq!(side_normal(np, -1.0), -np);
    }

    #[test]
    fn cosine_sampler_on_hemisphere() {
        for i in 0..32 {
            for j in 0..32 {
                let u = Vec2::new(i as f32 / 32.0, j as f32 / 32.0);
                for side in [1.0, -1.0] {
                    let w = sample_cosine(u, side);
                    assert!((w.length() - 1.0).abs() < 1e-5);
                    assert!(w.z * side >= 0.0);
                    assert!(pdf_cosine(w, side) >= 0.0);
                }
            }
        }
    }

    #[test]
    fn blend_pdf_normalised_and_albedo_exact() {
        // Midpoint rule over the front hemisphere in (z, φ).
        for np in [
            Vec3::Z,
            Vec3::new(0.5, 0.2, 0.6).normalize(),
            Vec3::new(1.0, 0.0, 1e-3).normalize(),
        ] {
            for &w in &[0.0f32, 0.4, 1.0] {
                let (nz, nphi) = (400, 400);
                let (mut mass, mut alb) = (0.0f64, 0.0f64);
                for i in 0..nz {
                    let z = (i as f32 + 0.5) / nz as f32;
                    let r = (1.0 - z * z).sqrt();
                    for j in 0..nphi {
                        let p = 2.0 * PI * (j as f32 + 0.5) / nphi as f32;
                        let l = Vec3::new(r * p.cos(), r * p.sin(), z);
                        mass += pdf_blend(w, np, l, z) as f64;
                        alb += blend_cos(Spectrum::ONE, w, np, l, z).x as f64;
                    }
                }
                let cell = 2.0 * std::f64::consts::PI / (nz * nphi) as f64;
                assert!(
                    (mass * cell - 1.0).abs() < 1e-3,
                    "np {np} w {w}: {}",
                    mass * cell
                );
                let want = albedo(Spectrum::ONE, w, np).x as f64;
                assert!(
                    (alb * cell - want).abs() < 1e-3,
                    "np {np} w {w}: {} vs {want}",
                    alb * cell
                );
                // Sampled directions stay on the hemisphere.
                for k in 0..64 {
                    let u = Vec2::new((k as f32 + 0.5) / 64.0, (k * 37 % 64) as f32 / 64.0);
                    let l = sample_blend(u, (k % 7) as f32 / 7.0, w, np, 1.0);
                    assert!(l.z >= 0.0 && (l.length() - 1.0).abs() < 1e-5);
                }
            }
        }
    }
}
