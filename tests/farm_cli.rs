//! The farm's pieces without a cluster: `clothc run --prepare`, `--piece K/N` and
//! `--merge-pieces N` give `clothc run`'s image bytes; `clothc farm --dry-run` prints the job
//! scripts; and bad input (`--pieces 0`, more pieces than samples, a local cache, stale or
//! missing pieces, no farm yet) is a clear error or warning, with nothing written.

mod cli;

use cli::{fails, ok};
use std::path::Path;
use std::process::{Command, Output};

/// `clothc args` in `dir`, with no Slurm cluster in its environment (these tests need none).
fn clothc(dir: &Path, args: &[&str]) -> Output {
    cli::command(dir, args)
        .env_remove("SLURM_CONF")
        .output()
        .expect("clothc runs")
}

const PATTERN: &str =
    r#"Woven(weave: Twill(over: 2, under: 1), output: (resolution: 32, supersampling: 1))"#;

const SCENE: &str = r#"Scene(
    camera: (from: (0, 0.4, 2), to: (0, 0, 0), fov: 30, fov_axis: X),
    film: (width: 40, height: 28, spp: 36, variance: true),
    materials: { "cloth": Cloth(repeat: (6, 6)) },
    shapes: [ (shape: Rectangle(width: 1, height: 1), material: "cloth") ],
    lights: [ Point(position: (1, 2, 2), intensity: (4, 4, 4)), Constant(radiance: (0.2, 0.2, 0.2)) ],
)"#;

fn pipeline(output: &str, cache: &str) -> String {
    format!(
        r#"Pipeline(
    scene: "scene.ron",
    fabrics: {{ "cloth": (pattern: "twill.ron") }},
    precompute: (azimuths: 8, ag_size: (4, 8), ag_texels: 8),
    output: "{output}",
    cache: "{cache}",
)"#
    )
}

fn setup(d: &Path) {
    std::fs::write(d.join("twill.ron"), PATTERN).unwrap();
    std::fs::write(d.join("scene.ron"), SCENE).unwrap();
    std::fs::write(d.join("run.ron"), pipeline("run-out", "cache")).unwrap();
    std::fs::write(d.join("p.ron"), pipeline("p-out", "cache2")).unwrap();
}

#[test]
fn pieces_of_a_pipeline_merge_to_the_run_bytes() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    setup(d);
    ok(clothc(d, &["run", "run.ron", "--threads", "2"]));
    let s = ok(clothc(d, &["run", "p.ron", "--prepare"]));
    assert!(s.contains("prepared: 2 stage(s) computed"), "{s}");
    assert!(!d.join("p-out/image.exr").exists());
    // Out of order, on different thread counts, one piece twice (kept: it is up to date).
    for (k, threads) in [(2, "1"), (0, "2"), (1, "2"), (2, "2")] {
        let s = ok(clothc(
            d,
            &[
                "run",
                "p.ron",
                "--piece",
                &format!("{k}/3"),
                "--threads",
                threads,
            ],
        ));
        assert!(s.contains(&format!("piece {k} of 3")), "{s}");
    }
    assert!(!d.join("p-out/image.exr").exists() && !d.join("p-out/report.txt").exists());
    let s = ok(clothc(d, &["run", "p.ron", "--merge-pieces", "3"]));
    assert!(s.contains("merged 3 pieces"), "{s}");
    for f in ["image.exr", "image.png"] {
        assert!(
            std::fs::read(d.join("p-out").join(f)).unwrap()
                == std::fs::read(d.join("run-out").join(f)).unwrap(),
            "{f} differs"
        );
    }
    assert!(d.join("p-out/report.txt").is_file() && d.join("p-out/timings.json").is_file());

    // A piece made before the inputs changed is refused by the merge.
    std::fs::write(d.join("scene.ron"), SCENE.replace("(4, 4, 4)", "(5, 5, 5)")).unwrap();
    let e = fails(clothc(d, &["run", "p.ron", "--merge-pieces", "3"]));
    assert!(
        e.contains("piece-0-of-3.exr is a piece of another render"),
        "{e}"
    );
    let e = fails(clothc(d, &["run", "p.ron", "--merge-pieces", "2"]));
    assert!(e.contains("pieces 0, 1 of 2 missing"), "{e}");
}

#[test]
fn pieces_of_a_pipeline_with_several_models_merge_per_model() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    setup(d);
    let two = |out: &str| {
        pipeline(out, "cache").replace("    output:", "    models: [Clothc, Irawan],\n    output:")
    };
    std::fs::write(d.join("a.ron"), two("a-out")).unwrap();
    std::fs::write(d.join("b.ron"), two("b-out")).unwrap();
    ok(clothc(d, &["run", "a.ron", "--threads", "2"]));
    for k in 0..2 {
        let s = ok(clothc(d, &["run", "b.ron", "--piece", &format!("{k}/2")]));
        assert!(s.contains(&format!("render irawan: piece {k} of 2")), "{s}");
    }
    ok(clothc(d, &["run", "b.ron", "--merge-pieces", "2"]));
    for m in ["clothc", "irawan"] {
        let f = format!("{m}/image.exr");
        assert!(
            std::fs::read(d.join("a-out").join(&f)).unwrap()
                == std::fs::read(d.join("b-out").join(&f)).unwrap(),
            "{m}: the merged image differs"
        );
    }
}

#[test]
fn farm_dry_run_and_bad_input() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    setup(d);
    let s = ok(clothc(
        d,
        &[
            "farm",
            "p.ron",
            "--slurm",
            "--pieces",
            "5",
            "--partition",
            "debug",
            "--dry-run",
        ],
    ));
    for want in [
        "p-out/farm/prepare.sh ----",
        "#SBATCH --partition=debug",
        "--prepare --threads 1",
        "--piece \"$SLURM_ARRAY_TASK_ID/5\"",
        "--merge-pieces 5",
        "--array=0-4",
        "--dependency=afterok:$A",
        // The cache is under the temporary directory: plainly local.
        "warning: the cache",
        "looks local to this machine",
    ] {
        assert!(s.contains(want), "no {want:?} in:\n{s}");
    }
    assert!(!d.join("p-out").exists(), "a dry run wrote something");
    let e = fails(clothc(d, &["farm", "p.ron", "--slurm", "--pieces", "0"]));
    assert!(e.contains("--pieces 0"), "{e}");
    let e = fails(clothc(d, &["farm", "p.ron", "--slurm", "--pieces", "6"]));
    assert!(e.contains("at most 5 pieces"), "{e}");
    let e = fails(clothc(d, &["farm", "p.ron", "--pieces", "2"]));
    assert!(e.contains("--slurm"), "{e}");
    // No Slurm on PATH: a clear error, no state file a status would trust.
    let o = Command::new(env!("CARGO_BIN_EXE_clothc"))
        .args(["farm", "p.ron", "--slurm", "--pieces", "2"])
        .current_dir(d)
        .env("PATH", "")
        .output()
        .unwrap();
    let e = fails(o);
    assert!(
        e.contains("`sbatch` was not found") && e.contains("--dry-run"),
        "{e}"
    );
    assert!(!d.join("p-out/farm/farm.ron").exists());
    let e = fails(clothc(d, &["farm", "status", "p.ron"]));
    assert!(e.contains("was not farmed from here"), "{e}");
    let e = fails(clothc(d, &["farm", "missing.ron", "--slurm", "--dry-run"]));
    assert!(e.contains("missing.ron"), "{e}");
    let e = fails(clothc(d, &["run", "p.ron", "--piece", "3/3"]));
    assert!(e.contains("numbered 0..3"), "{e}");
    let e = fails(clothc(d, &["run", "p.ron", "--piece", "0/0"]));
    assert!(e.contains("at least 1"), "{e}");
    let e = fails(clothc(
        d,
        &["run", "p.ron", "--piece", "1/2", "--merge-pieces", "2"],
    ));
    assert!(e.contains("cannot be used with"), "{e}");
}
