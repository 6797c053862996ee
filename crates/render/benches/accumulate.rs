//! What exact pixel sums cost (issue 20): the renderer's path — `f64` sums over a block of 8
//! samples, then one exact 192-bit add of the block's sums and squares
//! (`clothc_render::exact`) — against the plain `f64` running sums it replaced, and one exact
//! add per sample, on radiance values spread over eight decades.
//!
//! ```text
//! cargo bench -p clothc-render --bench accumulate
//! ```

use clothc_render::exact::BLOCK;
use clothc_render::film::{BlockAcc, PixelAcc};
use clothc_render::math::Rgb;

fn main() {
    divan::main();
}

fn samples() -> Vec<Rgb> {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    (0..4096)
        .map(|i| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let u = (s >> 40) as f32 / (1u64 << 24) as f32;
            let k = 10f32.powi(i % 8 - 5);
            Rgb::new(u * k, u * 0.5 * k, u * 0.25 * k)
        })
        .collect()
}

/// The sums before: `f64` running sums of the samples and their squares.
#[derive(Default)]
struct F64Acc {
    sum: [f64; 3],
    sum_sq: [f64; 3],
    n: u32,
}

impl F64Acc {
    #[inline]
    fn add(&mut self, c: Rgb) {
        for (i, v) in c.to_array().into_iter().enumerate() {
            let v = v as f64;
            self.sum[i] += v;
            self.sum_sq[i] += v * v;
        }
        self.n += 1;
    }
}

#[divan::bench(name = "blocks of 8, then exact (now), 4096 samples")]
fn blocks(b: divan::Bencher) {
    let xs = samples();
    b.bench(|| {
        let mut a = PixelAcc::default();
        let mut blk = BlockAcc::default();
        for (i, &c) in divan::black_box(&xs).iter().enumerate() {
            blk.add(c);
            if (i as u32 + 1).is_multiple_of(BLOCK) {
                a.add_block(&blk);
                blk = BlockAcc::default();
            }
        }
        a.add_block(&blk);
        divan::black_box(a)
    });
}

#[divan::bench(name = "exact every sample, 4096 samples")]
fn exact(b: divan::Bencher) {
    let xs = samples();
    b.bench(|| {
        let mut a = PixelAcc::default();
        for &c in divan::black_box(&xs) {
            a.add(c);
        }
        divan::black_box(a)
    });
}

#[divan::bench(name = "f64 (before), 4096 samples")]
fn plain(b: divan::Bencher) {
    let xs = samples();
    b.bench(|| {
        let mut a = F64Acc::default();
        for &c in divan::black_box(&xs) {
            a.add(c);
        }
        divan::black_box((a.sum, a.sum_sq, a.n))
    });
}
