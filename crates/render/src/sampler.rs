//! Deterministic sampler: every sample is a pure function of
//! `(pixel, sample index, dimension, seed)`.
//!
//! Dimensions are consumed in pairs. The first [`SOBOL_PAIRS`] pairs (pixel
//! jitter, lens, and the first bounce's light and BSDF samples: where
//! stratification pays) are each a 2D Sobol (0,2)-sequence (van der Corput ×
//! second Sobol dimension), Owen-scrambled with a hashed nested-uniform
//! scramble and index-shuffled per pair (Burley 2020, "Practical Hash-based
//! Owen Scrambling"), so pairs are decorrelated from each other and from
//! neighbouring pixels. Later pairs are plain hashes of
//! `(pixel, index, pair, seed)`: about five times cheaper, and deep bounces
//! gain little from stratification. Nothing depends on thread scheduling or on
//! the order in which pixels are rendered: the same scene and seed give the same
//! image bytes on any number of threads.

/// A cheap, well-mixing 32-bit hash (lowbias32 by Chris Wellons).
#[inline]
pub fn hash_u32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// Hashes several words into one.
#[inline]
pub fn hash_combine(seed: u32, v: u32) -> u32 {
    hash_u32(
        seed ^ v
            .wrapping_add(0x9e37_79b9)
            .wrapping_add(seed << 6)
            .wrapping_add(seed >> 2),
    )
}

#[inline]
fn laine_karras_permutation(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Nested uniform (Owen) scramble of a 32-bit fixed-point value.
#[inline]
fn nested_uniform_scramble(x: u32, seed: u32) -> u32 {
    laine_karras_permutation(x.reverse_bits(), seed).reverse_bits()
}

/// Direction numbers of the second Sobol dimension: `v_0 = 2^31`, `v_{k+1} = v_k ^ (v_k >> 1)`.
const fn sobol_dim1_matrix() -> [u32; 32] {
    let mut m = [0u32; 32];
    let mut v: u32 = 1 << 31;
    let mut k = 0;
    while k < 32 {
        m[k] = v;
        v ^= v >> 1;
        k += 1;
    }
    m
}

/// The matrix applied a byte at a time: `TABLE[b][x]` is the XOR of the direction
/// numbers selected by the bits of byte `x` in position `b`.
const fn sobol_dim1_tables() -> [[u32; 256]; 4] {
    let m = sobol_dim1_matrix();
    let mut t = [[0u32; 256]; 4];
    let mut b = 0;
    while b < 4 {
        let mut x = 0;
        while x < 256 {
            let mut r = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if x & (1 << bit) != 0 {
                    r ^= m[b * 8 + bit];
                }
                bit += 1;
            }
            t[b][x] = r;
            x += 1;
        }
        b += 1;
    }
    t
}

const fn reversed(mut t: [[u32; 256]; 4]) -> [[u32; 256]; 4] {
    let mut b = 0;
    while b < 4 {
        let mut x = 0;
        while x < 256 {
            t[b][x] = t[b][x].reverse_bits();
            x += 1;
        }
        b += 1;
    }
    t
}

/// `reverse_bits(sobol_dim1(i))`, a byte of `i` at a time.
static SOBOL_DIM1_REV: [[u32; 256]; 4] = reversed(sobol_dim1_tables());

#[inline]
fn sobol_dim1_reversed(i: u32) -> u32 {
    let t = &SOBOL_DIM1_REV;
    t[0][(i & 0xff) as usize]
        ^ t[1][((i >> 8) & 0xff) as usize]
        ^ t[2][((i >> 16) & 0xff) as usize]
        ^ t[3][(i >> 24) as usize]
}

#[inline]
fn to_unit(x: u32) -> f32 {
    // 24 high bits → [0, 1) exactly representable, never 1.0.
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// How many leading dimension pairs are Owen-scrambled Sobol; the rest are hashed.
pub const SOBOL_PAIRS: u32 = 6;

/// The sample stream of one pixel sample. Cheap to create; `Copy`.
#[derive(Clone, Copy, Debug)]
pub struct Sampler {
    pixel_seed: u32,
    index: u32,
    dim: u32,
}

impl Sampler {
    /// Starts the stream for sample `index` of pixel `(px, py)` under `seed`.
    pub fn new(px: u32, py: u32, index: u32, seed: u32) -> Self {
        let pixel_seed = hash_combine(hash_combine(hash_u32(seed ^ 0x5bd1_e995), px), py);
        Sampler {
            pixel_seed,
            index,
            dim: 0,
        }
    }

    /// The pair of values at dimension pair `pair` (a pure function).
    #[inline]
    pub fn pair_at(&self, pair: u32) -> [f32; 2] {
        let s = hash_combine(self.pixel_seed, pair);
        if pair >= SOBOL_PAIRS {
            let a = hash_u32(s ^ self.index.wrapping_mul(0x9e37_79b9));
            return [to_unit(a), to_unit(hash_u32(a ^ 0x68e3_1da4))];
        }
        let i = nested_uniform_scramble(self.index, s);
        // Owen scrambling works on bit-reversed values; van der Corput is the reversed
        // index and the Sobol table is stored reversed, so each dimension needs one
        // reversal instead of three (same bits as scrambling the plain values).
        let x = laine_karras_permutation(i, hash_combine(s, 0xa511_e9b3)).reverse_bits();
        let y = laine_karras_permutation(sobol_dim1_reversed(i), hash_combine(s, 0x63d8_3595))
            .reverse_bits();
        [to_unit(x), to_unit(y)]
    }

    /// Next 2D sample.
    #[inline]
    pub fn next_2d(&mut self) -> [f32; 2] {
        let p = self.pair_at(self.dim);
        self.dim += 1;
        p
    }

    /// Next 1D sample (uses a whole pair; dimension bookkeeping stays simple).
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        self.next_2d()[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sobol_table_matches_bit_loop() {
        let slow = |mut i: u32| {
            let (mut v, mut r) = (1u32 << 31, 0u32);
            while i != 0 {
                if i & 1 != 0 {
                    r ^= v;
                }
                i >>= 1;
                v ^= v >> 1;
            }
            r
        };
        for i in (0..5000u32).chain([u32::MAX, 0x8000_0001, 0x1234_5678]) {
            assert_eq!(sobol_dim1_reversed(i), slow(i).reverse_bits());
        }
    }

    #[test]
    fn pure_function_of_inputs() {
        let mut a = Sampler::new(3, 7, 11, 42);
        let mut b = Sampler::new(3, 7, 11, 42);
        for _ in 0..20 {
            assert_eq!(a.next_2d(), b.next_2d());
        }
        let mut c = Sampler::new(3, 7, 11, 43);
        assert_ne!(Sampler::new(3, 7, 11, 42).next_2d(), c.next_2d());
    }

    #[test]
    fn values_in_unit_interval_and_stratified() {
        // 256 samples of one pair: each of the 16x16 strata gets exactly one ((0,2)-net).
        let n = 256;
        let mut cells = vec![0u32; n];
        for i in 0..n as u32 {
            let [x, y] = Sampler::new(1, 2, i, 9).pair_at(3);
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            cells[(x * 16.0) as usize * 16 + (y * 16.0) as usize] += 1;
        }
        assert!(cells.iter().all(|&c| c == 1), "{cells:?}");
    }

    #[test]
    fn hashed_pairs_are_uniform_and_independent() {
        let n = 1 << 16;
        let (mut m, mut c) = (0.0f64, 0.0f64);
        let mut hist = [0u32; 16];
        for i in 0..n {
            let [x, y] = Sampler::new(4, 9, i, 2).pair_at(SOBOL_PAIRS + 3);
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            m += x as f64;
            c += (x as f64 - 0.5) * (y as f64 - 0.5);
            hist[(x * 4.0) as usize * 4 + (y * 4.0) as usize] += 1;
        }
        assert!((m / n as f64 - 0.5).abs() < 0.005);
        assert!((c / n as f64).abs() < 0.002);
        for h in hist {
            assert!((h as f64 / n as f64 - 1.0 / 16.0).abs() < 0.004, "{hist:?}");
        }
    }

    #[test]
    fn mean_is_unbiased() {
        let mut s = 0.0f64;
        let n = 4096;
        for i in 0..n {
            let mut smp = Sampler::new(5, 5, i, 1);
            smp.next_2d();
            s += smp.next_1d() as f64;
        }
        assert!((s / n as f64 - 0.5).abs() < 0.01);
    }
}
