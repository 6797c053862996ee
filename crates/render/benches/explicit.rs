//! The explicit reference's cost beside the meso model's (issue 15): a swatch of 64 × 64
//! tiles of a library fabric compiled at `N × N` (default 1024), seen at 45°, lit by a point
//! light and a dim sky, rendered with the meso model (shadowing from a precompute) and with
//! `model: Explicit` (local frame) on the same film, samples and depth. Per model: the render
//! time (median of `BENCH_ROUNDS`, default 3), camera paths/s, rays/s (closest-hit and shadow
//! rays), rays per path, and the cloth data the renderer holds (the texel records, lobes and
//! `F` tables; for the explicit model also its height-field tile); the process's peak
//! resident memory is printed at the end. Compile and precompute are not timed.
//!
//! ```text
//! cargo bench -p clothc-render --bench explicit
//! BENCH_ROUNDS=1 BENCH_SIZES=256 BENCH_PATTERNS=denim.ron cargo bench -p clothc-render --bench explicit
//! ```

#[path = "../tests/common/bundles.rs"]
#[allow(dead_code)]
mod bundles;

use clothc_render::cloth::ClothModel;
use clothc_render::material::Material;
use clothc_render::{render, RenderOptions, Scene};
use std::path::Path;

fn scene(dir: &Path, stem: &str, explicit: bool) -> Scene {
    let mat = if explicit {
        format!(r#"Cloth(bundle: "{stem}.bundle", repeat: (64, 64), model: Explicit)"#)
    } else {
        format!(r#"Cloth(bundle: "{stem}.bundle", precompute: "{stem}.pre", repeat: (64, 64))"#)
    };
    let text = format!(
        r#"Scene(
        camera: (from: (0, -0.9, 0.9), to: (0, 0, 0), fov: 40, fov_axis: X),
        film: (width: 192, height: 128, spp: 16),
        integrator: (max_depth: 4),
        materials: {{ "c": {mat} }},
        shapes: [ (shape: Rectangle(width: 1.6, height: 1.6), material: "c") ],
        lights: [ Point(position: (-0.5, -0.5, 1.5), intensity: (3, 3, 3)),
                  Constant(radiance: (0.1, 0.1, 0.12)) ],
    )"#
    );
    Scene::from_str(&text, &dir.join("scene.ron")).unwrap_or_else(|e| panic!("{e}"))
}

fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() {
    let env = |k: &str, d: &str| std::env::var(k).unwrap_or_else(|_| d.into());
    let rounds: usize = env("BENCH_ROUNDS", "3").parse().unwrap_or(3);
    let sizes: Vec<u32> = env("BENCH_SIZES", "1024")
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let patterns = env("BENCH_PATTERNS", "denim.ron,sheer-plain.ron");
    let dir = tempfile::tempdir().unwrap();
    println!(
        "| fabric | maps | model | render (median, best) | paths/s | rays/s | rays/path | cloth data |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for pattern in patterns.split(',') {
        let stem = pattern.trim_end_matches(".ron");
        for &n in &sizes {
            let b = bundles::compile_at(pattern, dir.path(), n);
            bundles::precompute_to(&b, &dir.path().join(format!("{stem}.pre")));
            let mut ratio = Vec::new();
            for explicit in [false, true] {
                let s = scene(dir.path(), stem, explicit);
                let Material::Cloth(c) = &s.materials[0] else {
                    panic!("cloth")
                };
                let (a, b) = c.maps.bytes();
                let mut bytes = a + b;
                if let ClothModel::Explicit { tile, .. } = &c.model {
                    bytes += tile.memory_bytes();
                }
                let opts = RenderOptions {
                    threads: 2,
                    ..Default::default()
                };
                let mut times = Vec::new();
                let mut last = None;
                for _ in 0..rounds.max(1) {
                    let out = render(&s, &opts).unwrap();
                    times.push(out.elapsed.as_secs_f64());
                    last = Some(out);
                }
                let out = last.expect("one round");
                times.sort_by(f64::total_cmp);
                let med = times[times.len() / 2];
                let rays = (out.rays.closest + out.rays.shadow) as f64;
                ratio.push(med);
                println!(
                    "| {stem} | {n}² | {} | {:.2} s, {:.2} s | {:.0} k | {:.2} M | {:.1} | {:.0} MB |",
                    if explicit { "explicit" } else { "meso" },
                    med,
                    times[0],
                    out.samples as f64 / med / 1e3,
                    rays / med / 1e6,
                    rays / out.samples as f64,
                    bytes as f64 / 1e6
                );
            }
            println!(
                "| {stem} | {n}² | explicit / meso time | {:.2}× | | | | |",
                ratio[1] / ratio[0]
            );
        }
    }
    if let Some(mb) = peak_rss_mb() {
        println!("\npeak resident memory of the bench process: {mb:.0} MB");
    }
}
