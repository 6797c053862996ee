//! `exp` and `expm1` for f32, about three times faster than the platform's `expm1f`, and
//! accurate to a few ulp (tested against f64). The lobes call them on every evaluation.

const LOG2E: f32 = std::f32::consts::LOG2_E;
// ln 2 split so that n * LN2_HI is exact for |n| < 2^10 (Cody–Waite).
const LN2_HI: f32 = 0.693_145_75;
const LN2_LO: f32 = 1.428_606_8e-6;
/// 1.5 · 2²³: adding it rounds to an integer (ties to even) in the low mantissa bits.
const ROUNDER: f32 = 12_582_912.0;

/// `e^x`. Outside `[-87, 88]` (results that are subnormal, or near overflow) it defers
/// to the platform.
#[inline]
pub fn exp(x: f32) -> f32 {
    if !(-87.0..=88.0).contains(&x) {
        return x.exp();
    }
    let t = x * LOG2E + ROUNDER;
    let n = t - ROUNDER;
    let ni = (t.to_bits() as i32) - (ROUNDER.to_bits() as i32);
    let r = (x - n * LN2_HI) - n * LN2_LO; // |r| <= ln2/2
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    p * f32::from_bits(((ni + 127) as u32) << 23)
}

/// `e^x − 1`, accurate for tiny `|x|` (no cancellation).
#[inline]
pub fn exp_m1(x: f32) -> f32 {
    if x.abs() < 0.3 {
        // Taylor to x⁹: relative truncation error < 2e-10 on |x| < 0.3.
        x * (1.0
            + x * (0.5
                + x * (1.0 / 6.0
                    + x * (1.0 / 24.0
                        + x * (1.0 / 120.0
                            + x * (1.0 / 720.0
                                + x * (1.0 / 5040.0
                                    + x * (1.0 / 40320.0 + x * (1.0 / 362_880.0)))))))))
    } else {
        exp(x) - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f32, b: f64) -> f64 {
        let b32 = b as f32;
        let ulp = (f32::from_bits(b32.abs().to_bits() + 1) - b32.abs()) as f64;
        (a as f64 - b).abs() / ulp.max(f64::MIN_POSITIVE)
    }

    #[test]
    fn exp_and_expm1_within_a_few_ulp() {
        let mut x = -100.0f32;
        let mut worst = (0.0f64, 0.0f64);
        while x < 88.5 {
            let e = ulps(exp(x), (x as f64).exp());
            let m = ulps(exp_m1(x), (x as f64).exp_m1());
            worst = (worst.0.max(e), worst.1.max(m));
            x += 0.000_97;
        }
        assert!(
            worst.0 <= 2.0 && worst.1 <= 4.0,
            "worst ulps exp {} expm1 {}",
            worst.0,
            worst.1
        );
        for &x in &[
            0.0f32, -0.0, 1e-30, -1e-30, 1e-8, -1e-8, 0.299_999, -0.3, 0.3,
        ] {
            assert!(ulps(exp_m1(x), (x as f64).exp_m1()) <= 4.0, "{x}");
        }
        assert_eq!(exp(-1e6), 0.0);
        assert_eq!(exp_m1(-1e6), -1.0);
        assert!(exp(f32::NAN).is_nan());
    }
}
