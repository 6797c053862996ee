//! Explicit cloth geometry: a periodic two-sided height field laid over a parallelogram
//! (a `Rectangle` shape), traced in tile space so that a swatch of many tiles costs one
//! tile's memory. It is the geometry of the explicit reference (`docs/model.md`, section 4).
//!
//! # The surface
//! A [`SheetTile`] holds, for each side, the `N × N` heights (mm about the mid-plane, the
//! bundle's `height` maps) and which texels are holes. Vertices sit at texel centres; each
//! cell between four of them is two triangles split along its `(0, 0)–(1, 1)` diagonal, so
//! the surface is the piecewise-linear interpolation of the heights (the precompute's horizon
//! sweep interpolates linearly too), and the tile wraps periodically in both directions.
//! - The **front** surface faces `+z` (out of the front), the **back** surface `−z`. A surface
//!   is hit only from outside (one-sided): the inside of the sheet is not simulated, so a ray
//!   that enters it through a hole travels straight on until it leaves.
//! - A hit whose nearest texel is a hole on that side is no hit (the hole is cut out of the
//!   triangles around it texel by texel, as the meso model's nearest-texel lookup sees it).
//!
//! # Placement
//! A [`Sheet`] places the tile on a parallelogram: `(u, v)` the shape's UVs, `(s, t) =
//! (u · repeat.x, v · repeat.y)` tile coordinates, height `z` mm along the shape's front
//! normal times `mm` (world units per mm). In grid coordinates `(a, b) = (s N − ½, t N − ½)`
//! vertex `(i, r)` (column `i`, row `r` counted from the bottom) sits at integer `(i, r)`;
//! the map from `(a, b, z)` to world space is affine, so a ray keeps its parameter `t` and is
//! intersected there. Only `u, v ∈ [0, 1]` is covered (the shape's extent; its edges are
//! open).
//!
//! # Hits
//! [`Sheet::intersect`] returns the distance and a packed facet id (cell, triangle, side and
//! nearest texel); [`Sheet::attributes`] turns it into the hit's normal (the facet's, on the
//! side of `+z`, so a ray meeting the back surface comes from the sheet's back), the UV of the
//! texel's centre (so a lookup of the UV reads exactly that texel), the point on the other
//! side's surface at the same `(s, t)` where light crossing the sheet leaves (the hit itself
//! where the two surfaces cross, beside gaps), and a ray offset much smaller than a texel.

use glam::{Mat3, Vec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use std::sync::Arc;

/// The largest `N` a sheet supports (its cell index is packed into 24 bits).
pub const MAX_RESOLUTION: u32 = 4096;

/// One side's heights, holes and min–max pyramid.
#[derive(Debug)]
struct Side {
    /// Heights in grid order: `h[r · N + i]`, row `r` from the bottom.
    h: Vec<f32>,
    /// Hole bits in grid order.
    hole: Vec<u64>,
    /// `pyr[l][y · dims[l] + x]`: (min, max) of the heights over the cells of node `(x, y)` at
    /// level `l` (level 0: one cell and its four corners).
    pyr: Vec<Vec<[f32; 2]>>,
    dims: Vec<u32>,
}

impl Side {
    fn new(n: u32, rows_top_down: &[f32], holes_top_down: &[bool]) -> Side {
        let nu = n as usize;
        let flip = |k: usize| (nu - 1 - k / nu) * nu + k % nu;
        let h: Vec<f32> = (0..nu * nu).map(|k| rows_top_down[flip(k)]).collect();
        let mut hole = vec![0u64; (nu * nu).div_ceil(64)];
        for k in 0..nu * nu {
            if holes_top_down[flip(k)] {
                hole[k / 64] |= 1 << (k % 64);
            }
        }
        let at = |i: usize, r: usize| h[(r % nu) * nu + i % nu];
        let mut pyr = vec![(0..nu * nu)
            .map(|k| {
                let (i, r) = (k % nu, k / nu);
                let c = [at(i, r), at(i + 1, r), at(i, r + 1), at(i + 1, r + 1)];
                [
                    c.iter().copied().fold(f32::INFINITY, f32::min),
                    c.iter().copied().fold(f32::NEG_INFINITY, f32::max),
                ]
            })
            .collect::<Vec<_>>()];
        let mut dims = vec![n];
        while *dims.last().expect("one level") > 1 {
            let (prev, pd) = (pyr.last().expect("one level"), *dims.last().expect("one"));
            let d = pd.div_ceil(2);
            let mut next = vec![[f32::INFINITY, f32::NEG_INFINITY]; (d * d) as usize];
            for y in 0..pd {
                for x in 0..pd {
                    let c = prev[(y * pd + x) as usize];
                    let e = &mut next[((y / 2) * d + x / 2) as usize];
                    e[0] = e[0].min(c[0]);
                    e[1] = e[1].max(c[1]);
                }
            }
            pyr.push(next);
            dims.push(d);
        }
        Side { h, hole, pyr, dims }
    }

    #[inline]
    fn is_hole(&self, k: usize) -> bool {
        self.hole[k / 64] >> (k % 64) & 1 == 1
    }
}

/// One tile of explicit cloth geometry: both sides' height fields and holes.
#[derive(Debug)]
pub struct SheetTile {
    n: u32,
    sides: [Side; 2],
    /// The lowest and highest height of either side (mm).
    z_range: [f32; 2],
}

impl SheetTile {
    /// A tile from `n × n` heights (mm, row 0 at the top as the bundle stores them) and hole
    /// flags of the front and the back. `n` must be `1..=MAX_RESOLUTION` and the heights
    /// finite (the bundle reader checks both).
    pub fn new(n: u32, heights: [&[f32]; 2], holes: [&[bool]; 2]) -> SheetTile {
        assert!((1..=MAX_RESOLUTION).contains(&n));
        let sides = [0, 1].map(|s| Side::new(n, heights[s], holes[s]));
        let lo = sides.iter().map(|s| s.pyr.last().expect("root")[0][0]);
        let hi = sides.iter().map(|s| s.pyr.last().expect("root")[0][1]);
        SheetTile {
            n,
            z_range: [
                lo.fold(f32::INFINITY, f32::min),
                hi.fold(f32::NEG_INFINITY, f32::max),
            ],
            sides,
        }
    }

    /// Bytes of geometry held (heights, holes and pyramids of both sides).
    pub fn memory_bytes(&self) -> usize {
        self.sides
            .iter()
            .map(|s| {
                s.h.len() * 4 + s.hole.len() * 8 + s.pyr.iter().map(|l| l.len() * 8).sum::<usize>()
            })
            .sum()
    }

    #[inline]
    fn height(&self, side: usize, i: i64, r: i64) -> f32 {
        let n = self.n as i64;
        self.sides[side].h[(r.rem_euclid(n) * n + i.rem_euclid(n)) as usize]
    }

    /// The triangle `tri` of cell `(ci, cr)` on `side`: its height at the cell's `(0, 0)`
    /// corner and its gradient `(∂z/∂a, ∂z/∂b)`.
    #[inline]
    fn plane(&self, side: usize, ci: i64, cr: i64, tri: u32) -> (f32, f32, f32) {
        let h00 = self.height(side, ci, cr);
        let h11 = self.height(side, ci + 1, cr + 1);
        if tri == 0 {
            let h10 = self.height(side, ci + 1, cr);
            (h00, h10 - h00, h11 - h10)
        } else {
            let h01 = self.height(side, ci, cr + 1);
            (h00, h11 - h01, h01 - h00)
        }
    }

    /// The surface height of `side` at grid point `(a, b)` (any tile).
    fn height_at(&self, side: usize, a: f32, b: f32) -> f32 {
        let (ci, cr) = (a.floor(), b.floor());
        let (fa, fb) = (a - ci, b - cr);
        let tri = u32::from(fb > fa);
        let (h, ga, gb) = self.plane(side, ci as i64, cr as i64, tri);
        h + ga * fa + gb * fb
    }

    /// The closest hit of one side inside the tile's cells `[0, N)²` (ray in that tile's grid
    /// coordinates) with `tmin < t < tmax`: `(t, packed id)`.
    fn side_hit(&self, side: usize, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<(f32, u32)> {
        let s = &self.sides[side];
        let n = self.n;
        let top = s.dims.len() - 1;
        let inv = Vec3::new(safe_inv(d.x), safe_inv(d.y), 0.0);
        let mut best: Option<(f32, u32)> = None;
        let mut tmax = tmax;
        let mut stack = [(0u8, 0u32, 0u32); 64];
        stack[0] = (top as u8, 0, 0);
        let mut sp = 1usize;
        // Children nearest the ray's origin are pushed last (visited first).
        let (fx, fy) = (u32::from(d.x < 0.0), u32::from(d.y < 0.0));
        while sp > 0 {
            sp -= 1;
            let (l, x, y) = stack[sp];
            let size = 1u32 << l;
            let (a0, b0) = ((x * size) as f32, (y * size) as f32);
            let (a1, b1) = (
                ((x + 1) * size).min(n) as f32,
                ((y + 1) * size).min(n) as f32,
            );
            let (ta0, ta1) = slab(o.x, inv.x, a0, a1);
            let (tb0, tb1) = slab(o.y, inv.y, b0, b1);
            let t0 = ta0.max(tb0).max(tmin);
            let t1 = ta1.min(tb1).min(tmax);
            if t0.is_nan() || t1.is_nan() || t0 > t1 {
                continue;
            }
            let [lo, hi] = s.pyr[l as usize][(y * s.dims[l as usize] + x) as usize];
            let (z0, z1) = (o.z + d.z * t0, o.z + d.z * t1);
            if z0.max(z1) < lo || z0.min(z1) > hi {
                continue;
            }
            if l == 0 {
                for tri in 0..2 {
                    if let Some(h) = self.triangle_hit(side, x, y, tri, o, d, tmin, tmax) {
                        tmax = h.0;
                        best = Some(h);
                    }
                }
                continue;
            }
            let d1 = s.dims[l as usize - 1];
            for k in [3u32, 1, 2, 0] {
                let (cx, cy) = (2 * x + ((k & 1) ^ fx), 2 * y + ((k >> 1) ^ fy));
                if cx < d1 && cy < d1 {
                    stack[sp] = (l - 1, cx, cy);
                    sp += 1;
                }
            }
        }
        best
    }

    /// A hit of triangle `tri` of cell `(ci, cr)` seen from outside `side`, not in a hole.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn triangle_hit(
        &self,
        side: usize,
        ci: u32,
        cr: u32,
        tri: u32,
        o: Vec3,
        d: Vec3,
        tmin: f32,
        tmax: f32,
    ) -> Option<(f32, u32)> {
        let (h00, ga, gb) = self.plane(side, ci as i64, cr as i64, tri);
        // `(−ga, −gb, 1)` is the facet's up normal (as a covector of grid space).
        let den = d.z - ga * d.x - gb * d.y;
        let outside = if side == 0 { den < 0.0 } else { den > 0.0 };
        if !outside {
            return None;
        }
        let (ox, oy) = (o.x - ci as f32, o.y - cr as f32);
        let t = (h00 - (o.z - ga * ox - gb * oy)) / den;
        if !(t > tmin && t < tmax) {
            return None;
        }
        let (fa, fb) = (ox + t * d.x, oy + t * d.y);
        // A little slack on the edges, so no ray slips between two triangles.
        const E: f32 = 1e-5;
        let inside = if tri == 0 {
            (-E..=1.0 + E).contains(&fa) && fb >= -E && fb <= fa + E
        } else {
            (-E..=1.0 + E).contains(&fb) && fa >= -E && fa <= fb + E
        };
        if !inside {
            return None;
        }
        let (dx, dy) = (u32::from(fa >= 0.5), u32::from(fb >= 0.5));
        let (ti, tr) = ((ci + dx) % self.n, (cr + dy) % self.n);
        if self.sides[side].is_hole((tr * self.n + ti) as usize) {
            return None;
        }
        let packed = (cr * self.n + ci) | tri << 24 | (side as u32) << 25 | dx << 26 | dy << 27;
        Some((t, packed))
    }
}

#[inline]
fn safe_inv(x: f32) -> f32 {
    if x.abs() > 1e-30 {
        1.0 / x
    } else {
        1e30_f32.copysign(x)
    }
}

/// The parameter interval of `o + t d` inside `[lo, hi]` (`inv = 1 / d`).
#[inline]
fn slab(o: f32, inv: f32, lo: f32, hi: f32) -> (f32, f32) {
    let (t0, t1) = ((lo - o) * inv, (hi - o) * inv);
    (t0.min(t1), t0.max(t1))
}

/// How a sheet's hits are shaded: on the facet (its normal is the shading normal) or on the
/// macro surface (the shape's normal is).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SheetShading {
    Facet,
    Macro,
}

/// A [`SheetTile`] placed on a parallelogram.
#[derive(Debug, Clone)]
pub struct Sheet {
    pub tile: Arc<SheetTile>,
    /// World position of grid point `(a, b, z) = (0, 0, 0)` and the world vectors of one
    /// unit of `a`, `b` and `z`.
    origin: Vec3,
    ea: Vec3,
    eb: Vec3,
    ez: Vec3,
    /// The inverse of `[ea eb ez]`.
    inv: Mat3,
    /// The grid extent of `u, v ∈ [0, 1]`: `a ∈ [−½, a_max]`, `b ∈ [−½, b_max]`.
    a_max: f32,
    b_max: f32,
    /// Tile repeats per UV unit.
    repeat: Vec2,
    /// The shape's front normal (unit) and `dp/du`.
    base_n: Vec3,
    dpdu: Vec3,
    shading: SheetShading,
    /// World distance a ray leaving a hit is moved off it.
    eps: f32,
}

/// What [`Sheet::attributes`] gives a hit.
#[derive(Clone, Copy, Debug)]
pub struct SheetHit {
    pub p: Vec3,
    /// The facet's unit normal, on the `+z` (front) side of the sheet.
    pub ng: Vec3,
    /// The shading normal: `ng` for facet shading, the shape's front normal for macro.
    pub ns: Vec3,
    /// The UV of the hit texel's centre.
    pub uv: Vec2,
    pub dpdu: Vec3,
    /// The shape's front normal.
    pub base_n: Vec3,
    /// Where light crossing the sheet here leaves: the other side's surface at the same
    /// `(s, t)`.
    pub through: Vec3,
    pub eps: f32,
}

impl Sheet {
    /// Places `tile` on the parallelogram `corner + u du + v dv` (`u, v ∈ [0, 1]`, the front
    /// on the side of `du × dv`), the tile repeating `repeat` times per UV unit, heights
    /// scaled by `mm` world units per mm.
    pub fn new(
        tile: Arc<SheetTile>,
        corner: Vec3,
        du: Vec3,
        dv: Vec3,
        repeat: Vec2,
        mm: f32,
        shading: SheetShading,
    ) -> Option<Sheet> {
        let n = tile.n as f32;
        let base_n = du.cross(dv).normalize_or_zero();
        let ea = du / (n * repeat.x);
        let eb = dv / (n * repeat.y);
        let ez = base_n * mm;
        let m = Mat3::from_cols(ea, eb, ez);
        let det = m.determinant();
        if !(det.abs() > 0.0 && det.is_finite() && base_n != Vec3::ZERO) {
            return None;
        }
        let origin = corner + 0.5 * ea + 0.5 * eb;
        let scale = corner.abs().max_element() + du.length() + dv.length();
        let eps = (0.01 * ea.length().min(eb.length())).max(4e-7 * (1.0 + scale));
        Some(Sheet {
            tile,
            origin,
            ea,
            eb,
            ez,
            inv: m.inverse(),
            a_max: n * repeat.x - 0.5,
            b_max: n * repeat.y - 0.5,
            repeat,
            base_n,
            dpdu: du,
            shading,
            eps,
        })
    }

    /// The world box of the sheet (its parallelogram thickened by the height range).
    pub fn aabb(&self) -> Aabb {
        let [z0, z1] = self.tile.z_range;
        let mut pts = Vec::with_capacity(8);
        for a in [-0.5, self.a_max] {
            for b in [-0.5, self.b_max] {
                for z in [z0, z1] {
                    pts.push(Vec3A::from(self.world(a, b, z)));
                }
            }
        }
        let mut bx = Aabb::from_points(&pts);
        let pad = Vec3A::splat(self.eps);
        bx.min -= pad;
        bx.max += pad;
        bx
    }

    #[inline]
    fn world(&self, a: f32, b: f32, z: f32) -> Vec3 {
        self.origin + self.ea * a + self.eb * b + self.ez * z
    }

    /// The closest hit of `o + t d` with `tmin < t < tmax`: `(t, packed facet id)`.
    pub fn intersect(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<(f32, u32)> {
        let ol = self.inv * (o - self.origin);
        let dl = self.inv * d;
        let [z0, z1] = self.tile.z_range;
        let (ta0, ta1) = slab(ol.x, safe_inv(dl.x), -0.5, self.a_max);
        let (tb0, tb1) = slab(ol.y, safe_inv(dl.y), -0.5, self.b_max);
        let (tz0, tz1) = slab(ol.z, safe_inv(dl.z), z0, z1);
        let t_in = ta0.max(tb0).max(tz0).max(tmin);
        let t_out = ta1.min(tb1).min(tz1).min(tmax);
        if t_in.is_nan() || t_out.is_nan() || t_in > t_out {
            return None;
        }
        // Walk the tiles the ray crosses in order (a 2D DDA over tiles of N × N cells); the
        // first tile with a hit holds the closest.
        let n = self.tile.n as f32;
        let p = ol + dl * t_in;
        let (mut tx, mut ty) = ((p.x / n).floor(), (p.y / n).floor());
        let step = |d: f32| if d >= 0.0 { 1.0 } else { -1.0 };
        let (sx, sy) = (step(dl.x), step(dl.y));
        let next = |t: f32, o: f32, d: f32, s: f32| {
            let edge = (t + f32::from(s > 0.0)) * n;
            if d == 0.0 {
                f32::INFINITY
            } else {
                (edge - o) / d
            }
        };
        let mut t0 = t_in;
        for _ in 0..1 << 20 {
            let nx = next(tx, ol.x, dl.x, sx);
            let ny = next(ty, ol.y, dl.y, sy);
            let t1 = nx.min(ny).min(t_out);
            let shift = Vec3::new(tx * n, ty * n, 0.0);
            let ot = ol - shift;
            // A hair of overlap between tiles, so a hit on their common edge is not lost.
            let (lo, hi) = (t0 - 1e-6 * t0.abs(), t1 + 1e-6 * t1.abs());
            let mut best: Option<(f32, u32)> = None;
            for side in 0..2 {
                let cap = best.map_or(hi, |b| b.0);
                if let Some(h) = self
                    .tile
                    .side_hit(side, ot, dl, lo.max(tmin), cap.min(tmax))
                {
                    best = Some(h);
                }
            }
            if best.is_some() {
                return best;
            }
            if t1 >= t_out {
                return None;
            }
            if nx <= ny {
                tx += sx;
            } else {
                ty += sy;
            }
            t0 = t1;
        }
        None
    }

    /// The attributes of a hit `(t, packed)` of [`Sheet::intersect`] on the ray `o + t d`.
    pub fn attributes(&self, o: Vec3, d: Vec3, t: f32, packed: u32) -> SheetHit {
        let tile = &*self.tile;
        let n = tile.n;
        let cell = packed & 0x00ff_ffff;
        let tri = packed >> 24 & 1;
        let side = (packed >> 25 & 1) as usize;
        let (dx, dy) = (packed >> 26 & 1, packed >> 27 & 1);
        let (ci, cr) = (cell % n, cell / n);
        let (_, ga, gb) = tile.plane(side, ci as i64, cr as i64, tri);
        let p = o + d * t;
        // The facet's normal: the grid covector (−ga, −gb, 1) mapped to world space.
        let ng = (self.inv.transpose() * Vec3::new(-ga, -gb, 1.0)).normalize_or(self.base_n);
        let pl = self.inv * (p - self.origin);
        let nf = n as f32;
        let (ti, tr) = ((ci + dx) % n, (cr + dy) % n);
        // The tile the hit lies in; a hit on a tile's edge may be given the neighbour's tile
        // number, which names the same texel once the UV wraps.
        let (tx, ty) = (
            ((pl.x + 0.5 - ti as f32) / nf).round(),
            ((pl.y + 0.5 - tr as f32) / nf).round(),
        );
        let uv = Vec2::new(
            (tx + (ti as f32 + 0.5) / nf) / self.repeat.x,
            (ty + (tr as f32 + 0.5) / nf) / self.repeat.y,
        );
        let z_here = tile.height_at(side, pl.x, pl.y);
        let z_other = tile.height_at(1 - side, pl.x, pl.y);
        // Where the two surfaces cross (beside a gap, whose front height is the far side of
        // the cloth), the sheet has no thickness: light leaves where it arrived.
        let crossed = if side == 0 {
            z_other > z_here
        } else {
            z_other < z_here
        };
        let through = if crossed {
            p
        } else {
            p + self.ez * (z_other - z_here)
        };
        SheetHit {
            p,
            ng,
            ns: match self.shading {
                SheetShading::Facet => ng,
                SheetShading::Macro => self.base_n,
            },
            uv,
            dpdu: self.dpdu,
            base_n: self.base_n,
            through,
            eps: self.eps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tile(
        n: u32,
        f: impl Fn(u32, u32) -> f32,
        back: f32,
        hole: impl Fn(u32) -> bool,
    ) -> SheetTile {
        let front: Vec<f32> = (0..n * n).map(|k| f(k % n, k / n)).collect();
        let back = vec![back; (n * n) as usize];
        let holes: Vec<bool> = (0..n * n).map(hole).collect();
        SheetTile::new(n, [&front, &back], [&holes, &holes])
    }

    fn unit_sheet(t: SheetTile, repeat: f32) -> Sheet {
        Sheet::new(
            Arc::new(t),
            Vec3::new(-0.5, -0.5, 0.0),
            Vec3::X,
            Vec3::Y,
            Vec2::splat(repeat),
            0.01,
            SheetShading::Facet,
        )
        .expect("valid")
    }

    #[test]
    fn a_flat_sheet_is_hit_at_its_height_from_both_sides() {
        let s = unit_sheet(tile(8, |_, _| 2.0, -1.0, |_| false), 3.0);
        let (t, _) = s
            .intersect(Vec3::new(0.1, 0.2, 1.0), -Vec3::Z, 0.0, 10.0)
            .unwrap();
        assert!((t - 0.98).abs() < 1e-5, "{t}");
        let (t, k) = s
            .intersect(Vec3::new(0.1, 0.2, -1.0), Vec3::Z, 0.0, 10.0)
            .unwrap();
        assert!((t - 0.99).abs() < 1e-5, "{t}");
        let h = s.attributes(Vec3::new(0.1, 0.2, -1.0), Vec3::Z, t, k);
        // Back hit: normal on the front side, the ray comes against it.
        assert!(h.ng.dot(Vec3::Z) > 0.999);
        assert!((h.through.z - 0.02).abs() < 1e-5, "{}", h.through);
        // Outside the rectangle: no hit.
        assert!(s
            .intersect(Vec3::new(0.6, 0.2, 1.0), -Vec3::Z, 0.0, 10.0)
            .is_none());
    }

    #[test]
    fn holes_let_rays_through_and_the_inside_is_not_hit() {
        // Every texel a hole on both sides: nothing is hit.
        let s = unit_sheet(tile(4, |_, _| 1.0, -1.0, |_| true), 1.0);
        assert!(s
            .intersect(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z, 0.0, 10.0)
            .is_none());
        // A ray starting inside the sheet going up does not hit the front from inside.
        let s = unit_sheet(tile(4, |_, _| 1.0, -1.0, |_| false), 1.0);
        assert!(s
            .intersect(Vec3::new(0.0, 0.0, 0.0), Vec3::Z, 0.0, 10.0)
            .is_none());
    }

    #[test]
    fn the_uv_names_the_hit_texel_and_tiles_wrap() {
        // Heights rise with the column, so the hit point says which texel it is under.
        let n = 16;
        let s = unit_sheet(tile(n, |i, _| i as f32 * 0.01, -1.0, |_| false), 4.0);
        let mut rng = crate::math::test_rng(7);
        for _ in 0..2000 {
            let (x, y) = (rng() - 0.5, rng() - 0.5);
            let o = Vec3::new(x, y, 1.0);
            let d = Vec3::new(0.3 * (rng() - 0.5), 0.3 * (rng() - 0.5), -1.0).normalize();
            let Some((t, k)) = s.intersect(o, d, 0.0, 10.0) else {
                continue;
            };
            let h = s.attributes(o, d, t, k);
            let st = (h.p.truncate() + Vec2::splat(0.5)) * 4.0;
            let want = ((st.x * n as f32 + 0.0).floor() as i64).rem_euclid(n as i64);
            let got = ((h.uv.x * 4.0 * n as f32).floor() as i64).rem_euclid(n as i64);
            // The texel is the nearest one to the hit, up to the edge slack.
            let frac = (st.x * n as f32).fract();
            if frac > 1e-3 && frac < 1.0 - 1e-3 {
                assert_eq!(got, want, "{st}");
            }
        }
    }

    #[test]
    fn grazing_rays_find_the_first_ridge_across_many_tiles() {
        // A ridge at column 0 of every tile, 1 mm high; elsewhere 0.
        let n = 8;
        let s = unit_sheet(
            tile(n, |i, _| if i == 0 { 1.0 } else { 0.0 }, -1.0, |_| false),
            32.0,
        );
        // At z = 0.5 mm (0.005 world), travelling along +x: the first ridge ahead is hit.
        let o = Vec3::new(-0.49, 0.013, 0.005);
        let (t, k) = s.intersect(o, Vec3::X, 0.0, 10.0).expect("hits a ridge");
        let h = s.attributes(o, Vec3::X, t, k);
        // Ridges at tile starts: u = k / 32 (+ half a texel, where the vertex sits).
        let tile_w = 1.0 / 32.0;
        let first = ((o.x + 0.5) / tile_w).ceil() * tile_w - 0.5 + 0.5 * tile_w / n as f32;
        assert!(h.p.x <= first + 1e-4 && h.p.x > o.x, "{} vs {first}", h.p.x);
        assert!(h.ng.x < 0.0);
    }
}
