//! `clothc trade` end to end on a tiny sweep (seconds): the CSV's columns, the reference's own
//! setting falling to the noise floor, the cache reused on a rerun and after an interrupted
//! run, and located errors for bad specs.

use clothc_trade::{run_trade, TradeOptions, CSV_COLUMNS};
use std::path::{Path, PathBuf};

fn patterns() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../patterns")
}

fn write_spec(dir: &Path, grid: &str) -> PathBuf {
    let p = dir.join("tiny.ron");
    let text = format!(
        r#"Trade(
    fabrics: {{ "twill": "{}" }},
    lightings: [Front],
    film: (width: 32, height: 32),
    swatch_mm: 20,
    reference: (resolution: 32, spp: 32),
    grid: ({grid}),
)"#,
        patterns().join("twill-2-2.ron").display()
    );
    std::fs::write(&p, text).unwrap();
    p
}

fn opts(dir: &Path) -> TradeOptions {
    TradeOptions {
        output: dir.join("out"),
        jobs: 2,
        threads: 2,
        verbose: false,
    }
}

#[test]
fn a_tiny_sweep_measures_caches_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let grid = "model: [Meso, Explicit], resolution: [32], azimuths: [8], ag_size: [(8, 16)], spp: [8, 32]";
    let spec = write_spec(dir.path(), grid);
    let t = run_trade(&spec, &opts(dir.path())).unwrap();
    // 2 meso + 2 explicit settings and the three references (R2, R1, R1 single scattering),
    // 2 seeds each.
    assert_eq!(t.rows.len(), 4);
    assert_eq!((t.runs, t.runs_computed), (14, 14));
    let csv = std::fs::read_to_string(dir.path().join("out/trade.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_COLUMNS));
    assert_eq!(lines.count(), 4);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/trade.json")).unwrap())
            .unwrap();
    assert_eq!(json.as_array().map(Vec::len), Some(4));
    let png = image::open(dir.path().join("out/pareto.png")).unwrap();
    assert_eq!((png.width(), png.height()), (1200, 800));
    for r in &t.rows {
        assert!(r.total_s > 0.0 && r.render_s > 0.0, "{r:?}");
        assert!(
            r.errors.rel_rmse.is_finite() && r.errors.flip.is_finite(),
            "{r:?}"
        );
        assert!(r.cloth_mb > 0.0, "{r:?}");
        assert!(r.image.is_file());
    }
    // The reference's own setting (other seeds): its error is noise, which the estimate removes.
    let own = t
        .rows
        .iter()
        .find(|r| r.setting == "explicit-r32-s32")
        .unwrap();
    assert!(
        own.errors.rel_rmse < 0.5 * own.errors.noisy_rel_rmse,
        "noise floor: {:?}",
        own.errors
    );
    assert!(
        own.errors.mean_rel.iter().all(|m| m.abs() < 0.05),
        "{:?}",
        own.errors
    );

    // A rerun computes nothing; one more spp value computes only its two renders.
    let again = run_trade(&spec, &opts(dir.path())).unwrap();
    assert_eq!(again.runs_computed, 0);
    assert_eq!(
        again
            .rows
            .iter()
            .map(|r| r.errors.rel_rmse)
            .collect::<Vec<_>>(),
        t.rows.iter().map(|r| r.errors.rel_rmse).collect::<Vec<_>>()
    );
    let spec = write_spec(
        dir.path(),
        &grid.replace("spp: [8, 32]", "spp: [8, 16, 32]"),
    );
    let more = run_trade(&spec, &opts(dir.path())).unwrap();
    assert_eq!((more.rows.len(), more.runs_computed), (6, 4));
    // An interrupted run (its render never finished: no key) is the only one redone.
    let key = own.image.with_file_name("render.key");
    std::fs::remove_file(&key).unwrap();
    let resumed = run_trade(&spec, &opts(dir.path())).unwrap();
    assert_eq!(resumed.runs_computed, 1);
}

#[test]
fn a_spec_naming_a_missing_pattern_is_located() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.ron");
    std::fs::write(
        &p,
        "Trade(\n  fabrics: {\n    \"gone\": \"nowhere.ron\",\n  },\n)",
    )
    .unwrap();
    let e = run_trade(&p, &opts(dir.path())).unwrap_err().to_string();
    assert!(
        e.contains("bad.ron:3") && e.contains("fabrics[\"gone\"]"),
        "{e}"
    );
    std::fs::write(&p, "Trade(fabrics: {\"a\": \"a.ron\"}, grid: (knob: [1]))").unwrap();
    let e = run_trade(&p, &opts(dir.path())).unwrap_err().to_string();
    assert!(e.contains("bad.ron:1:") && e.contains("knob"), "{e}");
}
