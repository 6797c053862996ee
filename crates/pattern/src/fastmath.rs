//! Bit-exact replacements for the libm calls of the rasteriser's inner loop (`fmod`, `round`
//! and `trunc` are function calls on baseline x86-64, which has no rounding instruction), and a
//! fast `acos`. The exact ones give the same bits as the standard functions on every input
//! their callers pass; the tests check them against the standard library.

use std::f64::consts::PI;

/// `a % b` for a whole number `1 ≤ b ≤ 64` (a ply count), bit for bit, without libm's slow
/// `fmod`; `inv_b` is `1 / b`. Below 4·10¹⁵ the quotient's integer part `q = ⌊a · inv_b⌋` is
/// exact or off by one (the product's relative error is below 2⁻⁵²), `q·b` is an exact integer,
/// `a − q·b` is exactly representable (a multiple of `a`'s ulp, no larger than `a`, or exact by
/// Sterbenz's lemma), and one step of `b` fixes an off-by-one, again exactly.
pub(crate) fn fmod(a: f64, b: f64, inv_b: f64) -> f64 {
    if (0.0..b).contains(&a) {
        return a;
    }
    // (NaN fails the range test and takes the standard path.)
    if !(0.0..4e15).contains(&a.abs()) || !(1.0..=64.0).contains(&b) || b.fract() != 0.0 {
        return a % b;
    }
    // The cast truncates toward zero (`trunc` is a libm call on x86-64).
    let mut r = a - ((a * inv_b) as i64) as f64 * b;
    if a >= 0.0 {
        if r < 0.0 {
            r += b;
        } else if r >= b {
            r -= b;
        }
    } else if r > 0.0 {
        r -= b;
    } else if r <= -b {
        r += b;
    }
    // The remainder has the sign of `a`, a zero included.
    r.copysign(a)
}

/// `x.round()` (half away from zero), bit for bit, without the libm call it is on x86-64:
/// below 2⁵² the truncation `r` is exact and so is `x − r`.
pub(crate) fn round(x: f64) -> f64 {
    if !(0.0..4e15).contains(&x.abs()) {
        return x.round();
    }
    let r = (x as i64) as f64;
    let r = if (x - r).abs() >= 0.5 {
        r + x.signum()
    } else {
        r
    };
    // A zero keeps the sign of `x`, as `round` gives it.
    r.copysign(x)
}

/// `a.rem_euclid(b)` for `b > 0`, with [`fmod`].
pub(crate) fn rem_euclid(a: f64, b: f64, inv_b: f64) -> f64 {
    let r = fmod(a, b, inv_b);
    if r < 0.0 {
        r + b
    } else {
        r
    }
}

/// `acos` on [-1, 1] to about 2e-8 radians (Abramowitz & Stegun 4.4.46), several times faster
/// than libm's.
pub(crate) fn acos(x: f64) -> f64 {
    let ax = x.abs().min(1.0);
    let p = ((((((-0.001_262_491_1 * ax + 0.006_670_090_1) * ax - 0.017_088_125_6) * ax
        + 0.030_891_881_0)
        * ax
        - 0.050_174_304_6)
        * ax
        + 0.088_978_987_4)
        * ax
        - 0.214_598_801_6)
        * ax
        + 1.570_796_305_0;
    let r = (1.0 - ax).sqrt() * p;
    if x >= 0.0 {
        r
    } else {
        PI - r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values near the cases where a quotient or a truncation could go wrong: multiples of
    /// the divisor and halves, their neighbours one ulp away, zeros of both signs, tiny and
    /// huge magnitudes, and a spread of random ones.
    fn cases() -> Vec<f64> {
        let mut v = vec![
            0.0, -0.0, 1e-300, -1e-300, 0.5, -0.5, 1.5, -2.5, 4e15, -4e15, 1e17,
        ];
        for k in -70..70 {
            for base in [k as f64, k as f64 + 0.5, k as f64 * 3.0, k as f64 * 7.0] {
                for x in [base, base.next_up(), base.next_down()] {
                    v.push(x);
                }
            }
        }
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let mantissa = (state >> 11) as f64 / (1u64 << 53) as f64;
            let exponent = ((state & 63) as i32) - 20;
            let sign = if state & 64 == 0 { 1.0 } else { -1.0 };
            v.push(sign * mantissa * 2f64.powi(exponent));
        }
        v
    }

    #[test]
    fn fmod_and_rem_euclid_match_the_standard_library_bit_for_bit() {
        for b in [1.0, 2.0, 3.0, 5.0, 7.0, 8.0, 64.0] {
            let inv = 1.0 / b;
            for a in cases() {
                assert_eq!(fmod(a, b, inv).to_bits(), (a % b).to_bits(), "{a} % {b}");
                assert_eq!(
                    rem_euclid(a, b, inv).to_bits(),
                    a.rem_euclid(b).to_bits(),
                    "{a}.rem_euclid({b})"
                );
            }
        }
    }

    #[test]
    fn round_matches_the_standard_library_bit_for_bit() {
        for x in cases() {
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "round({x})");
        }
    }

    #[test]
    fn acos_is_within_its_stated_error() {
        for k in 0..=20_000 {
            let x = -1.0 + k as f64 / 10_000.0;
            assert!((acos(x) - x.acos()).abs() < 3e-8, "acos({x})");
        }
    }
}
