//! Single-threaded f32 cost of the micro BSDF: `eval` (all lobes, the side of `wi`),
//! `eval_pdf`, `eval_lobes` (the CLI's per-lobe view) and `sample`.
//! Run: `cargo bench -p clothc-bsdf --bench bsdf`. Targets: eval ≤ 60 ns, sample ≤ 120 ns.

use clothc_bsdf::{ClothBsdf, ClothParams};
use divan::Bencher;
use glam::{Vec2, Vec3};

fn main() {
    divan::main();
}

struct Rng(u64);

impl Rng {
    fn f32(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 * (1.0 / 16_777_216.0)
    }
    fn dir(&mut self) -> Vec3 {
        let z = 1.0 - 2.0 * self.f32();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let p = std::f32::consts::TAU * self.f32();
        Vec3::new(r * p.cos(), r * p.sin(), z)
    }
}

fn bsdf() -> ClothBsdf {
    ClothBsdf::new(&ClothParams {
        tangent: Vec3::new(0.8, 0.3, 0.52),
        normal: Vec3::new(0.3, -0.1, 0.95),
        sigma: 0.1,
        thickness: 1.5,
        w: 0.6,
        k_rs: Vec3::new(0.8, 0.7, 0.6),
        k_rd: Vec3::splat(0.5),
        k_ts: Vec3::splat(0.6),
        k_td: Vec3::new(0.3, 0.2, 0.1),
        coverage: 0.9,
    })
}

#[divan::bench]
fn eval(bencher: Bencher) {
    let b = bsdf();
    let mut rng = Rng(1);
    bencher
        .with_inputs(|| (rng.dir(), rng.dir()))
        .bench_local_values(|(wo, wi)| b.eval(wo, wi));
}

#[divan::bench]
fn eval_pdf(bencher: Bencher) {
    let b = bsdf();
    let mut rng = Rng(2);
    bencher
        .with_inputs(|| (rng.dir(), rng.dir()))
        .bench_local_values(|(wo, wi)| b.eval_pdf(wo, wi));
}

#[divan::bench]
fn eval_lobes(bencher: Bencher) {
    let b = bsdf();
    let mut rng = Rng(3);
    bencher
        .with_inputs(|| (rng.dir(), rng.dir()))
        .bench_local_values(|(wo, wi)| b.eval_lobes(wo, wi));
}

#[divan::bench]
fn sample(bencher: Bencher) {
    let b = bsdf();
    let mut rng = Rng(4);
    bencher
        .with_inputs(|| (rng.dir(), rng.f32(), Vec2::new(rng.f32(), rng.f32())))
        .bench_local_values(|(wo, uc, u)| b.sample(wo, uc, u));
}
