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
pub fn horizons(hf: HeightField, azimuths: usize, progress: &(dyn Fn() + Sync)) -> Horizons {
    let n = hf.n;
    let transposed = transpose(hf.height, n);
    let planes: Vec<(Vec<f32>, bool)> = (0..azimuths)
        .into_par_iter()
        .map(|k| {
            let p = plane(hf, &transposed, azimuth(k, azimuths));
            progress();
            p
        })
        .collect();
    let mut sin_elev = vec![0.0f32; n * n * azimuths];
    sin_elev
        .par_chunks_mut(n * azimuths)
        .enumerate()
        .for_each(|(j, row)| {
            for (k, (plane, tr)) in planes.iter().enumerate() {
                for i in 0..n {
                    row[i * azimuths + k] = if *tr {
                        plane[i * n + j]
                    } else {
                        plane[j * n + i]
                    };
                }
            }
        });
    Horizons {
        n,
        azimuths,
        sin_elev,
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
    let (p, tr) = plane(hf, &transpose(hf.height, hf.n), phi);
    if tr {
        transpose(&p, hf.n)
    } else {
        p
    }
}

/// `transposed` is the height field with rows and columns swapped, so that either sweep axis
/// reads memory contiguously: `hm[minor · N + major]`. The result is in that same layout, so
/// that writes are contiguous too: row-major, or transposed when the flag is true.
fn plane(hf: HeightField, transposed: &[f32], phi: f64) -> (Vec<f32>, bool) {
    let n = hf.n;
    let mut out = vec![0.0f32; n * n];
    if n == 0 {
        return (out, false);
    }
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
    let hm: &[f32] = if major_cols { hf.height } else { transposed };
    // The window: at least one tile period along the sweep axis, and at least the longer tile
    // side in distance along the ray.
    let reach = (hf.px.max(hf.py) as f64) * n as f64;
    let window = n.max((reach / step_mm).ceil() as usize);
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
    // Height at `major`, interpolated at minor `m` + `fr` (`m < N`).
    let lerp = |major: usize, m: usize, fr: f32| -> f32 {
        let z0 = hm[m * n + major];
        if fr > 0.0 {
            z0 + fr * (hm[wrap(m + 1) * n + major] - z0)
        } else {
            z0
        }
    };
    let step = step_mm as f32;
    // Near field: per texel, the first NEAR steps along its own ray through its centre.
    let near_off: Vec<(usize, usize, f32)> = (1..=NEAR as i64)
        .map(|s| {
            let off = rho * s as f64;
            let fl = off.floor();
            (
                (sigma * s).rem_euclid(ni) as usize,
                (fl as i64).rem_euclid(ni) as usize,
                (off - fl) as f32,
            )
        })
        .collect();
    let near_inv: Vec<f32> = (1..=NEAR).map(|s| 1.0 / (s as f32 * step)).collect();
    let mut hull: Vec<(f32, f32)> = Vec::with_capacity(64);
    let mut line = vec![0.0f32; steps];
    for c in 0..n {
        for (z, &(major, fl, fr, _)) in line.iter_mut().zip(&walk) {
            *z = lerp(major, wrap(c + fl), fr);
        }
        hull.clear();
        let mut next = steps;
        for k in (0..n).rev() {
            // The far field: the line's points NEAR + 1 or more steps ahead.
            while next > k + NEAR + 1 {
                next -= 1;
                push_hull(&mut hull, next as f32 * step, line[next]);
            }
            let (major, _, _, near) = walk[k];
            let m = wrap(c + near);
            let base = hm[m * n + major];
            let t = k as f32 * step;
            let mut tan = tangent_slope(&hull, t, base);
            for (&(dm, fl, fr), &inv_t) in near_off.iter().zip(&near_inv) {
                let z = lerp(wrap(major + dm), wrap(m + fl), fr);
                tan = tan.max((z - base) * inv_t);
            }
            let s = if tan > 0.0 {
                tan / (1.0 + tan * tan).sqrt()
            } else {
                0.0
            };
            out[m * n + major] = s;
        }
    }
    (out, !major_cols)
}

fn slope(a: (f32, f32), b: (f32, f32)) -> f32 {
    (b.1 - a.1) / (b.0 - a.0)
}

/// `slope(p, a) > slope(p, b)` without dividing, for `a` and `b` both after `p`.
#[inline]
fn steeper(p: (f32, f32), a: (f32, f32), b: (f32, f32)) -> bool {
    (a.1 - p.1) * (b.0 - p.0) > (b.1 - p.1) * (a.0 - p.0)
}

/// Pushes a point that lies before (smaller `t` than) every point of the hull, keeping the
/// upper convex hull; the stack's top is the nearest vertex.
fn push_hull(hull: &mut Vec<(f32, f32)>, t: f32, z: f32) {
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

/// The largest slope from `(t, z)` to any hull vertex (`-inf` for an empty hull). The slope to
/// the vertices is unimodal along the hull, so a binary search finds the tangent vertex.
fn tangent_slope(hull: &[(f32, f32)], t: f32, z: f32) -> f32 {
    if hull.is_empty() {
        return f32::NEG_INFINITY;
    }
    let p = (t, z);
    // better(i): going from vertex i to the farther vertex i − 1 raises the slope.
    let better = |i: usize| steeper(p, hull[i - 1], hull[i]);
    let (mut lo, mut hi) = (0usize, hull.len() - 1);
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
        let mut hull = Vec::new();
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
                let got = tangent_slope(&hull, t, qz);
                assert!((want - got).abs() < 1e-5, "step {k}: {got} vs {want}");
            }
            push_hull(&mut hull, t, zs[k]);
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
