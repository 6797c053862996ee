//! Exact, order-independent sums of samples, so that a render split into pieces (by sample
//! range or by image window, on any number of machines) merges into the very bytes one process
//! writes (`clothc merge`, docs/farm.md).
//!
//! A floating-point sum depends on the order of its terms; an integer sum does not. Each sample
//! (an `f32`, or its square, exact in `f64`) is turned into a 192-bit two's-complement fixed-point
//! number with 64 fraction bits, truncating toward zero below `2^-64` (5.4e-20), and the sums add
//! those integers with wrapping arithmetic, which is associative and commutative. Whatever the
//! split and the order, a pixel's sum is the same integer, and its mean the same `f32`.
//!
//! A pixel's samples are summed in `f64` over fixed blocks of [`BLOCK`] consecutive sample
//! indices (`0..8`, `8..16`, …, each from zero, in index order), and each block's sums are then
//! added exactly: the rounding inside a block is the same in every split whose pieces start and
//! end on block boundaries, and the exact additions cost an eighth of one per sample.
//!
//! Range: samples are clamped to `±SAMPLE_MAX` (2^40 ≈ 1.1e12, far above any radiance a scene
//! of ours makes; a sample beyond it is a firefly that would dominate the pixel anyway), so a
//! square is below 2^80 and the fixed-point value below 2^144; with `MAX_SPP` samples the sums
//! stay below 2^166, inside the 191 bits of magnitude.

/// Fraction bits of the fixed point.
pub const FRACTION_BITS: i32 = 64;
/// The largest sample magnitude a sum takes (larger ones are clamped to it).
pub const SAMPLE_MAX: f32 = (1u64 << 40) as f32;
/// The most samples per pixel the sums hold without overflow (2^22 ≈ 4.2 M).
pub const MAX_SPP: u32 = 1 << 22;
/// Sample indices per block of `f64` sums (module docs): pieces of a render split by sample
/// range start and end on multiples of it (or at the end, `spp`).
pub const BLOCK: u32 = 8;

/// A 192-bit two's-complement fixed-point number (64 fraction bits), little-endian words.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Exact(pub [u64; 3]);

impl Exact {
    /// `x` in fixed point, truncated toward zero; `x` must be finite with `|x| < 2^126` (a
    /// larger magnitude is clamped there, a NaN gives 0).
    #[inline]
    pub fn from_f64(x: f64) -> Exact {
        // Integer work only: x = m·2^(e−1075) with m < 2^53, so x·2^64 = m << (e − 1011).
        const MAX_BITS: u64 = (1023 + 126) << 52; // 2^126
        let bits = x.to_bits();
        let mut mag_bits = bits & !(1u64 << 63);
        if mag_bits > 0x7ff0_0000_0000_0000 {
            return Exact::default(); // NaN
        }
        mag_bits = mag_bits.min(MAX_BITS);
        let exp = (mag_bits >> 52) as i32;
        let frac = mag_bits & ((1u64 << 52) - 1);
        let (m, e) = if exp == 0 {
            (frac, 1)
        } else {
            (frac | (1u64 << 52), exp)
        };
        let shift = e - 1011;
        let mag = if shift < 0 {
            if shift <= -64 {
                Exact::default()
            } else {
                Exact([m >> (-shift), 0, 0])
            }
        } else if shift < 75 {
            let v = (m as u128) << shift;
            Exact([v as u64, (v >> 64) as u64, 0])
        } else {
            let v = (m as u128) << (shift - 64);
            Exact([0, v as u64, (v >> 64) as u64])
        };
        if bits >> 63 != 0 {
            mag.negated()
        } else {
            mag
        }
    }

    /// Two's-complement negation.
    pub fn negated(self) -> Exact {
        let mut r = Exact([!self.0[0], !self.0[1], !self.0[2]]);
        r.add(Exact([1, 0, 0]));
        r
    }

    /// `self += o`, wrapping modulo 2^192.
    #[inline]
    pub fn add(&mut self, o: Exact) {
        let (a, c0) = self.0[0].overflowing_add(o.0[0]);
        let (b, c1) = self.0[1].overflowing_add(o.0[1]);
        let (b, c2) = b.overflowing_add(c0 as u64);
        let c = self.0[2]
            .wrapping_add(o.0[2])
            .wrapping_add((c1 | c2) as u64);
        self.0 = [a, b, c];
    }

    pub fn is_negative(self) -> bool {
        (self.0[2] as i64) < 0
    }

    /// The value as `f64` (a pure function of the integer, so equal sums give equal values).
    pub fn to_f64(self) -> f64 {
        let (neg, m) = if self.is_negative() {
            (true, self.negated())
        } else {
            (false, self)
        };
        // Integer part first (words 1 and 2), then the fraction (word 0).
        let v =
            (m.0[2] as f64) * 2f64.powi(64) + (m.0[1] as f64) + (m.0[0] as f64) * 2f64.powi(-64);
        if neg {
            -v
        } else {
            v
        }
    }

    /// The six 32-bit words, least significant first (the piece files' channels).
    pub fn words(self) -> [u32; 6] {
        let w = self.0;
        [
            w[0] as u32,
            (w[0] >> 32) as u32,
            w[1] as u32,
            (w[1] >> 32) as u32,
            w[2] as u32,
            (w[2] >> 32) as u32,
        ]
    }

    pub fn from_words(w: [u32; 6]) -> Exact {
        let j = |lo: u32, hi: u32| lo as u64 | (hi as u64) << 32;
        Exact([j(w[0], w[1]), j(w[2], w[3]), j(w[4], w[5])])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(s: &mut u64) -> u64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *s >> 11
    }

    #[test]
    fn round_trips_values_that_fit_the_grid() {
        for x in [
            0.0,
            1.0,
            -1.0,
            0.5,
            3.25,
            -1234.5678,
            2f64.powi(-64),
            2f64.powi(80),
            -(2f64.powi(100)),
            SAMPLE_MAX as f64,
        ] {
            assert_eq!(Exact::from_f64(x).to_f64(), x, "{x}");
        }
        // Bits below the grid are cut (toward zero).
        let t = Exact::from_f64(1e-10).to_f64();
        assert!(t <= 1e-10 && 1e-10 - t < 2f64.powi(-64), "{t}");
        let t = Exact::from_f64(-1e-10).to_f64();
        assert!(t >= -1e-10 && t + 1e-10 < 2f64.powi(-64), "{t}");
        // Below the grid: toward zero.
        assert_eq!(Exact::from_f64(2f64.powi(-65)), Exact::default());
        assert_eq!(Exact::from_f64(-(2f64.powi(-70))), Exact::default());
        assert_eq!(Exact::from_f64(f64::MIN_POSITIVE), Exact::default());
        assert_eq!(Exact::from_f64(f64::NAN), Exact::default());
        assert_eq!(Exact::from_f64(f64::INFINITY).to_f64(), 2f64.powi(126));
        assert_eq!(
            Exact::from_f64(f64::NEG_INFINITY).to_f64(),
            -(2f64.powi(126))
        );
        // A value with bits below the grid keeps those above it.
        let x = 1.0 + 2f64.powi(-52);
        assert_eq!(Exact::from_f64(x).to_f64(), x);
        assert_eq!(
            Exact::from_f64(3.0 * 2f64.powi(-66) + 2f64.powi(-63)).to_f64(),
            2f64.powi(-63)
        );
    }

    #[test]
    fn sums_do_not_depend_on_order_or_grouping() {
        let mut s = 7;
        let xs: Vec<f64> = (0..2000)
            .map(|i| {
                let v = (lcg(&mut s) as f64 / 2f64.powi(53)) * 10f64.powi(i % 13 - 6);
                let v = v as f32 as f64;
                if i % 7 == 0 {
                    -v
                } else {
                    v
                }
            })
            .collect();
        let sum = |v: &[f64]| {
            let mut a = Exact::default();
            for &x in v {
                a.add(Exact::from_f64(x));
            }
            a
        };
        let forward = sum(&xs);
        let mut rev = xs.clone();
        rev.reverse();
        assert_eq!(sum(&rev), forward);
        // Split into pieces, summed on their own, then added in another order.
        let mut parts: Vec<Exact> = xs.chunks(137).map(sum).collect();
        parts.reverse();
        let mut merged = Exact::default();
        for p in parts {
            merged.add(p);
        }
        assert_eq!(merged, forward);
        // And the value is the sum to f64 precision (the grid is far below these values).
        let f: f64 = xs.iter().sum();
        assert!((forward.to_f64() - f).abs() <= 1e-12 * xs.iter().map(|x| x.abs()).sum::<f64>());
    }

    #[test]
    fn wraps_through_overflow_and_back_exactly() {
        let big = Exact::from_f64(2f64.powi(125));
        let mut a = Exact::default();
        for _ in 0..8 {
            a.add(big); // passes 2^127 and wraps
        }
        for _ in 0..8 {
            a.add(big.negated());
        }
        assert_eq!(a, Exact::default());
        // The largest sums the film makes fit: MAX_SPP squares of SAMPLE_MAX.
        let sq = Exact::from_f64((SAMPLE_MAX as f64).powi(2));
        let mut a = Exact::default();
        for _ in 0..1024 {
            a.add(sq);
        }
        let mut total = Exact::default();
        for _ in 0..(MAX_SPP / 1024) {
            total.add(a);
        }
        assert!(!total.is_negative());
        assert_eq!(total.to_f64(), (SAMPLE_MAX as f64).powi(2) * MAX_SPP as f64);
    }

    #[test]
    fn words_round_trip() {
        let mut s = 3;
        for _ in 0..100 {
            let e = Exact([lcg(&mut s) << 11, lcg(&mut s) << 3, lcg(&mut s)]);
            assert_eq!(Exact::from_words(e.words()), e);
        }
    }
}
