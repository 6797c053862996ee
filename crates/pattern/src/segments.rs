//! The rasteriser's acceleration structure: yarn centrelines cut into straight [`Segment`]s,
//! and a periodic uniform [`Grid`] over the tile listing, per cell, the segments whose tube
//! footprint covers it (in segment order, so ties resolve the same way whatever the grid).
//! A query first rejects the segments that end before or start after the point from their
//! [`Cull`] record (one cache line each), then evaluates the rest with [`local`].
//!
//! The grid's cells are no wider than half the thinnest yarn and no longer than a typical
//! segment, within [`GRID_AXIS_MAX`] per axis, [`GRID_CELLS_MAX`] in all and [`GRID_ENTRIES_MAX`]
//! entries (coarser cells when a wide yarn would cover too many thin ones): finer cells only
//! change the time, never the result.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::fabric::{Fabric, YarnCurve};

/// One straight piece of a yarn's centreline, in two cache lines: the first holds what
/// [`local`] reads for every candidate, the second what shading the winner reads.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct Segment {
    pub(crate) a2: DVec2,
    pub(crate) dir2: DVec2,
    pub(crate) len2: f64,
    pub(crate) half_width: f64,
    /// Heights of the two ends.
    pub(crate) az: f64,
    pub(crate) bz: f64,
    /// The unit 3D direction `(b − a) / len3`.
    pub(crate) axis: DVec3,
    pub(crate) len3: f64,
    pub(crate) s0: f64,
    pub(crate) slope: f64,
    pub(crate) vert_half: f64,
    /// Index of the segment within its yarn.
    pub(crate) local: u32,
    pub(crate) yarn: u32,
}

impl Segment {
    /// The unit normal of the segment in the plane (`dir2` turned a quarter to the left).
    pub(crate) fn perp2(&self) -> DVec2 {
        DVec2::new(-self.dir2.y, self.dir2.x)
    }
}

/// What the grid query needs to skip a segment that does not reach the query point along its
/// length, in one cache line.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct Cull {
    pub(crate) mid: DVec2,
    pub(crate) a2: DVec2,
    pub(crate) dir2: DVec2,
    pub(crate) len2: f64,
    pub(crate) cap_reach: f64,
}

impl Cull {
    /// `cap_reach`: how far past its ends the segment's round cap must be looked up (bends
    /// only).
    pub(crate) fn new(s: &Segment, cap_reach: f64) -> Self {
        Cull {
            mid: s.a2 + s.dir2 * (0.5 * s.len2),
            a2: s.a2,
            dir2: s.dir2,
            len2: s.len2,
            cap_reach,
        }
    }
}

/// The segment grid (see the module doc).
pub(crate) struct Grid {
    /// Cell `c`'s segments are `indices[offsets[c]..offsets[c + 1]]` (one flat array: no
    /// allocation per cell, so the grid can be fine on large tiles).
    pub(crate) offsets: Vec<u32>,
    pub(crate) indices: Vec<u32>,
    pub(crate) nx: usize,
    pub(crate) ny: usize,
    pub(crate) cell: DVec2,
}

/// The most cells per axis of the segment grid, and in all (4 bytes each in `offsets`).
pub(crate) const GRID_AXIS_MAX: usize = 4096;
pub(crate) const GRID_CELLS_MAX: usize = 1 << 22;
/// The most cell entries (segment indices, 4 bytes each) the grid may hold: 256 MiB. With
/// [`MAX_TILE_POINTS`](crate::fabric::MAX_TILE_POINTS) segments of which each covers one cell
/// (the grid's own cells at their coarsest), this always fits.
pub(crate) const GRID_ENTRIES_MAX: u64 = 1 << 26;
/// And at most this many entries per segment (beyond 2²⁰ in all): every woven pattern and
/// real draft here has 51, the knits fewer, so only tiles of very unequal yarns coarsen.
pub(crate) const GRID_ENTRIES_PER_SEGMENT: u64 = 128;

/// Lateral coordinate `x ∈ [-1, 1]`, parameter `t`, envelope `e = √(1 − r²)` and centre height
/// of the closest point of segment `s` to `q`, whose distance along the segment from its start
/// is `along`, or `None` if `q` is outside the tube.
pub(crate) fn local(s: &Segment, q: DVec2, along: f64) -> Option<(f64, f64, f64, f64)> {
    let t = (along / s.len2).clamp(0.0, 1.0);
    let c = s.a2 + s.dir2 * (t * s.len2);
    let l = q - c;
    let r2 = l.length_squared() / (s.half_width * s.half_width);
    // The outline is closed (with a rounding margin), so abutting yarns leave no seam between
    // them for a sample to fall through.
    if r2 > 1.0 + 1e-9 {
        return None;
    }
    let r2 = r2.min(1.0);
    let x = (l.dot(s.perp2()) / s.half_width).clamp(-1.0, 1.0);
    let e = (1.0 - r2).sqrt();
    let zc = s.az + t * (s.bz - s.az);
    Some((x, t, e, zc))
}

/// The centrelines' segments, and each one's cap reach (for [`Cull`]).
pub(crate) fn build_segments(fabric: &Fabric) -> (Vec<Segment>, Vec<f64>) {
    // Yarn by yarn in parallel, joined in yarn order (a large draft has millions).
    let per_yarn: Vec<(Vec<Segment>, Vec<f64>)> = fabric
        .yarns
        .par_iter()
        .enumerate()
        .map(|(yi, y)| yarn_segments(yi, y))
        .collect();
    let total = per_yarn.iter().map(|(s, _)| s.len()).sum();
    let mut segs = Vec::with_capacity(total);
    let mut caps = Vec::with_capacity(total);
    for (s, c) in per_yarn {
        segs.extend(s);
        caps.extend(c);
    }
    (segs, caps)
}

/// One yarn's segments (`yi` its index) and their cap reaches.
fn yarn_segments(yi: usize, y: &YarnCurve) -> (Vec<Segment>, Vec<f64>) {
    let mut segs = Vec::with_capacity(y.points.len());
    let mut s0 = 0.0;
    for (local, w) in y.points.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let d2 = b.truncate() - a.truncate();
        let len2 = d2.length();
        let len3 = (b - a).length();
        if len3 <= 0.0 {
            continue;
        }
        let dir2 = if len2 > 1e-12 { d2 / len2 } else { DVec2::X };
        let slope = if len2 > 1e-12 {
            (b.z - a.z) / len2
        } else {
            0.0
        };
        let vert = y.half_thickness * (1.0 + slope * slope).sqrt().min(4.0);
        segs.push(Segment {
            a2: a.truncate(),
            dir2,
            len2: len2.max(1e-12),
            half_width: y.half_width,
            az: a.z,
            bz: b.z,
            axis: (b - a) / len3,
            len3,
            s0,
            slope,
            vert_half: vert,
            local: local as u32,
            yarn: yi as u32,
        });
        s0 += len3;
    }
    // Cap reach from the bend to each neighbour (the curve is closed).
    let m = segs.len();
    let caps = (0..m)
        .map(|k| {
            let cur = segs[k];
            let prev = segs[(k + m - 1) % m];
            let next = segs[(k + 1) % m];
            let reach = |o: &Segment| {
                let cos = cur.dir2.dot(o.dir2).clamp(-1.0, 1.0);
                let half = 0.5 * cos.acos();
                (cur.half_width * half.tan().min(1.0)).min(cur.half_width) + 1e-3 * cur.half_width
            };
            reach(&prev).max(reach(&next))
        })
        .collect();
    (segs, caps)
}

pub(crate) fn build_grid(tile: DVec2, segs: &[Segment], caps: &[f64]) -> Grid {
    let min_w = segs
        .iter()
        .map(|s| s.half_width)
        .fold(f64::INFINITY, f64::min);
    let min_w = if min_w.is_finite() {
        min_w.max(1e-4)
    } else {
        1.0
    };
    // Cells no wider than half a yarn nor longer than a typical segment: a query then tests
    // a few segments per yarn (results do not depend on the grid, only the time).
    let mean_len = segs.iter().map(|s| s.len2).sum::<f64>() / segs.len().max(1) as f64;
    let cell = (0.5 * min_w).min(mean_len).max(1e-4);
    let mut nx = ((tile.x / cell) as usize).clamp(1, GRID_AXIS_MAX);
    let mut ny = ((tile.y / cell) as usize).clamp(1, GRID_AXIS_MAX);
    while nx * ny > GRID_CELLS_MAX {
        nx = nx.div_ceil(2);
        ny = ny.div_ceil(2);
    }
    // Each segment's cells, as a range of the periodic grid (visited twice: count, then fill).
    let ranges_for = |nx: usize, ny: usize| -> Vec<(i64, i64, i64, i64)> {
        let cell = DVec2::new(tile.x / nx as f64, tile.y / ny as f64);
        segs.par_iter()
            .enumerate()
            .map(|(k, s)| {
                // The tube's footprint is the segment's rectangle, widened by the half width
                // across and by the cap reach along (only the outer side of a bend needs the
                // round cap).
                let b2 = s.a2 + s.dir2 * s.len2;
                let across = s.perp2() * s.half_width;
                let along = s.dir2 * caps[k];
                let corners = [
                    s.a2 - along + across,
                    s.a2 - along - across,
                    b2 + along + across,
                    b2 + along - across,
                ];
                let p0 = corners.iter().fold(DVec2::INFINITY, |m, c| m.min(*c));
                let p1 = corners.iter().fold(DVec2::NEG_INFINITY, |m, c| m.max(*c));
                let (i0, i1) = (
                    (p0.x / cell.x).floor() as i64,
                    (p1.x / cell.x).floor() as i64,
                );
                let (j0, j1) = (
                    (p0.y / cell.y).floor() as i64,
                    (p1.y / cell.y).floor() as i64,
                );
                // A footprint wider than the tile covers every cell once: clamp the ranges so
                // that each cell is visited at most once, whatever the footprint's size.
                (
                    i0,
                    i1.min(i0 + nx as i64 - 1),
                    j0,
                    j1.min(j0 + ny as i64 - 1),
                )
            })
            .collect()
    };
    // Coarser cells while the entries would pass their bound (yarns of very different
    // widths: cells sized for the thinnest, footprints of the widest).
    let entries = |r: &[(i64, i64, i64, i64)]| -> u64 {
        r.iter()
            .map(|&(i0, i1, j0, j1)| (i1 - i0 + 1).max(0) as u64 * (j1 - j0 + 1).max(0) as u64)
            .sum()
    };
    // Also in proportion to the segments: a grid of many more entries than that costs more
    // to build than it saves (a tiny tile of wide yarns at a low resolution).
    let limit = GRID_ENTRIES_MAX.min(GRID_ENTRIES_PER_SEGMENT * segs.len() as u64 + (1 << 20));
    let mut ranges = ranges_for(nx, ny);
    while entries(&ranges) > limit && nx * ny > 1 {
        nx = nx.div_ceil(2);
        ny = ny.div_ceil(2);
        ranges = ranges_for(nx, ny);
    }
    let cell = DVec2::new(tile.x / nx as f64, tile.y / ny as f64);
    let cell_of =
        |i: i64, j: i64| (j.rem_euclid(ny as i64) as usize) * nx + i.rem_euclid(nx as i64) as usize;
    let mut counts = vec![0u32; nx * ny + 1];
    for &(i0, i1, j0, j1) in &ranges {
        for j in j0..=j1 {
            for i in i0..=i1 {
                counts[cell_of(i, j) + 1] += 1;
            }
        }
    }
    for c in 1..counts.len() {
        counts[c] += counts[c - 1];
    }
    let offsets = counts;
    let mut fill = offsets.clone();
    let mut indices = vec![0u32; *offsets.last().expect("one more than the cells") as usize];
    for (k, &(i0, i1, j0, j1)) in ranges.iter().enumerate() {
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = cell_of(i, j);
                indices[fill[c] as usize] = k as u32;
                fill[c] += 1;
            }
        }
    }
    Grid {
        offsets,
        indices,
        nx,
        ny,
        cell,
    }
}

/// The lowest and highest points of all tubes.
pub(crate) fn z_extent(segs: &[Segment]) -> (f64, f64) {
    segs.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            let zl = s.az.min(s.bz) - s.vert_half;
            let zh = s.az.max(s.bz) + s.vert_half;
            (lo.min(zl), hi.max(zh))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fabric::{PlyStructure, YarnKind};
    use crate::spec::{Appearance, Twist};

    fn yarn(kind: YarnKind, points: Vec<DVec3>, period: DVec2, half_width: f64) -> YarnCurve {
        YarnCurve {
            kind,
            thread: 0,
            yarn_name: kind.name().into(),
            points,
            period,
            half_width,
            half_thickness: 0.5 * half_width,
            plies: PlyStructure {
                count: 1,
                twist: 0.0,
                direction: Twist::S,
                fiber_twist: 0.0,
                fiber_direction: Twist::S,
            },
            appearance: Appearance::default(),
            segment_colors: Vec::new(),
            ply_rate: 0.0,
            effective_ply_twist: 0.0,
        }
    }

    /// A yarn 1000× thinner than its neighbour sizes the cells for itself; the wide one's
    /// footprints would then cover millions of cells each. The grid coarsens instead of
    /// holding hundreds of millions of entries, and still lists every segment a point's
    /// cell is covered by.
    #[test]
    fn the_grid_stays_within_its_entries_bound_when_yarn_widths_differ() {
        let tile = DVec2::new(40.0, 40.0);
        let wide: Vec<DVec3> = (0..=64)
            .map(|k| DVec3::new(20.0, 40.0 * k as f64 / 64.0, 0.0))
            .collect();
        let thin: Vec<DVec3> = (0..=4)
            .map(|k| DVec3::new(10.0 * k as f64, 5.0, 0.0))
            .collect();
        // 24 wide yarns over one another (as loops overlap in a knit) and one thin one.
        let mut yarns = vec![yarn(YarnKind::Weft, thin, DVec2::new(40.0, 0.0), 0.01)];
        yarns.extend(
            (0..24).map(|_| yarn(YarnKind::Warp, wide.clone(), DVec2::new(0.0, 40.0), 19.0)),
        );
        let fabric = Fabric {
            name: "widths".into(),
            tile,
            yarns,
            interlacement_rows: vec!["X".into()],
        };
        let (segs, caps) = build_segments(&fabric);
        // Cells sized for the thin yarn (0.005 mm, clamped to 2048² cells of 0.0195 mm):
        // each wide yarn's footprints then cover about 38 × 40 mm / 0.0195² mm² = 4 M cells,
        // 96 M entries for the 24, over the 2^26 = 67 M bound.
        let g = build_grid(tile, &segs, &caps);
        assert!(g.nx < 2048, "the grid did not coarsen: {} × {}", g.nx, g.ny);
        assert!(
            g.indices.len() as u64 <= GRID_ENTRIES_MAX,
            "{}",
            g.indices.len()
        );
        assert_eq!(*g.offsets.last().unwrap() as usize, g.indices.len());
        // Every segment is listed in the cell of its own start point.
        for (k, s) in segs.iter().enumerate() {
            let (i, j) = (
                (s.a2.x / g.cell.x).floor().rem_euclid(g.nx as f64) as usize,
                (s.a2.y / g.cell.y).floor().rem_euclid(g.ny as f64) as usize,
            );
            let c = j * g.nx + i;
            let list = &g.indices[g.offsets[c] as usize..g.offsets[c + 1] as usize];
            assert!(
                list.contains(&(k as u32)),
                "segment {k} missing from its cell"
            );
        }
    }
}
