//! The rasteriser: [`Fabric`] → ply-level [`Maps`] of both sides, by orthographic projection
//! from the front (+z) and from the back (−z).
//!
//! Ply geometry. A yarn is an elliptical tube (half width `a` in the cloth plane, half thickness
//! `b` through it) around its centreline. Its surface is split into `N` helical ply strips:
//! at cross-section angle `ψ` (0 at the yarn's side, π/2 on top) and arc length `s`, the ply
//! coordinate is `p = (ψ − φ(s)) N / 2π`, `φ(s) = ply_rate · s` with the sign of the twist
//! direction. Ply `k = ⌊p⌋ mod N` bulges as a round tube: the radius is scaled by
//! `1 − g (1 − √(1 − (2q − 1)²))`, `q = frac(p)`, `g = ½ sin(π/N) / (1 + sin(π/N))`, so adjacent
//! plies meet in grooves; `g` is capped where the ply would be deeper than round, at a ply
//! twist near 90° (see `ply_groove`). One ply (`N = 1`) is the plain tube. This keeps every point inside the
//! yarn's outline covered (a dense weave has no holes) while each ply reads as its own tube.
//!
//! Heights are evaluated on vertical slices: at a point `(x, y)` the closest point of each
//! centreline segment in the plane gives `t`, the lateral offset `d` and the centre height; the
//! tube's vertical half extent there is `b √(1 + m²)` for a segment of slope `m`. The visible
//! surface of a side is the highest (front) or lowest (back) of all candidates. Normals come from
//! the analytic gradient of that surface; the fiber tangent is the yarn axis, projected into the
//! tangent plane, turned about the normal by the ply twist and the fiber twist (see
//! `fiber_tangent`), which mirrors between the two faces as a real helix does.
//!
//! Per texel, `supersampling` samples on a square grid are taken. `coverage` is the fraction that
//! hits yarn and `height` is averaged over the hits; `id`, `ply`, the albedos, `params` and the
//! tangent come from the hit nearest the texel centre, and `normal` is averaged over the hits on
//! that same yarn, so that a texel's shading quantities describe one surface (the tangent is
//! then made orthogonal to the averaged normal). Gap texels have `id = 0`, coverage 0, zero albedos and
//! params, the side's flat normal, tangent +x, and the height of the far side of the cloth (the
//! lowest yarn bottom for the front, the highest yarn top for the back).

use std::f64::consts::{PI, TAU};
use std::sync::atomic::{AtomicUsize, Ordering};

use clothc_bundle::{Maps, SideMaps};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::fabric::{Fabric, YarnCurve};
use crate::fastmath::{acos, rem_euclid, round};
use crate::segments::{build_grid, build_segments, local, z_extent, Cull, Grid, Segment};
use crate::spec::Twist;

/// Rasterisation settings.
#[derive(Debug, Clone, Copy)]
pub struct RasterSettings {
    pub resolution: u32,
    /// Samples per texel, a perfect square.
    pub supersampling: u32,
}

/// Per-yarn constants of the ply and fiber model.
#[derive(Debug, Clone, Copy)]
struct YarnConst {
    plies: u32,
    /// Signed ply phase rate (radians per mm).
    rate: f64,
    /// Groove depth of the ply bulge (a fraction of the radius), at most round
    /// ([`ply_groove`]).
    groove: f64,
    /// cos and sin of the fiber angle about the normal.
    cos_g: f64,
    sin_g: f64,
    /// Arc length of one period of the centreline.
    length: f64,
    /// `1 / plies`.
    inv_plies: f64,
}

impl YarnConst {
    fn new(y: &YarnCurve) -> Self {
        let sgn = |t: Twist| if t == Twist::Z { 1.0 } else { -1.0 };
        let gamma = -(sgn(y.plies.direction) * y.effective_ply_twist
            + sgn(y.plies.fiber_direction) * y.plies.fiber_twist);
        let n = y.plies.count as f64;
        YarnConst {
            plies: y.plies.count as u32,
            rate: sgn(y.plies.direction) * y.ply_rate,
            groove: ply_groove(y),
            cos_g: gamma.cos(),
            sin_g: gamma.sin(),
            length: y.length(),
            inv_plies: 1.0 / n,
        }
    }
}

/// One evaluated surface point.
#[derive(Debug, Clone, Copy)]
struct Hit {
    h: f64,
    seg: u32,
    /// Lateral coordinate in [-1, 1], along-segment parameter, and the point used.
    x: f64,
    t: f64,
    /// [`ply_profile`] there: radial scale, ply index and `dr/dq`.
    profile: (f64, u32, f64),
}

/// Bytes of memory a compile at `resolution` may need at its peak, an upper bound: the finished
/// maps of both sides (the rasteriser writes them in place), and as much again for the segment
/// grid, the pattern's yarns and the writer's blocks in flight. (Measured at 4096² on the
/// largest real draft, 706 yarns and 4 M segments: 4.3 GB resident of the 6.7 GB estimated.)
pub fn memory_estimate(resolution: u32) -> u64 {
    let texels = resolution as u64 * resolution as u64;
    let per_texel_maps = (3 * 4 + 3 * 4 + 4 + 4 + 4 + 4 + 5 * 3 * 4) as u64;
    texels * 2 * 2 * per_texel_maps
}

/// Bytes the rasteriser keeps per centreline point, an upper bound: a 128-byte segment, its
/// 64-byte cull record, its cap reach and grid entries, and the yarn's own points. (Measured:
/// a 1,500-row knit chart of 9.6 M points compiles in 2.4 GB at 32².)
pub const BYTES_PER_POINT: u64 = 256;

/// Bytes of memory the rasteriser's segments need for a tile of `points` centreline points,
/// beside [`memory_estimate`]'s maps: at most 4 GiB, at [`MAX_TILE_POINTS`](crate::fabric::MAX_TILE_POINTS).
pub fn centreline_memory(points: usize) -> u64 {
    points as u64 * BYTES_PER_POINT
}

/// Rasterises a fabric. `progress` is called with the number of texel rows finished since the
/// last call; it may be called from several threads.
pub fn rasterise(
    fabric: &Fabric,
    settings: RasterSettings,
    progress: &(dyn Fn(usize) + Sync),
) -> Maps {
    let n = settings.resolution as usize;
    let ss = (settings.supersampling as f64).sqrt().round().max(1.0) as usize;
    let (segs, caps) = build_segments(fabric);
    let grid = build_grid(fabric.tile, &segs, &caps);
    let culls: Vec<Cull> = segs
        .par_iter()
        .zip(caps)
        .map(|(s, c)| Cull::new(s, c))
        .collect();
    let (zmin, zmax) = z_extent(&segs);
    // Zeroed memory is mapped lazily, so the threads that store the texels also fault the
    // pages in, in parallel (filling the defaults here would be one serial pass over 3 GB at
    // 4096²); `store` writes every field of every texel.
    let mut front = SideMaps::zeroed(n * n);
    let mut back = SideMaps::zeroed(n * n);
    let consts: Vec<YarnConst> = fabric.yarns.iter().map(YarnConst::new).collect();
    let ctx = Ctx {
        fabric,
        consts: &consts,
        segs: &segs,
        culls: &culls,
        grid: &grid,
        n,
        ss,
    };
    let done = AtomicUsize::new(0);
    // Each texel row of both sides is written in place by the thread that computes it.
    rows_mut(&mut front, n)
        .into_par_iter()
        .zip(rows_mut(&mut back, n))
        .enumerate()
        .for_each(|(j, (mut rf, mut rb))| {
            let mut scratch = Box::new([[(0u32, 0.0f64, DVec3::ZERO); 64]; 2]);
            for i in 0..n {
                let (tf, tb) = ctx.texel(i, j, &mut scratch);
                store(&mut rf, i, tf, fabric, zmin, 1.0);
                store(&mut rb, i, tb, fabric, zmax, -1.0);
            }
            done.fetch_add(1, Ordering::Relaxed);
            progress(1);
        });
    Maps {
        resolution: settings.resolution,
        tile_mm: [fabric.tile.x as f32, fabric.tile.y as f32],
        front,
        back,
    }
}

/// A hit's yarn, arc length along it, and normal.
type HitRecord = (u32, f64, DVec3);

/// The result for one texel and side.
#[derive(Debug, Clone, Copy)]
struct Texel {
    hits: u32,
    samples: u32,
    height_sum: f64,
    normal_sum: DVec3,
    /// Representative hit: yarn index, segment within the yarn, ply, tangent.
    yarn: u32,
    seg: u32,
    ply: u32,
    tangent: DVec3,
}

/// One texel row of one side's maps, borrowed field by field.
struct RowMut<'a> {
    tangent: &'a mut [[f32; 3]],
    normal: &'a mut [[f32; 3]],
    height: &'a mut [f32],
    id: &'a mut [u32],
    ply: &'a mut [u32],
    coverage: &'a mut [f32],
    k_rs: &'a mut [[f32; 3]],
    k_rd: &'a mut [[f32; 3]],
    k_ts: &'a mut [[f32; 3]],
    k_td: &'a mut [[f32; 3]],
    params: &'a mut [[f32; 3]],
}

/// The rows of `m`, `n` texels each, in image order.
fn rows_mut(m: &mut SideMaps, n: usize) -> Vec<RowMut<'_>> {
    let tangent = m.tangent.chunks_mut(n);
    let mut normal = m.normal.chunks_mut(n);
    let mut height = m.height.chunks_mut(n);
    let mut id = m.id.chunks_mut(n);
    let mut ply = m.ply.chunks_mut(n);
    let mut coverage = m.coverage.chunks_mut(n);
    let mut k_rs = m.k_rs.chunks_mut(n);
    let mut k_rd = m.k_rd.chunks_mut(n);
    let mut k_ts = m.k_ts.chunks_mut(n);
    let mut k_td = m.k_td.chunks_mut(n);
    let mut params = m.params.chunks_mut(n);
    let mut rows = Vec::with_capacity(n);
    for t in tangent {
        rows.push(RowMut {
            tangent: t,
            normal: normal.next().expect("every field has n rows"),
            height: height.next().expect("every field has n rows"),
            id: id.next().expect("every field has n rows"),
            ply: ply.next().expect("every field has n rows"),
            coverage: coverage.next().expect("every field has n rows"),
            k_rs: k_rs.next().expect("every field has n rows"),
            k_rd: k_rd.next().expect("every field has n rows"),
            k_ts: k_ts.next().expect("every field has n rows"),
            k_td: k_td.next().expect("every field has n rows"),
            params: params.next().expect("every field has n rows"),
        });
    }
    rows
}

/// Writes texel `k` of a row: every field, so that the maps need no defaults beforehand. A gap
/// gets the side's flat normal (`side_z` = ±1), tangent +x, `gap_height`, and zeros.
fn store(m: &mut RowMut, k: usize, t: Texel, fabric: &Fabric, gap_height: f64, side_z: f32) {
    m.coverage[k] = t.hits as f32 / t.samples.max(1) as f32;
    if t.hits == 0 {
        m.height[k] = gap_height as f32;
        m.normal[k] = [0.0, 0.0, side_z];
        m.tangent[k] = [1.0, 0.0, 0.0];
        m.id[k] = 0;
        m.ply[k] = 0;
        m.k_rs[k] = [0.0; 3];
        m.k_rd[k] = [0.0; 3];
        m.k_ts[k] = [0.0; 3];
        m.k_td[k] = [0.0; 3];
        m.params[k] = [0.0; 3];
        return;
    }
    let nrm = t
        .normal_sum
        .try_normalize()
        .unwrap_or(DVec3::new(0.0, 0.0, t.normal_sum.z.signum()));
    let tan = orthogonalise(t.tangent, nrm);
    let y = &fabric.yarns[t.yarn as usize];
    let a = y.appearance;
    m.height[k] = (t.height_sum / t.hits as f64) as f32;
    m.normal[k] = nrm.as_vec3().to_array();
    m.tangent[k] = tan.as_vec3().to_array();
    m.id[k] = t.yarn + 1;
    m.ply[k] = t.ply;
    m.k_rs[k] = a.k_rs;
    let colour = y.segment_colors.get(t.seg as usize);
    m.k_rd[k] = colour.copied().unwrap_or(a.k_rd);
    m.k_ts[k] = a.k_ts;
    m.k_td[k] = colour.copied().unwrap_or(a.k_td);
    m.params[k] = [a.sigma, a.thickness, a.w];
}

/// `t` made unit and orthogonal to unit `n`; any orthogonal unit vector if `t ∥ n`.
fn orthogonalise(t: DVec3, n: DVec3) -> DVec3 {
    (t - n * t.dot(n))
        .try_normalize()
        .unwrap_or_else(|| n.any_orthonormal_vector())
}

struct Ctx<'a> {
    fabric: &'a Fabric,
    consts: &'a [YarnConst],
    segs: &'a [Segment],
    culls: &'a [Cull],
    grid: &'a Grid,
    n: usize,
    ss: usize,
}

impl Ctx<'_> {
    /// Texel `(i, j)` of both sides; `hits` is scratch space for the hits' yarn, arc length and
    /// normal per side (at most 64 samples per texel), reused from texel to texel: only the
    /// entries this texel writes are read.
    fn texel(&self, i: usize, j: usize, hits: &mut [[HitRecord; 64]; 2]) -> (Texel, Texel) {
        let tile = self.fabric.tile;
        let n = self.n as f64;
        let ss = self.ss;
        let mut front = Texel {
            hits: 0,
            samples: (ss * ss) as u32,
            height_sum: 0.0,
            normal_sum: DVec3::ZERO,
            yarn: 0,
            seg: 0,
            ply: 0,
            tangent: DVec3::X,
        };
        let mut back = front;
        let mut best_front = (f64::INFINITY, None);
        let mut best_back = (f64::INFINITY, None);
        let [hits_front, hits_back] = hits;
        for sy in 0..ss {
            for sx in 0..ss {
                let fu = (sx as f64 + 0.5) / ss as f64;
                let fv = (sy as f64 + 0.5) / ss as f64;
                let u = (i as f64 + fu) / n;
                let v = 1.0 - (j as f64 + fv) / n;
                let p = DVec2::new(u * tile.x, v * tile.y);
                let centre_dist = (fu - 0.5).powi(2) + (fv - 0.5).powi(2);
                let (top, bottom) = self.query(p);
                for (hit, sign, acc, best, list) in [
                    (top, 1.0, &mut front, &mut best_front, &mut *hits_front),
                    (bottom, -1.0, &mut back, &mut best_back, &mut *hits_back),
                ] {
                    let Some(hit) = hit else { continue };
                    let (nrm, ply) = self.shade(&hit, sign);
                    let seg = &self.segs[hit.seg as usize];
                    let yarn = seg.yarn;
                    list[acc.hits as usize] = (yarn, seg.s0 + hit.t * seg.len3, nrm);
                    acc.hits += 1;
                    acc.height_sum += hit.h;
                    if centre_dist < best.0 {
                        *best = (centre_dist, Some((hit, nrm)));
                        acc.yarn = yarn;
                        acc.seg = seg.local;
                        acc.ply = ply;
                    }
                }
            }
        }
        // Normal from the samples on the same stretch of the representative's yarn (within two
        // yarn widths of arc length: a knit's course passes a texel more than once); fiber
        // tangent from the representative alone.
        for (acc, best, list) in [
            (&mut front, best_front, &*hits_front),
            (&mut back, best_back, &*hits_back),
        ] {
            if let (_, Some((hit, nrm))) = best {
                let s = &self.segs[hit.seg as usize];
                let axis = s.axis;
                acc.tangent = fiber_tangent(&self.consts[s.yarn as usize], axis, nrm);
                let s_rep = s.s0 + hit.t * s.len3;
                let reach = 4.0 * s.half_width;
                let period = self.consts[s.yarn as usize].length;
                let near = |s1: f64| {
                    let d = (s1 - s_rep).abs();
                    // (`%` is a slow libm call, and the arc lengths rarely differ by a period.)
                    let d = if d < period { d } else { d % period };
                    d.min(period - d) < reach
                };
                acc.normal_sum = list[..acc.hits as usize]
                    .iter()
                    .filter(|h| h.0 == acc.yarn && near(h.1))
                    .map(|h| h.2)
                    .sum();
            }
        }
        (front, back)
    }

    /// The highest and lowest surface points above and below `p`.
    fn query(&self, p: DVec2) -> (Option<Hit>, Option<Hit>) {
        let g = self.grid;
        let cx = ((p.x / g.cell.x) as usize).min(g.nx - 1);
        let cy = ((p.y / g.cell.y) as usize).min(g.ny - 1);
        let mut top: Option<Hit> = None;
        let mut bottom: Option<Hit> = None;
        let c = cy * g.nx + cx;
        for &si in &g.indices[g.offsets[c] as usize..g.offsets[c + 1] as usize] {
            // Most of a cell's segments end before or start after `p`: that is decided from
            // one cache line, and only the others' full records are read.
            let cull = &self.culls[si as usize];
            let q = self.nearest_image(p, cull.mid);
            let along = (q - cull.a2).dot(cull.dir2);
            // Past its ends a segment only answers within its cap reach (the outer side of a
            // bend): elsewhere the neighbouring segment's body does, so results do not depend
            // on the grid.
            if along < -cull.cap_reach || along > cull.len2 + cull.cap_reach {
                continue;
            }
            let s = &self.segs[si as usize];
            let Some((x, t, e, zc)) = local(s, q, along) else {
                continue;
            };
            let y = &self.consts[s.yarn as usize];
            // acos(x) and the ply phase, shared by both sides and computed only if needed.
            let mut angles: Option<(f64, f64)> = None;
            for (sign, slot) in [(1.0, &mut top), (-1.0, &mut bottom)] {
                // The ply bulge only lowers the surface (r ≤ 1): skip if the envelope loses.
                let bound = zc + sign * s.vert_half * e;
                if matches!(slot, Some(o) if sign * bound <= sign * o.h) {
                    continue;
                }
                let profile = if y.plies <= 1 {
                    (1.0, 0, 0.0)
                } else {
                    let (acos_x, phase) =
                        *angles.get_or_insert_with(|| (acos(x), y.rate * (s.s0 + t * s.len3)));
                    ply_profile(y, acos_x, phase, sign)
                };
                let h = zc + sign * s.vert_half * profile.0 * e;
                let better = match slot {
                    None => true,
                    Some(o) => sign * h > sign * o.h,
                };
                if better {
                    *slot = Some(Hit {
                        h,
                        seg: si,
                        x,
                        t,
                        profile,
                    });
                }
            }
        }
        (top, bottom)
    }

    /// `p` shifted by whole tiles to lie nearest a segment's midpoint `mid`.
    fn nearest_image(&self, p: DVec2, mid: DVec2) -> DVec2 {
        let tile = self.fabric.tile;
        let d = mid - p;
        let mut q = p;
        if d.x.abs() > 0.5 * tile.x {
            q.x += tile.x * round(d.x / tile.x);
        }
        if d.y.abs() > 0.5 * tile.y {
            q.y += tile.y * round(d.y / tile.y);
        }
        q
    }

    /// Normal and ply index at a hit, for the side `sign` (+1 front, −1 back).
    fn shade(&self, hit: &Hit, sign: f64) -> (DVec3, u32) {
        let s = &self.segs[hit.seg as usize];
        let y = &self.consts[s.yarn as usize];
        let x = hit.x;
        let e = (1.0 - x * x).max(0.0).sqrt().max(1e-4);
        let (r, ply, dr_dq) = hit.profile;
        let dq_dpsi = y.plies as f64 / TAU;
        let a = s.half_width;
        let bv = s.vert_half;
        // ∂h/∂lateral and ∂h/∂along on this side's surface h = zc + sign·b·r·e.
        let dh_dlat = sign * bv * (-r * x / (e * a)) - bv * dr_dq * dq_dpsi / a;
        let dq_dalong = -dq_dpsi * y.rate * s.len3 / s.len2;
        let dh_dalong = s.slope + sign * bv * e * dr_dq * dq_dalong;
        let grad = s.perp2() * dh_dlat + s.dir2 * dh_dalong;
        let nrm = DVec3::new(-sign * grad.x, -sign * grad.y, sign).normalize();
        (nrm, ply)
    }
}

/// Radial scale `r`, ply index and `dr/dq` of a yarn of several plies at lateral `x` on the
/// side `sign`, from `acos(x)` and the ply phase `rate · s` at arc length `s`.
fn ply_profile(y: &YarnConst, acos_x: f64, phase: f64, sign: f64) -> (f64, u32, f64) {
    let n = y.plies;
    let nf = n as f64;
    let psi = sign * acos_x;
    let p = rem_euclid((psi - phase) * nf / TAU, nf, y.inv_plies);
    let k = (p as u32).min(n - 1);
    let q = p - k as f64;
    let u = 2.0 * q - 1.0;
    let c = (1.0 - u * u).max(0.0).sqrt();
    let r = 1.0 - y.groove * (1.0 - c);
    let dr_dq = -2.0 * y.groove * u / c.max(1e-3);
    (r, k, dr_dq)
}

/// Groove depth `g` of a yarn's ply bulge, as a fraction of its radius: where `N` round plies
/// around the axis meet, `½ sin(π/N) / (1 + sin(π/N))`, but never deeper than round.
///
/// Across a ply, the bulge `1 − g (1 − √(1 − u²))` is an elliptic arc of half width `λ / 2`
/// (half the crest spacing, [`ply_wavelength`]) and depth `g b` on the crown (`b`: the half
/// thickness), a round tube when `g b = λ / 2`. At a fixed yarn width `λ` shrinks as `cos α`, so
/// with a fixed `g` a twist near 90° turns each ply into a fin `1 / cos α` times steeper (at
/// 89.9° on a 2-ply yarn of 0.4 × 0.3 mm: 34 times deeper than wide, crests 1.1 µm apart).
/// Such fins are far below any texel, and their point-sampled normals lie almost in the macro
/// plane while the heights keep only their mean: the maps no longer describe one surface
/// (`A / cos θ` of the precompute up to 7.7 on 64² maps, where a height field with its own
/// normals gives 1). So `g ≤ λ / (2b)`; where that bound is below the model's `g` the plies are
/// round tubes, thinner as the twist grows, and as `α → 90°`, `λ → 0` and `g → 0`: the smooth
/// tube of the yarn. The bound is inactive for every pattern of the library (twists up to 30°);
/// for the yarn of the extremes suite's `twist-max` (2 plies, 0.4 × 0.3 mm) it starts at 83°.
fn ply_groove(y: &YarnCurve) -> f64 {
    let n = y.plies.count.max(1) as f64;
    let sn = (PI / n).sin();
    let g = 0.5 * sn / (1.0 + sn);
    if y.plies.count > 1 && y.half_thickness > 0.0 {
        g.min(ply_wavelength(y) / (2.0 * y.half_thickness))
    } else {
        g
    }
}

/// The distance between neighbouring ply crests on the crown of a yarn (mm), measured across
/// the plies: `(2π a / N) cos α` for `N` plies at the realised twist `α` on a yarn of half
/// width `a`, written with `tan α = a · ply_rate` as `(2π a / N) / √(1 + (a · ply_rate)²)`, which
/// stays positive and finite as `α → 90°` (then `≈ 2π / (N · ply_rate)`, the ply pitch along
/// the yarn).
fn ply_wavelength(y: &YarnCurve) -> f64 {
    let a = y.half_width;
    let t = a * y.ply_rate;
    TAU * a / (y.plies.count.max(1) as f64) / (1.0 + t * t).sqrt()
}

/// Fiber direction on the visible surface: the yarn axis projected into the tangent plane,
/// turned about the normal by `γ = −(s_p α + s_f β)` (signs +1 for Z, −1 for S). On the front
/// this makes a Z-twisted warp's strands run up to the right (`/`), and mirrored on the back.
fn fiber_tangent(y: &YarnConst, axis: DVec3, n: DVec3) -> DVec3 {
    let a = orthogonalise(axis, n);
    let t = a * y.cos_g + n.cross(a) * y.sin_g;
    orthogonalise(t, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 2-ply plain weave of the extremes suite's `twist-max`, at ply and fibre twist `twist`.
    fn plain(twist: f32) -> Fabric {
        let yarn = format!(
            "(spacing: PerCm(20.0), width: 0.4, thickness: 0.3, plies: 2, ply_twist: {twist}, fiber_twist: {twist})"
        );
        let text = format!("Woven(weave: Plain, warp: {yarn}, weft: {yarn})");
        crate::load_str(&text, "test.ron", std::path::Path::new("."))
            .expect("parses")
            .lower()
            .expect("lowers")
    }

    #[test]
    fn ply_bulge_is_never_deeper_than_round() {
        let model = 0.25; // ½ sin(π/2) / (1 + sin(π/2)) for 2 plies
        for twist in [0.0, 20.0, 60.0, 83.0, 84.0, 89.0, 89.9, 89.999] {
            for y in &plain(twist).yarns {
                let (g, l) = (ply_groove(y), ply_wavelength(y));
                assert!(g.is_finite() && g > 0.0 && l.is_finite() && l > 0.0);
                assert!(
                    g * y.half_thickness <= 0.5 * l * (1.0 + 1e-12),
                    "twist {twist}: groove {g} × b {} is deeper than round (crest spacing {l} mm)",
                    y.half_thickness
                );
                if twist <= 83.0 {
                    assert_eq!(g, model, "twist {twist}: the model's groove is kept");
                }
            }
        }
    }

    /// Mean of `1 / (ns·np)` (the projected-area weight of `A`) over the yarn texels of both
    /// sides, and the mean agreement `n · n_h` of the normal map with the normal of the height
    /// map's central differences.
    fn normal_stats(m: &Maps) -> (f64, f64) {
        let n = m.resolution as usize;
        let (px, py) = (m.tile_mm[0] / n as f32, m.tile_mm[1] / n as f32);
        let (mut inv, mut agree, mut count) = (0.0, 0.0, 0usize);
        for (s, sign) in [(&m.front, 1.0f32), (&m.back, -1.0)] {
            let h = |i: usize, j: usize| sign * s.height[(j % n) * n + i % n];
            for j in 0..n {
                for i in 0..n {
                    let k = j * n + i;
                    if s.id[k] == 0 {
                        continue;
                    }
                    let nrm = s.normal[k];
                    inv += 1.0 / (nrm[2] * sign).max(1e-3) as f64;
                    let gx = (h(i + 1, j) - h(i + n - 1, j)) / (2.0 * px);
                    let gy = -(h(i, j + 1) - h(i, j + n - 1)) / (2.0 * py);
                    let l = (gx * gx + gy * gy + 1.0).sqrt();
                    let d = (-gx * nrm[0] - gy * nrm[1] + sign * nrm[2]) / l;
                    agree += d as f64;
                    count += 1;
                }
            }
        }
        (inv / count as f64, agree / count as f64)
    }

    #[test]
    fn a_ply_twist_near_90_keeps_normals_and_heights_one_surface() {
        let settings = RasterSettings {
            resolution: 64,
            supersampling: 4,
        };
        let (inv0, agree0) = normal_stats(&rasterise(&plain(0.0), settings, &|_| {}));
        let (inv, agree) = normal_stats(&rasterise(&plain(89.9), settings, &|_| {}));
        // Before the groove was capped: mean 1 / (ns·np) 17 against 1.7 untwisted, agreement
        // with the heights 0.51 against 0.98.
        assert!(
            inv < 1.25 * inv0,
            "mean 1 / (ns·np) {inv} at 89.9° twist, {inv0} untwisted"
        );
        assert!(
            agree > agree0 - 0.1,
            "normals agree with the heights' to {agree} at 89.9° twist, {agree0} untwisted"
        );
    }
}
