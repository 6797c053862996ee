//! The figure pipelines, timed the way the published model's Table 1 reports them: Pre (A_G),
//! Pre (V) and render per pipeline, every stage computed afresh (a temporary cache), and the
//! cost of the cloth material against a diffuse transmitter in the same scene (the sharp
//! front-lit lamp, the 3-ply knit swatch and the cable close-up).
//!
//! ```text
//! cargo bench -p clothc-pipeline --bench figures            # 128 spp, as the issue asks
//! CLOTHC_BENCH_SPP=16 cargo bench -p clothc-pipeline --bench figures   # a quick look
//! CLOTHC_BENCH_ONLY=lamp cargo bench -p clothc-pipeline --bench figures
//! CLOTHC_BENCH_RATIOS_ONLY=1 cargo bench -p clothc-pipeline --bench figures  # cloth/diffuse only
//! CLOTHC_BENCH_ROUNDS=5 CLOTHC_BENCH_RATIOS_ONLY=1 cargo bench -p clothc-pipeline --bench figures
//! ```
//! Prints a markdown table for `docs/benchmarks.md`. One run per figure (each takes a minute
//! or more); the cloth/diffuse ratio is measured in the same process, back to back, in
//! `CLOTHC_BENCH_ROUNDS` rounds (default 1), with the median of the per-round ratios.

use clothc_pipeline::{run_pipeline, RunOptions};
use std::path::{Path, PathBuf};

const FIGURES: &[&str] = &[
    "quickstart",
    "lamp-sharp-front",
    "lamp-sharp-back",
    "lamp-smooth-front",
    "knit-3ply",
    "knit-1ply",
    "knit-cable",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A copy of pipeline `name` whose cache and output go to `tmp`, at `spp`.
fn temp_pipeline(name: &str, tmp: &Path, spp: Option<u32>, scene: Option<&Path>) -> PathBuf {
    let src = root().join("pipelines").join(format!("{name}.ron"));
    let text = std::fs::read_to_string(&src).unwrap();
    let dir = root().join("pipelines");
    let scene_line = match scene {
        Some(s) => format!("scene: {:?},", s.display().to_string()),
        None => String::new(),
    };
    let mut t = text.replacen(
        "Pipeline(",
        &format!(
            "Pipeline(\n    output: {:?}, cache: {:?},",
            tmp.join("out").join(name).display().to_string(),
            tmp.join("cache").display().to_string()
        ),
        1,
    );
    if let Some(s) = spp {
        t = t.replacen(
            "Pipeline(",
            &format!("Pipeline(\n    render: (spp: {s}),"),
            1,
        );
    }
    if scene.is_some() {
        // Replace the pipeline's own scene line.
        let at = t.find("    scene: \"").unwrap();
        let end = at + t[at..].find('\n').unwrap();
        t.replace_range(at..end, &format!("    {scene_line}"));
    }
    let p = dir.join(format!(".bench-{name}-{}.ron", std::process::id()));
    std::fs::write(&p, t).unwrap();
    p
}

fn main() {
    let spp = std::env::var("CLOTHC_BENCH_SPP")
        .ok()
        .and_then(|s| s.parse().ok());
    let only = std::env::var("CLOTHC_BENCH_ONLY").unwrap_or_default();
    let tmp = tempfile::tempdir().unwrap();
    println!("| pipeline | compile | Pre (A_G) | Pre (V) | render | spp |");
    println!("| --- | --- | --- | --- | --- | --- |");
    let ratios_only = std::env::var("CLOTHC_BENCH_RATIOS_ONLY").is_ok_and(|v| v == "1");
    for name in FIGURES.iter().filter(|n| n.contains(&only) && !ratios_only) {
        let p = temp_pipeline(name, tmp.path(), spp, None);
        let r = run_pipeline(&p, &RunOptions::default());
        let _ = std::fs::remove_file(&p);
        let s = r.unwrap_or_else(|e| panic!("{name}: {e}"));
        let t: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(s.image.with_file_name("timings.json")).unwrap(),
        )
        .unwrap();
        let f = |k: &str| t[k].as_f64().unwrap_or(f64::NAN);
        println!(
            "| {name} | {:.2} s | {:.2} s | {:.2} s | {:.2} s | {} |",
            f("compile_s"),
            f("pre_ag_s"),
            f("pre_v_s"),
            f("render_s"),
            spp.map_or("pipeline's".to_string(), |s: u32| s.to_string())
        );
    }
    // Cloth against a diffuse transmitter of similar albedo, same scene, back to back.
    for (name, scene, cloth, diffuse) in [
        (
            "lamp-sharp-front",
            "lamp-sharp-front.ron",
            "\"shade\": Cloth(scale_mm: (1571, 300)),\n        \"top\": Cloth(scale_mm: (1571, 250)),",
            "\"shade\": DiffuseTransmitter(reflectance: Rgb(0.5, 0.36, 0.2), transmittance: Rgb(0.4, 0.3, 0.15)),\n        \"top\": DiffuseTransmitter(reflectance: Rgb(0.5, 0.36, 0.2), transmittance: Rgb(0.4, 0.3, 0.15)),",
        ),
        (
            "knit-3ply",
            "knit-swatch.ron",
            "\"knit\": Cloth(scale_mm: (188.5, 200)),",
            "\"knit\": DiffuseTransmitter(reflectance: Rgb(0.5, 0.1, 0.08), transmittance: Rgb(0.2, 0.04, 0.03)),",
        ),
        (
            "knit-cable",
            "cable-closeup.ron",
            "\"knit\": Cloth(scale_mm: (188.5, 200)),",
            "\"knit\": DiffuseTransmitter(reflectance: Rgb(0.65, 0.62, 0.54), transmittance: Rgb(0.25, 0.24, 0.2)),",
        ),
    ] {
        if name.contains(&only) {
            cloth_vs_diffuse(name, scene, cloth, diffuse, spp, tmp.path());
        }
    }
}

/// Renders the figure `name` with its cloth and with the cloth material `cloth` of its scene
/// replaced by `diffuse`, back to back, and prints both render times and their ratio.
fn cloth_vs_diffuse(
    name: &str,
    scene: &str,
    cloth: &str,
    diffuse: &str,
    spp: Option<u32>,
    tmp: &Path,
) {
    let scene = root().join("pipelines/scenes").join(scene);
    let text = std::fs::read_to_string(&scene).unwrap();
    let replaced = text.replace(cloth, diffuse);
    assert_ne!(replaced, text, "{name}: {cloth} not in {}", scene.display());
    let dscene = root()
        .join("pipelines/scenes")
        .join(format!(".bench-diffuse-{name}-{}.ron", std::process::id()));
    std::fs::write(&dscene, replaced).unwrap();
    // Rounds of cloth then diffuse; on this noisy 2-core machine the median of the per-round
    // ratios is the figure to quote.
    let rounds: usize = std::env::var("CLOTHC_BENCH_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
        .max(1);
    let mut ratios = Vec::new();
    for round in 0..rounds {
        let secs = cloth_then_diffuse(name, &dscene, spp, &tmp.join(format!("r{round}")));
        println!();
        println!("| {name} material | render |");
        println!("| --- | --- |");
        for (l, s) in &secs {
            println!("| {l} | {s:.2} s |");
        }
        let r = secs[0].1 / secs[1].1;
        println!("{name}: cloth / diffuse = {r:.2}");
        ratios.push(r);
    }
    let _ = std::fs::remove_file(&dscene);
    if rounds > 1 {
        ratios.sort_by(f64::total_cmp);
        println!(
            "{name}: median of {rounds} per-round ratios = {:.2} (range {:.2}–{:.2})",
            ratios[rounds / 2],
            ratios[0],
            ratios[rounds - 1]
        );
    }
}

/// One round of [`cloth_vs_diffuse`]: the render seconds of the cloth and of the diffuse
/// scene, each in a fresh cache under `tmp`.
fn cloth_then_diffuse(
    name: &str,
    dscene: &Path,
    spp: Option<u32>,
    tmp: &Path,
) -> Vec<(&'static str, f64)> {
    let mut secs = Vec::new();
    for (label, sc) in [("cloth", None), ("diffuse", Some(dscene))] {
        let p = temp_pipeline(name, &tmp.join(format!("{name}-{label}")), spp, sc);
        let body = std::fs::read_to_string(&p).unwrap();
        if sc.is_some() {
            // The diffuse scene has no cloth material: drop the fabric.
            let at = body.find("    fabrics:").unwrap();
            let end = at + body[at..].find("    },\n").unwrap() + "    },\n".len();
            let mut b = body.clone();
            b.replace_range(at..end, "");
            std::fs::write(&p, b).unwrap();
        }
        // The render stage's own time (compile and precompute are timed apart).
        let s = run_pipeline(&p, &RunOptions::default()).unwrap();
        let render = s.stages.iter().find(|st| st.stage == "render").unwrap();
        let _ = std::fs::remove_file(&p);
        secs.push((label, render.seconds.unwrap_or(f64::NAN)));
    }
    secs
}
