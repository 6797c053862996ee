//! Pipelines end to end on tiny inputs: the stage cache (what is recomputed after which edit),
//! stale entries, the model report and timings, and bad input.

use clothc_pipeline::{run_pipeline, RunOptions};
use std::path::{Path, PathBuf};

mod common;
use common::PATTERN;

fn scene(camera_z: f32) -> String {
    format!(
        r#"Scene(
    camera: (from: (0, 0, {camera_z}), to: (0, 0, 0), fov: 30, fov_axis: X),
    film: (width: 24, height: 16, spp: 2),
    materials: {{ "cloth": Cloth(repeat: (20, 20)) }},
    shapes: [ (shape: Rectangle(width: 1, height: 1), material: "cloth") ],
    lights: [ Constant(radiance: (1, 1, 1)) ],
)"#
    )
}

const PIPELINE: &str = r#"Pipeline(
    scene: "scene.ron",
    fabrics: { "cloth": (pattern: "pattern.ron") },
    precompute: (azimuths: 8, ag_size: (4, 8), ag_texels: 8),
    output: "out/tiny",
    cache: "out/cache",
)"#;

struct Setup {
    _dir: tempfile::TempDir,
    root: PathBuf,
}

impl Setup {
    fn new() -> Setup {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        std::fs::write(root.join("pattern.ron"), PATTERN).unwrap();
        std::fs::write(root.join("scene.ron"), scene(2.0)).unwrap();
        std::fs::write(root.join("p.ron"), PIPELINE).unwrap();
        Setup { _dir: dir, root }
    }

    fn pipeline(&self) -> PathBuf {
        self.root.join("p.ron")
    }

    fn run(&self) -> Vec<String> {
        let s = run_pipeline(&self.pipeline(), &RunOptions::default()).unwrap();
        assert!(s.image.is_file(), "{}", s.image.display());
        let mut c = s.computed();
        c.sort();
        c
    }
}

fn kinds(computed: &[String]) -> Vec<&str> {
    let mut k: Vec<&str> = computed
        .iter()
        .map(|s| s.split(' ').next().unwrap())
        .collect();
    k.dedup();
    k
}

#[test]
fn the_cache_recomputes_only_what_an_edit_touches() {
    let s = Setup::new();
    let first = s.run();
    assert_eq!(
        kinds(&first),
        ["compile", "precompute", "render"],
        "{first:?}"
    );
    // Nothing changed: nothing is computed.
    assert!(s.run().is_empty());
    // Only the camera changed: both bundles are reused, the image is rendered again.
    std::fs::write(s.root.join("scene.ron"), scene(2.5)).unwrap();
    assert_eq!(s.run(), ["render p"]);
    // The pattern changed: compile, precompute and render again.
    std::fs::write(
        s.root.join("pattern.ron"),
        PATTERN.replace("width: 0.4", "width: 0.35"),
    )
    .unwrap();
    let edited = s.run();
    assert_eq!(
        kinds(&edited),
        ["compile", "precompute", "render"],
        "{edited:?}"
    );
    // Back to the first pattern: its cache entries are still there.
    std::fs::write(s.root.join("pattern.ron"), PATTERN).unwrap();
    assert_eq!(s.run(), ["render p"]);
}

#[test]
fn the_run_writes_the_image_report_and_timings() {
    let s = Setup::new();
    let sum = run_pipeline(&s.pipeline(), &RunOptions::default()).unwrap();
    let out = s.root.join("out/tiny");
    for f in [
        "image.exr",
        "image.png",
        "report.txt",
        "timings.md",
        "timings.json",
        "render.key",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let report = std::fs::read_to_string(out.join("report.txt")).unwrap();
    assert_eq!(report, sum.report);
    assert!(
        report.contains("cloth") && report.contains("visibility"),
        "{report}"
    );
    let t = std::fs::read_to_string(out.join("timings.md")).unwrap();
    assert!(
        t.contains("Pre (A_G)") && t.contains("Pre (V)") && t.contains("render"),
        "{t}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    for k in ["pre_ag_s", "pre_v_s", "render_s"] {
        assert!(j[k].as_f64().is_some_and(|x| x >= 0.0), "{k}: {j}");
    }
    // No temporary files are left beside the outputs.
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.contains("tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn shadowing_off_skips_the_precompute() {
    let s = Setup::new();
    std::fs::write(
        s.pipeline(),
        PIPELINE.replace(
            r#"(pattern: "pattern.ron")"#,
            r#"(pattern: "pattern.ron", shadowing: false)"#,
        ),
    )
    .unwrap();
    let sum = run_pipeline(&s.pipeline(), &RunOptions::default()).unwrap();
    assert!(sum
        .stages
        .iter()
        .all(|st| !st.stage.starts_with("precompute")));
    assert!(sum.report.contains("skipped"), "{}", sum.report);
}

#[test]
fn a_stale_cache_entry_is_rebuilt_not_trusted() {
    let s = Setup::new();
    s.run();
    // Make the cached compiled bundle look like one of an older format.
    let compile = s.root.join("out/cache/compile");
    let entry = std::fs::read_dir(&compile)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.is_dir())
        .unwrap();
    let m = entry.join("manifest.ron");
    let text = std::fs::read_to_string(&m).unwrap();
    let old = regex_free_replace_version(&text);
    assert_ne!(old, text);
    std::fs::write(&m, old).unwrap();
    let again = s.run();
    assert!(again.iter().any(|c| c.starts_with("compile")), "{again:?}");
    // The rebuilt entry is current again.
    assert!(clothc_bundle::read_manifest(&entry).is_ok());
}

fn regex_free_replace_version(text: &str) -> String {
    let at = text.find("format_version:").unwrap();
    let end = at + text[at..].find(',').unwrap();
    format!("{}format_version: 0{}", &text[..at], &text[end..])
}

fn err(setup: &Setup, pipeline: &str) -> String {
    std::fs::write(setup.pipeline(), pipeline).unwrap();
    run_pipeline(&setup.pipeline(), &RunOptions::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_pipelines_say_what_and_where() {
    let s = Setup::new();
    let p = s.pipeline().display().to_string();
    let e = err(&s, &PIPELINE.replace("pattern.ron", "missing.ron"));
    assert!(
        e.contains(&p) && e.contains("fabrics[\"cloth\"].pattern") && e.contains("missing.ron"),
        "{e}"
    );
    let e = err(&s, &PIPELINE.replace("scene.ron", "nope.ron"));
    assert!(
        e.contains(&p) && e.contains("scene") && e.contains("nope.ron"),
        "{e}"
    );
    let e = err(&s, &PIPELINE.replace("\"cloth\": (", "\"curtain\": ("));
    assert!(e.contains("curtain") && e.contains("`cloth`"), "{e}");
    let e = err(&s, &PIPELINE.replace("azimuths: 8", "azimuths: 6"));
    assert!(e.contains("precompute") && e.contains("azimuths"), "{e}");
    let e = err(
        &s,
        "Pipeline(scene: \"scene.ron\", fabrics: { \"cloth\": (pattern: 1) })",
    );
    assert!(
        e.contains("p.ron:1:") && e.contains("fabrics.cloth.pattern"),
        "{e}"
    );
    let e = err(
        &s,
        &PIPELINE.replace(
            "(pattern: \"pattern.ron\")",
            "(pattern: \"pattern.ron\", resolution: 0)",
        ),
    );
    assert!(e.contains("resolution") && e.contains('0'), "{e}");
    // A pattern with an error reports the pattern's file, line and column.
    std::fs::write(
        s.root.join("pattern.ron"),
        PATTERN.replace("Plain", "Plian"),
    )
    .unwrap();
    let e = err(&s, PIPELINE);
    assert!(e.contains("pattern.ron:3:"), "{e}");
    // Nothing half-written was left in the cache.
    assert!(
        !Path::new(&s.root.join("out/cache/compile")).exists()
            || std::fs::read_dir(s.root.join("out/cache/compile"))
                .unwrap()
                .count()
                == 0
    );
}

/// The sides of each precompute level the run wrote, from their manifests.
fn precomputed_sides(sum: &clothc_pipeline::RunSummary) -> Vec<Vec<String>> {
    sum.stages
        .iter()
        .filter(|st| st.stage.starts_with("precompute"))
        .map(|st| {
            clothc_precompute::bundle::read_precompute_manifest(&st.path)
                .unwrap()
                .sides
                .into_iter()
                .map(|r| r.side)
                .collect()
        })
        .collect()
}

#[test]
fn only_the_sides_the_scene_needs_are_precomputed() {
    let s = Setup::new();
    // Yarn as wide as its spacing: no gaps; with these overrides no light goes through.
    std::fs::write(
        s.root.join("pattern.ron"),
        PATTERN.replace("width: 0.4", "width: 0.5"),
    )
    .unwrap();
    let opaque = r#"Cloth(repeat: (20, 20), overrides: (k_ts: (0, 0, 0), k_td: (0, 0, 0), thickness: 100000))"#;
    let set_scene = |camera_z: f32, cloth: &str| {
        std::fs::write(
            s.root.join("scene.ron"),
            scene(camera_z).replace("Cloth(repeat: (20, 20))", cloth),
        )
        .unwrap();
        run_pipeline(&s.pipeline(), &RunOptions::default()).unwrap()
    };
    let sum = set_scene(2.0, opaque);
    let sides = precomputed_sides(&sum);
    assert!(!sides.is_empty());
    assert!(sides.iter().all(|s| s == &["front"]), "{sides:?}");
    assert!(
        sum.report
            .contains("sides: front only; the back skipped (no light goes through"),
        "{}",
        sum.report
    );
    // From behind, the back only (a new precompute: the key names the sides).
    let sum = set_scene(-2.0, opaque);
    assert!(sum
        .stages
        .iter()
        .any(|st| st.stage.starts_with("precompute") && st.computed));
    let sides = precomputed_sides(&sum);
    assert!(sides.iter().all(|s| s == &["back"]), "{sides:?}");
    // As compiled, the yarn lets light through: both sides, from the same camera.
    let sum = set_scene(-2.0, "Cloth(repeat: (20, 20))");
    let sides = precomputed_sides(&sum);
    assert!(sides.iter().all(|s| s == &["front", "back"]), "{sides:?}");
    assert!(
        sum.report
            .contains("sides: both precomputed (light goes through"),
        "{}",
        sum.report
    );
}

#[test]
fn only_the_map_parts_the_scene_reads_are_compiled() {
    let s = Setup::new();
    std::fs::write(
        s.root.join("scene.ron"),
        scene(2.0).replace(
            "Cloth(repeat: (20, 20))",
            "Cloth(repeat: (20, 20), shadowing: false, overrides: (k_rs: (0.2, 0.2, 0.2)))",
        ),
    )
    .unwrap();
    let sum = run_pipeline(&s.pipeline(), &RunOptions::default()).unwrap();
    let bundle = &sum
        .stages
        .iter()
        .find(|st| st.stage == "compile")
        .unwrap()
        .path;
    let m = clothc_bundle::read_manifest(bundle).unwrap();
    assert_eq!(
        m.omitted_parts(),
        [
            "front.height",
            "front.ply",
            "front.k_rs",
            "back.height",
            "back.ply",
            "back.k_rs"
        ]
    );
    assert!(
        sum.report.contains("left out: height (read only by the precompute, and shadowing is off), ply (no stage reads the ply index), k_rs (overridden)"),
        "{}",
        sum.report
    );
    // Such a bundle cannot be precomputed, and says why.
    let e = clothc_pipeline::stages::precompute(
        bundle,
        &clothc_precompute::Settings::default(),
        &s.root.join("x.pre"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("it has no part front.height"), "{e}");
    // With shadowing on, the heights are compiled (another cache entry) and precomputed.
    std::fs::write(s.root.join("scene.ron"), scene(2.0)).unwrap();
    let sum = run_pipeline(&s.pipeline(), &RunOptions::default()).unwrap();
    let st = sum.stages.iter().find(|st| st.stage == "compile").unwrap();
    assert!(st.computed && &st.path != bundle);
    let m = clothc_bundle::read_manifest(&st.path).unwrap();
    assert_eq!(m.omitted_parts(), ["front.ply", "back.ply"]);
}
