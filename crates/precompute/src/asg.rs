//! Per-texel visibility as an anisotropic spherical Gaussian (ASG), fitted in closed form to the
//! exact horizons, and the exact visibility it approximates.
//!
//! # The lobe
//! With lobe frame `(x, y, z)` (`z` the bent normal, `y = z × x`), amplitude `a` and
//! sharpnesses `λ1, λ2 ≥ 0`, for a direction `ω` (unit, cloth frame) on the texel's side:
//!
//! ```text
//! V_asg(ω) = min(1, a · ⟨ω·z⟩ · exp(−λ1 (ω·x)² − λ2 (ω·y)²))     if ω·ns > 0, else 0
//! ```
//!
//! `ns` is the side's macro normal (`+z` front, `−z` back) and `⟨·⟩` clamps at 0. The `min(1, ·)`
//! saturation lets a lobe be exactly 1 over the open part of the sky — binary visibility has a
//! flat top — so an unoccluded texel gets `V_asg ≡ 1` (flat maps give `F = 1`, `A = cos θ`).
//! [`Asg::eval`] is the one definition the renderer must use.
//!
//! # The fit (closed form, method of moments)
//! From the horizons (sine of elevation `s_k` in the wedge of azimuth `φ_k`, the horizon taken
//! constant over the wedge) the zeroth, first and second moments of the visible set `Ω_v` of
//! directions are exact integrals: solid angle `Ω`, `m1 = ∫ ω dω`, `S = ∫ ω ωᵀ dω`. Then
//! - `z = m1 / |m1|` (the bent normal);
//! - `x, y` are the eigenvectors of `S` projected on the plane ⟂ `z`, with eigenvalues `Ω μ_i`;
//! - each axis gets the angular radius `R_i` of the spherical cap with the same mean square
//!   tangent component: `μ = (1 − cos R)(2 + cos R)/6`, solved in closed form;
//! - the lobe is placed so that `V_asg = ½` at angle `R_i` from `z` along each axis, with edge
//!   sharpness fixed by [`EDGE`]: `ln a = EDGE − ln min_i cos R_i`,
//!   `λ_i = (ln a + ln 2 + ln cos R_i) / sin² R_i`.
//!
//! The loss this estimator targets is moment agreement, not a least-squares optimum; the error
//! reported ([`fit_error`]) is the L1 distance `(1/2π) ∫_H |V_asg − V| dω` (fraction of the
//! hemisphere misclassified, 0 to 1), measured on an equal-area grid.

use crate::horizon::azimuth;
use std::f64::consts::{FRAC_PI_4, TAU};

/// Edge sharpness of a fitted lobe (natural-log units of amplitude above the cap's level).
pub const EDGE: f64 = 12.0;
/// Smallest `cos R` a lobe may have, so that `a` stays finite (caps reaching within 0.006° of
/// the horizon count as reaching it).
pub const COS_R_MIN: f64 = 1e-4;

/// One texel's visibility lobe, in the cloth frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Asg {
    /// Bent normal (unit; on the texel's side).
    pub z: [f32; 3],
    /// First lobe axis (unit, ⟂ z).
    pub x: [f32; 3],
    pub lambda1: f32,
    pub lambda2: f32,
    pub amplitude: f32,
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl Asg {
    /// A lobe that sees nothing.
    pub const INVISIBLE: Asg = Asg {
        z: [0.0, 0.0, 1.0],
        x: [1.0, 0.0, 0.0],
        lambda1: 0.0,
        lambda2: 0.0,
        amplitude: 0.0,
    };

    /// The second lobe axis `z × x`.
    pub fn y(&self) -> [f32; 3] {
        cross(self.z, self.x)
    }

    /// `V_asg(ω)` for a unit `ω` in the cloth frame; `side` is `+1` (front) or `−1` (back).
    #[inline]
    pub fn eval(&self, w: [f32; 3], side: f32) -> f32 {
        if w[2] * side <= 0.0 {
            return 0.0;
        }
        let y = self.y();
        lobe(
            dot(w, self.z),
            dot(w, self.x),
            dot(w, y),
            self.lambda1,
            self.lambda2,
            self.amplitude,
        )
    }
}

/// The lobe's value from the direction's components in its frame; shared by [`Asg::eval`] and
/// the vectorised table loops so that both compute the same numbers.
#[inline(always)]
fn lobe(c: f32, ux: f32, uy: f32, l1: f32, l2: f32, a: f32) -> f32 {
    let v = a * c.max(0.0) * exp_neg(-(l1 * ux * ux + l2 * uy * uy));
    v.min(1.0)
}

/// `exp(x)` for `x ≤ 0` (clamped at −87, where it is 1.6e-38), relative error below 1e-5;
/// branch-free, so loops over it vectorise, and the same on every platform.
#[inline(always)]
pub fn exp_neg(x: f32) -> f32 {
    let t = x.clamp(-87.0, 0.0) * std::f32::consts::LOG2_E;
    let mut n = t as i32;
    if (n as f32) > t {
        n -= 1;
    }
    let g = (t - n as f32) * std::f32::consts::LN_2;
    let p = 1.0
        + g * (1.0
            + g * (0.5
                + g * (1.0 / 6.0
                    + g * (1.0 / 24.0
                        + g * (1.0 / 120.0 + g * (1.0 / 720.0 + g * (1.0 / 5040.0)))))));
    f32::from_bits(((n + 127) as u32) << 23) * p
}

/// Lobes as structure-of-arrays, for loops over many texels in one direction.
pub struct LobesSoa {
    c: [Vec<f32>; 12],
}

impl LobesSoa {
    /// The lobes, padded with invisible ones to a multiple of 8.
    pub fn new(lobes: &[Asg]) -> Self {
        let mut padded = lobes.to_vec();
        padded.resize(lobes.len().div_ceil(8) * 8, Asg::INVISIBLE);
        let g = |f: &dyn Fn(&Asg) -> f32| padded.iter().map(f).collect::<Vec<f32>>();
        LobesSoa {
            c: [
                g(&|a| a.z[0]),
                g(&|a| a.z[1]),
                g(&|a| a.z[2]),
                g(&|a| a.x[0]),
                g(&|a| a.x[1]),
                g(&|a| a.x[2]),
                g(&|a| a.y()[0]),
                g(&|a| a.y()[1]),
                g(&|a| a.y()[2]),
                g(&|a| a.lambda1),
                g(&|a| a.lambda2),
                g(&|a| a.amplitude),
            ],
        }
    }

    /// The lobes `k .. k + 8` (`k` a multiple of 8 below the padded length) in direction `d`,
    /// which must lie on the lobes' side.
    #[inline(always)]
    pub fn eval8(&self, k: usize, d: [f32; 3], v: &mut [f32; 8]) {
        let s = |i: usize| -> &[f32; 8] { self.c[i][k..k + 8].try_into().expect("padded") };
        let (z0, z1, z2, x0, x1, x2) = (s(0), s(1), s(2), s(3), s(4), s(5));
        let (y0, y1, y2, l1, l2, a) = (s(6), s(7), s(8), s(9), s(10), s(11));
        for l in 0..8 {
            let cz = d[0] * z0[l] + d[1] * z1[l] + d[2] * z2[l];
            let ux = d[0] * x0[l] + d[1] * x1[l] + d[2] * x2[l];
            let uy = d[0] * y0[l] + d[1] * y1[l] + d[2] * y2[l];
            v[l] = lobe(cz, ux, uy, l1[l], l2[l], a[l]);
        }
    }
}

/// Azimuthal integrals over each horizon wedge, shared by all texels.
#[derive(Debug, Clone)]
pub struct Wedges {
    pub width: f64,
    /// Per wedge: ∫cos φ, ∫sin φ, ∫cos² φ, ∫sin² φ, ∫sin φ cos φ.
    pub w: Vec<[f64; 5]>,
}

impl Wedges {
    pub fn new(azimuths: usize) -> Self {
        let d = TAU / azimuths as f64;
        let w = (0..azimuths)
            .map(|k| {
                let p = azimuth(k, azimuths);
                let (s1, c1) = p.sin_cos();
                let (s2, c2) = (2.0 * p).sin_cos();
                let h = 2.0 * (d / 2.0).sin();
                [
                    c1 * h,
                    s1 * h,
                    d / 2.0 + c2 * d.sin() / 2.0,
                    d / 2.0 - c2 * d.sin() / 2.0,
                    s2 * d.sin() / 2.0,
                ]
            })
            .collect();
        Wedges { width: d, w }
    }
}

/// The fitted lobe and the exact visible fraction of the hemisphere (`Ω / 2π`) of a texel from
/// its horizons (one per wedge); `side` is `+1` (front) or `−1` (back).
pub fn fit(horizon: &[f32], wedges: &Wedges, side: f32) -> (Asg, f32) {
    let (omega, m1, s) = moments([horizon], wedges);
    finish(omega[0], m1.map(|v| v[0]), s.map(|v| v[0]), side)
}

/// [`fit`] of consecutive texels whose horizons are stored texel-major (`azimuths` each, as
/// [`crate::Horizons`] holds them). Texels go four at a time through the sums, each in its
/// own vector lane, so the numbers are those of [`fit`].
pub fn fit_texels(horizons: &[f32], wedges: &Wedges, side: f32) -> Vec<(Asg, f32)> {
    let az = wedges.w.len();
    let mut out = Vec::with_capacity(horizons.len() / az.max(1));
    let mut quads = horizons.chunks_exact(4 * az);
    for q in &mut quads {
        let hs = [&q[..az], &q[az..2 * az], &q[2 * az..3 * az], &q[3 * az..]];
        let (omega, m1, s) = wide::moments4(hs, wedges);
        for l in 0..4 {
            out.push(finish(omega[l], m1.map(|v| v[l]), s.map(|v| v[l]), side));
        }
    }
    out.extend(
        quads
            .remainder()
            .chunks_exact(az)
            .map(|h| fit(h, wedges, side)),
    );
    out
}

mod wide {
    //! The sums of four texels at once, with AVX2 where the CPU has it (same bits either way:
    //! no operation is fused or reordered, only spread over lanes).
    use super::*;

    pub fn moments4(hs: [&[f32]; 4], wedges: &Wedges) -> Sums<4> {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { moments4_avx2(hs, wedges) };
        }
        moments(hs, wedges)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn moments4_avx2(hs: [&[f32]; 4], wedges: &Wedges) -> Sums<4> {
        moments(hs, wedges)
    }
}

/// Per lane: the solid angle `Ω`, the first moments `m1` and the second moments `S` (xx, yy,
/// zz, xy, xz, yz) of the visible set.
type Sums<const L: usize> = ([f64; L], [[f64; L]; 3], [[f64; L]; 6]);

/// The moments of `L` texels' visible sets from their horizons (each as long as `wedges`),
/// lane by lane: each lane's sums are the same operations in the same order whatever `L` is.
#[inline(always)]
fn moments<const L: usize>(hs: [&[f32]; L], wedges: &Wedges) -> Sums<L> {
    let d = wedges.width;
    let (mut omega, mut m1, mut s) = ([0.0f64; L], [[0.0f64; L]; 3], [[0.0f64; L]; 6]);
    // The elevations first, a chunk at a time: a call to `asin` inside the sums would spill
    // them all (no vector register survives a call), and an open wedge needs no call.
    const CHUNK: usize = 32;
    let (mut sin, mut elev) = ([[0.0f64; L]; CHUNK], [[0.0f64; L]; CHUNK]);
    for (c, ws) in wedges.w.chunks(CHUNK).enumerate() {
        for (q, (sq, eq)) in sin.iter_mut().zip(&mut elev).take(ws.len()).enumerate() {
            for l in 0..L {
                let sk = (hs[l][c * CHUNK + q] as f64).clamp(0.0, 1.0);
                sq[l] = sk;
                eq[l] = if sk == 0.0 { sk } else { sk.asin() };
            }
        }
        for ((w, sq), eq) in ws.iter().zip(&sin).zip(&elev) {
            for l in 0..L {
                let (sk, hk) = (sq[l], eq[l]);
                let c2 = 1.0 - sk * sk;
                let ck = c2.sqrt();
                omega[l] += d * (1.0 - sk);
                let hh = FRAC_PI_4 - hk / 2.0 - sk * ck / 2.0;
                m1[0][l] += w[0] * hh;
                m1[1][l] += w[1] * hh;
                m1[2][l] += d * c2 / 2.0;
                let t = 2.0 / 3.0 - sk + sk * sk * sk / 3.0;
                let c3 = c2 * ck / 3.0;
                s[0][l] += w[2] * t; // xx
                s[1][l] += w[3] * t; // yy
                s[2][l] += d * (1.0 - sk * sk * sk) / 3.0; // zz
                s[3][l] += w[4] * t; // xy
                s[4][l] += w[0] * c3; // xz
                s[5][l] += w[1] * c3; // yz
            }
        }
    }
    (omega, m1, s)
}

/// The lobe from a texel's moments (see the module docs).
fn finish(omega: f64, m1: [f64; 3], s: [f64; 6], side: f32) -> (Asg, f32) {
    let vis = (omega / TAU) as f32;
    let len = (m1[0] * m1[0] + m1[1] * m1[1] + m1[2] * m1[2]).sqrt();
    if omega < 1e-9 || len < 1e-12 || m1[2] <= 0.0 {
        return (to_side(Asg::INVISIBLE, side), vis.max(0.0));
    }
    let z = [m1[0] / len, m1[1] / len, m1[2] / len];
    let (e1, e2) = onb(z);
    let sm = |a: [f64; 3], b: [f64; 3]| -> f64 {
        a[0] * (s[0] * b[0] + s[3] * b[1] + s[4] * b[2])
            + a[1] * (s[3] * b[0] + s[1] * b[1] + s[5] * b[2])
            + a[2] * (s[4] * b[0] + s[5] * b[1] + s[2] * b[2])
    };
    let (a11, a12, a22) = (sm(e1, e1), sm(e1, e2), sm(e2, e2));
    let th = 0.5 * (2.0 * a12).atan2(a11 - a22);
    let (st, ct) = th.sin_cos();
    let x = [
        ct * e1[0] + st * e2[0],
        ct * e1[1] + st * e2[1],
        ct * e1[2] + st * e2[2],
    ];
    let y = [
        -st * e1[0] + ct * e2[0],
        -st * e1[1] + ct * e2[1],
        -st * e1[2] + ct * e2[2],
    ];
    let cos_r = |m: f64| -> f64 {
        let mu = (m / omega).clamp(0.0, 1.0 / 3.0);
        let u = (3.0 - (9.0 - 24.0 * mu).max(0.0).sqrt()) / 2.0;
        (1.0 - u).clamp(COS_R_MIN, 1.0 - 1e-6)
    };
    let (c1, c2) = (cos_r(sm(x, x)), cos_r(sm(y, y)));
    let ln_a = EDGE - c1.min(c2).ln();
    let lam = |c: f64| ((ln_a + std::f64::consts::LN_2 + c.ln()) / (1.0 - c * c)).max(0.0);
    let f = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
    let asg = Asg {
        z: f(z),
        x: f(x),
        lambda1: lam(c1) as f32,
        lambda2: lam(c2) as f32,
        amplitude: ln_a.exp() as f32,
    };
    (to_side(asg, side), vis)
}

/// Fits are done with the side's normal as +z; the back side mirrors z into the cloth frame.
fn to_side(mut a: Asg, side: f32) -> Asg {
    if side < 0.0 {
        a.z[2] = -a.z[2];
        a.x[2] = -a.x[2];
    }
    a
}

/// Orthonormal basis ⟂ a unit vector (Duff et al. 2017), deterministic and branch-stable.
fn onb(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let sign = 1.0f64.copysign(n[2]);
    let a = -1.0 / (sign + n[2]);
    let b = n[0] * n[1] * a;
    (
        [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]],
        [b, sign + n[1] * n[1] * a, -n[1]],
    )
}

/// Exact visibility of a texel with horizons `horizon` in direction `w` (unit, cloth frame):
/// 1 when `w` is above the horizon, which is linearly interpolated (in sine of elevation)
/// between the two nearest azimuths; 0 on the other side of the cloth.
#[inline]
pub fn exact_visibility(horizon: &[f32], w: [f32; 3], side: f32) -> f32 {
    let up = w[2] * side;
    if up <= 0.0 {
        return 0.0;
    }
    let (k0, k1, t) = azimuth_weights(w, horizon.len());
    let s = horizon[k0] * (1.0 - t) + horizon[k1] * t;
    if up > s {
        1.0
    } else {
        0.0
    }
}

/// The two horizon azimuths around `w`'s azimuth and the weight of the second.
#[inline]
pub fn azimuth_weights(w: [f32; 3], azimuths: usize) -> (usize, usize, f32) {
    let phi = w[1].atan2(w[0]).rem_euclid(std::f32::consts::TAU);
    let f = phi / std::f32::consts::TAU * azimuths as f32;
    let k0 = (f as usize).min(azimuths - 1);
    (k0, (k0 + 1) % azimuths, (f - k0 as f32).clamp(0.0, 1.0))
}

/// Elevation cells of the fit-error grid (equal solid angle: `sin e = (m + ½) / ELEV_CELLS`).
pub const ELEV_CELLS: usize = 16;

/// L1 fit error of a lobe against its texel's horizons: the mean of `|V_asg − V|` over an
/// equal-area grid of the side's hemisphere (each horizon azimuth × [`ELEV_CELLS`]).
pub fn fit_error(asg: &Asg, horizon: &[f32], side: f32) -> f32 {
    let n = horizon.len();
    let mut err = 0.0f32;
    for (k, &hk) in horizon.iter().enumerate() {
        let (sp, cp) = (azimuth(k, n) as f32).sin_cos();
        for m in 0..ELEV_CELLS {
            let se = (m as f32 + 0.5) / ELEV_CELLS as f32;
            let ce = (1.0 - se * se).sqrt();
            let w = [ce * cp, ce * sp, se * side];
            let exact = if se > hk { 1.0 } else { 0.0 };
            err += (asg.eval(w, side) - exact).abs();
        }
    }
    err / (n * ELEV_CELLS) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_is_accurate() {
        for k in 0..19300 {
            let x = -(k as f32) * 0.0045; // down to −86.85, inside the clamp
            let (got, want) = (exp_neg(x), (x as f64).exp());
            assert!(
                ((got as f64 - want) / want).abs() < 1e-5,
                "exp({x}) = {got} vs {want}"
            );
        }
        assert_eq!(exp_neg(0.0), 1.0);
        assert!(exp_neg(-1e30) > 0.0 && exp_neg(f32::NEG_INFINITY).is_finite());
    }

    #[test]
    fn unoccluded_texel_is_one_everywhere() {
        let w = Wedges::new(32);
        for side in [1.0f32, -1.0] {
            let (a, vis) = fit(&[0.0; 32], &w, side);
            assert!((vis - 1.0).abs() < 1e-6);
            for t in 0..90 {
                let th = (t as f32 + 0.5).to_radians();
                for p in 0..16 {
                    let ph = p as f32 * 0.4;
                    let d = [th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos() * side];
                    assert_eq!(a.eval(d, side), 1.0, "side {side} θ {t}");
                    assert_eq!(a.eval([d[0], d[1], -d[2]], side), 0.0);
                }
            }
        }
    }

    #[test]
    fn symmetric_cone_is_fitted_at_its_radius() {
        // Horizon at 60° elevation all round: a cap of radius 30° about the normal.
        let s = 60f32.to_radians().sin();
        let w = Wedges::new(64);
        let (a, vis) = fit(&[s; 64], &w, 1.0);
        assert!((vis - (1.0 - s)).abs() < 1e-5);
        assert!(a.z[2] > 0.9999);
        let at = |deg: f32| a.eval([deg.to_radians().sin(), 0.0, deg.to_radians().cos()], 1.0);
        assert!((at(30.0) - 0.5).abs() < 0.05, "{}", at(30.0));
        assert_eq!(at(10.0), 1.0);
        assert!(at(50.0) < 0.05);
        assert!(fit_error(&a, &[s; 64], 1.0) < 0.03);
    }

    #[test]
    fn grazing_and_degenerate_horizons_stay_finite() {
        let w = Wedges::new(8);
        for h in [
            [0.999_999f32; 8],
            [1.0; 8],
            [0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        ] {
            let (a, vis) = fit(&h, &w, 1.0);
            for v in
                a.z.iter()
                    .chain(&a.x)
                    .chain([&a.lambda1, &a.lambda2, &a.amplitude, &vis])
            {
                assert!(v.is_finite(), "{h:?} → {a:?}");
            }
            assert!(fit_error(&a, &h, 1.0).is_finite());
        }
    }
}
