//! The run's files: the render stage's cache key, the timing sidecars of cache entries, and
//! atomic writes (a temporary file beside the target, then a rename).

use crate::run::Fabric;
use crate::Error;
use std::path::{Path, PathBuf};

/// The key of the render stage: everything the image depends on. `baseline`: the model's
/// parameters per fabric, which replace the clothc precompute in the key.
pub(crate) fn render_key(
    scene_path: &Path,
    scene_text: &str,
    s: &clothc_render::scene::Settings,
    fabrics: &[Fabric],
    baseline: Option<&[String]>,
) -> String {
    let mut parts: Vec<Vec<u8>> = vec![
        b"render".to_vec(),
        env!("CARGO_PKG_VERSION").as_bytes().to_vec(),
        scene_text.as_bytes().to_vec(),
        format!("{s:?}").into_bytes(),
    ];
    match baseline {
        None => {
            for f in fabrics {
                parts.push(
                    format!(
                        "{}|{}|{}|{}",
                        f.material,
                        f.key,
                        f.shadowing,
                        f.pre_keys.join(",")
                    )
                    .into_bytes(),
                );
            }
        }
        Some(models) => {
            parts.push(b"baseline".to_vec());
            for f in fabrics {
                parts.push(format!("{}|{}", f.material, f.key).into_bytes());
            }
            parts.extend(models.iter().map(|m| m.as_bytes().to_vec()));
        }
    }
    parts.extend(clothc_render::scene::named_inputs(scene_path, scene_text));
    let refs: Vec<&[u8]> = parts.iter().map(|p| p.as_slice()).collect();
    clothc_bundle::input_hash(&refs)
}

/// Sidecar of a cache entry (or output directory): how long it took.
pub(crate) fn seconds_file(dir: &Path) -> PathBuf {
    let mut s = dir.as_os_str().to_owned();
    s.push(".timings.json");
    PathBuf::from(s)
}

pub(crate) fn write_seconds(dir: &Path, total: f64, split: Option<(f64, f64)>) {
    let j = match split {
        Some((v, ag)) => serde_json::json!({ "seconds": total, "pre_v_s": v, "pre_ag_s": ag }),
        None => serde_json::json!({ "seconds": total }),
    };
    // Informational only: a failure to write it costs nothing but the number.
    let _ = std::fs::write(seconds_file(dir), j.to_string());
}

pub(crate) fn read_json(dir: &Path) -> Option<serde_json::Value> {
    serde_json::from_str(&crate::run::read_text(&seconds_file(dir), "a timings file").ok()?).ok()
}

pub(crate) fn read_seconds(dir: &Path) -> Option<f64> {
    read_json(dir)?.get("seconds")?.as_f64()
}

pub(crate) fn read_pre_seconds(dir: &Path) -> (Option<f64>, Option<f64>) {
    let j = read_json(dir);
    let g = |k: &str| j.as_ref().and_then(|j| j.get(k)?.as_f64());
    (g("pre_v_s"), g("pre_ag_s"))
}

/// Writes `text` atomically (a temporary file beside `path`, then a rename).
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), Error> {
    // The error already names the path ("cannot write PATH: …").
    clothc_render::film::write_atomic(path, text.as_bytes())
        .map_err(|e| Error::Other(crate::chain(&e)))
}
