//! Several `clothc run` processes at once on one cache (docs/robustness.md): the same
//! pipeline started together, and two pipelines that share a fabric. Each must finish, write
//! the same image bytes as a run alone, leave one valid entry per stage in the cache and no
//! temporary leftovers, and never report a corrupt entry.

use std::path::Path;
use std::process::{Child, Command, Stdio};

const PATTERN: &str =
    r#"Woven(weave: Twill(over: 2, under: 1), output: (resolution: 64, supersampling: 1))"#;

const SCENE: &str = r#"Scene(
    camera: (from: (0, 0, 2), to: (0, 0, 0), fov: 30, fov_axis: X),
    film: (width: 24, height: 16, spp: 2),
    materials: { "cloth": Cloth(repeat: (10, 10)) },
    shapes: [ (shape: Rectangle(width: 1, height: 1), material: "cloth") ],
    lights: [ Constant(radiance: (1, 1, 1)) ],
)"#;

fn pipeline(output: &str, spp: u32) -> String {
    format!(
        r#"Pipeline(
    scene: "scene.ron",
    fabrics: {{ "cloth": (pattern: "twill.ron") }},
    precompute: (azimuths: 8, ag_size: (4, 8), ag_texels: 8),
    render: (spp: {spp}),
    output: "{output}",
    cache: "cache",
)"#
    )
}

fn spawn(dir: &Path, pipeline: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_clothc"))
        .args(["run", pipeline, "--threads", "1"])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("clothc starts")
}

fn finish(c: Child) -> String {
    let o = c.wait_with_output().expect("clothc runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "a concurrent run failed:\n{text}");
    assert!(
        !text.contains("corrupt") && !text.contains("truncated"),
        "a concurrent run saw a corrupt entry:\n{text}"
    );
    text
}

/// The names in `dir` and one level below.
fn entries(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if e.path().is_dir() {
            for f in std::fs::read_dir(e.path()).unwrap().flatten() {
                out.push(format!("{n}/{}", f.file_name().to_string_lossy()));
            }
        }
        out.push(n);
    }
    out.sort();
    out
}

fn setup(dir: &Path) {
    std::fs::write(dir.join("twill.ron"), PATTERN).unwrap();
    std::fs::write(dir.join("scene.ron"), SCENE).unwrap();
}

/// One run alone, in its own directory: the bytes the concurrent runs must write.
fn alone(spp: u32) -> Vec<u8> {
    let t = tempfile::tempdir().unwrap();
    setup(t.path());
    std::fs::write(t.path().join("p.ron"), pipeline("out", spp)).unwrap();
    finish(spawn(t.path(), "p.ron"));
    std::fs::read(t.path().join("out/image.exr")).unwrap()
}

fn check_cache(dir: &Path) {
    let cache = entries(&dir.join("cache"));
    let leftovers: Vec<&String> = cache
        .iter()
        .filter(|n| n.contains(".tmp-") || n.contains(".old-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary leftovers: {leftovers:?}");
    for (stage, ext) in [("compile", ".bundle"), ("precompute", ".pre")] {
        let n = cache
            .iter()
            .filter(|n| n.starts_with(&format!("{stage}/")) && n.ends_with(ext))
            .count();
        assert_eq!(n, 1, "{stage} entries: {cache:?}");
    }
}

/// Processes per round and rounds: the races are narrow (a rename), so many tries.
const PROCS: usize = 6;
const ROUNDS: usize = 12;

/// Six processes of the same pipeline, started together on a fresh cache, twelve times.
#[test]
fn the_same_pipeline_six_times_at_once() {
    let want = alone(2);
    for round in 0..ROUNDS {
        let t = tempfile::tempdir().unwrap();
        let d = t.path();
        setup(d);
        let names: Vec<String> = (0..PROCS).map(|k| format!("p{k}.ron")).collect();
        for (k, n) in names.iter().enumerate() {
            std::fs::write(d.join(n), pipeline(&format!("out{k}"), 2)).unwrap();
        }
        let kids: Vec<Child> = names.iter().map(|n| spawn(d, n)).collect();
        for c in kids {
            finish(c);
        }
        for k in 0..PROCS {
            let got = std::fs::read(d.join(format!("out{k}/image.exr"))).unwrap();
            assert!(
                got == want,
                "round {round}: run {k}'s image differs from a run alone"
            );
        }
        check_cache(d);
    }
}

/// Two pipelines that share the fabric (different samples) at once, twice each, and the
/// same pipeline into the same output directory twice at once.
#[test]
fn pipelines_sharing_a_fabric_and_an_output_at_once() {
    let (want2, want3) = (alone(2), alone(3));
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    setup(d);
    std::fs::write(d.join("a.ron"), pipeline("out-a", 2)).unwrap();
    std::fs::write(d.join("b.ron"), pipeline("out-b", 3)).unwrap();
    let kids = vec![
        spawn(d, "a.ron"),
        spawn(d, "b.ron"),
        spawn(d, "a.ron"),
        spawn(d, "b.ron"),
    ];
    for c in kids {
        finish(c);
    }
    assert!(std::fs::read(d.join("out-a/image.exr")).unwrap() == want2);
    assert!(std::fs::read(d.join("out-b/image.exr")).unwrap() == want3);
    check_cache(d);
    let leftovers: Vec<String> = entries(&d.join("out-a"))
        .into_iter()
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
