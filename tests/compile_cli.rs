//! `clothc compile`, `inspect` and `preview` from the command line: good runs, the cache, and
//! every kind of bad input (error text, exit status, no panic, nothing half-written).

mod cli;

use cli::clothc;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// Runs a compile that must fail; returns stderr after checking the exit status, that nothing
/// panicked and that no bundle or temporary directory was left.
fn fails(dir: &Path, args: &[&str]) -> String {
    let before: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let out = clothc(dir, args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(
        out.status.code(),
        Some(1),
        "exit status for {args:?}: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.starts_with("error: "), "{err}");
    let after: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(before, after, "a failed compile left files behind");
    err
}

fn pattern(dir: &Path, text: &str) -> &'static str {
    std::fs::write(dir.join("p.ron"), text).unwrap();
    "p.ron"
}

#[test]
fn malformed_ron_names_file_line_column_and_what_was_expected() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(t.path(), "Woven(\n    weave: Twill(over: 2 under: 1),\n)\n");
    let e = fails(t.path(), &["compile", p, "-o", "x.bundle"]);
    assert!(e.contains("p.ron:2:26"), "{e}");
    assert!(e.contains("weave"), "field named: {e}");
    assert!(e.to_lowercase().contains("expected"), "{e}");
    assert!(
        e.contains("| ") && e.contains('^'),
        "source line shown: {e}"
    );
}

#[test]
fn unknown_fields_and_variants_list_the_choices() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(t.path(), "Woven(\n  warp: (plys: 3),\n)\n");
    let e = fails(t.path(), &["compile", p]);
    assert!(
        e.contains("p.ron:2:") && e.contains("unknown field `plys`") && e.contains("`plies`"),
        "{e}"
    );
    let p = pattern(t.path(), "Woven(weave: Herringbone)");
    let e = fails(t.path(), &["compile", p]);
    assert!(
        e.contains("unknown variant `Herringbone`") && e.contains("`Twill`"),
        "{e}"
    );
}

#[test]
fn out_of_range_values_name_parameter_value_and_range() {
    let t = tempfile::tempdir().unwrap();
    let cases = [
        (
            "Woven(warp: (plies: 0))",
            "warp.plies: 0 is out of range",
            "[1, 8]",
        ),
        (
            "Woven(weft: (plies: 9))",
            "weft.plies: 9 is out of range",
            "[1, 8]",
        ),
        (
            "Woven(warp: (ply_twist: 90.0))",
            "warp.ply_twist: 90 is out of range",
            "[0, 90)",
        ),
        (
            "Woven(warp: (fiber_twist: -5.0))",
            "warp.fiber_twist: -5 is out of range",
            "[0, 90)",
        ),
        (
            "Woven(warp: (width: -0.2))",
            "warp.width: -0.2 is out of range",
            "(0,",
        ),
        (
            "Woven(output: (resolution: 0))",
            "output.resolution: 0 is out of range",
            "[1, 16384]",
        ),
        (
            "Woven(output: (resolution: 20000))",
            "output.resolution: 20000 is out of range",
            "[1, 16384]",
        ),
        (
            "Woven(output: (supersampling: 3))",
            "supersampling must be a perfect square",
            "1, 4, 9",
        ),
        (
            "Woven(warp: (appearance: (sigma: 0.0)))",
            "warp.appearance.sigma: 0 is out of range",
            "(0, 1]",
        ),
        (
            "Woven(weave: Satin(shafts: 6, step: 2))",
            "satin step 2 does not work with 6 shafts",
            "share no factor",
        ),
    ];
    for (src, msg, range) in cases {
        let p = pattern(t.path(), src);
        let e = fails(t.path(), &["compile", p]);
        assert!(e.contains("p.ron:1:"), "{src}: {e}");
        assert!(e.contains(msg) && e.contains(range), "{src}: {e}");
    }
}

#[test]
fn yarns_wider_than_their_spacing_allows_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(
        t.path(),
        "Woven(\n  warp: (spacing: Pitch(0.5), width: 0.6),\n)",
    );
    let e = fails(t.path(), &["compile", p]);
    assert!(e.contains("p.ron:2:") && e.contains("warp.width"), "{e}");
    assert!(
        e.contains("0.6 mm is wider than its spacing allows") && e.contains("pitch of 0.5 mm"),
        "{e}"
    );
}

#[test]
fn bad_command_line_overrides_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(t.path(), "Woven()");
    let e = fails(t.path(), &["compile", p, "--resolution", "0"]);
    assert!(
        e.contains("--resolution: 0 is out of range") && e.contains("[1, 16384]"),
        "{e}"
    );
    let e = fails(t.path(), &["compile", p, "--resolution", "16385"]);
    assert!(e.contains("16385 is out of range"), "{e}");
    let e = fails(t.path(), &["compile", p, "--supersampling", "5"]);
    assert!(e.contains("--supersampling: 5 is not allowed"), "{e}");
}

#[test]
fn malformed_wif_names_section_and_line() {
    let t = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(repo().join("tests/wif/54235plain.wif")).unwrap();
    std::fs::write(
        t.path().join("d.wif"),
        good.replace("[TREADLING]\n1=1", "[TREADLING]\n1=7"),
    )
    .unwrap();
    let e = fails(t.path(), &["compile", "d.wif"]);
    assert!(
        e.contains("d.wif:") && e.contains("[TREADLING]") && e.contains("treadle 7"),
        "{e}"
    );
    let line = good.lines().position(|l| l == "[TREADLING]").unwrap() + 2;
    assert!(e.contains(&format!("d.wif:{line}:")), "line {line}: {e}");
    std::fs::write(
        t.path().join("e.wif"),
        "[WIF]\nVersion=1.1\n[WEAVING]\nShafts=two\n",
    )
    .unwrap();
    let e = fails(t.path(), &["compile", "e.wif"]);
    assert!(
        e.contains("e.wif:4:")
            && e.contains("[WEAVING]")
            && e.contains("Shafts=`two`: expected a number"),
        "{e}"
    );
}

#[test]
fn missing_files_are_named() {
    let t = tempfile::tempdir().unwrap();
    let e = fails(t.path(), &["compile", "nowhere.ron"]);
    assert!(
        e.contains("nowhere.ron: cannot read the file: no such file"),
        "{e}"
    );
    let p = pattern(t.path(), "Woven(\n  draft: Wif(\"drafts/none.wif\"),\n)");
    let e = fails(t.path(), &["compile", p]);
    assert!(
        e.contains("none.wif: cannot read the file: no such file"),
        "{e}"
    );
    assert!(
        e.contains("p.ron:2:") && e.contains("referenced here"),
        "{e}"
    );
    let e = fails(t.path(), &["inspect", "no.bundle"]);
    assert!(e.contains("not a clothc bundle"), "{e}");
}

#[test]
fn compile_caches_by_content_hash_and_inspect_and_preview_work() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(
        t.path(),
        "Woven(weave: Twill(over: 2, under: 1), output: (resolution: 32))",
    );
    let run = |args: &[&str]| {
        let o = clothc(t.path(), args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let first = run(&["compile", p, "-o", "t.bundle"]);
    assert!(first.starts_with("compiled "), "{first}");
    let second = run(&["compile", p, "-o", "t.bundle"]);
    assert!(second.starts_with("up to date"), "{second}");
    assert!(run(&["compile", p, "-o", "t.bundle", "--force"]).starts_with("compiled "));
    assert!(run(&["compile", p, "-o", "t.bundle", "--resolution", "16"]).starts_with("compiled "));
    pattern(
        t.path(),
        "Woven(weave: Twill(over: 2, under: 1), output: (resolution: 16), warp: (plies: 2))",
    );
    assert!(
        run(&["compile", p, "-o", "t.bundle", "--resolution", "16"]).starts_with("compiled "),
        "an edit rebuilds"
    );
    let info = run(&["inspect", "t.bundle"]);
    assert!(
        info.contains("resolution 16×16")
            && info.contains("front.tangent")
            && info.contains("2 plies"),
        "{info}"
    );
    let sheet = run(&["preview", "t.bundle", "-o", "sheet.png"]);
    assert!(sheet.contains("sheet.png"), "{sheet}");
    let png = std::fs::read(t.path().join("sheet.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // The default output goes to out/NAME.bundle.
    assert!(run(&["compile", p]).contains("out/p.bundle"));
}

#[test]
fn bad_knit_charts_and_gauges_are_explained() {
    let t = tempfile::tempdir().unwrap();
    let cases = [
        (
            "Knit(\n  chart: Rows([\"KKPP\", \"KKP\"]),\n)",
            "p.ron:2:",
            "row 2 has 3 stitches, but row 1 has 4",
        ),
        (
            "Knit(\n  chart: Rows([\"KKPP\", \"KPXP\"]),\n)",
            "p.ron:2:",
            "row 2, column 3: unknown symbol 'X'",
        ),
        (
            "Knit(\n  chart: Rows([\"KKPPKK\", \"KKC6F\"]),\n)",
            "p.ron:2:",
            "C6F needs 6 stitches but only 4 remain in the 6-stitch chart",
        ),
        (
            "Knit(\n  gauge: PerTenCm(stitches: 40.0, rows: 30.0),\n  yarn: (diameter: 1.1),\n)",
            "p.ron:2:",
            "cannot hold a 1.1 mm yarn",
        ),
        (
            "Knit(yarn: (plies: 0))",
            "p.ron:1:",
            "yarn.plies: 0 is out of range",
        ),
        (
            "Knit(chart: Ribbing(2))",
            "p.ron:1:",
            "unknown variant `Ribbing`",
        ),
    ];
    for (src, at, msg) in cases {
        let p = pattern(t.path(), src);
        let e = fails(t.path(), &["compile", p]);
        assert!(e.contains(at) && e.contains(msg), "{src}: {e}");
    }
}

#[test]
fn bad_colourwork_is_explained() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(
        t.path(),
        "Knit(\n  colorwork: (palette: {\"R\": (1.0, 0.0, 0.0)}, rows: [\"RR\", \"RQ\"]),\n)",
    );
    let e = fails(t.path(), &["compile", p]);
    assert!(
        e.contains("p.ron:2:") && e.contains("row 2, column 2: `Q` is not in the palette (`R`)"),
        "{e}"
    );
    let p = pattern(
        t.path(),
        "Knit(colorwork: (palette: {\"Red\": (1.0, 0.0, 0.0)}, rows: [\"R\"]))",
    );
    let e = fails(t.path(), &["compile", p]);
    assert!(
        e.contains("palette name `Red` must be a single character"),
        "{e}"
    );
}

#[test]
fn an_interrupted_compile_leaves_no_bundle_a_later_run_would_trust() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(
        t.path(),
        "Woven(weave: Twill(over: 2, under: 1), output: (resolution: 2048))",
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_clothc"))
        .args(["compile", p, "-o", "k.bundle"])
        .current_dir(t.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(400));
    let _ = child.kill();
    let _ = child.wait();
    let dest = t.path().join("k.bundle");
    // Killed mid-way there is no bundle; had it finished, the bundle is whole.
    if dest.exists() {
        assert!(clothc_bundle::read_map_bundle(&dest).is_ok());
    }
    let o = clothc(
        t.path(),
        &["compile", p, "-o", "k.bundle", "--resolution", "16"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(clothc_bundle::read_map_bundle(&dest).is_ok());
    let left: Vec<String> = std::fs::read_dir(t.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "temporary directories left: {left:?}");
}

#[test]
fn non_ascii_text_and_existing_outputs_are_handled() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(
        t.path(),
        "Woven(\n  name: \"Über-Köper ü\",\n  warp: (width: 0.6),\n)",
    );
    let e = fails(t.path(), &["compile", p]);
    assert!(
        e.contains("p.ron:3:") && e.contains("wider than its spacing allows"),
        "{e}"
    );
    // -o naming an ordinary directory (or file) is refused and its content kept.
    std::fs::create_dir_all(t.path().join("mine/sub")).unwrap();
    std::fs::write(t.path().join("mine/sub/notes.txt"), "precious").unwrap();
    let p = pattern(t.path(), "Woven(output: (resolution: 8))");
    let e = fails(t.path(), &["compile", p, "-o", "mine"]);
    assert!(
        e.contains("is not a clothc bundle") && e.contains("refusing to replace"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(t.path().join("mine/sub/notes.txt")).unwrap(),
        "precious"
    );
}

#[test]
fn oversized_or_non_finite_inputs_are_refused_early() {
    let t = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(repo().join("tests/wif/54235plain.wif")).unwrap();
    let cases = [
        (
            good.replace("[WARP]\nThreads=2", "[WARP]\nThreads=1000000000"),
            "1000000000 threads are out of range",
        ),
        (
            good.replace("1=0,102,0", "1=nan,102,0"),
            "colour components must be finite",
        ),
        (
            good.replace("Spacing=0.0185", "Spacing=1e38"),
            "out of range, a thread's spacing must be at most 100 mm",
        ),
        (
            good.replace("Treadles=2", "Treadles=99999"),
            "treadles = 99999 is out of range",
        ),
    ];
    for (text, msg) in cases {
        std::fs::write(t.path().join("d.wif"), text).unwrap();
        let e = fails(t.path(), &["compile", "d.wif"]);
        assert!(e.contains("d.wif:") && e.contains(msg), "{msg}: {e}");
    }
    let p = pattern(t.path(), "Woven(warp: (spacing: Pitch(1e6)))");
    let e = fails(t.path(), &["compile", p]);
    assert!(e.contains("pitch of 1000000 mm: out of range"), "{e}");
    let p = pattern(
        t.path(),
        "Woven(yarns: {\"a\": (spacing: PerCm(1e-45))}, warp_sequence: [\"a\"])",
    );
    let e = fails(t.path(), &["compile", p]);
    assert!(
        e.contains("yarns.a.spacing") && e.contains("pitch of inf mm"),
        "{e}"
    );
    let seq: Vec<String> = (0..2048)
        .map(|k| format!("\"{}\"", if k % 2 == 0 { "warp" } else { "b" }))
        .collect();
    let src = format!(
        "Woven(yarns: {{\"b\": (color: (1.0, 0.0, 0.0))}}, warp_sequence: [{0}], weft_sequence: [{1}])",
        seq.join(","),
        seq.join(",").replace("warp", "weft")
    );
    let p = pattern(t.path(), &src);
    let e = fails(t.path(), &["compile", p]);
    assert!(e.contains("crossings are allowed"), "{e}");
    let p = pattern(t.path(), "Knit(\n  yarn: (compression: 0.0001),\n)");
    let e = fails(t.path(), &["compile", p]);
    assert!(
        e.contains("too wide for") && e.contains("yarn.compression"),
        "{e}"
    );
}

#[test]
fn preview_draws_the_precompute_sheet_too() {
    let t = tempfile::tempdir().unwrap();
    let p = pattern(
        t.path(),
        "Woven(weave: Twill(over: 2, under: 1), output: (resolution: 32))",
    );
    for args in [
        vec!["compile", p, "-o", "w.bundle"],
        vec!["precompute", "w.bundle"],
    ] {
        let o = clothc(t.path(), &args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let o = clothc(t.path(), &["preview", "w.bundle"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("w.sheet.png") && out.contains("w.pre.png"),
        "{out}"
    );
    let o = clothc(t.path(), &["preview", "w.pre", "-o", "only.png"]);
    assert!(o.status.success() && t.path().join("only.png").is_file());
}

/// A draft that bends the WIF specification compiles, says so on stderr, and keeps the warning
/// in the bundle, where `clothc inspect` shows it.
#[test]
fn wif_warnings_are_printed_kept_and_inspected() {
    let t = tempfile::tempdir().unwrap();
    let draft = repo().join("tests/wif/real/fiberworks_simple.wif");
    let out = clothc(
        t.path(),
        &[
            "compile",
            draft.to_str().unwrap(),
            "-o",
            "f.bundle",
            "--resolution",
            "32",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning: ")
            && err.contains("treadle 6 is tied up, but [WEAVING] declares Treadles=4"),
        "{err}"
    );
    let m = clothc_bundle::read_manifest(&t.path().join("f.bundle")).unwrap();
    assert_eq!(m.warnings.len(), 2, "{:?}", m.warnings);
    let out = clothc(t.path(), &["inspect", "f.bundle"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("warning    ") && text.contains("taking 6 treadles from the tie-up"),
        "{text}"
    );
}
