//! Time to a clean image: how long each figure takes to reach 1 % relative RMSE against a
//! high-sample reference of the same scene, for each variant of the renderer's sampling
//! (issue 18).
//!
//! ```text
//! cargo bench -p clothc-pipeline --bench time_to_clean
//! CLOTHC_BENCH_ONLY=lamp CLOTHC_BENCH_WIDTH=96 cargo bench -p clothc-pipeline --bench time_to_clean
//! CLOTHC_BENCH_REF_SPP=2048 CLOTHC_BENCH_SPP=64 CLOTHC_BENCH_ROUNDS=3 cargo bench ...
//! CLOTHC_BENCH_VARIANTS=Power,Uniform CLOTHC_BENCH_MODELS=1 cargo bench ...  # every model of compare-*
//! ```
//!
//! For each figure pipeline, at `CLOTHC_BENCH_WIDTH` pixels across (default 128, the
//! figure's aspect kept):
//! 1. a reference at `CLOTHC_BENCH_REF_SPP` (default 1024) with seed 7919 and the default
//!    sampling, per model;
//! 2. each variant at `CLOTHC_BENCH_SPP` (default 64) with seed 0, its render timed (the
//!    render step only: the scene and the cloth are loaded before the clock starts) over
//!    `CLOTHC_BENCH_ROUNDS` rounds (default 1; the median is reported).
//!
//! The error is the relative RMSE of the image as displayed (radiance × 2^exposure),
//! `e = sqrt(mean over pixels and channels of ((x − r)² − Var[r]) / (r² + 0.01))` — the
//! relMSE of the denoising and path-guiding literature (the 0.01 keeps black pixels from
//! dividing by zero; a pixel at display value 1 counts its relative error, one at 0.1 about
//! half of it). The reference's own noise (its per-pixel variance of the mean; the seeds
//! differ, so the two are independent) is taken out of the squared error. Variance falls as
//! 1/spp, so the time to reach `e = 1 %` is `t · (e / 0.01)²` — the figure of merit of a
//! renderer, variance × time. The reference's remaining noise is printed beside (`ref e`):
//! it must be well under the measured `e`.
//!
//! Prints a markdown table for `docs/benchmarks.md`.

use clothc_pipeline::{run_pipeline, RunOptions};
use std::path::{Path, PathBuf};

const FIGURES: &[&str] = &[
    "lamp-sharp-front",
    "lamp-sharp-back",
    "lamp-smooth-front",
    "knit-3ply",
    "grazing-swatch",
];

const COMPARE: &[&str] = &[
    "compare-lamp-sharp-front",
    "compare-lamp-sharp-back",
    "compare-lamp-smooth-front",
];

const REF_SEED: u32 = 7919;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn env_or<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(d)
}

/// Replaces the number after `key: ` in the first `(…)` group that starts with `group: (`.
fn set_field(text: &str, group: &str, key: &str, value: &str) -> String {
    let g = text
        .find(&format!("{group}: ("))
        .unwrap_or_else(|| panic!("no `{group}: (` in the scene"));
    let end = g + text[g..].find(')').unwrap();
    let body = &text[g..end];
    let new_body = match body.find(&format!("{key}: ")) {
        Some(k) => {
            let v0 = k + key.len() + 2;
            let v1 = v0 + body[v0..].find([',', ')']).unwrap_or(body.len() - v0);
            format!("{}{value}{}", &body[..v0], &body[v1..])
        }
        None => format!("{}, {key}: {value}", body.trim_end_matches([',', ' '])),
    };
    format!("{}{new_body}{}", &text[..g], &text[end..])
}

fn field(text: &str, group: &str, key: &str) -> u32 {
    let g = text.find(&format!("{group}: (")).unwrap();
    let end = g + text[g..].find(')').unwrap();
    let body = &text[g..end];
    let k = body.find(&format!("{key}: ")).unwrap() + key.len() + 2;
    let v: String = body[k..]
        .chars()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    v.parse().unwrap()
}

/// A copy of pipeline `name` and of its scene, at `width` pixels across, `spp`, `seed` and
/// `light_selection`; cache and output under `work`.
fn variant(
    name: &str,
    work: &Path,
    width: u32,
    spp: u32,
    seed: u32,
    sel: &str,
) -> (PathBuf, PathBuf) {
    let dir = root().join("pipelines");
    let text = std::fs::read_to_string(dir.join(format!("{name}.ron"))).unwrap();
    let at = text.find("scene: \"").unwrap() + 8;
    let scene_rel = &text[at..at + text[at..].find('"').unwrap()];
    let scene_path = dir.join(scene_rel);
    let mut s = std::fs::read_to_string(&scene_path).unwrap();
    let (w, h) = (field(&s, "film", "width"), field(&s, "film", "height"));
    let height = ((h as f64 * width as f64 / w as f64).round() as u32).max(1);
    s = set_field(&s, "film", "width", &width.to_string());
    s = set_field(&s, "film", "height", &height.to_string());
    s = set_field(&s, "film", "spp", &spp.to_string());
    s = set_field(&s, "film", "variance", "true");
    s = set_field(&s, "integrator", "seed", &seed.to_string());
    s = set_field(&s, "integrator", "light_selection", sel);
    let tag = format!("{}-{}-{sel}-{seed}", std::process::id(), name);
    let scene_copy = scene_path.with_file_name(format!(".bench-{tag}.ron"));
    std::fs::write(&scene_copy, s).unwrap();
    let mut p = text.replacen(
        &format!("scene: \"{scene_rel}\""),
        &format!(
            "scene: \"{}\"",
            Path::new(scene_rel)
                .with_file_name(scene_copy.file_name().unwrap())
                .display()
        ),
        1,
    );
    p = p.replacen(
        "Pipeline(",
        &format!(
            "Pipeline(\n    output: {:?}, cache: {:?},",
            work.join("out").join(&tag).display().to_string(),
            work.join("cache").display().to_string()
        ),
        1,
    );
    let pipe = dir.join(format!(".bench-{tag}.ron"));
    std::fs::write(&pipe, p).unwrap();
    (pipe, scene_copy)
}

/// Each model's image (mean, variance of the mean) and render seconds, and the display gain.
type Images = (Vec<(String, Vec<[f32; 3]>, Vec<[f32; 3]>, f64)>, f64);

/// The film's `exposure` (0 when absent).
fn exposure(scene: &str) -> f64 {
    let g = scene.find("film: (").unwrap();
    let body = &scene[g..g + scene[g..].find(')').unwrap()];
    body.find("exposure: ").map_or(0.0, |k| {
        let v: String = body[k + 10..]
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '-' || *c == '.')
            .collect();
        v.parse().unwrap()
    })
}

fn render(name: &str, work: &Path, width: u32, spp: u32, seed: u32, sel: &str) -> Images {
    let (pipe, scene) = variant(name, work, width, spp, seed, sel);
    let gain = 2f64.powf(exposure(&std::fs::read_to_string(&scene).unwrap()));
    let r = run_pipeline(
        &pipe,
        &RunOptions {
            force: true,
            ..Default::default()
        },
    );
    let _ = std::fs::remove_file(&pipe);
    let _ = std::fs::remove_file(&scene);
    let s = r.unwrap_or_else(|e| panic!("{name}: {e}"));
    let images = s
        .models
        .iter()
        .map(|m| {
            let (_, _, mean, var) = clothc_render::film::read_exr(&m.image).unwrap();
            let var = var.expect("variance was asked for");
            (
                m.model.name().to_string(),
                mean.iter().map(|c| c.to_array()).collect(),
                var.iter().map(|c| c.to_array()).collect(),
                m.render_s.unwrap_or(f64::NAN),
            )
        })
        .collect();
    (images, gain)
}

/// Relative RMSE of `x` against `r` with `r`'s noise removed, and `r`'s own relative noise,
/// on values scaled by `gain` (the display exposure).
fn rel_rmse(x: &[[f32; 3]], r: &[[f32; 3]], r_var: &[[f32; 3]], gain: f64) -> (f64, f64) {
    let (mut se, mut rv) = (0.0f64, 0.0f64);
    for ((a, b), v) in x.iter().zip(r).zip(r_var) {
        for c in 0..3 {
            let (a, b, v) = (
                a[c] as f64 * gain,
                b[c] as f64 * gain,
                v[c] as f64 * gain * gain,
            );
            let w = 1.0 / (b * b + 0.01);
            se += (a - b) * (a - b) * w;
            rv += v * w;
        }
    }
    let n = 3.0 * x.len().max(1) as f64;
    (((se - rv).max(0.0) / n).sqrt(), (rv / n).sqrt())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let width = env_or("CLOTHC_BENCH_WIDTH", 128u32);
    let ref_spp = env_or("CLOTHC_BENCH_REF_SPP", 1024u32);
    let spp = env_or("CLOTHC_BENCH_SPP", 64u32);
    let rounds = env_or("CLOTHC_BENCH_ROUNDS", 1usize).max(1);
    let only = std::env::var("CLOTHC_BENCH_ONLY").unwrap_or_default();
    let variants =
        std::env::var("CLOTHC_BENCH_VARIANTS").unwrap_or("Contribution,Power,Uniform".into());
    let figures = if std::env::var("CLOTHC_BENCH_MODELS").is_ok_and(|v| v == "1") {
        COMPARE
    } else {
        FIGURES
    };
    let work = root().join("target/time-to-clean");
    println!(
        "{width} px across, reference {ref_spp} spp (seed {REF_SEED}), measured at {spp} spp, \
         {rounds} round(s)\n"
    );
    println!("| figure | model | variant | render ({spp} spp) | rel. RMSE | time to 1 % | ref e |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for name in figures.iter().filter(|n| n.contains(&only)) {
        let (reference, gain) = render(name, &work, width, ref_spp, REF_SEED, "Contribution");
        for sel in variants.split(',') {
            let runs: Vec<Images> = (0..rounds)
                .map(|_| render(name, &work, width, spp, 0, sel))
                .collect();
            for (k, (model, rm, rv, _)) in reference.iter().enumerate() {
                // The images are the same bytes every round; only the times differ.
                let (e, re) = rel_rmse(&runs[0].0[k].1, rm, rv, gain);
                let t = median(runs.iter().map(|r| r.0[k].3).collect());
                println!(
                    "| {name} | {model} | {sel} | {t:.2} s | {:.2} % | {:.1} s | {:.2} % |",
                    100.0 * e,
                    t * (e / 0.01).powi(2),
                    100.0 * re
                );
            }
        }
    }
}
