//! The extremes suite (`pipelines/extremes/`, docs/robustness.md): every fabric of
//! `pipelines/extremes/patterns/` (each a parameter at the edge of its documented range)
//! compiled, precomputed and rendered in the front-lit, back-lit, grazing (85°) and
//! white-furnace scenes, at reduced size (64² maps, 32² images, 8 spp). Every render holds no
//! NaN, Inf or negative value; in the furnace, no cloth with energy-conserving albedos looks
//! brighter than the environment (each fabric's white-furnace version: white specular
//! albedos, its own geometry, σ, T and w); and the precompute's ASG fit and `A / cos θ` stay
//! within what docs/model.md states for them, but for the fabrics listed as open.

use clothc_pipeline::run::{read_pipeline, run_spec, RunOptions};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn patterns() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("pipelines/extremes/patterns"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

/// The bounds docs/model.md (section 2.6) states for the suite: the ASG fit's mean L1 error
/// per side, and `A / cos θ` for θ ≤ 70°.
const FIT_MEAN_MAX: f32 = 0.1;
const A_OVER_COS: (f32, f32) = (0.3, 1.3);
/// Fabrics known to break the `A / cos θ` bound, with why (docs/robustness.md): their values
/// must still be finite, and the test fails when one of them comes within the bound (so that
/// it leaves this list).
/// (None now: `twist-max` left it when the rasteriser capped the ply bulge at round, see
/// docs/robustness.md.)
const A_OVER_COS_OPEN: &[(&str, &str)] = &[];

/// The white-furnace version of a pattern: the same geometry, σ, T and w, with the albedos
/// that conserve energy in this model for any of them (docs/model.md section 1): white
/// specular reflection and transmission, no diffuse pair.
fn furnace_version(text: &str) -> String {
    // Drop the pattern's own albedos, then put the white ones first in every appearance (a
    // knit's yarn gets one).
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = ["k_rs:", "k_rd:", "k_ts:", "k_td:"]
        .iter()
        .filter_map(|k| rest.find(k))
        .min()
    {
        out.push_str(&rest[..i]);
        let after = &rest[i..];
        let close = after.find(')').expect("an albedo tuple") + 1;
        let tail = after[close..].trim_start();
        rest = tail.strip_prefix(',').unwrap_or(tail);
    }
    out.push_str(rest);
    let white = "k_rs: (1.0, 1.0, 1.0), k_ts: (1.0, 1.0, 1.0), k_rd: (0.0, 0.0, 0.0), k_td: (0.0, 0.0, 0.0), ";
    if out.contains("appearance: (") {
        out.replace("appearance: (", &format!("appearance: ({white}"))
    } else {
        out.replace("yarn: (", &format!("yarn: (appearance: ({white}), "))
    }
}

#[test]
fn every_extreme_fabric_renders_finite_and_within_the_furnace() {
    let work = Path::new(env!("CARGO_TARGET_TMPDIR")).join("extremes");
    let mut failures = Vec::new();
    let mut rows = Vec::new();
    for scene in ["front", "back", "grazing", "furnace"] {
        let pipeline = root().join(format!("pipelines/extremes/{scene}.ron"));
        for pattern in patterns() {
            let name = pattern.file_stem().unwrap().to_string_lossy().to_string();
            let mut spec = read_pipeline(&pipeline).unwrap();
            let f = spec
                .fabrics
                .get_mut("cloth")
                .expect("the suite's fabric is `cloth`");
            let pattern = if scene == "furnace" {
                let p = work.join("furnace-patterns").join(format!("{name}.ron"));
                std::fs::create_dir_all(p.parent().unwrap()).unwrap();
                let text = std::fs::read_to_string(&pattern).unwrap();
                std::fs::write(&p, furnace_version(&text)).unwrap();
                p
            } else {
                pattern.clone()
            };
            f.pattern = Some(pattern.display().to_string());
            f.resolution = Some(64);
            spec.render.spp = Some(8);
            spec.render.width = Some(32);
            spec.render.height = Some(32);
            spec.output = Some(work.join(scene).join(&name).display().to_string());
            spec.cache = Some(work.join("cache").display().to_string());
            let what = format!("{name} in {scene}");
            let summary = match run_spec(&spec, &pipeline, &RunOptions::default()) {
                Ok(s) => s,
                Err(e) => {
                    failures.push(format!("{what}: the run failed: {e}"));
                    continue;
                }
            };
            let (w, h, img, _) = clothc_render::film::read_exr(&summary.models[0].image).unwrap();
            let bad = img
                .iter()
                .filter(|c| !c.is_finite() || c.min_element() < 0.0)
                .count();
            if bad > 0 {
                failures.push(format!("{what}: {bad} pixels NaN, Inf or negative"));
            }
            let lum: Vec<f64> = img
                .iter()
                .map(|c| (c.x as f64 + c.y as f64 + c.z as f64) / 3.0)
                .collect();
            let n = (w * h) as f64;
            let mean = lum.iter().sum::<f64>() / n;
            let sd = (lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            if scene == "furnace" && mean > 1.0 + 3.0 * sd / n.sqrt() + 1e-3 {
                failures.push(format!(
                    "{what}: brighter than the environment: mean {mean:.4} ± {:.4}",
                    sd / n.sqrt()
                ));
            }
            let mut fit = String::new();
            for s in summary.stages.iter().filter(|s| s.stage == "precompute") {
                let m = clothc_precompute::bundle::read_precompute_manifest(&s.path).unwrap();
                for r in &m.sides {
                    let [lo, hi] = r.a_over_cos_70;
                    fit = format!(
                        "fit L1 mean {:.3}, A/cos θ {lo:.3}–{hi:.3}",
                        r.fit_error_mean
                    );
                    if r.fit_error_mean.is_nan() || r.fit_error_mean > FIT_MEAN_MAX {
                        failures.push(format!(
                            "{what}: {} side's ASG fit error {} above {FIT_MEAN_MAX}",
                            r.side, r.fit_error_mean
                        ));
                    }
                    let within = lo >= A_OVER_COS.0 && hi <= A_OVER_COS.1;
                    let open = A_OVER_COS_OPEN.iter().any(|(n, _)| *n == name);
                    if !lo.is_finite() || !hi.is_finite() {
                        failures.push(format!("{what}: {} side's A/cos θ is not finite", r.side));
                    } else if !within && !open {
                        failures.push(format!(
                            "{what}: {} side's A/cos θ {lo}–{hi} outside {A_OVER_COS:?}",
                            r.side
                        ));
                    } else if within && open {
                        failures.push(format!(
                            "{what}: A/cos θ {lo}–{hi} is now within {A_OVER_COS:?}: take it off A_OVER_COS_OPEN"
                        ));
                    }
                }
            }
            rows.push(format!("{scene:8} {name:14} mean {mean:.4} {fit}"));
        }
    }
    for r in &rows {
        println!("{r}");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
