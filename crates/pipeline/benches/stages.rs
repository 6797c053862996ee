//! The compile and precompute stages end to end, as `clothc compile` and `clothc precompute`
//! run them, with the share of each that is bundle I/O:
//! - a 4096² compile of the largest real draft (`tests/wif/real/`, 364 × 171 threads, a
//!   772 × 725 mm tile, 706 yarns) and of the 2/2 twill (issue 16: under 15 s);
//! - a 1024² twill: the compile's validation and writing, and the precompute's reading and
//!   writing, against issue 18's 0.5 s per stage.
//!
//! ```text
//! cargo bench -p clothc-pipeline --bench stages
//! CLOTHC_BENCH_ROUNDS=5 cargo bench -p clothc-pipeline --bench stages
//! CLOTHC_BENCH_COMPILE_RES=2048 cargo bench -p clothc-pipeline --bench stages   # a quick look
//! ```
//! Prints medians over `CLOTHC_BENCH_ROUNDS` rounds (default 3) as markdown rows.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clothc_pattern::RasterSettings;
use clothc_pipeline::stages;
use clothc_precompute::Settings;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// Compiles `pattern` at `resolution` into `dest`: (whole, rasterise) seconds.
fn compile(pattern: &Path, resolution: u32, dest: &Path) -> (f64, f64) {
    let t0 = Instant::now();
    let loaded = clothc_pattern::load(pattern).expect("pattern loads");
    let settings = RasterSettings {
        resolution,
        supersampling: 4,
    };
    let c = stages::compile(&loaded, settings, dest).expect("compiles");
    (secs(t0.elapsed()), secs(c.raster))
}

fn main() {
    let rounds = env_usize("CLOTHC_BENCH_ROUNDS", 3);
    let res = env_usize("CLOTHC_BENCH_COMPILE_RES", 4096) as u32;
    let tmp = tempfile::tempdir().expect("temporary folder");
    println!("| stage | input | resolution | median whole | median compute | median rest (I/O, checks, setup) |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (label, pattern) in [
        (
            "364 × 171 Fiberworks draft",
            "tests/wif/real/fiberworks_chiu_twill_plain_crlf.wif",
        ),
        ("twill 2/2", "patterns/twill-2-2.ron"),
    ] {
        let (mut whole, mut raster) = (Vec::new(), Vec::new());
        for _ in 0..rounds {
            let dest = tmp.path().join("big.bundle");
            let (w, r) = compile(&root().join(pattern), res, &dest);
            whole.push(w);
            raster.push(r);
            // Free the disk (a 4096² bundle is about 1 GB) before the next round.
            std::fs::remove_dir_all(&dest).ok();
        }
        let rest: Vec<f64> = whole.iter().zip(&raster).map(|(w, r)| w - r).collect();
        println!(
            "| compile | {label} | {res}² | {:.2} s | {:.2} s (rasterise) | {:.2} s |",
            median(whole),
            median(raster),
            median(rest)
        );
    }
    // 1024² twill: the compile, then the precompute of its bundle.
    let bundle = tmp.path().join("twill.bundle");
    let (mut whole, mut raster) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        let (w, r) = compile(&root().join("patterns/twill-2-2.ron"), 1024, &bundle);
        whole.push(w);
        raster.push(r);
    }
    let rest: Vec<f64> = whole.iter().zip(&raster).map(|(w, r)| w - r).collect();
    println!(
        "| compile | twill 2/2 | 1024² | {:.2} s | {:.2} s (rasterise) | {:.2} s |",
        median(whole),
        median(raster),
        median(rest)
    );
    let (mut whole, mut work, mut io) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds {
        let t0 = Instant::now();
        let p = stages::precompute(&bundle, &Settings::default(), &tmp.path().join("twill.pre"))
            .expect("precomputes");
        let w = secs(t0.elapsed());
        let c = secs(p.timings.v + p.timings.ag);
        whole.push(w);
        work.push(c);
        io.push(w - c);
    }
    println!(
        "| precompute | twill 2/2 | 1024² | {:.2} s | {:.2} s (V + A_G) | {:.2} s |",
        median(whole),
        median(work),
        median(io)
    );
}
