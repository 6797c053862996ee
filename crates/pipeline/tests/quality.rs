//! Quality presets (`quality: …` in a pipeline, `--quality` on the command line): a preset
//! fills the knobs a pipeline leaves open, what the pipeline states wins, the model report
//! names the preset and its measured error band, and switching presets is a different render.

use clothc_pipeline::quality::Quality;
use clothc_pipeline::{run_pipeline, RunOptions, RunSummary};
use std::path::{Path, PathBuf};

mod common;
use common::PATTERN;

const SCENE: &str = r#"Scene(
    camera: (from: (0, 0, 2), to: (0, 0, 0), fov: 30, fov_axis: X),
    film: (width: 16, height: 12, spp: 2),
    materials: { "cloth": Cloth(repeat: (20, 20)) },
    shapes: [ (shape: Rectangle(width: 1, height: 1), material: "cloth") ],
    lights: [ Constant(radiance: (1, 1, 1)) ],
)"#;

fn setup(pipeline: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("pattern.ron"), PATTERN).unwrap();
    std::fs::write(dir.path().join("scene.ron"), SCENE).unwrap();
    let p = dir.path().join("p.ron");
    std::fs::write(&p, pipeline).unwrap();
    (dir, p)
}

fn run(p: &Path, quality: Option<Quality>) -> RunSummary {
    run_pipeline(
        p,
        &RunOptions {
            quality,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The compiled bundle's resolution and, if any, the precompute's azimuths.
fn knobs(s: &RunSummary) -> (u32, Option<usize>) {
    let mut res = 0;
    let mut az = None;
    for st in &s.stages {
        match st.stage.as_str() {
            "compile" => res = clothc_bundle::read_manifest(&st.path).unwrap().resolution,
            "precompute" => {
                let m = clothc_precompute::bundle::read_precompute_manifest(&st.path).unwrap();
                az = Some(m.azimuths);
            }
            _ => {}
        }
    }
    (res, az)
}

fn spp(s: &RunSummary) -> u32 {
    s.models[0].spp
}

#[test]
fn a_preset_fills_the_open_knobs_and_the_report_names_it() {
    let (_d, p) = setup(
        r#"Pipeline(scene: "scene.ron", fabrics: { "cloth": (pattern: "pattern.ron") },
                   output: "out/q", cache: "out/cache", quality: Preview)"#,
    );
    let s = run(&p, None);
    let k = Quality::Preview.knobs();
    assert_eq!(knobs(&s), (k.resolution, Some(k.azimuths)));
    assert_eq!(spp(&s), k.spp);
    assert!(
        s.report.contains(&Quality::Preview.report_line()),
        "{}",
        s.report
    );
    // Draft turns shadowing off: no precompute at all.
    let s = run(&p, Some(Quality::Draft));
    let k = Quality::Draft.knobs();
    assert_eq!(knobs(&s), (k.resolution, None));
    assert_eq!(spp(&s), k.spp);
    assert!(s.report.contains("quality Draft"), "{}", s.report);
}

#[test]
fn what_the_pipeline_states_wins_over_the_preset() {
    let (_d, p) = setup(
        r#"Pipeline(scene: "scene.ron", fabrics: { "cloth": (pattern: "pattern.ron", resolution: 32) },
                   precompute: (azimuths: 8, ag_size: (4, 8), ag_texels: 8),
                   render: (spp: 3), output: "out/q", cache: "out/cache", quality: Final)"#,
    );
    let s = run(&p, None);
    assert_eq!(knobs(&s), (32, Some(8)));
    assert_eq!(spp(&s), 3);
    // A different preset is a different render, even where it changes no stage input.
    let again = run(&p, Some(Quality::Preview));
    assert!(
        again.models[0].computed,
        "the render under another preset was reused"
    );
    let same = run(&p, Some(Quality::Preview));
    assert!(!same.models[0].computed);
}

#[test]
fn the_reference_preset_renders_the_explicit_model() {
    let (_d, p) = setup(
        r#"Pipeline(scene: "scene.ron", fabrics: { "cloth": (pattern: "pattern.ron", resolution: 32) },
                   render: (spp: 2), output: "out/q", cache: "out/cache", quality: Reference)"#,
    );
    let s = run(&p, None);
    assert_eq!(
        knobs(&s),
        (32, None),
        "no precompute for the explicit model"
    );
    assert!(s.report.contains("explicit reference"), "{}", s.report);
}

#[test]
fn presets_parse_by_name() {
    for q in Quality::ALL {
        assert_eq!(Quality::parse(&q.name().to_lowercase()), Some(q));
    }
    assert_eq!(Quality::parse("superb"), None);
}

/// The presets table of `docs/trade.md` states each preset's knobs and error band as the code
/// has them (the numbers come from the measured sweep; this keeps the two from drifting).
#[test]
fn docs_trade_md_lists_the_presets_as_the_code_has_them() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/trade.md");
    let md = std::fs::read_to_string(&path).unwrap();
    for q in Quality::ALL {
        let line = md
            .lines()
            .find(|l| l.starts_with(&format!("| {} |", q.name())))
            .unwrap_or_else(|| panic!("docs/trade.md has no presets row for {}", q.name()));
        let k = q.knobs();
        assert!(line.contains(&format!("{}²", k.resolution)), "{line}");
        assert!(line.contains(&format!("{} spp", k.spp)), "{line}");
        let vis = match (k.explicit, k.visibility) {
            (true, _) => "explicit",
            (false, None) => "visibility off",
            (false, Some(false)) => "ASG",
            (false, Some(true)) => "exact",
        };
        assert!(line.contains(vis), "{line}");
        for (l, lo, hi) in q.band() {
            let band = format!("{l} {lo:.0}–{hi:.0} %");
            assert!(line.contains(&band), "{line} lacks {band}");
        }
    }
}
