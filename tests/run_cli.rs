//! `clothc run` and `clothc render BUNDLE` from the command line: a tiny pipeline end to end,
//! the cache message on a rerun, a bundle in the built-in swatch scene, and bad input (exit 1,
//! a message naming the file and field, no panic).

mod cli;

use cli::clothc;
use std::process::Output;

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

const PATTERN: &str =
    r#"Woven(weave: Twill(over: 2, under: 1), output: (resolution: 32, supersampling: 1))"#;

const SCENE: &str = r#"Scene(
    camera: (from: (0, 0, 2), to: (0, 0, 0), fov: 30, fov_axis: X),
    film: (width: 16, height: 12, spp: 2),
    materials: { "cloth": Cloth(repeat: (10, 10)) },
    shapes: [ (shape: Rectangle(width: 1, height: 1), material: "cloth") ],
    lights: [ Constant(radiance: (1, 1, 1)) ],
)"#;

const PIPELINE: &str = r#"Pipeline(
    scene: "scene.ron",
    fabrics: { "cloth": (pattern: "twill.ron") },
    precompute: (azimuths: 8, ag_size: (4, 8), ag_texels: 8),
    output: "out/tiny",
    cache: "out/cache",
)"#;

#[test]
fn a_pipeline_runs_then_reuses_its_cache() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(d.join("twill.ron"), PATTERN).unwrap();
    std::fs::write(d.join("scene.ron"), SCENE).unwrap();
    std::fs::write(d.join("tiny.ron"), PIPELINE).unwrap();
    let o = clothc(d, &["run", "tiny.ron"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(
        out.contains("model report") && out.contains("Pre (A_G)"),
        "{out}"
    );
    assert!(d.join("out/tiny/image.png").is_file());
    let o = clothc(d, &["run", "tiny.ron"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(
        out.contains("compile cloth: cached") && out.contains("render: up to date"),
        "{out}"
    );
    for line in out
        .lines()
        .filter(|l| l.starts_with("compile ") || l.starts_with("precompute "))
    {
        assert!(
            line.contains("cached"),
            "nothing should be computed again: {line}"
        );
    }
}

#[test]
fn a_bundle_renders_in_the_swatch_scene() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(d.join("twill.ron"), PATTERN).unwrap();
    let o = clothc(d, &["compile", "twill.ron", "-o", "twill.bundle"]);
    assert!(o.status.success(), "{:?}", text(&o));
    let o = clothc(
        d,
        &[
            "render",
            "twill.bundle",
            "--lighting",
            "back",
            "--spp",
            "1",
            "--width",
            "24",
            "--height",
            "16",
            "-o",
            "swatch",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(d.join("swatch/image.exr").is_file() && d.join("swatch/image.png").is_file());
    assert!(out.contains("precompute cloth"), "{out}");
    // The scene it used is there to read.
    assert!(d.join("out/cache/scenes/swatch-back.ron").is_file());
    // A bundle's output is a directory: an image file name is refused, nothing written.
    let o = clothc(
        d,
        &["render", "twill.bundle", "--spp", "1", "-o", "swatch.exr"],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("-o swatch.exr") && err.contains("directory"),
        "{err}"
    );
    assert!(!d.join("swatch.exr").exists());
    // --lighting belongs to bundles.
    std::fs::write(d.join("scene.ron"), SCENE).unwrap();
    let o = clothc(d, &["render", "scene.ron", "--lighting", "front"]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--lighting") && err.contains("scene file"),
        "{err}"
    );
}

#[test]
fn bad_pipelines_fail_cleanly() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(d.join("scene.ron"), SCENE).unwrap();
    std::fs::write(d.join("p.ron"), PIPELINE).unwrap();
    for (args, want) in [
        (vec!["run", "p.ron"], "twill.ron"),
        (vec!["run", "missing.ron"], "missing.ron"),
    ] {
        let o = clothc(d, &args);
        let (_, err) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.starts_with("error: ") && err.contains(want), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// `--quality` takes a preset by name (the model report names it) and refuses an unknown one
/// with the presets listed; `clothc trade` names a missing spec.
#[test]
fn quality_presets_and_trade_from_the_command_line() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(d.join("twill.ron"), PATTERN).unwrap();
    std::fs::write(d.join("scene.ron"), SCENE).unwrap();
    std::fs::write(d.join("tiny.ron"), PIPELINE).unwrap();
    let o = clothc(d, &["run", "tiny.ron", "--quality", "draft"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(out.contains("quality Draft"), "{out}");
    let o = clothc(d, &["run", "tiny.ron", "--quality", "superb"]);
    let (out, err) = text(&o);
    assert!(!o.status.success(), "{out}{err}");
    assert!(
        err.contains("superb") && err.contains("draft, preview, final, reference"),
        "{err}"
    );
    let o = clothc(d, &["trade", "missing.ron"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}{err}");
    assert!(
        err.contains("missing.ron") && !err.contains("panicked"),
        "{err}"
    );
}

/// `clothc figure --check`'s options are refused without `--check`, and its bad values are
/// named (no render is started for any of these).
#[test]
fn figure_check_options_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    for (args, want) in [
        (
            &["figure", "x.png", "p.ron", "--size", "64"][..],
            "--size is an option of `clothc figure --check`",
        ),
        (
            &["figure", "x.png", "p.ron", "--sabotage", "plies"][..],
            "--sabotage is an option of `clothc figure --check`",
        ),
        (
            &["figure", "--check", "--claims", "9"][..],
            "there is no claim 9",
        ),
        (
            &["figure", "--check", "--sabotage", "nope"][..],
            "expected transmission, shadowing or plies",
        ),
        (
            &["figure", "x.png", "--check"][..],
            "cannot be used with '--check'",
        ),
    ] {
        let o = clothc(dir.path(), args);
        let (_, err) = text(&o);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
