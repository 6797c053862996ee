//! Deterministic sampler: every sample is a pure function of
//! `(pixel, sample index, dimension, seed)`.
//!
//! Dimensions are consumed in pairs. The first [`SOBOL_PAIRS`] pairs (pixel
//! jitter, lens, the first bounce's light and BSDF samples and the second's light
//! sample: where stratification pays) are each a 2D Sobol (0,2)-sequence (van der Corput ×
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

/// Nested uniform (Owen) scramble of a 32-bit fixed-point value ([`Sampler::pair_at`]
/// writes it out, sharing the reversals; the tests check it against this).
#[cfg(test)]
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

/// The second value of a pair from [`Sampler::next_2d_deferred`], not yet computed.
#[derive(Clone, Copy, Debug)]
pub enum Deferred {
    Sobol { i: u32, seed: u32 },
    Hashed(u32),
}

impl Deferred {
    /// The value (`Sampler::next_2d()[1]` of the same pair).
    #[inline]
    pub fn get(self) -> f32 {
        match self {
            Deferred::Sobol { i, seed } => {
                to_unit(laine_karras_permutation(sobol_dim1_reversed(i), seed).reverse_bits())
            }
            Deferred::Hashed(a) => to_unit(hash_u32(a ^ 0x68e3_1da4)),
        }
    }
}

/// Pairs whose per-pixel seeds [`Sampler::new`] computes up front (the rest hash theirs
/// on use); most paths use fewer.
const CACHED_PAIRS: usize = 10;

/// The sample stream of one pixel sample; `Copy`.
///
/// The seeds that depend only on the pixel (one per dimension pair, and the two Owen
/// scrambling seeds of each Sobol pair) are computed once by [`Sampler::new`]; a renderer
/// that takes several samples of a pixel builds one `Sampler` per pixel and derives each
/// sample's stream with [`Sampler::with_index`], which costs nothing.
#[derive(Clone, Copy, Debug)]
pub struct Sampler {
    pixel_seed: u32,
    index: u32,
    /// `index.reverse_bits()`, for the index scramble.
    index_rev: u32,
    dim: u32,
    /// `hash_combine(pixel_seed, pair)` for the first [`CACHED_PAIRS`] pairs.
    pair_seed: [u32; CACHED_PAIRS],
    /// The x and y scrambling seeds of each Sobol pair.
    sobol_seed: [[u32; 2]; SOBOL_PAIRS as usize],
}

impl Sampler {
    /// Starts the stream for sample `index` of pixel `(px, py)` under `seed`.
    #[inline(always)]
    pub fn new(px: u32, py: u32, index: u32, seed: u32) -> Self {
        let pixel_seed = hash_combine(hash_combine(hash_u32(seed ^ 0x5bd1_e995), px), py);
        let pair_seed: [u32; CACHED_PAIRS] =
            std::array::from_fn(|p| hash_combine(pixel_seed, p as u32));
        let sobol_seed = std::array::from_fn(|p| {
            let s = pair_seed[p];
            [hash_combine(s, 0xa511_e9b3), hash_combine(s, 0x63d8_3595)]
        });
        Sampler {
            pixel_seed,
            index,
            index_rev: index.reverse_bits(),
            dim: 0,
            pair_seed,
            sobol_seed,
        }
    }

    /// The stream of sample `index` of the same pixel, from its first dimension: the same
    /// values as `Sampler::new(px, py, index, seed)`.
    #[inline]
    pub fn with_index(&self, index: u32) -> Self {
        Sampler {
            index,
            index_rev: index.reverse_bits(),
            dim: 0,
            ..*self
        }
    }

    /// The pair of values at dimension pair `pair` (a pure function).
    #[inline(always)]
    pub fn pair_at(&self, pair: u32) -> [f32; 2] {
        if pair >= SOBOL_PAIRS {
            let a = self.hashed_first(pair);
            return [to_unit(a), to_unit(hash_u32(a ^ 0x68e3_1da4))];
        }
        let s = self.pair_seed[pair as usize];
        let [sx, sy] = self.sobol_seed[pair as usize];
        // nested_uniform_scramble(index, s), with the index's reversal done once per sample.
        let i = laine_karras_permutation(self.index_rev, s).reverse_bits();
        // Owen scrambling works on bit-reversed values; van der Corput is the reversed
        // index and the Sobol table is stored reversed, so each dimension needs one
        // reversal instead of three (same bits as scrambling the plain values).
        let x = laine_karras_permutation(i, sx).reverse_bits();
        let y = laine_karras_permutation(sobol_dim1_reversed(i), sy).reverse_bits();
        [to_unit(x), to_unit(y)]
    }

    /// Next 2D sample.
    #[inline]
    pub fn next_2d(&mut self) -> [f32; 2] {
        let p = self.pair_at(self.dim);
        self.dim += 1;
        p
    }

    /// Next 1D sample (uses a whole pair; dimension bookkeeping stays simple): the first
    /// value of [`Sampler::next_2d`], without computing the second.
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        let x = self.first_at(self.dim);
        self.dim += 1;
        x
    }

    /// Next 2D sample, with the second value computed only if it is asked for
    /// ([`Deferred::get`]): the same two values as [`Sampler::next_2d`].
    #[inline]
    pub fn next_2d_deferred(&mut self) -> (f32, Deferred) {
        let pair = self.dim;
        self.dim += 1;
        if pair >= SOBOL_PAIRS {
            let a = self.hashed_first(pair);
            return (to_unit(a), Deferred::Hashed(a));
        }
        let [sx, sy] = self.sobol_seed[pair as usize];
        let i =
            laine_karras_permutation(self.index_rev, self.pair_seed[pair as usize]).reverse_bits();
        (
            to_unit(laine_karras_permutation(i, sx).reverse_bits()),
            Deferred::Sobol { i, seed: sy },
        )
    }

    /// Skips a pair (the same stream afterwards as drawing it).
    #[inline]
    pub fn skip_2d(&mut self) {
        self.dim += 1;
    }

    /// `pair_at(pair)[0]`.
    #[inline]
    fn first_at(&self, pair: u32) -> f32 {
        if pair >= SOBOL_PAIRS {
            return to_unit(self.hashed_first(pair));
        }
        let [sx, _] = self.sobol_seed[pair as usize];
        let i =
            laine_karras_permutation(self.index_rev, self.pair_seed[pair as usize]).reverse_bits();
        to_unit(laine_karras_permutation(i, sx).reverse_bits())
    }

    /// The first hash of a hashed pair.
    #[inline]
    fn hashed_first(&self, pair: u32) -> u32 {
        let s = match self.pair_seed.get(pair as usize) {
            Some(&s) => s,
            None => hash_combine(self.pixel_seed, pair),
        };
        hash_u32(s ^ self.index.wrapping_mul(0x9e37_79b9))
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

    /// The cached seeds give the same values as hashing them on use.
    #[test]
    fn cached_seeds_match_the_definition() {
        let reference = |px: u32, py: u32, index: u32, seed: u32, pair: u32| {
            let pixel_seed = hash_combine(hash_combine(hash_u32(seed ^ 0x5bd1_e995), px), py);
            let s = hash_combine(pixel_seed, pair);
            if pair >= SOBOL_PAIRS {
                let a = hash_u32(s ^ index.wrapping_mul(0x9e37_79b9));
                return [to_unit(a), to_unit(hash_u32(a ^ 0x68e3_1da4))];
            }
            let i = nested_uniform_scramble(index, s);
            let x = nested_uniform_scramble(i.reverse_bits(), hash_combine(s, 0xa511_e9b3));
            let y = nested_uniform_scramble(
                sobol_dim1_reversed(i).reverse_bits(),
                hash_combine(s, 0x63d8_3595),
            );
            [to_unit(x), to_unit(y)]
        };
        let base = Sampler::new(17, 4, 0, 3);
        for index in [0u32, 1, 5, 63, 1000, u32::MAX] {
            let mut a = Sampler::new(17, 4, index, 3);
            let mut b = base.with_index(index);
            let mut c = b;
            for pair in 0..(CACHED_PAIRS as u32 + 4) {
                let want = reference(17, 4, index, 3, pair);
                assert_eq!(a.next_2d(), want, "pair {pair} index {index}");
                assert_eq!(b.next_2d(), want, "pair {pair} index {index}");
                match pair % 4 {
                    0 => assert_eq!(c.next_1d(), want[0], "pair {pair} index {index}"),
                    1 => c.skip_2d(),
                    2 => {
                        let (x, y) = c.next_2d_deferred();
                        assert_eq!([x, y.get()], want, "pair {pair} index {index}");
                    }
                    _ => assert_eq!(c.next_2d(), want),
                }
            }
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
