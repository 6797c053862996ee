//! The `Cloth` material: a compiled map bundle (`clothc compile`) evaluated with the micro
//! cloth BSDF of `clothc-bsdf` at the hit texel.
//!
//! **This is the first step of the meso-scale model.** Visibility is `V ≡ 1` and the
//! normaliser is `A_G ≡ 1`, so the material *equals* the micro BSDF `f(x; wo, wi)` at the
//! texel `x` under the ray's hit point. Shadowing/masking by the ply height field, the
//! `A_G` normalisation and footprint-aware (mip) lookups are not done yet; see
//! `docs/model.md` for the estimator and the TODO list.
//!
//! # Scene syntax
//! ```ron
//! materials: {
//!     // The tile repeats 8 × 8 times per UV unit (u, v).
//!     "denim": Cloth(bundle: "../../out/denim.bundle", repeat: (8, 8)),
//!     // Or a physical scale: one UV unit spans 300 mm × 300 mm, so the tile repeats
//!     // 300 / tile_mm.x times along u and 300 / tile_mm.y times along v.
//!     "shirt": Cloth(bundle: "shirting.bundle", scale_mm: (300, 300),
//!                    // Optional: replace the appearance of every yarn texel (gaps stay gaps).
//!                    overrides: (sigma: 0.07, k_rd: (0.5, 0.1, 0.1), w: 0.5)),
//! }
//! ```
//! `bundle` is relative to the scene file. At most one of `repeat` and `scale_mm`
//! (default `repeat: (1, 1)`); both must be finite and `> 0`. Override fields: `k_rs`,
//! `k_rd`, `k_ts`, `k_td` (RGB, `>= 0`), `sigma` (`[1e-4, 1]`), `thickness` (`[0, 1e6]`),
//! `w` (`[0, 1]`). A bundle that is missing or fails the bundle reader's checks (foreign
//! directory, corrupt EXR, wrong format version, …) is a scene error naming the scene file,
//! the field (`materials["NAME"].bundle`) and the bundle path. Materials that name the
//! same bundle path share one loaded copy of its maps ([`Arc`]).
//!
//! # Tile mapping
//! Tile coordinates are `(s, t) = (u · repeat.x, v · repeat.y)`, wrapped to `[0, 1)` (the maps
//! are periodic). They are the bundle's `(u, v)`: texel `(i, j)` (column `i`, row `j`, row 0
//! at the top) covers `s ∈ [i/N, (i+1)/N)`, `t ∈ [1 − (j+1)/N, 1 − j/N)`, so
//! `i = ⌊s N⌋`, `j = N − 1 − ⌊t N⌋` (`docs/bundle-format.md`).
//!
//! **Texel lookup is nearest-texel at level 0** (no filtering, no mip levels): the
//! footprint in [`ShadingContext::footprint`] is not used yet, so distant cloth aliases.
//!
//! # Sides and frames
//! The renderer's local shading frame *is* the cloth frame: `x` = `dP/du` made orthogonal to
//! the shading normal (weft, `+u`), `y = z × x` (warp, `+v` for a UV layout that is not
//! mirrored), `z` = the surface's **front** normal. A ray that arrives from the front
//! (`wo.z > 0`) reads the bundle's `front` maps, one from the back (`wo.z < 0`) reads the
//! `back` maps. Both sides' vectors are stored in that same cloth frame (back normals have
//! `z < 0`), so they are used as they are, with no rotation: the back of a quad shows the
//! back of the fabric, with its warp and weft where they really are. The BSDF crate
//! handles `wo.z < 0` itself (diffuse formulas against `ns = −z`).
//!
//! # Gaps and straight-through light
//! The straight-through part goes through the renderer's pass-through mechanism
//! ([`crate::material::Material::pass_through`]), never through the BSDF's delta lobe:
//! - the pass-through weight is the BSDF's delta transmittance
//!   `tau(wo) = (1 − c) + c exp(−T Λ(wo))` (gaps *and* the unscattered part of the yarn
//!   slab), evaluated in the local frame for the ray's own direction; shadow rays multiply it
//!   (it is symmetric, `Λ` is even). A texel with `id = 0` or `coverage = 0` is a gap: no
//!   BSDF at all and a pass-through weight of 1.
//! - the BSDF the integrator sees ([`crate::material::Bsdf::Cloth`]) is the rest:
//!   `eval` = `ClothBsdf::eval` (all four lobes, coverage-weighted, no cosine, exactly).
//!   Because the integrator has already decided "no pass" with probability `1 − tau`,
//!   `sample` must never return the delta lobe: the lobe-choosing number `uc` is mapped
//!   affinely onto the non-delta part of the lobe interval, `uc' = P_δ + uc (1 − P_δ)`
//!   (`P_δ` = the BSDF's own delta choice probability, `ClothBsdf::sample(wo, 0, ·)`), and the
//!   density is the conditional one, `pdf = ClothBsdf::pdf / (1 − P_δ)`, which integrates to
//!   1 and is what NEE's MIS weight uses too. (If rounding lands `uc'` on the delta lobe the
//!   sample is dropped; it has probability ~1e-7.)
//!
//! # Non-reciprocity
//! The micro BSDF is not reciprocal (the diffuse `⟨wi·np⟩/⟨wi·ns⟩` blend). The renderer
//! traces only camera paths, which carry radiance, and `eval(wo, wi)` is evaluated with `wo`
//! towards the camera and `wi` towards the light in both NEE and BSDF sampling: the form the
//! BSDF crate documents for radiance transport. A light-tracing or BDPT integrator would need
//! the adjoint `eval(b, a)` (see `clothc_bsdf`'s crate docs); none exists here.

use crate::material::ShadingContext;
use crate::math::Rgb;
use clothc_bsdf::{ClothBsdf, ClothParams};
use clothc_bundle::{Maps, SideMaps};
use glam::{Vec2, Vec3};
use std::sync::Arc;

/// One texel's parameters, resolved from the maps once at load.
#[derive(Clone, Copy, Debug)]
struct Texel {
    params: ClothParams,
    /// `id = 0` or `coverage = 0`: no yarn.
    gap: bool,
}

/// The maps of a bundle in the form the material reads them.
#[derive(Debug)]
pub struct ClothMaps {
    /// The fabric's display name (from the manifest).
    pub name: String,
    /// `N`, texels per tile side.
    pub resolution: u32,
    /// Physical tile size in mm along u and v.
    pub tile_mm: [f32; 2],
    front: Vec<Texel>,
    back: Vec<Texel>,
}

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

fn side_texels(s: &SideMaps) -> Vec<Texel> {
    (0..s.len())
        .map(|k| {
            let [sigma, thickness, w] = s.params[k];
            let gap = s.id[k] == 0 || s.coverage[k] <= 0.0;
            Texel {
                params: ClothParams {
                    tangent: v3(s.tangent[k]),
                    normal: v3(s.normal[k]),
                    sigma,
                    thickness,
                    w,
                    k_rs: v3(s.k_rs[k]),
                    k_rd: v3(s.k_rd[k]),
                    k_ts: v3(s.k_ts[k]),
                    k_td: v3(s.k_td[k]),
                    coverage: s.coverage[k],
                },
                gap,
            }
        })
        .collect()
}

impl ClothMaps {
    /// Converts the maps of a (validated) bundle.
    pub fn new(name: &str, maps: &Maps) -> ClothMaps {
        ClothMaps {
            name: name.to_owned(),
            resolution: maps.resolution,
            tile_mm: maps.tile_mm,
            front: side_texels(&maps.front),
            back: side_texels(&maps.back),
        }
    }

    /// The texel index (row-major, row 0 at the top) under tile coordinates `st`
    /// (wrapped into the tile; see the module docs).
    pub fn texel_index(&self, st: Vec2) -> usize {
        let n = self.resolution.max(1);
        let cell = |x: f32| {
            let f = x - x.floor();
            // NaN casts to 0; f = 1 - ulp rounds to n: clamp.
            ((f * n as f32) as u32).min(n - 1)
        };
        let i = cell(st.x);
        let j = n - 1 - cell(st.y);
        (j * n + i) as usize
    }
}

/// Appearance values that replace the maps' values on every yarn texel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    pub k_rs: Option<Rgb>,
    pub k_rd: Option<Rgb>,
    pub k_ts: Option<Rgb>,
    pub k_td: Option<Rgb>,
    pub sigma: Option<f32>,
    pub thickness: Option<f32>,
    pub w: Option<f32>,
}

impl Overrides {
    fn apply(&self, p: &mut ClothParams) {
        let set = |dst: &mut Vec3, v: Option<Rgb>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        set(&mut p.k_rs, self.k_rs);
        set(&mut p.k_rd, self.k_rd);
        set(&mut p.k_ts, self.k_ts);
        set(&mut p.k_td, self.k_td);
        if let Some(v) = self.sigma {
            p.sigma = v;
        }
        if let Some(v) = self.thickness {
            p.thickness = v;
        }
        if let Some(v) = self.w {
            p.w = v;
        }
    }
}

/// A cloth material: shared maps, the tile's mapping onto the UVs and overrides.
#[derive(Clone, Debug)]
pub struct Cloth {
    pub maps: Arc<ClothMaps>,
    /// Tile repeats per UV unit along u and v.
    pub repeat: Vec2,
    pub overrides: Overrides,
}

impl Cloth {
    /// The micro BSDF parameters at `uv` on the side `front`, or `None` in a gap.
    pub fn params_at(&self, uv: Vec2, front: bool) -> Option<ClothParams> {
        let k = self.maps.texel_index(uv * self.repeat);
        let t = if front {
            self.maps.front[k]
        } else {
            self.maps.back[k]
        };
        if t.gap {
            return None;
        }
        let mut p = t.params;
        self.overrides.apply(&mut p);
        Some(p)
    }

    /// The micro BSDF at a hit (`V ≡ 1`, `A_G ≡ 1`), or `None` in a gap.
    pub fn bsdf(&self, ctx: &ShadingContext) -> Option<ClothBsdf> {
        self.params_at(ctx.uv, ctx.front)
            .map(|p| ClothBsdf::new(&p))
    }

    /// The straight-through weight `tau(wo)` for a ray travelling along `−wo_world`.
    pub fn pass_through(&self, ctx: &ShadingContext, wo_world: Vec3) -> f32 {
        match self.bsdf(ctx) {
            None => 1.0,
            Some(b) => b.delta_transmittance(ctx.frame.to_local(wo_world)),
        }
    }
}

/// The probability with which `ClothBsdf::sample` picks its delta lobe at `wo`.
pub fn delta_probability(b: &ClothBsdf, wo: Vec3) -> f32 {
    // The delta lobe comes first in the lobe interval: uc = 0 picks it whenever it can be.
    match b.sample(wo, 0.0, Vec2::ZERO) {
        Some(s) if s.is_delta() => s.pdf,
        _ => 0.0,
    }
}

/// The largest f32 below 1.
const ONE_MINUS_EPS: f32 = 1.0 - f32::EPSILON / 2.0;

/// `pdf` of the non-delta lobes conditioned on not passing straight through.
pub fn conditional_pdf(b: &ClothBsdf, wo: Vec3, wi: Vec3) -> f32 {
    let keep = 1.0 - delta_probability(b, wo);
    if keep <= 0.0 {
        return 0.0;
    }
    b.pdf(wo, wi) / keep
}

/// Samples the non-delta lobes: `(wi, f, pdf)` with `pdf` the conditional density.
pub fn sample_non_delta(b: &ClothBsdf, wo: Vec3, uc: f32, u: [f32; 2]) -> Option<(Vec3, Rgb, f32)> {
    let pd = delta_probability(b, wo);
    let keep = 1.0 - pd;
    if keep <= 0.0 {
        return None;
    }
    let uc = (pd + uc * keep).min(ONE_MINUS_EPS);
    let s = b.sample(wo, uc, Vec2::from(u))?;
    if s.is_delta() {
        return None;
    }
    let pdf = s.pdf / keep;
    (pdf > 0.0 && pdf.is_finite()).then_some((s.wi, s.f, pdf))
}
