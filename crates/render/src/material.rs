//! Materials and their BSDFs.
//!
//! # Conventions (shared with the cloth BSDF that joins [`Material`] later)
//! - Directions are in the local shading frame: `+z` is the shading normal on
//!   the surface's **front** side (the side its geometric normal faces). Both
//!   sides are valid: `wo.z < 0` means the viewer is on the back.
//! - `wo` points towards the viewer, `wi` towards the light; both unit length.
//! - [`Bsdf::f`] excludes the cosine; pdfs are per unit solid angle of `wi`.
//! - Random numbers come in as arguments; nothing owns a generator.
//! - A perfect straight-through transmission (a gap in a sheer cloth, a
//!   [`Material::Null`] surface) is a *pass-through* lobe: it is not part of
//!   the BSDF but is returned by [`Material::pass_through`], so the integrator
//!   can continue the ray unchanged and shadow rays can be attenuated by it.
//!   [`Material::bsdf`] is the *rest* of the full BSDF, not conditioned on
//!   missing the gap: a surface with coverage `c` returns `c · f` and passes
//!   `1 − c`, and the two together conserve energy.
//! - The local frame's `+x` follows `dp/du` (the cloth's weft, `+u`), `+y` is
//!   `+v` (warp) up to orthogonalisation.
//!
//! # Adding a model (the cloth BSDF)
//! 1. A `Bsdf` variant holding the resolved per-hit parameters, with `f`,
//!    `pdf` and `sample` forwarding to the model (which may set
//!    [`BsdfSample::delta`] for lobes with no density).
//! 2. A `Material` variant holding its maps; `bsdf(ctx)` looks them up with
//!    `ctx.uv`, `ctx.front` and `ctx.footprint` (world-space ray width, for
//!    the mip level), and `pass_through(ctx, wo)` returns the direction- and
//!    side-dependent straight-through weight (gaps, unscattered slab light).
//! 3. `has_pass_through` true where that weight can be non-zero, so shadow
//!    rays look for the surfaces they cross.
//! 4. A `MaterialDesc` variant and its lowering in `scene::parts::material`.
//!
//! [`Material::Cloth`] (module [`crate::cloth`]) is built this way: [`Bsdf::Cloth`] holds the
//! meso-scale BSDF of the hit texel (micro BSDF, visibility lobes, the viewed point's weight);
//! its straight-through part is the pass-through ([`Material::pass_split`] at camera-path
//! vertices, [`Material::pass_through`] on shadow rays).
//!
//! [`Material::Baseline`] (module [`crate::baseline`]) holds a published cloth model of
//! `clothc-baselines`; [`Bsdf::Baseline`] borrows it with the hit's tile coordinate (hence the
//! lifetime on [`Bsdf`]: the per-hit BSDF stays `Copy` without copying a weave table).

use crate::baseline::{BaselineMaterial, BaselineSurface};
use crate::cloth::{self, Cloth};
use crate::math::{cosine_hemisphere_pdf, luminance, sample_cosine_hemisphere, Frame, Rgb};
use crate::texture::Texture;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// What a material may look at where a ray hits it.
#[derive(Clone, Copy, Debug)]
pub struct ShadingContext {
    pub p: Vec3,
    pub uv: Vec2,
    /// True when the incoming ray arrived from the front side.
    pub front: bool,
    /// World-space width of the ray's footprint at the hit (for filtering; 0: finest level).
    pub footprint: f32,
    /// `|dp/du|` at the hit (world length per unit of `u`), to turn the footprint into texels.
    pub dpdu_len: f32,
    /// A uniform number in `[0, 1)` for the stochastic choice between two mip levels (drawn
    /// from the path's sampler only at cloth hits; 0 for shadow rays).
    pub u_level: f32,
    /// World direction towards the viewer (`−` the ray direction).
    pub wo: Vec3,
    /// The local shading frame (`+z` the front normal, `+x` along `dp/du`) the BSDF's
    /// directions are in; [`Material::pass_through`] uses it for direction-dependent weights.
    pub frame: Frame,
    /// The frame of the macro surface (the shape itself): `frame`, except on explicit cloth,
    /// where `frame` follows the hit facet and the maps' vectors are given in this one.
    pub base: Frame,
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub wi: Vec3,
    /// `f(wo, wi)` without the cosine (for delta lobes: the weight times pdf divided by |cos|).
    pub f: Rgb,
    pub pdf: f32,
    pub delta: bool,
}

/// A BSDF at one shading point, textures already resolved. `Copy` and closed; it may borrow
/// from the [`Material`] it came from.
// The cloth variant is the large one (280 bytes, with a coarse texel's filtered fiber
// normals): a `Bsdf` lives on the stack for one path vertex, and boxing it would allocate there.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
pub enum Bsdf<'a> {
    /// Lambertian reflection on whichever side `wo` is.
    Diffuse { albedo: Rgb },
    /// Lambertian reflection `r` on `wo`'s side and Lambertian transmission `t` to the other side.
    DiffuseTransmitter { r: Rgb, t: Rgb },
    /// The meso-scale cloth BSDF at one texel without its delta lobe (which is the material's
    /// pass-through weight): `f` is `f(x) V(x, wi) V(x, wo) / F(wo)`, `sample` and `pdf` are
    /// the micro BSDF's, conditioned on not passing (see [`cloth`]).
    Cloth(cloth::ClothSurface<'a>),
    /// A baseline cloth model at the hit's tile coordinate (reflection only, both sides).
    Baseline(BaselineSurface<'a>),
}

impl Bsdf<'_> {
    #[inline(always)]
    pub fn f(&self, wo: Vec3, wi: Vec3) -> Rgb {
        let same = wo.z * wi.z > 0.0;
        match *self {
            Bsdf::Diffuse { albedo } => {
                if same {
                    albedo * FRAC_1_PI
                } else {
                    Rgb::ZERO
                }
            }
            Bsdf::DiffuseTransmitter { r, t } => (if same { r } else { t }) * FRAC_1_PI,
            Bsdf::Cloth(b) => b.f(wo, wi),
            Bsdf::Baseline(b) => b.f(wo, wi),
        }
    }

    #[inline(always)]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let same = wo.z * wi.z > 0.0;
        match *self {
            Bsdf::Diffuse { .. } => {
                if same {
                    cosine_hemisphere_pdf(wi.z.abs())
                } else {
                    0.0
                }
            }
            Bsdf::DiffuseTransmitter { r, t } => {
                let pr = reflect_probability(r, t);
                (if same { pr } else { 1.0 - pr }) * cosine_hemisphere_pdf(wi.z.abs())
            }
            Bsdf::Cloth(b) => b.pdf(wo, wi),
            Bsdf::Baseline(b) => b.pdf(wo, wi),
        }
    }

    /// Whether [`Bsdf::sample`] reads its `uc` (all but the one-lobe [`Bsdf::Diffuse`]
    /// do): the integrator leaves that number uncomputed where it is not.
    #[inline]
    pub fn reads_uc(&self) -> bool {
        !matches!(self, Bsdf::Diffuse { .. })
    }

    /// Samples `wi` given `wo`; `uc` picks the lobe, `u` the direction.
    #[inline(always)]
    pub fn sample(&self, wo: Vec3, uc: f32, u: [f32; 2]) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        if let Bsdf::Cloth(b) = self {
            let (wi, f, pdf) = b.sample(wo, uc, u)?;
            return Some(BsdfSample {
                wi,
                f,
                pdf,
                delta: false,
            });
        }
        if let Bsdf::Baseline(b) = self {
            return b.sample(wo, uc, u);
        }
        let side = wo.z.signum();
        let mut wi = sample_cosine_hemisphere(u);
        match *self {
            Bsdf::Diffuse { albedo } => {
                wi.z *= side;
                let pdf = cosine_hemisphere_pdf(wi.z.abs());
                (pdf > 0.0).then_some(BsdfSample {
                    wi,
                    f: albedo * FRAC_1_PI,
                    pdf,
                    delta: false,
                })
            }
            Bsdf::DiffuseTransmitter { r, t } => {
                let pr = reflect_probability(r, t);
                let reflect = uc < pr;
                wi.z *= if reflect { side } else { -side };
                let p_lobe = if reflect { pr } else { 1.0 - pr };
                let pdf = p_lobe * cosine_hemisphere_pdf(wi.z.abs());
                let f = if reflect { r } else { t } * FRAC_1_PI;
                (pdf > 0.0).then_some(BsdfSample {
                    wi,
                    f,
                    pdf,
                    delta: false,
                })
            }
            Bsdf::Cloth(_) | Bsdf::Baseline(_) => unreachable!("handled above"),
        }
    }
}

fn reflect_probability(r: Rgb, t: Rgb) -> f32 {
    let (lr, lt) = (luminance(r).max(0.0), luminance(t).max(0.0));
    if lr + lt > 0.0 {
        lr / (lr + lt)
    } else {
        0.5
    }
}

/// The closed set of materials. The cloth model joins here.
#[derive(Clone, Debug)]
pub enum Material {
    /// `coverage` < 1: the rest passes straight through.
    Diffuse { albedo: Texture, coverage: f32 },
    DiffuseTransmitter {
        reflectance: Texture,
        transmittance: Texture,
        coverage: f32,
    },
    /// No scattering at all: rays and shadow rays pass straight through.
    Null,
    /// A compiled map bundle with the micro cloth BSDF (see [`crate::cloth`]).
    Cloth(Cloth),
    /// A published cloth model (Irawan, Sadeghi, Jin; see [`crate::baseline`]).
    Baseline(BaselineMaterial),
}

impl Material {
    /// The BSDF at a hit, or `None` when the surface only passes light through.
    #[inline(always)]
    pub fn bsdf(&self, ctx: &ShadingContext) -> Option<Bsdf<'_>> {
        match self {
            Material::Diffuse { albedo, coverage } => Some(Bsdf::Diffuse {
                albedo: albedo.eval(ctx.uv) * *coverage,
            }),
            Material::DiffuseTransmitter {
                reflectance,
                transmittance,
                coverage,
            } => Some(Bsdf::DiffuseTransmitter {
                r: reflectance.eval(ctx.uv) * *coverage,
                t: transmittance.eval(ctx.uv) * *coverage,
            }),
            Material::Null => None,
            Material::Cloth(c) => c.surface(ctx).map(Bsdf::Cloth),
            Material::Baseline(b) => Some(Bsdf::Baseline(b.surface(ctx))),
        }
    }

    /// Straight-through (delta) transmittance for a ray travelling along `-wo`
    /// (world space; may depend on direction and side for thin sheer surfaces).
    pub fn pass_through(&self, ctx: &ShadingContext, wo: Vec3) -> Rgb {
        match self {
            Material::Null => Rgb::ONE,
            Material::Cloth(c) => Rgb::splat(c.pass_through(ctx, wo)),
            Material::Baseline(_) => Rgb::ZERO,
            Material::Diffuse { coverage, .. } | Material::DiffuseTransmitter { coverage, .. } => {
                Rgb::splat(1.0 - coverage)
            }
        }
    }

    /// The straight-through part at a camera-path vertex, given the vertex's BSDF:
    /// `(weight, probability)`. The path passes with the probability and multiplies by
    /// `weight / probability`; otherwise it scatters and divides by `1 − probability`.
    /// With no BSDF the probability is 1.
    pub fn pass_split(
        &self,
        ctx: &ShadingContext,
        bsdf: &Option<Bsdf<'_>>,
        wo: Vec3,
    ) -> (Rgb, f32) {
        match (self, bsdf) {
            (Material::Cloth(_), Some(Bsdf::Cloth(s))) => {
                let (w, p) = s.pass(ctx.frame.to_local(wo));
                (Rgb::splat(w), p)
            }
            _ => {
                let tr = self.pass_through(ctx, wo);
                let p = if bsdf.is_none() {
                    1.0
                } else {
                    tr.max_element().clamp(0.0, 1.0)
                };
                (tr, p)
            }
        }
    }

    /// [`Material::bsdf`] and, for a material that passes light ([`Material::has_pass_through`]),
    /// [`Material::pass_split`] of it (`(Rgb::ZERO, 0)` otherwise), at a camera-path vertex
    /// seen from `ctx.wo`: cloth reads its texel once for both.
    #[inline]
    pub fn shade(&self, ctx: &ShadingContext) -> (Option<Bsdf<'_>>, Rgb, f32) {
        match self {
            Material::Cloth(c) => {
                let (s, w, p) = c.shade(ctx);
                (s.map(Bsdf::Cloth), Rgb::splat(w), p)
            }
            _ => {
                let bsdf = self.bsdf(ctx);
                if self.has_pass_through() {
                    let (tr, p) = self.pass_split(ctx, &bsdf, ctx.wo);
                    (bsdf, tr, p)
                } else {
                    (bsdf, Rgb::ZERO, 0.0)
                }
            }
        }
    }

    /// Whether the material reads a mip level (and so a sampler dimension for its choice).
    pub fn is_cloth(&self) -> bool {
        matches!(self, Material::Cloth(_))
    }

    /// Cheap test: can this material ever pass light straight through?
    pub fn has_pass_through(&self) -> bool {
        match self {
            // Gaps, and the slab's unscattered light `exp(−T Λ)`, which is > 0 for any finite T.
            Material::Null | Material::Cloth(_) => true,
            Material::Baseline(_) => false,
            Material::Diffuse { coverage, .. } | Material::DiffuseTransmitter { coverage, .. } => {
                *coverage < 1.0
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dirs() -> Vec<Vec3> {
        let mut v = Vec::new();
        for i in 0..16 {
            for j in 0..16 {
                let u = [(i as f32 + 0.5) / 16.0, (j as f32 + 0.5) / 16.0];
                v.push(sample_cosine_hemisphere(u));
            }
        }
        v
    }

    /// Sampling agrees with `f` and `pdf`, and the sampled estimator of the
    /// albedo matches the expected albedo (white furnace through sampling).
    #[test]
    fn sample_matches_eval_and_pdf() {
        let bsdfs = [
            Bsdf::Diffuse {
                albedo: Rgb::splat(0.7),
            },
            Bsdf::DiffuseTransmitter {
                r: Rgb::splat(0.3),
                t: Rgb::splat(0.6),
            },
        ];
        let wo = Vec3::new(0.3, -0.2, 0.9).normalize();
        for b in bsdfs {
            let mut albedo = Rgb::ZERO;
            let n = 4096;
            for k in 0..n {
                let uc = ((k * 7919) % n) as f32 / n as f32;
                let u = [
                    (k % 64) as f32 / 64.0 + 0.5 / 64.0,
                    (k / 64) as f32 / 64.0 + 0.5 / 64.0,
                ];
                for wo in [wo, -wo] {
                    let s = b.sample(wo, uc, u).unwrap();
                    assert!((b.f(wo, s.wi) - s.f).abs().max_element() < 1e-6);
                    assert!((b.pdf(wo, s.wi) - s.pdf).abs() < 1e-4 * s.pdf.max(1.0));
                    if wo.z > 0.0 {
                        albedo += s.f * s.wi.z.abs() / s.pdf;
                    }
                }
            }
            albedo /= n as f32;
            let expect = match b {
                Bsdf::Diffuse { albedo } => albedo,
                Bsdf::DiffuseTransmitter { r, t } => r + t,
                Bsdf::Cloth(_) | Bsdf::Baseline(_) => {
                    unreachable!("tested in tests/cloth.rs and tests/baselines.rs")
                }
            };
            assert!(
                (albedo - expect).abs().max_element() < 1e-3,
                "{albedo} vs {expect}"
            );
            // pdf integrates to one over the sphere.
            let mut total = 0.0;
            for d in dirs() {
                for wi in [d, Vec3::new(d.x, d.y, -d.z)] {
                    total += b.pdf(wo, wi) / cosine_hemisphere_pdf(d.z);
                }
            }
            assert!((total / 256.0 - 1.0).abs() < 1e-3, "{total}");
        }
    }

    #[test]
    fn diffuse_is_two_sided_and_transmitter_crosses() {
        let d = Bsdf::Diffuse { albedo: Rgb::ONE };
        assert!(d.f(Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.6, -0.8)).x > 0.0);
        assert_eq!(d.f(Vec3::Z, -Vec3::Z), Rgb::ZERO);
        let t = Bsdf::DiffuseTransmitter {
            r: Rgb::ZERO,
            t: Rgb::ONE,
        };
        assert_eq!(t.f(Vec3::Z, Vec3::Z), Rgb::ZERO);
        assert!(t.f(Vec3::Z, -Vec3::Z).x > 0.0);
    }

    #[test]
    fn chi_square_of_samplers() {
        use crate::chi2::{chi2_test, random_pair};
        let bsdfs = [
            (
                "diffuse",
                Bsdf::Diffuse {
                    albedo: Rgb::splat(0.7),
                },
            ),
            (
                "transmitter",
                Bsdf::DiffuseTransmitter {
                    r: Rgb::splat(0.2),
                    t: Rgb::new(0.7, 0.6, 0.5),
                },
            ),
        ];
        for (name, b) in bsdfs {
            for wo in [
                Vec3::new(0.3, -0.2, 0.9).normalize(),
                Vec3::new(0.1, 0.5, -0.4).normalize(),
            ] {
                chi2_test(
                    name,
                    200_000,
                    |i| {
                        b.sample(wo, random_pair(i, 0)[0], random_pair(i, 1))
                            .map(|s| s.wi)
                    },
                    |wi| b.pdf(wo, wi),
                );
            }
        }
    }
}
