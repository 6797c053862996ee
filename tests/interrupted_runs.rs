//! `clothc run` killed at chosen moments (SIGKILL: no chance to clean up), then run again:
//! the rerun's image must be byte-identical to a clean run's, whatever the killed process
//! left behind, so no temporary leftover is ever taken for a result. And Ctrl-C (SIGINT)
//! during the render writes the documented partial image (docs/robustness.md).
//!
//! The kill moments are spread over each stage's window in a watched clean run (compile,
//! precompute, render: from one cache entry's appearance to the next) and over each cache
//! entry's write (from its temporary directory's appearance to the entry's), timed from the
//! same event in the killed run; at least `CLOTHC_KILL_TRIALS` kills must land in each stage
//! and in entry writes (default 8, CI's reduced size; the figures in docs/robustness.md are
//! from 20). See `killed_at_any_moment_then_rerun_gives_the_clean_bytes`.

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
        .max(1)
}

/// The cache's stage directories, with the extension of their entries.
const ENTRIES: [(&str, &str); 2] = [("compile", ".bundle"), ("precompute", ".pre")];

fn names_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default()
}

/// A bundle writer's temporary directory: `.NAME.tmp-PID` (`write_dir_atomically`).
fn is_tmp_dir(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// What the cache held, per stage (compile, precompute): whether its entry exists, and the
/// bundle writers' temporary directories there.
type CacheState = [(bool, Vec<String>); 2];

fn cache_state(dir: &Path) -> CacheState {
    ENTRIES.map(|(sub, ext)| {
        let names = names_in(&dir.join("cache").join(sub));
        (
            names
                .iter()
                .any(|n| !n.starts_with('.') && n.ends_with(ext)),
            names.into_iter().filter(|n| is_tmp_dir(n)).collect(),
        )
    })
}

/// Which stage a killed run had reached, by what its cache held afterwards: 0 the compile
/// (no compile entry), 1 the precompute (no precompute entry), 2 the render.
fn stage_of(state: &CacheState) -> usize {
    match state {
        [(false, _), _] => 0,
        [_, (false, _)] => 1,
        _ => 2,
    }
}

/// A clean run watched, polled every 0.5 ms: when (seconds from its start) each entry's
/// temporary directory and the entry itself first appeared (compile, precompute), and when
/// the run ended.
struct Watched {
    tmp: [Option<f64>; 2],
    entry: [Option<f64>; 2],
    total: f64,
}

fn watch(dir: &Path) -> Watched {
    let t0 = Instant::now();
    let mut c = spawn(dir);
    let mut w = Watched {
        tmp: [None; 2],
        entry: [None; 2],
        total: 0.0,
    };
    while c.try_wait().unwrap().is_none() {
        let now = t0.elapsed().as_secs_f64();
        for (k, (has, tmps)) in cache_state(dir).iter().enumerate() {
            if !tmps.is_empty() {
                w.tmp[k].get_or_insert(now);
            }
            if *has {
                w.entry[k].get_or_insert(now);
            }
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    w.total = t0.elapsed().as_secs_f64();
    let (ok, out) = output(c);
    assert!(ok, "{out}");
    w
}

/// What a kill is timed from, in the killed run itself (watched every 0.2 ms).
#[derive(Clone, Copy, Debug)]
enum From {
    /// The process's start.
    Start,
    /// The appearance of its temporary directory for entry 0 (compile) or 1 (precompute).
    Tmp(usize),
    /// The appearance of entry 0 or 1.
    Entry(usize),
}

/// What a run killed (SIGKILL) left behind.
struct Killed {
    /// The kill's moment, in seconds from the start.
    at: f64,
    pid: u32,
    /// False when the run had ended before the kill came.
    killed: bool,
    cache: CacheState,
}

impl Killed {
    /// Which entries (compile, precompute) the killed process was writing: its own
    /// temporary directory is still there.
    fn mid_write(&self) -> [bool; 2] {
        let mine = format!(".tmp-{}", self.pid);
        [0, 1].map(|k| self.cache[k].1.iter().any(|n| n.ends_with(&mine)))
    }
}

/// A run killed `delay` seconds after `from` (at once where `from` cannot come any more: the
/// run ended, or the entry whose temporary directory was awaited appeared first).
fn kill_after(dir: &Path, from: From, delay: f64) -> Killed {
    use std::os::unix::process::ExitStatusExt;
    setup(dir);
    let t0 = Instant::now();
    let mut c = spawn(dir);
    let pid = c.id();
    let mine = format!(".tmp-{pid}");
    let mut delay = delay;
    while c.try_wait().unwrap().is_none() {
        let s = cache_state(dir);
        match from {
            From::Start => break,
            From::Entry(e) if s[e].0 => break,
            From::Tmp(e) if s[e].1.iter().any(|n| n.ends_with(&mine)) => break,
            From::Tmp(e) if s[e].0 => {
                delay = 0.0;
                break;
            }
            _ => std::thread::sleep(Duration::from_micros(200)),
        }
    }
    std::thread::sleep(Duration::from_secs_f64(delay.max(0.0)));
    let at = t0.elapsed().as_secs_f64();
    let _ = c.kill(); // SIGKILL
    let status = c.wait().unwrap();
    Killed {
        at,
        pid,
        killed: status.signal() == Some(9),
        cache: cache_state(dir),
    }
}

/// The atomic file writes' temporaries (`.clothc-*.tmp`, `film::write_atomic`) anywhere under
/// `dir`: a killed process leaves them, under names nothing reads.
fn temp_files(dir: &Path, under: &str, found: &mut Vec<String>) {
    for n in names_in(dir) {
        let p = dir.join(&n);
        let rel = format!("{under}{n}");
        if p.is_dir() {
            temp_files(&p, &format!("{rel}/"), found);
        } else if n.starts_with(".clothc-") && n.ends_with(".tmp") {
            found.push(rel);
        }
    }
}

/// The rerun after a kill: it succeeds, its image holds the clean run's bytes, and no bundle
/// writer's temporary directory is left in the cache (the rerun's writers remove those of
/// dead processes). Returns the `.clothc-*.tmp` files left under `dir`.
fn rerun_gives_the_clean_bytes(dir: &Path, want: &[u8], what: &str, k: &Killed) -> Vec<String> {
    let left = format!(
        "the run was {} at {:.4} s (pid {}); its cache held (entry there?, temporary directories) compile {:?}, precompute {:?}",
        if k.killed { "killed" } else { "over before the kill" },
        k.at,
        k.pid,
        k.cache[0],
        k.cache[1]
    );
    let (ok, out) = output(spawn(dir));
    assert!(ok, "{what}: the rerun failed; {left}:\n{out}");
    let got = std::fs::read(dir.join("out/image.exr")).unwrap();
    assert!(
        got == want,
        "{what}: the rerun's image differs from a clean run's; {left}"
    );
    let after = cache_state(dir);
    assert!(
        after.iter().all(|(_, t)| t.is_empty()),
        "{what}: temporary directories left after the rerun: {after:?}; {left}"
    );
    // The rerun's file writes remove the temporaries of dead writers in the directories they
    // write (`film::write_atomic`).
    let mut found = Vec::new();
    temp_files(dir, "", &mut found);
    assert!(
        found.is_empty(),
        "{what}: temporary files left after the rerun: {found:?}; {left}"
    );
    found
}

/// The stage trials' tally, per stage (compile, precompute, render): kills landed there, kills
/// aimed there, and the scale of its window in the watched run (as the misses suggest); kills
/// after the run's end, and kills that left the killed process's temporary directory.
#[derive(Default)]
struct Stages {
    hits: [usize; 3],
    aimed: [usize; 3],
    scale: [f64; 3],
    ended: usize,
    mid_write: usize,
}

/// The fractional part of `0.5 + j φ`: moments spread across a window, none repeated.
fn spread(j: usize) -> f64 {
    (0.5 + j as f64 * 0.618_033_988_749_895).fract()
}

/// The kill trials, `CLOTHC_KILL_TRIALS` = N (default 8, CI's reduced size; the figures in
/// docs/robustness.md are from 20). Each kill is timed from an event in the killed run
/// itself, so that a run slower or faster than the watched one (the load varies) is still
/// hit where it was aimed.
///
/// Stages: N moments spread evenly over each stage's window in a watched clean run (the
/// compile's from the start, the precompute's from the compile entry's appearance, the
/// render's from the precompute entry's to the end), each kill counted for the stage the
/// killed run had reached (by what its cache held); then, for a stage with fewer than N,
/// more moments across its window, the window shortened when kills landed later or after
/// the run's end (lengthened when earlier), at most 4N aimed at a stage.
///
/// Entry writes: moments across each entry's write window in the watched run (from its
/// temporary directory's appearance to the entry's), from the killed process's own
/// temporary directory's appearance (the window shortened when a kill came after the entry
/// was in place), counted only where that directory was left (it died mid-write): at least
/// N/2 (rounded up) per entry (compile, precompute), at most 5N tries per entry.
///
/// After every kill, a rerun: it succeeds with the clean run's image bytes and leaves no
/// temporary directory in the cache.
#[test]
fn killed_at_any_moment_then_rerun_gives_the_clean_bytes() {
    let t_start = Instant::now();
    let clean = tempfile::tempdir().unwrap();
    setup(clean.path());
    let w = watch(clean.path());
    let want = std::fs::read(clean.path().join("out/image.exr")).unwrap();
    let (tc, tp) = (
        w.entry[0].expect("the compile entry appeared"),
        w.entry[1].expect("the precompute entry appeared"),
    );
    let n = trials();
    let mut temp_left = std::collections::BTreeMap::<String, usize>::new();
    let mut trial = |what: &str, from: From, delay: f64| -> Killed {
        let t = tempfile::tempdir().unwrap();
        let k = kill_after(t.path(), from, delay);
        for f in rerun_gives_the_clean_bytes(t.path(), &want, what, &k) {
            let parent = f.rsplit_once('/').map_or("", |(p, _)| p).to_string();
            *temp_left.entry(parent).or_default() += 1;
        }
        k
    };

    // The stages.
    let windows = [
        (From::Start, tc),
        (From::Entry(0), tp - tc),
        (From::Entry(1), w.total - tp),
    ];
    let mut st = Stages {
        scale: [1.0; 3],
        ..Stages::default()
    };
    let mut stage_trial = |st: &mut Stages, s: usize, u: f64| {
        let (from, width) = windows[s];
        let delay = st.scale[s] * width * u;
        let what = format!("stage {s}, {:.1} ms after {from:?}", 1e3 * delay);
        let k = trial(&what, from, delay);
        st.aimed[s] += 1;
        let landed = k.killed.then(|| stage_of(&k.cache));
        match landed {
            Some(l) => st.hits[l] += 1,
            None => st.ended += 1,
        }
        st.mid_write += k.mid_write().iter().filter(|&&m| m).count();
        match landed {
            Some(l) if l < s => st.scale[s] *= 1.15,
            Some(l) if l == s => {}
            _ => st.scale[s] /= 1.15,
        }
    };
    for s in 0..3 {
        for j in 0..n {
            stage_trial(&mut st, s, (j as f64 + 0.5) / n as f64);
        }
    }
    for s in 0..3 {
        let mut j = 0;
        while st.hits[s] < n && st.aimed[s] < 4 * n {
            stage_trial(&mut st, s, spread(j));
            j += 1;
        }
    }
    let Stages {
        hits,
        aimed,
        ended,
        mid_write: stage_kills_mid_write,
        ..
    } = st;
    assert!(
        hits.iter().all(|&h| h >= n),
        "fewer than {n} kills landed in a stage: {hits:?} (compile, precompute, render) of {aimed:?} aimed at them, {ended} after the run's end"
    );

    // The entry writes.
    let widths = [0, 1].map(|e| {
        let b = w.entry[e].unwrap();
        b - w.tmp[e].unwrap_or(b).min(b)
    });
    let per = n.div_ceil(2);
    let mut mid = [0usize; 2];
    let mut tried = [0usize; 2];
    let mut scale = [1.0f64; 2];
    for e in 0..2 {
        let mut j = 0;
        while mid[e] < per && tried[e] < 5 * n {
            let delay = scale[e] * widths[e].max(0.001) * spread(j);
            j += 1;
            tried[e] += 1;
            let what = format!(
                "{:.2} ms into the {} entry's write",
                1e3 * delay,
                ENTRIES[e].0
            );
            let k = trial(&what, From::Tmp(e), delay);
            for (h, &m) in mid.iter_mut().zip(&k.mid_write()) {
                *h += usize::from(k.killed && m);
            }
            // Too late (the entry was in place, or the run over): this run wrote faster.
            if !k.killed || k.cache[e].0 {
                scale[e] /= 1.15;
            }
        }
    }
    println!(
        "kill -9, N = {n}, clean run {:.2} s: {} stage kills, landed in the compile {}, the precompute {}, the render {} ({} after the run's end, {} mid-write); {} kills in entry writes (windows {:.1} ms compile, {:.1} ms precompute), {} died mid-write (compile entry {}, precompute entry {}); every rerun gave the clean bytes and left no temporary directory (`.clothc-*.tmp` files left, never read: {:?}); {:.0} s",
        w.total,
        aimed.iter().sum::<usize>(),
        hits[0],
        hits[1],
        hits[2],
        ended,
        stage_kills_mid_write,
        tried[0] + tried[1],
        1e3 * widths[0],
        1e3 * widths[1],
        mid[0] + mid[1],
        mid[0],
        mid[1],
        temp_left,
        t_start.elapsed().as_secs_f64()
    );
    assert!(
        mid.iter().all(|&m| m >= per),
        "fewer than {per} kills per entry died mid-write: {mid:?} (compile, precompute) of {tried:?} tried"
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
