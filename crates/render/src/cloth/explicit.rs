//! The explicit reference: a cloth bundle rendered as the geometry its maps describe instead
//! of a flat surface with the meso-scale BSDF (`docs/model.md`, section 4).
//!
//! The geometry is a [`crate::geometry::sheet::Sheet`] per shape (each side's `height` map
//! as a real surface at the fabric's physical scale, holes where there is no yarn); this
//! module makes its tile from the maps and shades its hits:
//! - **Holes:** a texel with `id = 0` is a hole; one with `0 < coverage < 1` is a hole with
//!   probability `1 − coverage`, decided per texel by a hash of its position (the same number
//!   for both sides, so a thin edge is open or closed through the whole sheet). A texel that
//!   is not a hole is fully covered: its micro BSDF has `coverage = 1`.
//! - **Shading:** the micro BSDF of the texel the hit lands on, with no visibility and no
//!   normaliser (`V ≡ 1`, `F ≡ 1`: the geometry does their work). `frame: Local` (R2 of
//!   `MODEL-NOTES.md`, the default) evaluates it in the facet's own frame: `ns` = the facet's
//!   normal, `np` = the map's ply normal, `t` = the map's tangent projected onto the facet's
//!   plane (the slab follows the ply, and the fibres lie in it). `frame: Macro` (R1)
//!   evaluates it in the shape's frame, as the meso model does.
//! - **Crossing:** light the BSDF transmits and the unscattered slab light leave from the
//!   other side's surface at the same `(s, t)` (the integrator starts those rays at
//!   [`crate::geometry::SurfaceHit::through`]); light through a hole goes straight on.

use super::Cloth;
use crate::geometry::sheet::SheetTile;
use crate::material::ShadingContext;
use clothc_bsdf::{ClothBsdf, ClothParams};
use clothc_bundle::Maps;
use glam::Vec3;

/// A number in `[0, 1)` for texel `(i, j)`: the hole decision of partly covered texels.
fn texel_u01(i: u32, j: u32) -> f32 {
    // The sampler's lowbias32 finaliser (the holes of the measured references in
    // docs/trade.md were drawn with it).
    let h = i.wrapping_mul(0x9e37_79b9) ^ j.wrapping_mul(0x85eb_ca6b).rotate_left(13);
    crate::math::u01(crate::sampler::hash_u32(h))
}

/// Whether texel `k` (row-major, row 0 at the top) of an `n × n` side is a hole.
pub fn is_hole(n: u32, k: usize, id: u32, coverage: f32) -> bool {
    let (i, j) = (k as u32 % n, k as u32 / n);
    // `coverage` NaN counts as 0 (a hole); 1 is never a hole (the number is below 1).
    id == 0 || coverage.is_nan() || texel_u01(i, j) >= coverage
}

/// The explicit geometry of a bundle's tile: both sides' heights and holes. The bundle must
/// hold its `height` parts (the scene loader checks it).
pub fn sheet_tile(maps: &Maps) -> SheetTile {
    let n = maps.resolution;
    let holes = |s: &clothc_bundle::SideMaps| -> Vec<bool> {
        (0..s.len())
            .map(|k| is_hole(n, k, s.id[k], s.coverage[k]))
            .collect()
    };
    let (hf, hb) = (holes(&maps.front), holes(&maps.back));
    SheetTile::new(n, [&maps.front.height, &maps.back.height], [&hf, &hb])
}

/// `v` given in the frame `from` (local coordinates), in the frame `to`.
#[inline]
fn reframe(v: Vec3, from: &crate::math::Frame, to: &crate::math::Frame) -> Vec3 {
    to.to_local(from.to_world(v))
}

impl Cloth {
    /// The micro BSDF of an explicit hit: the texel under `ctx.uv` (the sheet gives its
    /// centre), fully covered, its vectors in `ctx.frame`; `None` in a gap.
    pub(super) fn explicit_micro(&self, ctx: &ShadingContext, facet: bool) -> Option<ClothBsdf> {
        let (t, _, _) = self.texel(ctx.uv, ctx.front, 0);
        let mut p: ClothParams = t.params(&self.maps.looks)?;
        p.coverage = 1.0;
        self.overrides.apply(&mut p);
        p.normal = reframe(p.normal, &ctx.base, &ctx.frame);
        let tangent = reframe(p.tangent, &ctx.base, &ctx.frame);
        p.tangent = if facet {
            // The fibres lie in the facet: the tangent's part along the facet normal goes.
            Vec3::new(tangent.x, tangent.y, 0.0).normalize_or(Vec3::X)
        } else {
            tangent
        };
        Some(ClothBsdf::from_sanitized(&p.sanitized()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_follow_coverage() {
        let n = 256;
        let count = |c: f32| {
            (0..(n * n) as usize)
                .filter(|&k| is_hole(n, k, 1, c))
                .count()
        };
        assert_eq!(count(1.0), 0);
        assert_eq!(count(0.0), (n * n) as usize);
        assert_eq!((0..16).filter(|&k| is_hole(4, k, 0, 1.0)).count(), 16);
        for c in [0.1f32, 0.5, 0.9] {
            let frac = count(c) as f32 / (n * n) as f32;
            // 65536 texels: the standard deviation of the fraction is below 0.002.
            assert!((frac - (1.0 - c)).abs() < 0.01, "{c}: {frac}");
        }
        assert!(is_hole(4, 3, 1, f32::NAN));
    }

    #[test]
    fn the_tangent_is_kept_in_the_facet_plane() {
        let t = Vec3::new(0.6, 0.0, 0.8);
        let base = crate::math::Frame::from_normal_tangent(Vec3::Z, Vec3::X);
        let n = Vec3::new(0.3, 0.1, 1.0).normalize();
        let facet = crate::math::Frame::from_normal_tangent(n, Vec3::X);
        let tl = reframe(t, &base, &facet);
        assert!((facet.to_world(tl) - t).length() < 1e-5);
    }
}
