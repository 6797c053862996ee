//! `clothc farm` on a real Slurm cluster (issue 20): a small pipeline farmed as 4 pieces
//! merges into the very bytes of `clothc run`; a failing piece stops the merge and `farm
//! status` says which piece and why; a piece killed with `scancel` while it runs is
//! resubmitted by `farm resume`, which completes the image, again byte for byte.
//!
//! It needs a cluster: `.ci/run` starts the one-node cluster of `../shared/tools/local-slurm`
//! and sets `SLURM_CONF`. By hand:
//!
//! ```sh
//! eval "$(bash ../shared/tools/local-slurm/start.sh)"
//! cargo test --release -p clothc --test farm_slurm -- --nocapture
//! bash ../shared/tools/local-slurm/stop.sh
//! ```
//!
//! Without `SLURM_CONF` or `sbatch` it says so and passes (the rest of the suite never needs
//! Slurm).

mod cli;

use cli::{clothc, ok, text};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const PATTERN: &str =
    r#"Woven(weave: Twill(over: 2, under: 1), output: (resolution: 64, supersampling: 1))"#;

// About 2–3 s a piece on one core, so a running piece can be caught and killed.
const SCENE: &str = r#"Scene(
    camera: (from: (0, 0.4, 2), to: (0, 0, 0), fov: 30, fov_axis: X),
    film: (width: 160, height: 120, spp: 640),
    materials: { "cloth": Cloth(repeat: (6, 6)) },
    shapes: [ (shape: Rectangle(width: 1, height: 1), material: "cloth") ],
    lights: [ Point(position: (1, 2, 2), intensity: (4, 4, 4)), Constant(radiance: (0.2, 0.2, 0.2)) ],
)"#;

fn pipeline(output: &str) -> String {
    format!(
        r#"Pipeline(
    scene: "scene.ron",
    fabrics: {{ "cloth": (pattern: "twill.ron") }},
    precompute: (azimuths: 16, ag_size: (8, 16), ag_texels: 16),
    output: "{output}",
    cache: "cache",
)"#
    )
}

fn status(dir: &Path) -> String {
    ok(clothc(dir, &["farm", "status", "farm.ron"]))
}

/// Polls `farm status` until `done` holds for it, at most `secs` seconds.
fn wait_for(dir: &Path, secs: u64, what: &str, done: impl Fn(&str) -> bool) -> String {
    let t0 = Instant::now();
    loop {
        let s = status(dir);
        if done(&s) {
            return s;
        }
        if t0.elapsed() > Duration::from_secs(secs) {
            let logs = std::fs::read_dir(dir.join("farm-out/farm/logs"))
                .map(|rd| {
                    rd.flatten()
                        .map(|e| {
                            format!(
                                "--- {}\n{}",
                                e.path().display(),
                                std::fs::read_to_string(e.path()).unwrap_or_default()
                            )
                        })
                        .collect::<Vec<_>>()
                        .join("\n")
                })
                .unwrap_or_default();
            panic!("timed out after {secs} s waiting for {what}:\n{s}\n{logs}");
        }
        std::thread::sleep(Duration::from_millis(300));
    }
}

fn slurm_field(job: &str, key: &str) -> String {
    let o = Command::new("scontrol")
        .args(["-o", "show", "job", job])
        .output()
        .expect("scontrol runs");
    String::from_utf8_lossy(&o.stdout)
        .split_whitespace()
        .find_map(|w| w.strip_prefix(&format!("{key}=")).map(str::to_string))
        .unwrap_or_default()
}

fn array_id(dir: &Path, round: usize) -> String {
    let s = std::fs::read_to_string(dir.join("farm-out/farm/farm.ron")).unwrap();
    s.split("array: ")
        .nth(round + 1)
        .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next())
        .unwrap_or_else(|| panic!("no array {round} in farm.ron:\n{s}"))
        .to_string()
}

#[test]
fn farmed_pieces_merge_to_the_run_bytes_and_resume_after_failures() {
    if std::env::var_os("SLURM_CONF").is_none()
        || Command::new("sbatch").arg("--version").output().is_err()
    {
        println!(
            "skipped: no Slurm cluster here (SLURM_CONF unset or no sbatch); .ci/run starts one with ../shared/tools/local-slurm"
        );
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(d.join("twill.ron"), PATTERN).unwrap();
    std::fs::write(d.join("scene.ron"), SCENE).unwrap();
    std::fs::write(d.join("run.ron"), pipeline("run-out")).unwrap();
    std::fs::write(d.join("farm.ron"), pipeline("farm-out")).unwrap();
    ok(clothc(d, &["run", "run.ron", "--threads", "2"]));
    let want = std::fs::read(d.join("run-out/image.exr")).unwrap();
    let image = d.join("farm-out/image.exr");

    // 1. Four pieces, nothing going wrong.
    let s = ok(clothc(d, &["farm", "farm.ron", "--slurm", "--pieces", "4"]));
    assert!(s.contains("submitted farm (4 pieces of 640 spp)"), "{s}");
    let s = wait_for(d, 180, "the merge", |s| s.contains("image    done"));
    assert_eq!(s.matches(" done\n").count(), 4, "{s}");
    assert!(
        std::fs::read(&image).unwrap() == want,
        "the farmed image differs from clothc run's"
    );
    assert!(
        std::fs::read(d.join("farm-out/image.png")).unwrap()
            == std::fs::read(d.join("run-out/image.png")).unwrap()
    );
    assert!(d.join("farm-out/report.txt").is_file() && d.join("farm-out/timings.md").is_file());

    // 2. Piece 1 cannot write its file (a directory in its way), piece 3 is killed while it
    //    runs: the merge must not run, and status says why.
    std::fs::remove_dir_all(d.join("farm-out")).unwrap();
    std::fs::create_dir_all(d.join("farm-out/pieces/piece-1-of-4.exr")).unwrap();
    ok(clothc(d, &["farm", "farm.ron", "--slurm", "--pieces", "4"]));
    let array = array_id(d, 0);
    let task3 = format!("{array}_3");
    let t0 = Instant::now();
    loop {
        match slurm_field(&task3, "JobState").as_str() {
            "RUNNING" => break,
            "PENDING" | "" if t0.elapsed() < Duration::from_secs(120) => {
                std::thread::sleep(Duration::from_millis(50))
            }
            other => {
                panic!("piece 3 was never caught running (state {other:?}): make the scene slower")
            }
        }
    }
    let o = Command::new("scancel").arg(&task3).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let s = wait_for(d, 180, "the merge to be cancelled", |s| {
        s.contains("merge") && s.contains("it did not run")
    });
    let line = |k: u32| {
        s.lines()
            .find(|l| l.trim_start().starts_with(&format!("piece {k} ")))
            .unwrap_or_default()
            .to_string()
    };
    assert!(
        line(1).contains("failed: failed (exit 1:0)") && line(1).contains("piece-1-of-4.exr"),
        "{s}"
    );
    assert!(line(3).contains("failed: cancelled"), "{s}");
    assert!(
        line(0).ends_with("done") && line(2).ends_with("done"),
        "{s}"
    );
    assert!(s.contains("because a piece it waits for failed"), "{s}");
    assert!(!image.exists(), "the merge ran although a piece failed");

    // 3. Resume: only pieces 1 and 3 again, then the merge; the same bytes.
    std::fs::remove_dir(d.join("farm-out/pieces/piece-1-of-4.exr")).unwrap();
    let r = ok(clothc(d, &["farm", "resume", "farm.ron"]));
    assert!(r.contains("resubmitted pieces 1,3"), "{r}");
    wait_for(d, 180, "the resumed merge", |s| s.contains("image    done"));
    assert!(
        std::fs::read(&image).unwrap() == want,
        "the resumed image differs from clothc run's"
    );
    let r = ok(clothc(d, &["farm", "resume", "farm.ron"]));
    assert!(r.contains("nothing to resume"), "{r}");
}
