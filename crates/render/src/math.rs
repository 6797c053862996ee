//! Small math helpers: orthonormal frames, warps from the unit square, MIS weights.

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// RGB radiance/reflectance triple (linear Rec.709 primaries).
pub type Rgb = Vec3;

/// Rec.709 luminance.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// An orthonormal frame; `n` is the local `+z`.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// Frame around `n` (unit) using Duff et al. 2017 (branchless ONB).
    #[inline(always)]
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    /// Frame around `n` whose `s` follows the projection of `tangent` (falls back to any frame).
    #[inline(always)]
    pub fn from_normal_tangent(n: Vec3, tangent: Vec3) -> Self {
        let s = tangent - n * n.dot(tangent);
        let len = s.length();
        if len.is_nan() || len <= 1e-6 {
            return Self::from_normal(n);
        }
        let s = s / len;
        Frame {
            s,
            t: n.cross(s),
            n,
        }
    }

    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// `x.floor()` without a libm call on targets without SSE4.1 (the same value for every
/// input, up to the sign of a zero result).
#[inline]
pub fn floor_fast(x: f32) -> f32 {
    // Below 2^23 in magnitude the truncation is exact; above it every f32 is an integer.
    if x.abs() < 8_388_608.0 {
        let t = (x as i32) as f32;
        if t > x {
            t - 1.0
        } else {
            t
        }
    } else {
        x.floor()
    }
}

/// Concentric map of the unit square to the unit disc (Shirley–Chiu).
#[inline(always)]
pub fn sample_concentric_disk(u: [f32; 2]) -> Vec2 {
    let o = Vec2::new(2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    // θ = π/4 · (y/x) in the first case and π/2 − π/4 · (x/y) in the second: both need
    // only sin and cos on [−π/4, π/4] (the second with the two swapped).
    // Written as selects, not branches: which case applies is a coin flip per sample.
    let first = o.x.abs() > o.y.abs();
    let (r, other) = if first { (o.x, o.y) } else { (o.y, o.x) };
    let (s, c) = sin_cos_quarter(PI / 4.0 * (other / r));
    let (a, b) = if first { (c, s) } else { (s, c) };
    Vec2::new(r * a, r * b)
}

/// `(sin x, cos x)` for `|x| <= π/4` (Taylor polynomials to x⁹ and x¹⁰: truncation below
/// 2e-9, so the result is within about an ulp of the libm value, at a fraction of the cost
/// of a general `sin_cos` with its range reduction).
#[inline]
pub fn sin_cos_quarter(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let s = x
        * (1.0
            + x2 * (-1.0 / 6.0
                + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let c = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0
                + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 + x2 * (-1.0 / 3_628_800.0)))));
    (s, c)
}

/// `(sin 2πu, cos 2πu)` for `u` in `[0, 1]`: reduced exactly to the nearest quarter turn,
/// then [`sin_cos_quarter`].
#[inline]
pub fn sin_cos_turns(u: f32) -> (f32, f32) {
    // Truncation is floor here (the argument is >= 0), without a libm `floorf` call on
    // targets without SSE4.1.
    let qi = (u * 4.0 + 0.5) as i32;
    let q = qi as f32;
    // Exact: u and q/4 are multiples of u's ulp (u <= 1) and |u − q/4| <= 1/8.
    let (s, c) = sin_cos_quarter((u - q * 0.25) * (2.0 * PI));
    match qi & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Cosine-weighted hemisphere around `+z`; pdf = cos θ / π.
#[inline(always)]
pub fn sample_cosine_hemisphere(u: [f32; 2]) -> Vec3 {
    let d = sample_concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Uniform direction on the sphere; pdf = 1 / 4π.
#[inline(always)]
pub fn sample_uniform_sphere(u: [f32; 2]) -> Vec3 {
    let z = 1.0 - 2.0 * u[0];
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (sin_phi, cos_phi) = sin_cos_turns(u[1]);
    Vec3::new(r * cos_phi, r * sin_phi, z)
}

pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// Uniform point in a triangle, as barycentrics `(b1, b2)` (Heitz 2019 low-distortion map).
pub fn sample_uniform_triangle(u: [f32; 2]) -> (f32, f32) {
    let (b0, b1);
    if u[0] < u[1] {
        b0 = u[0] / 2.0;
        b1 = u[1] - b0;
    } else {
        b1 = u[1] / 2.0;
        b0 = u[0] - b1;
    }
    (b1, 1.0 - b0 - b1)
}

/// Veach's power heuristic with β = 2.
#[inline]
pub fn power_heuristic(f: f32, g: f32) -> f32 {
    let (f2, g2) = (f * f, g * g);
    if f2.is_infinite() {
        return 1.0;
    }
    if f2 + g2 == 0.0 {
        return 0.0;
    }
    f2 / (f2 + g2)
}

/// Offsets a ray origin off a surface along the geometric normal, towards `dir`,
/// scaled with the magnitude of the position (avoids self-intersection).
#[inline]
pub fn offset_origin(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    offset_origin_by(p, ng, dir, default_eps(p))
}

/// The finaliser of MurmurHash3: a well-mixed `u32` from any `u32`.
#[inline]
pub fn mix32(mut h: u32) -> u32 {
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    h = h.wrapping_mul(0xc2b2_ae35);
    h ^= h >> 16;
    h
}

/// The top 24 bits of `h` as a number in `[0, 1)`.
#[inline]
pub fn u01(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// The offset [`offset_origin`] uses at `p`.
#[inline]
pub fn default_eps(p: Vec3) -> f32 {
    1e-4 * (1.0 + p.abs().max_element())
}

/// [`offset_origin`] by a given distance `eps` (explicit cloth's texels are far smaller
/// than the default offset).
#[inline]
pub fn offset_origin_by(p: Vec3, ng: Vec3, dir: Vec3, eps: f32) -> Vec3 {
    let n = if ng.dot(dir) < 0.0 { -ng } else { ng };
    p + n * eps
}

/// A xorshift32 stream of numbers in `[0, 1]` from `state` (not zero), for tests that want
/// many deterministic random points and directions.
#[cfg(test)]
pub(crate) fn test_rng(mut state: u32) -> impl FnMut() -> f32 {
    move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
            Vec3::X,
        ] {
            let f = Frame::from_normal(n);
            assert!((f.s.dot(f.t)).abs() < 1e-5 && (f.s.dot(f.n)).abs() < 1e-5);
            assert!((f.s.cross(f.t) - f.n).length() < 1e-5);
            let v = Vec3::new(0.1, 0.2, 0.97);
            assert!((f.to_local(f.to_world(v)) - v).length() < 1e-5);
        }
    }

    #[test]
    fn cosine_sampling_stays_in_hemisphere() {
        for i in 0..64 {
            let u = [(i as f32 + 0.5) / 64.0, ((i * 37 % 64) as f32 + 0.5) / 64.0];
            let d = sample_cosine_hemisphere(u);
            assert!(d.z >= 0.0 && (d.length() - 1.0).abs() < 1e-4);
        }
    }

    #[test]
    fn fast_sin_cos_match_libm() {
        let mut worst = 0.0f32;
        for i in 0..=100_000 {
            let u = i as f32 / 100_000.0;
            let (s, c) = sin_cos_turns(u);
            let (s0, c0) = ((u as f64) * std::f64::consts::TAU).sin_cos();
            worst = worst
                .max((s as f64 - s0).abs() as f32)
                .max((c as f64 - c0).abs() as f32);
            let x = (u - 0.5) * (PI / 2.0);
            let (s, c) = sin_cos_quarter(x);
            let (s0, c0) = (x as f64).sin_cos();
            worst = worst
                .max((s as f64 - s0).abs() as f32)
                .max((c as f64 - c0).abs() as f32);
        }
        assert!(worst < 2.5e-7, "{worst}");
    }

    #[test]
    fn floor_fast_is_floor() {
        for x in [
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999_8,
            -2.999_999_8,
            1e7,
            -1e7,
            8_388_607.5,
            -8_388_607.5,
            3e9,
            -3e9,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            assert_eq!(floor_fast(x), x.floor(), "{x}");
        }
        assert!(floor_fast(f32::NAN).is_nan());
        for i in -5000..5000 {
            let x = i as f32 * 0.013_7;
            assert_eq!(floor_fast(x), x.floor(), "{x}");
        }
    }

    #[test]
    fn power_heuristic_limits() {
        assert_eq!(power_heuristic(1.0, 0.0), 1.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
        assert!((power_heuristic(1.0, 1.0) - 0.5).abs() < 1e-6);
    }
}
