//! The far field of a cloth at one mip level: what the renderer's estimator returns on
//! average over the whole tile, for a distant viewer and distant light. It is how the coarse
//! levels are judged (`docs/model.md`, section 3): a level keeps the far field when its
//! tile averages equal level 0's.
//!
//! For a level `L` and a viewing direction `wo` (cloth frame, the side `wo.z` points to):
//!
//! ```text
//! R_L(wo) = (1/N²) Σ_x ∫_{wi·wo > 0} f̂_L(x; wo, wi) |wi.z| dwi             (reflectance)
//! T_L(wo) = (1/N²) Σ_x [ ∫_{wi·wo < 0} f̂_L(x; wo, wi) |wi.z| dwi + p̂_L(x; wo) ] (transmittance)
//! ```
//!
//! with `x` every texel of level 0 (the point a ray lands on: every level is evaluated at the
//! same points, so the sums differ only by what the level changes), `f̂_L` the meso
//! estimator of that vertex at level `L` (`m V(x, wi) f`, [`crate::cloth::ClothSurface`]) and
//! `p̂_L` its straight-through weight. The integrals over `wi` are importance sampled with the
//! estimator's own sampler at `S` stratified samples per texel, with the same sample points at
//! every level (so level differences carry little noise).

use super::Cloth;
use crate::material::ShadingContext;
use crate::math::{Frame, Rgb};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// A shading context at tile coordinate `st` seen from `wo` (cloth frame = world axes, one
/// tile per UV unit) that selects exactly level `level` of `cloth`.
fn context(cloth: &Cloth, st: Vec2, wo: Vec3, level: usize) -> ShadingContext {
    let n = cloth.maps.resolution as f32;
    // Footprint of 2^L level-0 texels along u: `Cloth::level_f` = L exactly, u_level = 0.
    let texel = 1.0 / (cloth.repeat.x * n);
    ShadingContext {
        p: Vec3::ZERO,
        uv: st / cloth.repeat,
        front: wo.z > 0.0,
        footprint: if level == 0 {
            0.0
        } else {
            texel * (1u64 << level) as f32
        },
        dpdu_len: 1.0,
        u_level: 0.0,
        wo,
        frame: Frame::from_normal_tangent(Vec3::Z, Vec3::X),
        base: Frame::from_normal_tangent(Vec3::Z, Vec3::X),
    }
}

/// The texel centres of level 0 in tile coordinates.
fn centres(cloth: &Cloth) -> Vec<Vec2> {
    let n = cloth.maps.resolution as usize;
    (0..n * n)
        .map(|k| {
            let (i, j) = (k % n, k / n);
            Vec2::new(
                (i as f32 + 0.5) / n as f32,
                1.0 - (j as f32 + 0.5) / n as f32,
            )
        })
        .collect()
}

/// A point of a 3-D low-discrepancy set (`k` of `count`, rotated by `shift`): stratified in
/// the first dimension, golden-ratio sequences in the other two.
fn sample_point(k: usize, count: usize, shift: [f32; 3]) -> (f32, [f32; 2]) {
    let fract = |x: f32| x - x.floor();
    let a = (k as f32 + 0.5) / count as f32;
    let b = k as f32 * 0.754_877_7;
    let c = k as f32 * 0.569_840_3;
    (
        fract(a + shift[0]).min(0.999_999_94),
        [
            fract(b + shift[1]).min(0.999_999_94),
            fract(c + shift[2]).min(0.999_999_94),
        ],
    )
}

/// A deterministic per-texel rotation of the sample set.
fn shift(k: usize) -> [f32; 3] {
    let h = |x: u64| {
        let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    };
    let k = k as u64;
    [h(3 * k), h(3 * k + 1), h(3 * k + 2)]
}

/// The far field at one viewing direction: reflectance `R`, and transmittance `T` split into
/// its scattered part and its straight-through part (gaps and unscattered slab light).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Albedos {
    pub reflect: Rgb,
    pub scatter_through: Rgb,
    pub straight: f32,
}

impl Albedos {
    /// `T = scatter_through + straight`.
    pub fn transmit(&self) -> Rgb {
        self.scatter_through + Rgb::splat(self.straight)
    }
}

/// `R_L(wo)` and `T_L(wo)` with `samples` directions per texel (see the module docs).
pub fn albedos(cloth: &Cloth, level: usize, wo: Vec3, samples: usize) -> Albedos {
    let pts = centres(cloth);
    let r = pts
        .par_iter()
        .enumerate()
        .map(|(k, &st)| {
            let ctx = context(cloth, st, wo, level);
            let (surface, pass, _) = cloth.shade(&ctx);
            let mut r = glam::DVec3::ZERO;
            let mut t = glam::DVec3::ZERO;
            if let Some(s) = surface {
                let sh = shift(k);
                let mut acc_r = glam::DVec3::ZERO;
                let mut acc_t = glam::DVec3::ZERO;
                for q in 0..samples {
                    let (uc, u) = sample_point(q, samples, sh);
                    if let Some((wi, f, pdf)) = s.sample(wo, uc, u) {
                        let v = (f * wi.z.abs() / pdf).as_dvec3();
                        if wi.z * wo.z > 0.0 {
                            acc_r += v;
                        } else {
                            acc_t += v;
                        }
                    }
                }
                r += acc_r / samples as f64;
                t += acc_t / samples as f64;
            }
            (r, t, pass as f64)
        })
        .reduce(
            || (glam::DVec3::ZERO, glam::DVec3::ZERO, 0.0),
            |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2),
        );
    let n = pts.len() as f64;
    Albedos {
        reflect: (r.0 / n).as_vec3(),
        scatter_through: (r.1 / n).as_vec3(),
        straight: (r.2 / n) as f32,
    }
}
