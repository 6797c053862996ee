//! Compile-stage speed, both sides, 4 samples per texel, on all cores:
//! - a 3-ply 2/2 twill at 1024×1024 (issue 2 target: ≤ 2 s on the 2-core machine), with the
//!   scaling over resolution;
//! - a 3-ply stockinette at 1024×1024 (issue 3 target: ≤ 4 s).
//!
//! Run: `cargo bench -p clothc-pattern --bench compile`

use std::path::Path;

use clothc_pattern::{load, rasterise, Fabric, RasterSettings};

fn main() {
    divan::main();
}

fn fabric(name: &str) -> Fabric {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../patterns/{name}.ron"));
    load(&p)
        .expect("pattern loads")
        .lower()
        .expect("pattern lowers")
}

fn run(f: &Fabric, resolution: u32) -> clothc_bundle::Maps {
    rasterise(
        f,
        RasterSettings {
            resolution,
            supersampling: 4,
        },
        &|_| {},
    )
}

#[divan::bench(sample_count = 5, sample_size = 1, args = [256, 512, 1024])]
fn rasterise_twill_3ply_ss4(bencher: divan::Bencher, resolution: u32) {
    let f = fabric("twill-2-2");
    bencher.bench_local(|| run(&f, resolution));
}

#[divan::bench(sample_count = 5, sample_size = 1, args = [256, 1024])]
fn rasterise_jersey_3ply_ss4(bencher: divan::Bencher, resolution: u32) {
    let f = fabric("jersey-3ply");
    bencher.bench_local(|| run(&f, resolution));
}

#[divan::bench(sample_count = 20)]
fn load_and_lower_twill() -> Fabric {
    fabric("twill-2-2")
}
