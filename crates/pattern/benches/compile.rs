//! Compile-stage speed: rasterising a 3-ply twill at 1024×1024 with 4 samples per texel, both
//! sides (issue target: ≤ 2 s on the 2-core machine), and how it scales with resolution.
//!
//! Run: `cargo bench -p clothc-pattern --bench compile`

use std::path::Path;

use clothc_pattern::{load, rasterise, RasterSettings};

fn main() {
    divan::main();
}

fn twill() -> clothc_pattern::Fabric {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../patterns/twill-2-2.ron");
    load(&p)
        .expect("pattern loads")
        .lower()
        .expect("pattern lowers")
}

#[divan::bench(sample_count = 5, sample_size = 1, args = [256, 512, 1024])]
fn rasterise_twill_3ply_ss4(bencher: divan::Bencher, resolution: u32) {
    let f = twill();
    bencher.bench_local(|| {
        rasterise(
            &f,
            RasterSettings {
                resolution,
                supersampling: 4,
            },
            &|_| {},
        )
    });
}

#[divan::bench(sample_count = 20)]
fn load_and_lower_twill() -> clothc_pattern::Fabric {
    twill()
}
