//! Exact horizons of a periodic height field: for each texel and each of `azimuths` evenly
//! spaced directions, the sine of the elevation above which the texel sees the sky.
//!
//! Azimuth `k` is `φ_k = 2π k / azimuths`, measured in the cloth's xy plane from +x towards +y
//! (so `k = 0` looks along +x, `k = azimuths/4` along +y), for both sides. Elevations are measured
//! from the side's surface plane towards its outward normal; a horizon below the plane is stored
//! as 0 (the texel sees its whole half-space in that azimuth), so values lie in `[0, 1)`.
//!
//! # Method (Stewart 1998, with periodic wrap)
//! For one azimuth, the tile is covered by `N` parallel lines in that direction, one per texel
//! along the minor axis, each stepping exactly one texel along the major axis (the axis the
//! direction is closer to). Along a line the height is linearly interpolated across the minor
//! axis. Sweeping each line from its far end back to its start while keeping the upper convex
//! hull of the profile seen so far gives every point's horizon in amortised `O(log h)`, `h` the
//! hull size. The line serves the texels of its first `N` steps and is walked on, wrapping
//! periodically, for a window of `max(N, ⌈max(tile_x, tile_y) / step⌉)` more steps, so every
//! texel's horizon includes every occluder — the neighbouring tiles' shadows included — within
//! one tile period along the sweep axis and within the longer tile side along the ray, and
//! ignores occluders further away (they subtend less than `atan(Δh / tile)`).
//!
//! Each texel is served by the line that passes within half a texel of its centre (along the
//! minor axis) for occluders more than [`NEAR`] steps away; the nearer ones are sampled on the
//! texel's own ray through its centre, and the texel's own height is the base of its horizon.
//! The angular resolution is the azimuth spacing `2π / azimuths`; spatially, heights are
//! sampled once per texel along the major axis and linearly interpolated across it, and far
//! occluders are seen from up to half a texel aside.
//!
//! # Order of work (issue 18)
//! The far field goes one azimuth per task, lines in blocks of 16 neighbours whose
//! heights are interpolated together; the near field and the sine go one image row per task,
//! over all azimuths, straight into the texel-major output (or, through [`horizon_rows`], to
//! a caller that needs each row once). The hull keeps its two nearest vertices aside and the
//! tangent search walks from the nearest vertex before it bisects. None of this changes a
//! bit: the tests check every horizon against the per-texel form this replaced.

use rayon::prelude::*;

/// Steps along each texel's own ray before the shared line takes over.
pub const NEAR: usize = 8;

/// A periodic height field seen from its "up" side: heights in mm, row-major, row 0 at the
/// top (image order, as the bundle stores maps), texels `px × py` mm.
#[derive(Debug, Clone, Copy)]
pub struct HeightField<'a> {
    pub n: usize,
    pub px: f32,
    pub py: f32,
    pub height: &'a [f32],
}

/// Horizons of one side, texel-major: `sin_elev[t * azimuths + k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Horizons {
    pub n: usize,
    pub azimuths: usize,
    pub sin_elev: Vec<f32>,
}

impl Horizons {
    /// The horizons of texel `t` (index `j · N + i`), one per azimuth.
    pub fn texel(&self, t: usize) -> &[f32] {
        &self.sin_elev[t * self.azimuths..(t + 1) * self.azimuths]
    }
}

/// Azimuth `k` of `azimuths`, in radians.
pub fn azimuth(k: usize, azimuths: usize) -> f64 {
    std::f64::consts::TAU * k as f64 / azimuths as f64
}

/// Exact horizons of every texel at `azimuths` evenly spaced azimuths. `progress` is called
/// once per finished azimuth.
///
/// Two passes. The sweep (one task per azimuth) keeps the hull of each line and stores, per
/// texel, the steepest slope to the far field, in image order. The near field and the sine
/// then go row by row (one task per row of texels), over all azimuths at once: the `NEAR`
/// samples of a texel's own ray are the same shifted rows for every texel of an image row, so
/// that loop runs over contiguous memory, and its result is written straight into the
/// texel-major output. The numbers are those of the per-texel form (same operations, same
/// order; see the tests).
pub fn horizons(hf: HeightField, azimuths: usize, progress: &(dyn Fn() + Sync)) -> Horizons {
    let n = hf.n;
    let sweep = Sweep::new(hf, azimuths, progress);
    let mut sin_elev = vec![0.0f32; n * n * azimuths];
    if n > 0 {
        sin_elev
            .par_chunks_mut(n * azimuths)
            .enumerate()
            .for_each_init(|| vec![0.0f32; n], |tan, (j, row)| sweep.row(j, row, tan));
    }
    Horizons {
        n,
        azimuths,
        sin_elev,
    }
}

/// [`horizons`] a row of texels at a time, without keeping them: `f(j, row)` gets the
/// horizons of row `j` (texel-major, as [`Horizons::sin_elev`] holds them) and its results
/// are returned in row order. For callers that need each texel's horizons only once, this
/// saves writing and reading back `N² × azimuths` floats.
pub fn horizon_rows<T: Send>(
    hf: HeightField,
    azimuths: usize,
    progress: &(dyn Fn() + Sync),
    f: impl Fn(usize, &[f32]) -> T + Sync,
) -> Vec<T> {
    let n = hf.n;
    let sweep = Sweep::new(hf, azimuths, progress);
    (0..n)
        .into_par_iter()
        .map_init(
            || (vec![0.0f32; n * azimuths], vec![0.0f32; n]),
            |(row, tan), j| {
                sweep.row(j, row, tan);
                f(j, row)
            },
        )
        .collect()
}

/// The far field of every azimuth, and the field it came from.
struct Sweep<'a> {
    field: Field<'a>,
    planes: Vec<(Geometry, Vec<f32>)>,
}

impl<'a> Sweep<'a> {
    fn new(hf: HeightField<'a>, azimuths: usize, progress: &(dyn Fn() + Sync)) -> Sweep<'a> {
        let field = Field::new(hf);
        let planes = (0..azimuths)
            .into_par_iter()
            .map(|k| {
                let g = Geometry::new(hf, azimuth(k, azimuths));
                let far = far_plane(&field, &g);
                progress();
                (g, far)
            })
            .collect();
        Sweep { field, planes }
    }

    /// The horizons of image row `j` into `row` (texel-major); `tan` is scratch of `N`.
    fn row(&self, j: usize, row: &mut [f32], tan: &mut [f32]) {
        let (n, azimuths) = (self.field.hf.n, self.planes.len());
        for (k, (g, far)) in self.planes.iter().enumerate() {
            tan.copy_from_slice(&far[j * n..(j + 1) * n]);
            near_row(&self.field.rows, g, j, tan);
            for t in tan.iter_mut() {
                *t = sine(*t);
            }
            for (out, &s) in row.chunks_exact_mut(azimuths).zip(tan.iter()) {
                out[k] = s;
            }
        }
    }
}

fn transpose(h: &[f32], n: usize) -> Vec<f32> {
    let mut t = vec![0.0f32; n * n];
    for j in 0..n {
        for i in 0..n {
            t[i * n + j] = h[j * n + i];
        }
    }
    t
}

/// Horizons at one azimuth `phi` (radians), row-major, as sines of the elevation.
pub fn horizon_plane(hf: HeightField, phi: f64) -> Vec<f32> {
    let g = Geometry::new(hf, phi);
    let field = Field::new(hf);
    let mut out = far_plane(&field, &g);
    if hf.n > 0 {
        for (j, row) in out.chunks_exact_mut(hf.n).enumerate() {
            near_row(&field.rows, &g, j, row);
            for t in row.iter_mut() {
                *t = sine(*t);
            }
        }
    }
    out
}

/// The height field in the layouts the passes read: as given and transposed (so that either
/// sweep axis reads its major axis contiguously), and both with padded rows (so that runs
/// across the other axis are plain slices).
struct Field<'a> {
    hf: HeightField<'a>,
    transposed: Vec<f32>,
    /// `hf.height` padded: image rows.
    rows: Padded,
    /// `transposed` padded: image columns.
    cols: Padded,
}

impl<'a> Field<'a> {
    fn new(hf: HeightField<'a>) -> Field<'a> {
        let transposed = transpose(hf.height, hf.n);
        Field {
            rows: Padded::new(hf.height, hf.n),
            cols: Padded::new(&transposed, hf.n),
            transposed,
            hf,
        }
    }
}

/// The sine of the elevation whose tangent is `tan`; 0 at or below the plane.
#[inline(always)]
fn sine(tan: f32) -> f32 {
    if tan > 0.0 {
        tan / (1.0 + tan * tan).sqrt()
    } else {
        0.0
    }
}

/// How one azimuth's lines cross the texel grid.
struct Geometry {
    /// Whether the lines step along columns (`+x` is the major axis), else along rows.
    major_cols: bool,
    /// The major index's step (±1) and the minor offset per step.
    sigma: i64,
    rho: f64,
    /// Length of one step, mm.
    step: f32,
    step_mm: f64,
    /// Per near step `s = 1 ..= NEAR`: the major offset `σ s`, the minor offset's floor and
    /// fraction, and `1 / (s · step)`.
    near: [(i64, i64, f32, f32); NEAR],
}

impl Geometry {
    fn new(hf: HeightField, phi: f64) -> Geometry {
        // Direction in texel index space: columns grow with +x, rows grow with −y.
        let di = phi.cos() / hf.px as f64;
        let dj = -phi.sin() / hf.py as f64;
        let major_cols = di.abs() >= dj.abs();
        let (sigma, rho, step_mm) = if major_cols {
            let rho = dj / di.abs();
            (
                di.signum() as i64,
                rho,
                (hf.px as f64).hypot(rho * hf.py as f64),
            )
        } else {
            let rho = di / dj.abs();
            (
                dj.signum() as i64,
                rho,
                (hf.py as f64).hypot(rho * hf.px as f64),
            )
        };
        let step = step_mm as f32;
        let near = std::array::from_fn(|s| {
            let s = s as i64 + 1;
            let off = rho * s as f64;
            let fl = off.floor();
            (
                sigma * s,
                fl as i64,
                (off - fl) as f32,
                1.0 / (s as f32 * step),
            )
        });
        Geometry {
            major_cols,
            sigma,
            rho,
            step,
            step_mm,
            near,
        }
    }
}

/// The height field's rows, each extended periodically by [`PAD`] texels on both sides, so
/// that the near field's shifted rows are plain slices.
struct Padded {
    n: usize,
    rows: Vec<f32>,
}

/// At least the largest column offset of a near sample (`NEAR + 1`, as `|ρ| ≤ 1`) and the
/// length of a block's run in [`far_plane`] (`LINES + 1`).
const PAD: usize = LINES + 1;

impl Padded {
    fn new(h: &[f32], n: usize) -> Padded {
        let w = n + 2 * PAD;
        let mut rows = vec![0.0f32; n * w];
        for (dst, src) in rows.chunks_exact_mut(w).zip(h.chunks_exact(n)) {
            for (x, d) in dst.iter_mut().enumerate() {
                *d = src[(x as i64 - PAD as i64).rem_euclid(n as i64) as usize];
            }
        }
        Padded { n, rows }
    }

    /// Row `j < N`, columns `m .. m + LINES + 1` (periodic, `m < N`).
    #[inline]
    fn run(&self, j: usize, m: usize) -> &[f32] {
        let start = j * (self.n + 2 * PAD) + PAD + m;
        &self.rows[start..start + LINES + 1]
    }

    /// Row `j` (taken periodically), columns `off .. off + N` (periodic, `|off| ≤ PAD`).
    #[inline]
    fn row(&self, j: i64, off: i64) -> &[f32] {
        let n = self.n;
        let w = n + 2 * PAD;
        let start = j.rem_euclid(n as i64) as usize * w + (PAD as i64 + off) as usize;
        &self.rows[start..start + n]
    }
}

/// The near field of image row `j`: `tan[i]` becomes the largest of its value and the slopes
/// from texel `(i, j)` to the `NEAR` samples of its own ray, each height interpolated across
/// the minor axis as the sweep does.
fn near_row(p: &Padded, g: &Geometry, j: usize, tan: &mut [f32]) {
    let j = j as i64;
    let base = p.row(j, 0);
    for &(dm, fl, fr, inv_t) in &g.near {
        // z0 at minor offset `fl`, z1 one further along the minor axis.
        let (z0, z1) = if g.major_cols {
            (p.row(j + fl, dm), p.row(j + fl + 1, dm))
        } else {
            (p.row(j + dm, fl), p.row(j + dm, fl + 1))
        };
        if fr > 0.0 {
            for (t, ((&a, &b), &h)) in tan.iter_mut().zip(z0.iter().zip(z1).zip(base)) {
                let z = a + fr * (b - a);
                *t = t.max((z - h) * inv_t);
            }
        } else {
            for (t, (&a, &h)) in tan.iter_mut().zip(z0.iter().zip(base)) {
                *t = t.max((a - h) * inv_t);
            }
        }
    }
}

/// The far field of one azimuth: per texel (image order), the steepest slope from the texel
/// to the points of its line more than [`NEAR`] steps ahead (`-inf` if none). `transposed` is
/// the height field with rows and columns swapped, so that either sweep axis can read its
/// minor axis contiguously.
///
/// Lines go in blocks of [`LINES`] neighbours: at each step their heights are one contiguous
/// run of the height field across the minor axis, interpolated in one vector loop; then each
/// line of the block is swept on its own.
fn far_plane(field: &Field, g: &Geometry) -> Vec<f32> {
    let hf = field.hf;
    let n = hf.n;
    let mut out = vec![0.0f32; n * n];
    if n == 0 {
        return out;
    }
    let (sigma, rho, step) = (g.sigma, g.rho, g.step);
    // hm[minor · N + major] (the base heights, read along the sweep) and the rows of its
    // transpose, cross[major][minor] (the line heights, read across it).
    let (hm, cross): (&[f32], &Padded) = if g.major_cols {
        (hf.height, &field.cols)
    } else {
        (&field.transposed, &field.rows)
    };
    // The window: at least one tile period along the sweep axis, and at least the longer tile
    // side in distance along the ray.
    let reach = (hf.px.max(hf.py) as f64) * n as f64;
    let window = n.max((reach / g.step_mm).ceil() as usize);
    let steps = n + window;
    let ni = n as i64;
    // Per step: the major index, and the minor offset (floor mod N, fraction, nearest mod N)
    // common to all lines, so every line serves exactly one texel per major index.
    let walk: Vec<(usize, usize, f32, usize)> = (0..steps)
        .map(|k| {
            let major = (sigma * k as i64).rem_euclid(ni) as usize;
            let off = rho * k as f64;
            let fl = off.floor();
            (
                major,
                (fl as i64).rem_euclid(ni) as usize,
                (off - fl) as f32,
                (off.round() as i64).rem_euclid(ni) as usize,
            )
        })
        .collect();
    let wrap = |m: usize| if m >= n { m - n } else { m };
    // Image index of (minor, major).
    let at = |m: usize, major: usize| {
        if g.major_cols {
            m * n + major
        } else {
            major * n + m
        }
    };
    let mut hull = Hull::new(steps);
    // Heights of the block's lines, step-major: block[k · LINES + b] is line c0 + b at step k.
    let mut block = vec![0.0f32; steps * LINES];
    for c0 in (0..n).step_by(LINES) {
        for (zs, &(major, fl, fr, _)) in block.chunks_exact_mut(LINES).zip(&walk) {
            let run = cross.run(major, wrap(c0 + fl));
            if fr > 0.0 {
                for (z, pair) in zs.iter_mut().zip(run.windows(2)) {
                    *z = pair[0] + fr * (pair[1] - pair[0]);
                }
            } else {
                zs.copy_from_slice(&run[..LINES]);
            }
        }
        for b in 0..LINES.min(n - c0) {
            let c = c0 + b;
            let line = |k: usize| block[k * LINES + b];
            hull.clear();
            let mut next = steps;
            for k in (0..n).rev() {
                // The far field: the line's points NEAR + 1 or more steps ahead.
                while next > k + NEAR + 1 {
                    next -= 1;
                    hull.push(next as f32 * step, line(next));
                }
                let (major, _, _, near) = walk[k];
                let m = wrap(c + near);
                let base = hm[m * n + major];
                out[at(m, major)] = hull.tangent_slope(k as f32 * step, base);
            }
        }
    }
    out
}

/// Lines per block of [`far_plane`].
const LINES: usize = 16;

/// The upper convex hull of the points swept so far, nearest last. The two nearest vertices
/// are also kept aside (in registers, once inlined), so that the test of the next push does
/// not wait for the previous push's stores.
struct Hull {
    v: Vec<(f32, f32)>,
    len: usize,
    top: (f32, f32),
    second: (f32, f32),
}

impl Hull {
    fn new(capacity: usize) -> Hull {
        Hull {
            v: vec![(0.0, 0.0); capacity.max(1)],
            len: 0,
            top: (0.0, 0.0),
            second: (0.0, 0.0),
        }
    }

    fn clear(&mut self) {
        self.len = 0;
    }

    fn vertices(&self) -> &[(f32, f32)] {
        &self.v[..self.len]
    }

    /// Pushes a point that lies before (smaller `t` than) every point of the hull, keeping the
    /// upper convex hull; the stack's top is the nearest vertex.
    #[inline(always)]
    fn push(&mut self, t: f32, z: f32) {
        let q = (t, z);
        let mut len = self.len;
        if len >= 2 && !steeper(q, self.top, self.second) {
            // The top goes; then those below it, as long as they do not rise above the line
            // from q to the vertex below them.
            len -= 1;
            while len >= 2 && !steeper(q, self.v[len - 1], self.v[len - 2]) {
                len -= 1;
            }
            self.second = self.v[len - 1];
        } else {
            self.second = self.top;
        }
        self.v[len] = q;
        self.top = q;
        self.len = len + 1;
    }

    /// [`tangent_slope`] of the vertices, its first test on the two kept aside.
    #[inline(always)]
    fn tangent_slope(&self, t: f32, z: f32) -> f32 {
        let p = (t, z);
        match self.len {
            0 => f32::NEG_INFINITY,
            1 => slope(p, self.top),
            _ if !steeper(p, self.second, self.top) => slope(p, self.top),
            len => tangent_slope_from(self.vertices(), p, len - 2, WALK - 1),
        }
    }
}

fn slope(a: (f32, f32), b: (f32, f32)) -> f32 {
    (b.1 - a.1) / (b.0 - a.0)
}

/// `slope(p, a) > slope(p, b)` without dividing, for `a` and `b` both after `p`.
#[inline]
fn steeper(p: (f32, f32), a: (f32, f32), b: (f32, f32)) -> bool {
    (a.1 - p.1) * (b.0 - p.0) > (b.1 - p.1) * (a.0 - p.0)
}

/// The largest slope from `(t, z)` to any hull vertex (`-inf` for an empty hull). The slope to
/// the vertices is unimodal along the hull, so the tangent vertex is where going to the next
/// farther vertex stops raising it. It is usually within a few vertices of the nearest one
/// (about 3 on average at 1024² against ~84 on the hull): walk those first, then search the
/// rest by bisection.
/// [`tangent_slope`] from `p` when every vertex above `hi` is known to be worse than the next
/// farther one: at most `walk` more vertices one by one, then bisection.
fn tangent_slope_from(hull: &[(f32, f32)], p: (f32, f32), mut hi: usize, walk: usize) -> f32 {
    // better(i): going from vertex i to the farther vertex i − 1 raises the slope.
    let better = |i: usize| steeper(p, hull[i - 1], hull[i]);
    for _ in 0..walk {
        if hi == 0 || !better(hi) {
            return slope(p, hull[hi]);
        }
        hi -= 1;
    }
    let mut lo = 0usize;
    // Invariant: the tangent vertex is in [lo, hi]; better() is true above it, false at and
    // below it (index 0 has no farther vertex).
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        if better(mid) {
            hi = mid - 1;
        } else {
            lo = mid;
        }
    }
    slope(p, hull[lo])
}

/// Vertices [`tangent_slope`] tries one by one from the nearest before it bisects.
const WALK: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(hull_pts: &[(f32, f32)], t: f32, z: f32) -> f32 {
        hull_pts
            .iter()
            .map(|&q| slope((t, z), q))
            .fold(f32::NEG_INFINITY, f32::max)
    }

    #[test]
    fn hull_tangent_matches_brute_force() {
        // A deterministic pseudo-random profile.
        let mut x = 12345u32;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x as f32 / u32::MAX as f32) - 0.5
        };
        let zs: Vec<f32> = (0..300).map(|_| rnd()).collect();
        let mut hull = Hull::new(zs.len());
        for k in (0..zs.len()).rev() {
            let t = k as f32;
            let qz = rnd();
            if k + 1 < zs.len() {
                let want = brute(
                    &zs[k + 1..]
                        .iter()
                        .enumerate()
                        .map(|(i, &z)| ((k + 1 + i) as f32, z))
                        .collect::<Vec<_>>(),
                    t,
                    qz,
                );
                let got = hull.tangent_slope(t, qz);
                assert!((want - got).abs() < 1e-5, "step {k}: {got} vs {want}");
                assert_eq!(got, bisect(hull.vertices(), t, qz), "step {k}");
            }
            hull.push(t, zs[k]);
        }
    }

    /// Per-texel march along the exact ray through the texel centre, bilinear heights.
    fn march(hf: HeightField, i: usize, j: usize, phi: f64) -> f32 {
        let n = hf.n as f64;
        let (px, py) = (hf.px as f64, hf.py as f64);
        let h = |x: f64, y: f64| -> f64 {
            // Continuous texel coordinates: column u, row v (centres at integers).
            let (u, v) = (x / px - 0.5, (n * py - y) / py - 0.5);
            let (u0, v0) = (u.floor(), v.floor());
            let (fu, fv) = (u - u0, v - v0);
            let at = |a: f64, b: f64| {
                hf.height[(b.rem_euclid(n) as usize) * hf.n + a.rem_euclid(n) as usize] as f64
            };
            (1.0 - fv) * ((1.0 - fu) * at(u0, v0) + fu * at(u0 + 1.0, v0))
                + fv * ((1.0 - fu) * at(u0, v0 + 1.0) + fu * at(u0 + 1.0, v0 + 1.0))
        };
        let (x0, y0) = ((i as f64 + 0.5) * px, (n - j as f64 - 0.5) * py);
        let z0 = hf.height[j * hf.n + i] as f64;
        let ds = px.min(py) / 4.0;
        let mut best = 0.0f64;
        let mut t = ds;
        while t < px.max(py) * n {
            best = best.max((h(x0 + t * phi.cos(), y0 + t * phi.sin()) - z0) / t);
            t += ds;
        }
        (best / (1.0 + best * best).sqrt()) as f32
    }

    #[test]
    fn sweep_agrees_with_per_texel_marching_on_a_smooth_field() {
        let n = 48;
        let (tx, ty) = (1.0f32, 0.8f32);
        let h: Vec<f32> = (0..n * n)
            .map(|k| {
                let (x, y) = ((k % n) as f32 / n as f32, 1.0 - (k / n) as f32 / n as f32);
                let tau = std::f32::consts::TAU;
                0.08 * (tau * x).sin() * (2.0 * tau * y).cos() + 0.03 * (tau * (x + y)).cos()
            })
            .collect();
        let hf = HeightField {
            n,
            px: tx / n as f32,
            py: ty / n as f32,
            height: &h,
        };
        let (mut sum, mut worst, mut count) = (0.0f64, 0.0f64, 0);
        for a in 0..12 {
            let phi = azimuth(a, 12);
            let plane = horizon_plane(hf, phi);
            for j in (0..n).step_by(5) {
                for i in (0..n).step_by(3) {
                    let want = (march(hf, i, j, phi) as f64).asin().to_degrees();
                    let got = (plane[j * n + i] as f64).asin().to_degrees();
                    sum += (got - want).abs();
                    worst = worst.max((got - want).abs());
                    count += 1;
                }
            }
        }
        let mean = sum / count as f64;
        eprintln!("sweep vs march: mean {mean:.3}°, worst {worst:.3}°");
        // The reference interpolates bilinearly between texels, the sweep linearly across the
        // minor axis only; on this steep field (slopes up to 52°) they differ by a few degrees
        // at strongly curved points.
        assert!(mean < 0.4 && worst < 6.0, "mean {mean}°, worst {worst}°");
    }

    /// The hull update as it was before the two passes: a growing stack.
    fn push_vec(hull: &mut Vec<(f32, f32)>, t: f32, z: f32) {
        let q = (t, z);
        while hull.len() >= 2 {
            let top = hull[hull.len() - 1];
            let second = hull[hull.len() - 2];
            if !steeper(q, top, second) {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(q);
    }

    /// The tangent search as it was: bisection over the whole hull.
    fn bisect(hull: &[(f32, f32)], t: f32, z: f32) -> f32 {
        if hull.is_empty() {
            return f32::NEG_INFINITY;
        }
        let p = (t, z);
        let better = |i: usize| steeper(p, hull[i - 1], hull[i]);
        let (mut lo, mut hi) = (0usize, hull.len() - 1);
        while lo < hi {
            let mid = (lo + hi).div_ceil(2);
            if better(mid) {
                hi = mid - 1;
            } else {
                lo = mid;
            }
        }
        slope(p, hull[lo])
    }

    /// The per-texel form of the sweep, as it was before the two passes (issue 18): one line
    /// at a time, its hull searched by bisection (or, with `brute`, every point of its far
    /// field), and the near field on the texel's own ray, each texel finished in place.
    /// Row-major sines.
    fn reference_plane(hf: HeightField, phi: f64, brute: bool) -> Vec<f32> {
        let n = hf.n;
        let mut out = vec![0.0f32; n * n];
        if n == 0 {
            return out;
        }
        let transposed = transpose(hf.height, n);
        let di = phi.cos() / hf.px as f64;
        let dj = -phi.sin() / hf.py as f64;
        let major_cols = di.abs() >= dj.abs();
        let (sigma, rho, step_mm) = if major_cols {
            let rho = dj / di.abs();
            let s = (hf.px as f64).hypot(rho * hf.py as f64);
            (di.signum() as i64, rho, s)
        } else {
            let rho = di / dj.abs();
            let s = (hf.py as f64).hypot(rho * hf.px as f64);
            (dj.signum() as i64, rho, s)
        };
        let hm: &[f32] = if major_cols { hf.height } else { &transposed };
        let reach = (hf.px.max(hf.py) as f64) * n as f64;
        let steps = n + n.max((reach / step_mm).ceil() as usize);
        let ni = n as i64;
        let wrap = |m: i64| m.rem_euclid(ni) as usize;
        // Height `k` steps from (minor c, major 0) along the line, interpolated across.
        let lerp = |major: usize, m: usize, fr: f32| -> f32 {
            let z0 = hm[m * n + major];
            if fr > 0.0 {
                z0 + fr * (hm[wrap(m as i64 + 1) * n + major] - z0)
            } else {
                z0
            }
        };
        let split = |off: f64| (off.floor() as i64, (off - off.floor()) as f32);
        let step = step_mm as f32;
        for c in 0..ni {
            let line: Vec<f32> = (0..steps as i64)
                .map(|k| {
                    let (fl, fr) = split(rho * k as f64);
                    lerp(wrap(sigma * k), wrap(c + fl), fr)
                })
                .collect();
            let mut hull = Vec::new();
            let mut next = steps;
            for k in (0..n).rev() {
                while next > k + NEAR + 1 {
                    next -= 1;
                    push_vec(&mut hull, next as f32 * step, line[next]);
                }
                let major = wrap(sigma * k as i64);
                let m = wrap(c + (rho * k as f64).round() as i64);
                let base = hm[m * n + major];
                let t = k as f32 * step;
                let mut tan = if brute {
                    (k + NEAR + 1..steps)
                        .map(|q| slope((t, base), (q as f32 * step, line[q])))
                        .fold(f32::NEG_INFINITY, f32::max)
                } else {
                    bisect(&hull, t, base)
                };
                for s in 1..=NEAR as i64 {
                    let (fl, fr) = split(rho * s as f64);
                    let z = lerp(wrap(major as i64 + sigma * s), wrap(m as i64 + fl), fr);
                    tan = tan.max((z - base) * (1.0 / (s as f32 * step)));
                }
                let (i, j) = if major_cols { (major, m) } else { (m, major) };
                out[j * n + i] = sine(tan);
            }
        }
        out
    }

    /// Deterministic pseudo-random height fields: smooth, noisy, flat, spiky, steps.
    fn fields(n: usize, seed: u32) -> Vec<Vec<f32>> {
        let mut x = seed.max(1);
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as f32 / u32::MAX as f32
        };
        let tau = std::f32::consts::TAU;
        let smooth: Vec<f32> = (0..n * n)
            .map(|k| {
                let (u, v) = ((k % n) as f32 / n as f32, (k / n) as f32 / n as f32);
                0.1 * (tau * u).sin() * (2.0 * tau * v).cos() + 0.04 * (tau * (u - v)).cos()
            })
            .collect();
        let noise: Vec<f32> = (0..n * n).map(|_| 0.2 * (rnd() - 0.5)).collect();
        let spiky: Vec<f32> = (0..n * n)
            .map(|_| if rnd() < 0.03 { 5.0 * rnd() } else { 0.0 })
            .collect();
        let steps: Vec<f32> = (0..n * n)
            .map(|k| if (k % n) < n / 2 { 0.3 } else { -0.2 })
            .collect();
        vec![
            smooth,
            noise,
            spiky,
            steps,
            vec![0.0; n * n],
            vec![-1.5; n * n],
        ]
    }

    #[test]
    fn two_passes_give_the_per_texel_bits() {
        let mut checked = 0;
        for (n, px, py, az) in [
            (1, 0.1, 0.1, 4),
            (3, 0.1, 0.2, 8),
            (7, 0.03, 0.05, 12),
            (16, 0.1, 0.07, 16),
            (33, 0.02, 0.02, 32),
            (40, 0.05, 0.02, 36),
        ] {
            for (f, h) in fields(n, n as u32 * 7919).iter().enumerate() {
                let hf = HeightField {
                    n,
                    px,
                    py,
                    height: h,
                };
                let hz = horizons(hf, az, &|| {});
                assert!(hz.sin_elev.iter().all(|s| (0.0..1.0).contains(s)));
                for k in 0..az {
                    let phi = azimuth(k, az);
                    let want = reference_plane(hf, phi, false);
                    let plane = horizon_plane(hf, phi);
                    for t in 0..n * n {
                        let got = hz.texel(t)[k];
                        assert_eq!(
                            (got.to_bits(), plane[t].to_bits()),
                            (want[t].to_bits(), want[t].to_bits()),
                            "n {n} field {f} azimuth {k} texel {t}: {got} / {} vs {}",
                            plane[t],
                            want[t]
                        );
                        checked += 1;
                    }
                    // The hull finds the steepest far point (up to rounding of the
                    // orientation tests near collinear points).
                    for (t, (&a, &b)) in
                        want.iter().zip(&reference_plane(hf, phi, true)).enumerate()
                    {
                        assert!(
                            (a - b).abs() <= 1e-5,
                            "n {n} field {f} azimuth {k} texel {t}: hull {a} vs all points {b}"
                        );
                    }
                }
            }
        }
        eprintln!("{checked} horizons equal to the bit");
    }

    #[test]
    fn rows_are_the_horizons() {
        let n = 24;
        for h in fields(n, 99) {
            let hf = HeightField {
                n,
                px: 0.04,
                py: 0.03,
                height: &h,
            };
            let rows = horizon_rows(hf, 12, &|| {}, |j, row| (j, row.to_vec()));
            assert!(rows.iter().enumerate().all(|(j, r)| r.0 == j));
            let flat: Vec<f32> = rows.into_iter().flat_map(|r| r.1).collect();
            assert_eq!(flat, horizons(hf, 12, &|| {}).sin_elev);
        }
    }

    #[test]
    fn flat_field_has_zero_horizons() {
        let h = vec![0.25f32; 16 * 16];
        let hz = horizons(
            HeightField {
                n: 16,
                px: 0.1,
                py: 0.07,
                height: &h,
            },
            12,
            &|| {},
        );
        assert!(hz.sin_elev.iter().all(|&s| s == 0.0));
    }
}
