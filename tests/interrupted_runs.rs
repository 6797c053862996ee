//! `clothc run` killed at chosen moments (SIGKILL: no chance to clean up), then run again:
//! the rerun's image must be byte-identical to a clean run's, whatever the killed process
//! left behind, so no temporary leftover is ever taken for a result. And Ctrl-C (SIGINT)
//! during the render writes the documented partial image (docs/robustness.md).
//!
//! The kill moments are spread evenly over each stage's window in a clean run (compile,
//! precompute, render: from one cache entry's appearance to the next, watched in the clean
//! run), `CLOTHC_KILL_TRIALS` per stage (default 8, CI's reduced size; the figures in
//! docs/robustness.md are from 20).

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const PATTERN: &str =
    r#"Woven(weave: Twill(over: 2, under: 1), output: (resolution: 256, supersampling: 4))"#;

const SCENE: &str = r#"Scene(
    camera: (from: (0, 0.4, 2), to: (0, 0, 0), fov: 30, fov_axis: X),
    film: (width: 64, height: 48, spp: 24),
    materials: { "cloth": Cloth(repeat: (6, 6)) },
    shapes: [ (shape: Rectangle(width: 1, height: 1), material: "cloth") ],
    lights: [ Point(position: (1, 2, 2), intensity: (4, 4, 4)), Constant(radiance: (0.2, 0.2, 0.2)) ],
)"#;

const PIPELINE: &str = r#"Pipeline(
    scene: "scene.ron",
    fabrics: { "cloth": (pattern: "twill.ron") },
    precompute: (azimuths: 32, ag_size: (8, 16), ag_texels: 16),
    output: "out",
    cache: "cache",
)"#;

fn setup(dir: &Path) {
    std::fs::write(dir.join("twill.ron"), PATTERN).unwrap();
    std::fs::write(dir.join("scene.ron"), SCENE).unwrap();
    std::fs::write(dir.join("p.ron"), PIPELINE).unwrap();
}

fn spawn(dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_clothc"))
        .args(["run", "p.ron", "--threads", "2"])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("clothc starts")
}

fn output(c: Child) -> (bool, String) {
    let o = c.wait_with_output().expect("clothc runs");
    (
        o.status.success(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

/// The seconds of the stage table's last row: compile, A_G, V, render.
fn stage_seconds(out: &str) -> [f64; 4] {
    let row = out
        .lines()
        .rfind(|l| l.starts_with("| p |"))
        .unwrap_or_else(|| panic!("no stage table:\n{out}"));
    let v: Vec<f64> = row
        .split('|')
        .filter_map(|c| c.trim().strip_suffix(" s").and_then(|n| n.parse().ok()))
        .collect();
    assert_eq!(v.len(), 4, "{row}");
    [v[0], v[1], v[2], v[3]]
}

fn trials() -> usize {
    std::env::var("CLOTHC_KILL_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8)
}

/// Which stage a killed run had reached: by what its cache and output held afterwards.
fn reached(dir: &Path) -> usize {
    let has = |sub: &str, ext: &str| {
        std::fs::read_dir(dir.join("cache").join(sub))
            .map(|rd| {
                rd.flatten()
                    .any(|e| e.file_name().to_string_lossy().ends_with(ext))
            })
            .unwrap_or(false)
    };
    if !has("compile", ".bundle") {
        0
    } else if !has("precompute", ".pre") {
        1
    } else {
        2
    }
}

#[test]
fn killed_at_any_moment_then_rerun_gives_the_clean_bytes() {
    // A clean run, watched: when its compile and precompute entries appear.
    let clean = tempfile::tempdir().unwrap();
    setup(clean.path());
    let t0 = Instant::now();
    let mut c = spawn(clean.path());
    let mut done = [None::<f64>; 2];
    while c.try_wait().unwrap().is_none() {
        let r = reached(clean.path());
        for (k, d) in done.iter_mut().enumerate() {
            if r > k && d.is_none() {
                *d = Some(t0.elapsed().as_secs_f64());
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let total = t0.elapsed().as_secs_f64();
    let (ok, out) = output(c);
    assert!(ok, "{out}");
    let want = std::fs::read(clean.path().join("out/image.exr")).unwrap();
    let (tc, tp) = (
        done[0].expect("the compile entry appeared"),
        done[1].expect("the precompute entry appeared"),
    );
    // Each stage's window: from the previous entry's appearance to its own (the render's
    // to the end); the start-up belongs to the compile's.
    let windows = [(0.0, tc), (tc, tp), (tp, total)];
    let n = trials();
    let mut hits = [0usize; 3];
    for (stage, &(a, b)) in windows.iter().enumerate() {
        for k in 0..n {
            let at = a + (b - a) * (k as f64 + 0.5) / n as f64;
            let t = tempfile::tempdir().unwrap();
            let d = t.path();
            setup(d);
            let mut c = spawn(d);
            std::thread::sleep(Duration::from_secs_f64(at));
            let _ = c.kill(); // SIGKILL
            let _ = c.wait();
            hits[reached(d).min(2)] += 1;
            let (ok, out) = output(spawn(d));
            assert!(
                ok,
                "stage {stage}, kill at {at:.3} s: the rerun failed:\n{out}"
            );
            let got = std::fs::read(d.join("out/image.exr")).unwrap();
            assert!(
                got == want,
                "stage {stage}, kill at {at:.3} s: the rerun's image differs from a clean run's"
            );
        }
    }
    println!(
        "{} kills over {total:.2} s: before the compile entry {}, before the precompute entry {}, after both {}",
        3 * n,
        hits[0],
        hits[1],
        hits[2]
    );
    assert!(
        hits.iter().all(|&h| h > 0),
        "a stage was never interrupted: {hits:?}"
    );
}

/// Ctrl-C in the middle of the render: the run stops early, says so, and writes the image
/// of what was done (every pixel averaged over the rounds finished), not cached as done.
#[test]
fn ctrl_c_during_the_render_keeps_the_partial_image() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    setup(d);
    // Compile and precompute first, so that the interrupt lands in the render.
    let (ok, out) = output(spawn(d));
    assert!(ok, "{out}");
    let s = stage_seconds(&out);
    std::fs::remove_dir_all(d.join("out")).unwrap();
    let scene = SCENE.replace("spp: 24", "spp: 4000");
    std::fs::write(d.join("scene.ron"), scene).unwrap();
    let c = spawn(d);
    std::thread::sleep(Duration::from_secs_f64(0.5 + 2.0 * s[3]));
    let pid = c.id().to_string();
    let sent = Command::new("kill").args(["-INT", &pid]).status().unwrap();
    assert!(sent.success());
    let (_, out) = output(c);
    assert!(
        d.join("out/image.exr").is_file() && d.join("out/image.png").is_file(),
        "no partial image after Ctrl-C:\n{out}"
    );
    assert!(
        !d.join("out/render.key").exists(),
        "a partial render was cached as done"
    );
}

/// The cache's and output's entries left after a failed run: none may look like a result.
fn results_in(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for sub in ["cache/compile", "cache/precompute", "out"] {
        if let Ok(rd) = std::fs::read_dir(dir.join(sub)) {
            out.extend(
                rd.flatten()
                    .map(|e| e.file_name().to_string_lossy().to_string())
                    .filter(|n| !n.starts_with('.'))
                    .map(|n| format!("{sub}/{n}")),
            );
        }
    }
    out
}

/// A full disk, made as a file-size limit (`ulimit -f`, RLIMIT_FSIZE: the writes fail with
/// EFBIG as on a full disk, without a mount the test cannot make unprivileged): a clear error
/// naming the file, exit 1, no bundle or cache entry left; then, with room, the clean bytes.
#[test]
fn a_full_disk_is_an_error_naming_the_file_and_leaves_no_entry() {
    if Command::new("bash").arg("-c").arg("true").status().is_err() {
        println!("skipped: no bash to set the file-size limit with");
        return;
    }
    let clean = tempfile::tempdir().unwrap();
    setup(clean.path());
    let (ok, out) = output(spawn(clean.path()));
    assert!(ok, "{out}");
    let want = std::fs::read(clean.path().join("out/image.exr")).unwrap();
    // 200 KiB: less than one map part, so the compile's bundle cannot be written; then
    // 3 MiB, enough for the compile but not the precompute.
    for kib in [200, 3000] {
        let t = tempfile::tempdir().unwrap();
        let d = t.path();
        setup(d);
        let o = Command::new("bash")
            .arg("-c")
            .arg(format!(
                "ulimit -f {kib} && exec \"$0\" run p.ron --threads 2"
            ))
            .arg(env!("CARGO_BIN_EXE_clothc"))
            .current_dir(d)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "limit {kib} KiB:\n{err}");
        assert!(
            err.contains("File too large") && err.contains(".exr"),
            "limit {kib} KiB: the error must name the file and why:\n{err}"
        );
        let left = results_in(d);
        let stage_left = left.iter().filter(|n| {
            (kib == 200 && n.starts_with("cache/compile/") && n.ends_with(".bundle"))
                || n.ends_with(".pre")
                || n.starts_with("out/")
        });
        assert_eq!(stage_left.count(), 0, "limit {kib} KiB left {left:?}");
        let (ok, out) = output(spawn(d));
        assert!(ok, "{out}");
        assert!(std::fs::read(d.join("out/image.exr")).unwrap() == want);
    }
}

/// A read-only output directory: a clear error naming it, exit 1, nothing written. Root is
/// not stopped by permissions, so as root the run is made as `nobody` (setpriv); where
/// neither works the test skips and says so.
#[test]
fn a_read_only_output_directory_is_an_error_naming_it() {
    use std::os::unix::fs::PermissionsExt;
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    setup(d);
    let ro = d.join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::write(
        d.join("p.ron"),
        PIPELINE.replace("cache: \"cache\"", "cache: \"ro/cache\""),
    )
    .unwrap();
    let mode = |p: &Path, m: u32| std::fs::set_permissions(p, std::fs::Permissions::from_mode(m));
    mode(&ro, 0o555).unwrap();
    let exe = env!("CARGO_BIN_EXE_clothc");
    let mut cmd = if std::fs::write(ro.join("probe"), b"x").is_err() {
        Command::new(exe)
    } else {
        // Root: run as nobody, in a directory nobody may enter and write (but not `ro`).
        let _ = std::fs::remove_file(ro.join("probe"));
        let nobody = Command::new("setpriv")
            .args(["--reuid=65534", "--regid=65534", "--clear-groups", "true"])
            .status();
        if !nobody.is_ok_and(|s| s.success()) {
            println!("skipped: running as root, and setpriv cannot drop to nobody here");
            return;
        }
        mode(d, 0o777).unwrap();
        for f in ["twill.ron", "scene.ron", "p.ron"] {
            mode(&d.join(f), 0o644).unwrap();
        }
        // The executable's directories must be reachable by nobody too.
        let mut c = Command::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups", exe]);
        c
    };
    let o = cmd
        .args(["run", "p.ron", "--threads", "2"])
        .current_dir(d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    if err.contains("Permission denied") && err.contains("clothc") && !err.contains("ro/") {
        println!("skipped: nobody cannot run the test's clothc binary here:\n{err}");
        return;
    }
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("ro/cache") && err.contains("ermission denied"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(&ro).unwrap().count(),
        0,
        "something was written"
    );
}
