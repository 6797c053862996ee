//! `A_G` tables: the meso-scale BSDF's normalisers, per outgoing direction.
//!
//! For a side with macro normal `ns` (`+z` front, `−z` back) and the direction
//! `ω(θ, φ) = (sin θ cos φ, sin θ sin φ, cos θ · side)`:
//!
//! ```text
//! F(ω) = (1/|P|) Σ_x V(x, ω)                                  (visible fraction, reading A)
//! A(ω) = (1/|P|) Σ_x ⟨ω·np(x)⟩ V(x, ω) / max(ns·np(x), NP_MIN)   (visible projected area, reading B)
//! ```
//!
//! The table has `n_theta × n_phi` cells, cell `(i, j)` at its centre `θ_i = (i + ½) π / (2 n_theta)`,
//! `φ_j = (j + ½) 2π / n_phi`; stored row-major `[i · n_phi + j]`. `P` is the tile, sampled by
//! at most `ag_texels × ag_texels` texels, one per cell of `stride × stride` texels
//! (`stride = ⌈N / ag_texels⌉`, see [`sample_texels`]); every texel is weighted equally, gaps included (a gap is a
//! point of the footprint whose micro BSDF is the delta transmission). `V` is the lobe the
//! renderer will use: the ASG ([`crate::Asg::eval`]) for `ag`, the exact horizons
//! ([`crate::exact_visibility`]) for `ag_exact`. Sums run in a fixed order (8 f32 lanes per
//! block of 256 texels, blocks added in f64), so tables are the same at any thread count; the
//! loops run 8-wide with AVX2 where the CPU has it, with the same IEEE operations as the
//! baseline build (no fused multiply-add), so the same bits either way.

use rayon::prelude::*;

/// Smallest `ns·np` the projected-area weight divides by: a ply normal within 0.06° of the
/// macro plane (a cliff face of the height field) would otherwise weigh without bound.
pub const NP_MIN: f32 = 1e-3;

/// One side's normaliser table.
#[derive(Debug, Clone, PartialEq)]
pub struct AgTable {
    pub n_theta: usize,
    pub n_phi: usize,
    pub f: Vec<f32>,
    pub a: Vec<f32>,
}

impl AgTable {
    /// The cell centre `(θ, φ)` of cell `(i, j)`.
    pub fn angles(&self, i: usize, j: usize) -> (f32, f32) {
        cell_angles(i, j, self.n_theta, self.n_phi)
    }

    /// `(min, max)` of `A / cos θ` over the cells with `θ ≤ theta_max` (radians).
    pub fn a_over_cos_range(&self, theta_max: f32) -> (f32, f32) {
        let mut r = (f32::INFINITY, f32::NEG_INFINITY);
        for i in 0..self.n_theta {
            let (th, _) = self.angles(i, 0);
            if th > theta_max {
                continue;
            }
            for j in 0..self.n_phi {
                let q = self.a[i * self.n_phi + j] / th.cos();
                r = (r.0.min(q), r.1.max(q));
            }
        }
        r
    }
}

pub fn cell_angles(i: usize, j: usize, n_theta: usize, n_phi: usize) -> (f32, f32) {
    let th = (i as f64 + 0.5) * std::f64::consts::FRAC_PI_2 / n_theta as f64;
    let ph = (j as f64 + 0.5) * std::f64::consts::TAU / n_phi as f64;
    (th as f32, ph as f32)
}

/// The unit direction of a cell centre on a side (`side = ±1`).
pub fn cell_direction(i: usize, j: usize, n_theta: usize, n_phi: usize, side: f32) -> [f32; 3] {
    let (th, ph) = cell_angles(i, j, n_theta, n_phi);
    let (st, ct) = th.sin_cos();
    let (sp, cp) = ph.sin_cos();
    [st * cp, st * sp, ct * side]
}

/// The texels (`j · N + i`) the tables integrate over: the tile is cut into cells of
/// `stride × stride` texels (`stride = ⌈N / max_per_axis⌉`) and one texel of each cell is taken,
/// at an offset given by a fixed hash of the cell (stratified, so that a regular stride cannot
/// alias with the weave's or the plies' period). With `stride = 1` every texel is taken.
pub fn sample_texels(n: usize, max_per_axis: usize) -> Vec<usize> {
    let stride = n.div_ceil(max_per_axis.max(1)).max(1);
    let cells = n.div_ceil(stride);
    let mut out = Vec::with_capacity(cells * cells);
    for cj in 0..cells {
        for ci in 0..cells {
            let h = splitmix64((cj * cells + ci) as u64);
            let (oj, oi) = (
                (h >> 32) as usize % stride,
                (h & 0xffff_ffff) as usize % stride,
            );
            let (j, i) = ((cj * stride + oj).min(n - 1), (ci * stride + oi).min(n - 1));
            out.push(j * n + i);
        }
    }
    out
}

fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// What the tables need of the sampled texels, as structure-of-arrays so that the inner loops
/// over texels vectorise.
pub struct Sampled {
    /// Ply normal and `1 / max(ns·np, NP_MIN)`.
    nx: Vec<f32>,
    ny: Vec<f32>,
    nz: Vec<f32>,
    inv: Vec<f32>,
    len: usize,
}

impl Sampled {
    /// The sampled texels' normals, padded with zero weights to a multiple of 8.
    pub fn new(normals: &[[f32; 3]], side: f32) -> Self {
        let len = normals.len();
        let padded = len.div_ceil(LANES) * LANES;
        let pad = |mut v: Vec<f32>| {
            v.resize(padded, 0.0);
            v
        };
        Sampled {
            nx: pad(normals.iter().map(|n| n[0]).collect()),
            ny: pad(normals.iter().map(|n| n[1]).collect()),
            nz: pad(normals.iter().map(|n| n[2]).collect()),
            inv: pad(normals
                .iter()
                .map(|n| 1.0 / (n[2] * side).max(NP_MIN))
                .collect()),
            len,
        }
    }

    /// Texels sampled (without the padding).
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Lanes of the partial sums: 8 f32 lanes per block of `BLOCK` texels, blocks summed in f64,
/// always in the same order.
const LANES: usize = 8;
const BLOCK: usize = 256;

/// `(Σ v, Σ max(ω·np, 0) v / max(ns·np, NP_MIN))` over the texels `start .. end` (a block),
/// `v` given per 8 texels (padding texels must give 0).
#[inline(always)]
fn sums(
    d: [f32; 3],
    t: &Sampled,
    start: usize,
    end: usize,
    vis: impl Fn(usize, &mut [f32; LANES]),
) -> (f64, f64) {
    let mut v = [0.0f32; LANES];
    let (mut fl, mut al) = ([0.0f32; LANES], [0.0f32; LANES]);
    for k in (start..end).step_by(LANES) {
        vis(k, &mut v);
        let s = |x: &Vec<f32>| -> [f32; LANES] { x[k..k + LANES].try_into().expect("padded") };
        let (nx, ny, nz, inv) = (s(&t.nx), s(&t.ny), s(&t.nz), s(&t.inv));
        for l in 0..LANES {
            let c = (d[0] * nx[l] + d[1] * ny[l] + d[2] * nz[l]).max(0.0);
            fl[l] += v[l];
            al[l] += c * v[l] * inv[l];
        }
    }
    (
        fl.iter().map(|&x| x as f64).sum(),
        al.iter().map(|&x| x as f64).sum(),
    )
}

/// Fills a table: `block(d, start, end)` sums one block of texels in direction `d`. Blocks are
/// visited in order for every direction (the same sums at any thread count) and each block
/// serves a whole row of directions while it is in cache.
fn integrate(
    n_theta: usize,
    n_phi: usize,
    side: f32,
    t: &Sampled,
    block: &(dyn Fn([f32; 3], usize, usize) -> (f64, f64) + Sync),
    progress: &(dyn Fn() + Sync),
) -> AgTable {
    let inv = 1.0 / t.len().max(1) as f64;
    let padded = t.nx.len();
    let rows: Vec<(Vec<f32>, Vec<f32>)> = (0..n_theta)
        .into_par_iter()
        .map(|i| {
            let dirs: Vec<[f32; 3]> = (0..n_phi)
                .map(|j| cell_direction(i, j, n_theta, n_phi, side))
                .collect();
            let (mut f, mut a) = (vec![0.0f64; n_phi], vec![0.0f64; n_phi]);
            for start in (0..padded).step_by(BLOCK) {
                let end = (start + BLOCK).min(padded);
                for (j, &d) in dirs.iter().enumerate() {
                    let (bf, ba) = block(d, start, end);
                    f[j] += bf;
                    a[j] += ba;
                }
            }
            progress();
            (
                f.iter().map(|&x| (x * inv) as f32).collect(),
                a.iter().map(|&x| (x * inv) as f32).collect(),
            )
        })
        .collect();
    let (mut f, mut a) = (
        Vec::with_capacity(n_theta * n_phi),
        Vec::with_capacity(n_theta * n_phi),
    );
    for (fr, ar) in rows {
        f.extend(fr);
        a.extend(ar);
    }
    AgTable {
        n_theta,
        n_phi,
        f,
        a,
    }
}

/// The table with ASG visibility ([`crate::Asg::eval`], evaluated branch-free with
/// [`crate::asg::exp_neg`]).
pub fn table_asg(
    lobes: &[crate::Asg],
    t: &Sampled,
    n_theta: usize,
    n_phi: usize,
    side: f32,
    progress: &(dyn Fn() + Sync),
) -> AgTable {
    let soa = crate::asg::LobesSoa::new(lobes);
    integrate(
        n_theta,
        n_phi,
        side,
        t,
        &|d, b, e| {
            dispatch(&|| asg_sums(&soa, t, d, b, e), &|| {
                wide::asg(&soa, t, d, b, e)
            })
        },
        progress,
    )
}

#[inline(always)]
fn asg_sums(
    soa: &crate::asg::LobesSoa,
    t: &Sampled,
    d: [f32; 3],
    b: usize,
    e: usize,
) -> (f64, f64) {
    sums(
        d,
        t,
        b,
        e,
        #[inline(always)]
        |k, v| soa.eval8(k, d, v),
    )
}

/// The table with exact visibility ([`crate::exact_visibility`]); `horizons[s]` are the
/// horizons of the `s`-th sampled texel.
pub fn table_exact(
    horizons: &[&[f32]],
    t: &Sampled,
    n_theta: usize,
    n_phi: usize,
    side: f32,
    progress: &(dyn Fn() + Sync),
) -> AgTable {
    let az = horizons.first().map_or(1, |h| h.len());
    // Per azimuth, the sampled texels' horizons, contiguous; padding texels get horizon 1
    // (never visible).
    let padded = horizons.len().div_ceil(LANES) * LANES;
    let planes: Vec<Vec<f32>> = (0..az)
        .map(|k| {
            let mut p: Vec<f32> = horizons.iter().map(|h| h[k]).collect();
            p.resize(padded, 1.0);
            p
        })
        .collect();
    integrate(
        n_theta,
        n_phi,
        side,
        t,
        &|d, b, e| {
            let (k0, k1, w) = crate::asg::azimuth_weights(d, az);
            let (p0, p1, up) = (&planes[k0][..], &planes[k1][..], d[2] * side);
            dispatch(&|| exact_sums(p0, p1, w, up, t, d, b, e), &|| {
                wide::exact(p0, p1, w, up, t, d, b, e)
            })
        },
        progress,
    )
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn exact_sums(
    p0: &[f32],
    p1: &[f32],
    w: f32,
    up: f32,
    t: &Sampled,
    d: [f32; 3],
    b: usize,
    e: usize,
) -> (f64, f64) {
    sums(
        d,
        t,
        b,
        e,
        #[inline(always)]
        |k, v| {
            for l in 0..LANES {
                let s = p0[k + l] * (1.0 - w) + p1[k + l] * w;
                v[l] = if up > s { 1.0 } else { 0.0 };
            }
        },
    )
}

/// Runs the AVX2 build of a loop where the CPU has it, else the baseline build. Both perform
/// the same IEEE operations in the same order (no fused multiply-add), so they give the same
/// bits.
fn dispatch(plain: &dyn Fn() -> (f64, f64), wide: &dyn Fn() -> Option<(f64, f64)>) -> (f64, f64) {
    wide().unwrap_or_else(plain)
}

mod wide {
    //! AVX2 builds of the table loops, behind a run-time CPU check.
    use super::*;

    pub fn asg(
        soa: &crate::asg::LobesSoa,
        t: &Sampled,
        d: [f32; 3],
        b: usize,
        e: usize,
    ) -> Option<(f64, f64)> {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return Some(unsafe { asg_avx2(soa, t, d, b, e) });
        }
        let _ = (soa, t, d, b, e);
        None
    }

    #[allow(clippy::too_many_arguments)]
    pub fn exact(
        p0: &[f32],
        p1: &[f32],
        w: f32,
        up: f32,
        t: &Sampled,
        d: [f32; 3],
        b: usize,
        e: usize,
    ) -> Option<(f64, f64)> {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return Some(unsafe { exact_avx2(p0, p1, w, up, t, d, b, e) });
        }
        let _ = (p0, p1, w, up, t, d, b, e);
        None
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn asg_avx2(
        soa: &crate::asg::LobesSoa,
        t: &Sampled,
        d: [f32; 3],
        b: usize,
        e: usize,
    ) -> (f64, f64) {
        asg_sums(soa, t, d, b, e)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn exact_avx2(
        p0: &[f32],
        p1: &[f32],
        w: f32,
        up: f32,
        t: &Sampled,
        d: [f32; 3],
        b: usize,
        e: usize,
    ) -> (f64, f64) {
        exact_sums(p0, p1, w, up, t, d, b, e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn avx2_and_baseline_loops_agree_bitwise() {
        let lobes: Vec<crate::Asg> = (0..37)
            .map(|k| {
                let (a, b) = (k as f32 * 0.37, k as f32 * 0.11);
                let z = [a.sin() * b.sin() * 0.5, a.cos() * b.sin() * 0.5, 0.0];
                let l = (1.0 - z[0] * z[0] - z[1] * z[1]).sqrt();
                let z = [z[0], z[1], l];
                let x = crate::asg::cross([0.0, 1.0, 0.0], z);
                let lx = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                crate::Asg {
                    z,
                    x: [x[0] / lx, x[1] / lx, x[2] / lx],
                    lambda1: k as f32,
                    lambda2: 2.0 * k as f32,
                    amplitude: 1.0 + k as f32 * 50.0,
                }
            })
            .collect();
        let normals: Vec<[f32; 3]> = lobes.iter().map(|a| a.z).collect();
        let t = Sampled::new(&normals, 1.0);
        let soa = crate::asg::LobesSoa::new(&lobes);
        for j in 0..16 {
            let d = cell_direction(j % 4, j, 4, 16, 1.0);
            let plain = asg_sums(&soa, &t, d, 0, 40);
            if let Some(wide) = wide::asg(&soa, &t, d, 0, 40) {
                assert_eq!(plain.0.to_bits(), wide.0.to_bits());
                assert_eq!(plain.1.to_bits(), wide.1.to_bits());
            }
            // And both agree with the scalar definition.
            let want: f64 = lobes.iter().map(|a| a.eval(d, 1.0) as f64).sum();
            assert!((plain.0 - want).abs() < 1e-5, "{} vs {want}", plain.0);
        }
    }

    #[test]
    fn sub_grid_covers_small_maps_fully_and_strides_large_ones() {
        assert_eq!(sample_texels(8, 256).len(), 64);
        let s = sample_texels(1024, 256);
        assert_eq!(s.len(), 256 * 256);
        // One texel in each 4 × 4 cell, at varying offsets.
        assert!(s
            .iter()
            .enumerate()
            .all(|(k, &t)| (t / 1024) / 4 == k / 256 && (t % 1024) / 4 == k % 256));
        let offsets: std::collections::HashSet<_> =
            s.iter().map(|&t| (t / 1024 % 4, t % 4)).collect();
        assert_eq!(offsets.len(), 16);
    }
}
