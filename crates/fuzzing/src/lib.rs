//! The bodies of clothc's fuzz targets: one function per reader of user or stage input, each
//! taking arbitrary bytes and returning whether the reader accepted them. `fuzz/` (cargo-fuzz,
//! nightly) calls them from libFuzzer; `tests/replay.rs` calls them on stable for every input
//! of the seed corpora and every regression in `fuzz/regressions/`, so CI keeps what the
//! fuzzers found without running one.
//!
//! The property of every target (docs/robustness.md): no panic, no abort, no hang, no
//! allocation beyond the readers' documented bounds, and on failure an error message (a
//! non-empty one, which the targets check). The fuzzers enforce the time and memory parts
//! (`-timeout=1 -rss_limit_mb=2048`); a panic fails the replay.
//!
//! ```
//! use clothc_fuzzing::{run, Target};
//! assert_eq!(run(Target::PatternRon, b"Woven(weave: Plain)"), Some(true));
//! assert_eq!(run(Target::SceneRon, b"not a scene"), Some(false));
//! assert_eq!(run(Target::Obj, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), Some(true));
//! ```

use std::path::{Path, PathBuf};

/// One reader under test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// A RON pattern (woven or knit), lowered and, when small, rasterised at 8².
    PatternRon,
    /// A WIF draft, read and lowered as a pattern's weave, rasterised when small.
    Wif,
    /// A scene file, parsed and built (meshes, lights, materials).
    SceneRon,
    /// A pipeline file, parsed and checked.
    PipelineRon,
    /// A compiled bundle's `manifest.ron`, beside a valid `maps.exr`.
    Manifest,
    /// A compiled bundle's `maps.exr`, beside the golden plain weave's manifest.
    MapsExr,
    /// A precompute bundle's `precompute.exr`, beside a valid manifest.
    PrecomputeExr,
    /// An OBJ mesh.
    Obj,
    /// An environment map (EXR).
    EnvMapExr,
}

impl Target {
    pub const ALL: [Target; 9] = [
        Target::PatternRon,
        Target::Wif,
        Target::SceneRon,
        Target::PipelineRon,
        Target::Manifest,
        Target::MapsExr,
        Target::PrecomputeExr,
        Target::Obj,
        Target::EnvMapExr,
    ];

    /// The target's name in `fuzz/fuzz_targets/` and `fuzz/regressions/`.
    pub fn name(self) -> &'static str {
        match self {
            Target::PatternRon => "pattern_ron",
            Target::Wif => "wif",
            Target::SceneRon => "scene_ron",
            Target::PipelineRon => "pipeline_ron",
            Target::Manifest => "manifest",
            Target::MapsExr => "maps_exr",
            Target::PrecomputeExr => "precompute_exr",
            Target::Obj => "obj",
            Target::EnvMapExr => "envmap_exr",
        }
    }
}

/// Tiles up to this many centreline points are rasterised (8², 1 sample a texel), so that
/// every input returns within the fuzzers' 1 s; larger ones are only lowered.
const RASTERISE_POINTS: usize = 100_000;

/// The repository root (for the valid companions of the stage-file targets).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The files of `dir` (relative to the repository) whose names end with `suffix`, and of its
/// subdirectories one level down when `nested`.
pub fn files(dir: &str, suffix: &str, nested: bool) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(root().join(dir)) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() && nested {
            if let Ok(inner) = std::fs::read_dir(&p) {
                out.extend(
                    inner
                        .flatten()
                        .map(|e| e.path())
                        .filter(|p| p.to_string_lossy().ends_with(suffix)),
                );
            }
        } else if p.to_string_lossy().ends_with(suffix) {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The seed corpus of a target: the repository's files of its kind and `fuzz/seeds/TARGET/`
/// (where the repository has none). `fuzz-seed` copies them into `fuzz/corpus/TARGET/`.
pub fn seeds(t: Target) -> Vec<PathBuf> {
    let own = files(&format!("fuzz/seeds/{}", t.name()), "", false);
    let repo = match t {
        Target::PatternRon => files("patterns", ".ron", false),
        Target::Wif => [
            files("patterns/drafts", ".wif", false),
            files("tests/wif", ".wif", true),
        ]
        .concat(),
        Target::SceneRon => files("pipelines/scenes", ".ron", false),
        Target::PipelineRon => files("pipelines", ".ron", false),
        Target::Manifest => files("tests/golden/compile", "manifest.ron", true),
        Target::MapsExr => files("tests/golden/compile", "maps.exr", true),
        Target::PrecomputeExr => files("tests/golden/precompute", "precompute.exr", true),
        Target::Obj => Vec::new(),
        Target::EnvMapExr => files("tests/golden/render", ".exr", false),
    };
    [repo, own].concat()
}

/// A scratch directory of this process and thread, made once.
fn scratch() -> PathBuf {
    thread_local! {
        static DIR: PathBuf = {
            let base = if Path::new("/dev/shm").is_dir() {
                PathBuf::from("/dev/shm")
            } else {
                std::env::temp_dir()
            };
            let d = base.join(format!(
                "clothc-fuzz-{}-{:?}",
                std::process::id(),
                std::thread::current().id()
            ));
            std::fs::create_dir_all(&d).expect("a scratch directory");
            d
        };
    }
    DIR.with(|d| d.clone())
}

/// Puts `data` at `dir/name` beside copies of the files `companions` (from the repository).
fn stage(dir: &Path, name: &str, data: &[u8], companions: &[(&str, &str)]) -> PathBuf {
    std::fs::create_dir_all(dir).expect("scratch");
    for (from, to) in companions {
        let dst = dir.join(to);
        if !dst.exists() {
            std::fs::copy(root().join(from), &dst).expect("a companion file");
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, data).expect("scratch write");
    p
}

/// Accepted, or refused with a message ([`rejected`]).
fn verdict<T, E: std::fmt::Display>(r: Result<T, E>) -> bool {
    r.map(|_| true).unwrap_or_else(|e| rejected(e.to_string()))
}

/// Checks that a rejection says something.
fn rejected(msg: String) -> bool {
    assert!(!msg.trim().is_empty(), "an error with no message");
    false
}

/// Runs `target` on `data`: `Some(true)` when the reader accepted it, `Some(false)` when it
/// refused it with a message; `None` when the input is not even text where text is needed.
/// Panics (which the fuzzer reports) when the property fails.
pub fn run(target: Target, data: &[u8]) -> Option<bool> {
    let dir = scratch().join(target.name());
    Some(match target {
        Target::PatternRon => {
            let text = std::str::from_utf8(data).ok()?;
            // Its draft, if it names one, is the repository's point twill.
            let d = stage(
                &dir,
                "point-twill-18067.wif",
                &std::fs::read(root().join("patterns/drafts/point-twill-18067.wif")).ok()?,
                &[],
            );
            let base = d.parent().unwrap_or(Path::new("."));
            match clothc_pattern::load_str(text, "fuzz.ron", base) {
                Ok(l) => lower_and_rasterise(&l),
                Err(e) => rejected(e.to_string()),
            }
        }
        Target::Wif => match clothc_pattern::wif::parse_wif_bytes(data, "fuzz.wif") {
            Err(e) => rejected(e.to_string()),
            Ok(_) => {
                stage(&dir, "fuzz.wif", data, &[]);
                match clothc_pattern::load_str(r#"Woven(weave: Wif("fuzz.wif"))"#, "fuzz.ron", &dir)
                {
                    Ok(l) => lower_and_rasterise(&l),
                    Err(e) => rejected(e.to_string()),
                }
            }
        },
        Target::SceneRon => {
            let text = std::str::from_utf8(data).ok()?;
            let path = dir.join("scene.ron");
            std::fs::create_dir_all(&dir).ok()?;
            match clothc_render::scene::Scene::from_str(text, &path) {
                Ok(s) => s.camera_for(8, 8).map(|_| true).unwrap_or_else(rejected),
                Err(e) => rejected(e.to_string()),
            }
        }
        Target::PipelineRon => {
            let text = std::str::from_utf8(data).ok()?;
            verdict(clothc_pipeline::spec::parse(
                text,
                &dir.join("pipeline.ron"),
            ))
        }
        Target::Manifest => {
            let b = dir.join("f.bundle");
            stage(
                &b,
                "manifest.ron",
                data,
                &[("tests/golden/compile/plain.bundle/maps.exr", "maps.exr")],
            );
            verdict(clothc_bundle::read_map_bundle(&b))
        }
        Target::MapsExr => {
            let b = dir.join("f.bundle");
            stage(
                &b,
                "maps.exr",
                data,
                &[(
                    "tests/golden/compile/plain.bundle/manifest.ron",
                    "manifest.ron",
                )],
            );
            verdict(clothc_bundle::read_map_bundle(&b))
        }
        Target::PrecomputeExr => {
            let b = dir.join("f.pre");
            stage(
                &b,
                "precompute.exr",
                data,
                &[(
                    "tests/golden/precompute/plain.pre/manifest.ron",
                    "manifest.ron",
                )],
            );
            verdict(clothc_precompute::bundle::read_precompute(&b))
        }
        Target::Obj => {
            let p = stage(&dir, "mesh.obj", data, &[]);
            verdict(clothc_render::geometry::obj::load_obj(&p))
        }
        Target::EnvMapExr => {
            let p = stage(&dir, "env.exr", data, &[]);
            verdict(clothc_render::texture::RgbImage::load(&p))
        }
    })
}

/// Lowers a loaded pattern and rasterises it at 8² when it is small enough.
fn lower_and_rasterise(l: &clothc_pattern::Loaded) -> bool {
    match l.lower() {
        Err(e) => rejected(e.to_string()),
        Ok(f) => {
            if f.points() <= RASTERISE_POINTS {
                let maps = clothc_pattern::rasterise(
                    &f,
                    clothc_pattern::RasterSettings {
                        resolution: 8,
                        supersampling: 1,
                    },
                    &|_| {},
                );
                let all_finite = maps.front.height.iter().all(|h| h.is_finite());
                assert!(all_finite, "the rasteriser wrote a non-finite height");
            }
            true
        }
    }
}
