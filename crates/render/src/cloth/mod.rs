//! The `Cloth` material: a compiled map bundle (`clothc compile`) and, optionally, its
//! precompute bundles (`clothc precompute`), rendered with the **meso-scale effective BSDF**
//! of `docs/model.md` (reading A of `MODEL-NOTES.md`): at a path vertex on cloth,
//!
//! ```text
//! f_eff(wo, wi) ≈ f(x; wo, wi) · V(x, wi) · V(x, wo) / F(wo)
//! ```
//!
//! with `x` the texel under the hit (the camera's sub-pixel jitter and the path's randomness
//! spread it over the footprint), `f` the micro BSDF of `clothc-bsdf` there, `V` the texel's
//! visibility lobe (ASG) from the precompute and `F` the visible fraction of the side that was
//! hit, interpolated in `(θ, φ)` at the **viewing** direction `wo`. Without precompute data
//! (or with `shadowing: false`) `V ≡ 1` and `F ≡ 1`: the micro BSDF at the texel.
//!
//! # Scene syntax
//! ```ron
//! materials: {
//!     // The tile repeats 8 × 8 times per UV unit (u, v); shadowing from denim.pre, which
//!     // serves every mip level.
//!     "denim": Cloth(bundle: "../../out/denim.bundle", precompute: "../../out/denim.pre",
//!                    repeat: (8, 8)),
//!     // Or a physical scale: one UV unit spans 300 mm × 300 mm, so the tile repeats
//!     // 300 / tile_mm.x times along u and 300 / tile_mm.y times along v.
//!     "shirt": Cloth(bundle: "shirting.bundle", scale_mm: (300, 300),
//!                    // Optional: replace the appearance of every yarn texel (gaps stay gaps).
//!                    overrides: (sigma: 0.07, k_rd: (0.5, 0.1, 0.1), w: 0.5)),
//!     // Precompute data present but unused: V ≡ 1, F ≡ 1.
//!     "flat": Cloth(bundle: "x.bundle", precompute: "x.pre", shadowing: false),
//!     // No bundle: a pipeline supplies it (`Scene::load_with`, `clothc run`).
//!     "shade": Cloth(repeat: (4, 2)),
//!     // The explicit reference: the height maps as geometry (a Rectangle shape only), each
//!     // hit shaded with its texel's micro BSDF in the facet's frame; `frame: Macro` shades
//!     // in the shape's frame instead. No precompute is read.
//!     "truth": Cloth(bundle: "denim.bundle", scale_mm: (200, 200), model: Explicit),
//! }
//! ```
//! - `bundle`: the `NAME.bundle` directory, relative to the scene file. Optional in the file
//!   because a pipeline may supply it ([`crate::scene::ClothSource`]); when neither does, the
//!   error names `materials["NAME"].bundle`.
//! - `precompute`: the `NAME.pre` directory (`clothc precompute`), relative to the scene file.
//!   It must have been computed from this very bundle (its `input.hash` is the bundle's
//!   `hash`), for its resolution, at level 0; otherwise the scene error names both paths and
//!   both hashes (or the level / resolutions). Coarse levels have no precompute of their own
//!   (an old `NAME.L1.pre` beside it is not read).
//! - `shadowing`: default `true` when precompute data are given, else `false`; `true`
//!   without any precompute is a scene error naming `materials["NAME"].shadowing`.
//! - At most one of `repeat` and `scale_mm` (default `repeat: (1, 1)`); both must be finite
//!   and `> 0`. Override fields: `k_rs`, `k_rd`, `k_ts`, `k_td` (RGB, `>= 0`), `sigma`
//!   (`[1e-4, 1]`), `thickness` (`[0, 1e6]`), `w` (`[0, 1]`).
//! - `visibility`: `Asg` (default: the precompute's lobes) or `Exact` (its exact horizons and
//!   exact `F`; needs `clothc precompute --exact`). `levels`: `All` (default: the level the
//!   footprint selects) or `Finest` (level 0 everywhere).
//! - `model`: `Meso` (default) or `Explicit` (module [`explicit`], `docs/model.md` section 4;
//!   the bundle must hold its `height` parts, `precompute` and `shadowing` must be left out,
//!   and every shape using it must be a `Rectangle` without `flip_normals`). `frame`: `Local`
//!   (default) or `Macro`, only with `Explicit`.
//! - A bundle that is missing or fails the bundle reader's checks (foreign directory, corrupt
//!   EXR, wrong format version, …) is a scene error naming the scene file, the field
//!   (`materials["NAME"].bundle` or `.precompute`) and the path. Materials that name the same
//!   files share one loaded copy ([`Arc`]).
//!
//! # Tile mapping and levels
//! Tile coordinates are `(s, t) = (u · repeat.x, v · repeat.y)`, wrapped to `[0, 1)` (the maps
//! are periodic). They are the bundle's `(u, v)`: texel `(i, j)` (column `i`, row `j`, row 0
//! at the top) of an `n × n` level covers `s ∈ [i/n, (i+1)/n)`, `t ∈ [1 − (j+1)/n, 1 − j/n)`,
//! so `i = ⌊s n⌋`, `j = n − 1 − ⌊t n⌋` (`docs/bundle-format.md`). Lookups are nearest-texel
//! within a level.
//!
//! **Levels** ([`Cloth::level`]): level `L` of `N × N` maps has `N / 2^L` blocks of
//! `2^L × 2^L` level-0 texels per side, down to 1 × 1 while the resolution stays even. A hit
//! with ray footprint `w` (world width, [`ShadingContext::footprint`]) and `|dp/du|` covers
//! `l = log2(w · repeat.u · N / |dp/du|)` level-0 texels along `u` (0 when that is below 1);
//! it uses level `⌊l⌋` or `⌊l⌋ + 1`, the coarser with probability `l − ⌊l⌋` (a sampler
//! dimension, [`ShadingContext::u_level`], so deterministic), clamped to the coarsest level.
//! At every level the vertex is shaded at the level-0 texel under the hit (its yarn, coverage,
//! ply normal, visibility lobes and `F` are level 0's: the path's jitter spreads it over the
//! footprint, so their footprint average is exact); the level replaces the texel's fiber
//! lobe by the filtered lobe of its group in its block (module `prefilter`, `docs/model.md`
//! section 3). A shadow ray carries the footprint a BSDF sample from its receiver would (so
//! light and BSDF sampling see the same cloth, `docs/model.md` 2.5), and chooses between the
//! two levels by a hash of the crossing point.
//!
//! # Sides and frames
//! The renderer's local shading frame *is* the cloth frame: `x` = `dP/du` made orthogonal to
//! the shading normal (weft, `+u`), `y = z × x` (warp, `+v` for a UV layout that is not
//! mirrored), `z` = the surface's **front** normal. A ray that arrives from the front
//! (`wo.z > 0`) reads the bundle's `front` maps, one from the back (`wo.z < 0`) reads the
//! `back` maps. Both sides' vectors (and the precompute's lobes) are stored in that same
//! cloth frame, so they are used as they are: the back of a quad shows the back of the
//! fabric, with its warp and weft where they really are.
//!
//! # Visibility, transmission and straight-through light
//! `V(x, ω)` is the lobe of the side `ω` leaves through: the viewer's side for `wo` and for a
//! reflected `wi`; the **other** side's lobe at the same texel for a transmitted `wi` (light
//! arriving from behind must be clear of the back's height field) and for the straight-through
//! direction `−wo`. The weight of the viewed point is `m = V(x, wo) / F(wo)`.
//! - the BSDF the integrator sees ([`crate::material::Bsdf::Cloth`], a [`ClothSurface`]) is
//!   `f_eff = m · f(x; wo, wi) · V(x, wi)` without the delta lobe. `sample` draws the micro
//!   BSDF's non-delta lobes (the lobe number mapped past the delta interval,
//!   `uc' = P_δ + uc (1 − P_δ)`) and returns `f_eff` with the density it really used, the
//!   conditional `ClothBsdf::pdf / (1 − P_δ)`, which is also what `pdf` (NEE's MIS weight)
//!   returns.
//! - the straight-through part: on yarn `tau(wo) = (1 − c) + c exp(−T Λ(wo))`, in a gap 1,
//!   times `V(x, −wo)` (the line must be clear on both sides: sheer fabric closes up at grazing
//!   angles) and times `m`. A camera path passes with probability `tau · V(x, −wo)` and
//!   multiplies by `m` ([`crate::material::Material::pass_split`]); shadow rays multiply the
//!   whole weight ([`Cloth::pass_through`]).
//!
//! # Non-reciprocity
//! The micro BSDF is not reciprocal (the diffuse `⟨wi·np⟩/⟨wi·ns⟩` blend), and neither is the
//! normaliser `F(wo)`. The renderer traces only camera paths, which carry radiance, and
//! `eval(wo, wi)` is evaluated with `wo` towards the camera and `wi` towards the light in both
//! NEE and BSDF sampling: the form the BSDF crate documents for radiance transport. A
//! light-tracing or BDPT integrator would need the adjoint; none exists here.

pub mod explicit;
pub mod far_field;
mod maps;
mod meso;
mod prefilter;

pub use maps::{ClothMaps, FTable, Level, Shadowing};
pub use meso::{
    conditional_pdf, delta_probability, sample_non_delta, visibility, ClothSurface, Vis,
};

use crate::material::ShadingContext;
use crate::math::Rgb;
use clothc_bsdf::{ClothBsdf, ClothParams};
use glam::{Vec2, Vec3};
use prefilter::Fiber;
use std::sync::Arc;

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
    fn is_empty(&self) -> bool {
        *self == Overrides::default()
    }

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

/// How a cloth is rendered.
#[derive(Clone, Debug, Default)]
pub enum ClothModel {
    /// A flat surface with the meso-scale effective BSDF (`docs/model.md`, sections 2–3).
    #[default]
    Meso,
    /// The explicit reference (module [`explicit`], `docs/model.md` section 4): the maps'
    /// height fields as geometry (`tile`, placed on each shape by the scene builder), each
    /// hit shaded with its texel's micro BSDF in the facet's frame (`facet`, R2) or the
    /// shape's (R1).
    Explicit {
        tile: Arc<crate::geometry::sheet::SheetTile>,
        facet: bool,
    },
}

/// A cloth material: shared maps, the tile's mapping onto the UVs and overrides.
#[derive(Clone, Debug)]
pub struct Cloth {
    pub maps: Arc<ClothMaps>,
    /// Tile repeats per UV unit along u and v.
    pub repeat: Vec2,
    pub overrides: Overrides,
    /// Use the precompute data's visibility and `F` (needs [`ClothMaps::has_shadowing`]);
    /// `false`: `V ≡ 1`, `F ≡ 1`, the micro BSDF at the texel.
    pub shadowing: bool,
    /// Use the level the ray footprint selects (`false`: level 0 everywhere).
    pub mip: bool,
    pub model: ClothModel,
}

impl Cloth {
    /// The continuous mip level `log2(footprint / texel size)` of a hit (0 or more): the texel
    /// size is that of level 0 along `u`, `|dp/du| / (repeat.u N)`, in world units.
    pub fn level_f(&self, footprint: f32, dpdu_len: f32) -> f32 {
        let texel = dpdu_len / (self.repeat.x * self.maps.resolution as f32);
        let w = footprint / texel;
        if w > 1.0 && w.is_finite() {
            w.log2()
        } else {
            0.0
        }
    }

    /// The level a hit uses: between the two levels nearest [`Cloth::level_f`], the coarser
    /// with probability equal to the fraction (`ctx.u_level` decides), clamped to the levels
    /// the maps have.
    pub fn level(&self, ctx: &ShadingContext) -> usize {
        let n = self.maps.levels.len();
        if n == 1 || !self.mip || self.is_explicit() {
            return 0;
        }
        let l = self.level_f(ctx.footprint, ctx.dpdu_len);
        let base = crate::math::floor_fast(l);
        let up = (ctx.u_level < l - base) as usize;
        (base as usize + up).min(n - 1)
    }

    /// The level-0 texel under `uv` on the side `front`, its index, and the prefiltered fiber
    /// of its group at `level` (`None` at level 0 and in a gap).
    #[inline]
    fn texel(&self, uv: Vec2, front: bool, level: usize) -> (maps::Texel, usize, Option<Fiber>) {
        let cm = &*self.maps;
        let n = cm.resolution;
        let (i, j) = maps::texel_ij(n, uv * self.repeat);
        let k = (j * n + i) as usize;
        let t = if front { cm.front[k] } else { cm.back[k] };
        let fiber = match cm.levels.get(level) {
            Some(lv) if level > 0 && t.look != maps::GAP => {
                let b = ((j >> level) * lv.resolution + (i >> level)) as usize;
                lv.fibers[usize::from(!front)]
                    .find(b, prefilter::group_key(t.look, t.tangent))
                    .copied()
            }
            _ => None,
        };
        (t, k, fiber)
    }

    /// The micro BSDF of a texel at a level: the map's parameters (sanitised at load), the
    /// overrides applied, and at a coarse level the group's filtered fiber lobe; `None` in a
    /// gap.
    #[inline]
    fn micro(&self, t: &maps::Texel, fiber: Option<Fiber>) -> Option<ClothBsdf> {
        let mut p = t.params(&self.maps.looks)?;
        if !self.overrides.is_empty() {
            // The texels are sanitised at load; only overridden ones need it again.
            self.overrides.apply(&mut p);
            p = p.sanitized();
        }
        // A group without spread gives exactly the texel's own fiber.
        Some(match fiber {
            None => ClothBsdf::from_sanitized(&p),
            Some(f) => ClothBsdf::from_sanitized_spread(&p, &f.spread),
        })
    }

    /// The micro BSDF parameters at `uv` on the side `front` at level 0 (sanitised at load,
    /// [`ClothParams::sanitized`], then overridden), or `None` in a gap.
    pub fn params_at(&self, uv: Vec2, front: bool) -> Option<ClothParams> {
        let (t, _, _) = self.texel(uv, front, 0);
        let mut p = t.params(&self.maps.looks)?;
        self.overrides.apply(&mut p);
        Some(p)
    }

    /// Whether this is the explicit reference ([`ClothModel::Explicit`]).
    pub fn is_explicit(&self) -> bool {
        matches!(self.model, ClothModel::Explicit { .. })
    }

    /// Everything one vertex needs: the texel's micro BSDF (or `None` in a gap), its lobes,
    /// and the viewed point's weight `m = V(x, wo) / F(wo)` for `wo` (local frame). The
    /// texel, its lobes and `F` are level 0's at every level; the level chooses the fiber lobe.
    /// On explicit cloth: the hit texel's micro BSDF, with `m = 1` and no lobes.
    fn lookup(&self, ctx: &ShadingContext, wo: Vec3) -> (Option<ClothBsdf>, meso::Meso<'_>) {
        if let ClothModel::Explicit { facet, .. } = self.model {
            let none = meso::Meso {
                weight: 1.0,
                vis: None,
            };
            return (self.explicit_micro(ctx, facet), none);
        }
        let level = self.level(ctx);
        let (t, k, fiber) = self.texel(ctx.uv, ctx.front, level);
        let params = self.micro(&t, fiber);
        let meso = match (&self.maps.shadowing, self.shadowing) {
            // A side the precompute left out: shaded without shadowing (and reported).
            (Some(s), true) if !s.has[usize::from(wo.z < 0.0)] => {
                s.note_missing(wo.z < 0.0, &self.maps.name);
                meso::Meso {
                    weight: 1.0,
                    vis: None,
                }
            }
            (Some(s), true) => {
                let vis = Some(match &s.exact {
                    None => meso::Vis::Asg(s.lobes[k]),
                    Some((h, az)) => {
                        let at = |side: usize| &h[side][k * az..(k + 1) * az];
                        meso::Vis::Exact([at(0), at(1)])
                    }
                });
                let f = s.f[usize::from(wo.z < 0.0)].eval(wo);
                let v = visibility(&vis, wo);
                // F = 0 only where no point of the tile sees wo, so V(x, wo) = 0 as well:
                // nothing is seen, the vertex is black (the limit of V / F along the table).
                let weight = if f > 0.0 { v / f } else { 0.0 };
                meso::Meso { weight, vis }
            }
            _ => meso::Meso {
                weight: 1.0,
                vis: None,
            },
        };
        (params, meso)
    }

    /// The viewed point's weight `m = V(x, wo) / F(wo)` at a hit (1 without shadowing), for
    /// `ctx.wo`; it multiplies the BSDF and the straight-through part alike.
    pub fn view_weight(&self, ctx: &ShadingContext) -> f32 {
        self.lookup(ctx, ctx.frame.to_local(ctx.wo)).1.weight
    }

    /// The cloth BSDF at a hit, or `None` in a gap.
    pub fn surface(&self, ctx: &ShadingContext) -> Option<ClothSurface<'_>> {
        let wo = ctx.frame.to_local(ctx.wo);
        let (b, m) = self.lookup(ctx, wo);
        b.map(|b| ClothSurface::new(b, m.weight, m.vis, wo))
    }

    /// [`Cloth::surface`] and the straight-through split of [`ClothSurface::pass`] from one
    /// lookup: `(surface, weight, probability)`. In a gap there is no surface and the path
    /// passes with probability 1 and weight `m V(x, −wo)` (as [`Cloth::pass_through`]).
    #[inline]
    pub fn shade(&self, ctx: &ShadingContext) -> (Option<ClothSurface<'_>>, f32, f32) {
        let wo = ctx.frame.to_local(ctx.wo);
        let (b, m) = self.lookup(ctx, wo);
        match b {
            Some(b) => {
                let s = ClothSurface::new(b, m.weight, m.vis, wo);
                let (w, p) = s.pass(wo);
                (Some(s), w, p)
            }
            None => (None, m.straight_through(1.0, wo), 1.0),
        }
    }

    /// The micro BSDF at a hit (level from the footprint), or `None` in a gap.
    pub fn bsdf(&self, ctx: &ShadingContext) -> Option<ClothBsdf> {
        if let ClothModel::Explicit { facet, .. } = self.model {
            return self.explicit_micro(ctx, facet);
        }
        let (t, _, fiber) = self.texel(ctx.uv, ctx.front, self.level(ctx));
        self.micro(&t, fiber)
    }

    /// The straight-through weight for a ray travelling along `−wo_world`: in a gap
    /// `m V(x, −wo)`, on yarn `m tau(wo) V(x, −wo)` (see [`ClothSurface::pass`]).
    pub fn pass_through(&self, ctx: &ShadingContext, wo_world: Vec3) -> f32 {
        let wo = ctx.frame.to_local(wo_world);
        let (b, m) = self.lookup(ctx, wo);
        let tau = match b {
            None => 1.0,
            Some(b) => b.delta_transmittance(wo),
        };
        m.straight_through(tau, wo)
    }
}
