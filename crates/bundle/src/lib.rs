//! clothc's on-disk bundles: the contract between the compile, precompute and render stages.
//!
//! A bundle is a directory `NAME.bundle/` holding `manifest.ron` (see [`Manifest`]) and
//! `maps.exr`, a multi-part OpenEXR file with one part per side and quantity (`front.tangent`,
//! `back.normal`, …; see [`maps::QUANTITIES`]). `docs/bundle-format.md` is the full
//! specification.
//!
//! Writing is atomic: everything goes into a temporary sibling directory that is renamed into
//! place only when complete, so an interrupted run never leaves a bundle a later run would trust.
//! Reading validates the format version, stage, parts, channels, sizes and finiteness, and says
//! what is wrong.

pub mod exr_io;
pub mod exr_write;
pub mod limits;
pub mod manifest;
pub mod maps;

use std::fs;
use std::path::{Path, PathBuf};

pub use manifest::{
    AppearanceRecord, Manifest, PartRecord, SourceFile, Stage, YarnRecord, FORMAT_VERSION,
};
pub use maps::{Maps, SideMaps, QUANTITIES, SIDES};

/// What can go wrong reading or writing a bundle.
#[derive(Debug, thiserror::Error)]
pub enum BundleError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}: not a clothc bundle: {reason}")]
    NotABundle { path: String, reason: String },
    #[error("{path}: bundle format version {found} is newer than this clothc reads (up to {supported}); rebuild it or update clothc")]
    NewerFormat {
        path: String,
        found: u32,
        supported: u32,
    },
    #[error("{path}: bundle format version {found} is older than this clothc reads ({supported}); rebuild it with --force")]
    OlderFormat {
        path: String,
        found: u32,
        supported: u32,
    },
    #[error("{path}: malformed manifest at line {line}, column {col}: {message}")]
    Manifest {
        path: String,
        line: usize,
        col: usize,
        message: String,
    },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

impl BundleError {
    pub(crate) fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        BundleError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    }

    pub(crate) fn invalid(path: &Path, message: impl Into<String>) -> Self {
        BundleError::Invalid {
            path: path.display().to_string(),
            message: message.into(),
        }
    }
}

/// Content hash of canonical inputs: each piece is length-prefixed so that concatenations
/// cannot collide. Includes the format version.
pub fn input_hash(pieces: &[&[u8]]) -> String {
    let mut h = blake3::Hasher::new();
    h.update(b"clothc-bundle");
    h.update(&FORMAT_VERSION.to_le_bytes());
    for p in pieces {
        h.update(&(p.len() as u64).to_le_bytes());
        h.update(p);
    }
    h.finalize().to_hex().to_string()
}

/// The quantities every compiled bundle holds for both sides: the renderer cannot do without
/// them. The others may be left out by a compile that knows nobody reads them
/// ([`map_parts_without`]).
pub const REQUIRED_QUANTITIES: [&str; 4] = ["tangent", "normal", "id", "coverage"];

/// The part records `maps.exr` holds, in file order, without the parts named in `omit`
/// (`side.quantity`). Fails naming a required part ([`REQUIRED_QUANTITIES`]) or a name that
/// is not a part.
pub fn map_parts_without(omit: &[String]) -> Result<Vec<PartRecord>, String> {
    let all = map_parts();
    for o in omit {
        match all.iter().find(|p| &p.name == o) {
            None => return Err(format!("{o:?} is not a part of a compiled bundle")),
            Some(_)
                if REQUIRED_QUANTITIES
                    .iter()
                    .any(|q| o.ends_with(&format!(".{q}"))) =>
            {
                return Err(format!("{o} is required and cannot be left out"))
            }
            Some(_) => {}
        }
    }
    Ok(all
        .into_iter()
        .filter(|p| !omit.contains(&p.name))
        .collect())
}

/// The part records `maps.exr` holds, in file order.
pub fn map_parts() -> Vec<PartRecord> {
    let mut parts = Vec::new();
    for side in SIDES {
        for (q, ch) in QUANTITIES {
            parts.push(PartRecord {
                name: format!("{side}.{q}"),
                channels: ch.iter().map(|c| c.to_string()).collect(),
                sample_type: if matches!(*q, "id" | "ply") {
                    "U32"
                } else {
                    "F32"
                }
                .into(),
            });
        }
    }
    parts
}

/// Writes a directory atomically: `fill` writes into a fresh temporary sibling of `dest`,
/// which then replaces `dest` (an existing `dest` is moved aside first and removed after).
/// An existing `dest` that holds exactly the same bytes is kept as it is, so two processes
/// writing the same bundle at once (two runs on one cache; the stages are deterministic)
/// both succeed and leave one bundle, and a reader of the first never finds it missing.
pub fn write_dir_atomically(
    dest: &Path,
    fill: impl FnOnce(&Path) -> Result<(), BundleError>,
) -> Result<(), BundleError> {
    let parent = dest
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(parent).map_err(|e| BundleError::io(parent, e))?;
    let name = dest
        .file_name()
        .ok_or_else(|| BundleError::invalid(dest, "the output path has no file name"))?
        .to_string_lossy()
        .to_string();
    if dest.exists() && !is_replaceable_bundle(dest) {
        return Err(BundleError::invalid(
            dest,
            if dest.is_dir() {
                "exists and is not a clothc bundle (no readable manifest.ron); refusing to replace it: choose another output path or remove it"
            } else {
                "exists and is a file, not a bundle directory; refusing to replace it: choose another output path or remove it"
            },
        ));
    }
    remove_stale_siblings(parent, &name);
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(|e| BundleError::io(&tmp, e))?;
    }
    fs::create_dir(&tmp).map_err(|e| BundleError::io(&tmp, e))?;
    if let Err(e) = fill(&tmp) {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    // Another process (a second run on the same cache) may have written the same bundle
    // meanwhile: when the one in place holds exactly these bytes it stays (no moment without
    // it for a reader of that process).
    if same_contents(&tmp, dest) {
        let _ = fs::remove_dir_all(&tmp);
        return Ok(());
    }
    let old = parent.join(format!(".{name}.old-{}", std::process::id()));
    let had_old = dest.exists();
    if had_old {
        fs::rename(dest, &old).map_err(|e| BundleError::io(dest, e))?;
    }
    if let Err(e) = fs::rename(&tmp, dest) {
        // Renaming onto a directory that appeared since (a concurrent writer won the race)
        // fails; holding the same bytes, it is the bundle this write would have made.
        let won_by_other = !had_old && same_contents(&tmp, dest);
        if had_old {
            let _ = fs::rename(&old, dest);
        }
        let _ = fs::remove_dir_all(&tmp);
        if won_by_other {
            return Ok(());
        }
        return Err(BundleError::io(dest, e));
    }
    if had_old {
        let _ = fs::remove_dir_all(&old);
    }
    Ok(())
}

/// Whether the directories `a` and `b` hold the same files with the same bytes (the
/// manifests first: they differ whenever the inputs do, so most mismatches cost one small
/// read).
fn same_contents(a: &Path, b: &Path) -> bool {
    let names = |d: &Path| -> Option<Vec<std::ffi::OsString>> {
        let mut v: Vec<_> = fs::read_dir(d)
            .ok()?
            .map(|e| e.map(|e| e.file_name()))
            .collect::<Result<_, _>>()
            .ok()?;
        v.sort();
        Some(v)
    };
    let same_file = |n: &std::ffi::OsStr| match (fs::read(a.join(n)), fs::read(b.join(n))) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    };
    match (names(a), names(b)) {
        (Some(x), Some(y)) if x == y => {
            same_file("manifest.ron".as_ref()) && x.iter().all(|n| same_file(n))
        }
        _ => false,
    }
}

/// Only a directory holding a clothc manifest (of any stage or version) may be replaced: a
/// mistyped `-o` must never delete a user's directory.
fn is_replaceable_bundle(dest: &Path) -> bool {
    dest.is_dir()
        && fs::read_to_string(dest.join("manifest.ron"))
            .ok()
            .is_some_and(|t| ron::from_str::<manifest::Header>(&t).is_ok())
}

/// Removes `.NAME.tmp-PID` and `.NAME.old-PID` directories left by interrupted writes whose
/// process is gone (Linux: no `/proc/PID`; elsewhere only this process's own).
fn remove_stale_siblings(parent: &Path, name: &str) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().to_string();
        let Some(rest) = file.strip_prefix(&format!(".{name}.")) else {
            continue;
        };
        let Some(pid) = rest
            .strip_prefix("tmp-")
            .or_else(|| rest.strip_prefix("old-"))
        else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        let gone = if Path::new("/proc/self").exists() {
            !Path::new(&format!("/proc/{pid}")).exists()
        } else {
            pid == std::process::id()
        };
        if gone || pid == std::process::id() {
            let _ = fs::remove_dir_all(e.path());
        }
    }
}

/// Writes a compiled map bundle atomically.
pub fn write_map_bundle(dest: &Path, manifest: &Manifest, maps: &Maps) -> Result<(), BundleError> {
    let text = ron::ser::to_string_pretty(manifest, ron::ser::PrettyConfig::default())
        .map_err(|e| BundleError::invalid(dest, format!("cannot serialise the manifest: {e}")))?;
    let keep = |part: &str| manifest.parts.iter().any(|p| p.name == part);
    write_dir_atomically(dest, |tmp| {
        exr_io::write_map_parts(&tmp.join("maps.exr"), maps, &keep)?;
        let m = tmp.join("manifest.ron");
        fs::write(&m, text + "\n").map_err(|e| BundleError::io(&m, e))
    })
}

/// Reads and checks a bundle's manifest only.
pub fn read_manifest(dir: &Path) -> Result<Manifest, BundleError> {
    read_manifest_of(dir, Stage::Compile, "a compiled map bundle")
}

/// Reads the manifest of a bundle of any stage: checks that `dir` is a directory with a
/// readable `manifest.ron`, its format version and that its stage is `stage` (`what` names it
/// in the message), then parses the whole manifest as `T`.
pub fn read_manifest_of<T: serde::de::DeserializeOwned>(
    dir: &Path,
    stage: Stage,
    what: &str,
) -> Result<T, BundleError> {
    let path = dir.join("manifest.ron");
    if !dir.is_dir() {
        return Err(BundleError::NotABundle {
            path: dir.display().to_string(),
            reason: if dir.exists() {
                "it is a file, and a bundle is a directory".into()
            } else {
                "no such directory".into()
            },
        });
    }
    let text = limits::read_text_limited(&path, limits::MAX_TEXT_FILE_BYTES, "a manifest")
        .map_err(|e| BundleError::NotABundle {
            path: dir.display().to_string(),
            reason: format!("cannot read manifest.ron ({e})"),
        })?;
    let err = |e: ron::error::SpannedError| BundleError::Manifest {
        path: path.display().to_string(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: e.code.to_string(),
    };
    let header: manifest::Header = ron::from_str(&text).map_err(err)?;
    check_version(&path, header.format_version)?;
    if header.stage != stage {
        return Err(BundleError::invalid(
            &path,
            format!(
                "this is a {:?} bundle, but {what} was expected",
                header.stage
            ),
        ));
    }
    ron::from_str(&text).map_err(err)
}

/// Checks a format version against this build's.
pub fn check_version(path: &Path, found: u32) -> Result<(), BundleError> {
    let p = path.display().to_string();
    match found.cmp(&FORMAT_VERSION) {
        std::cmp::Ordering::Greater => Err(BundleError::NewerFormat {
            path: p,
            found,
            supported: FORMAT_VERSION,
        }),
        std::cmp::Ordering::Less => Err(BundleError::OlderFormat {
            path: p,
            found,
            supported: FORMAT_VERSION,
        }),
        std::cmp::Ordering::Equal => Ok(()),
    }
}

/// Reads a compiled map bundle and validates it against its manifest.
pub fn read_map_bundle(dir: &Path) -> Result<(Manifest, Maps), BundleError> {
    let manifest = read_manifest(dir)?;
    let omitted = manifest.omitted_parts();
    if map_parts_without(&omitted).ok().as_ref() != Some(&manifest.parts) {
        return Err(BundleError::invalid(
            &dir.join("manifest.ron"),
            "the manifest's part list is not the one this format version defines (all parts \
             in file order; only parts other than the required tangent, normal, id and \
             coverage may be left out)",
        ));
    }
    let present = |part: &str| !omitted.iter().any(|o| o == part);
    let maps = exr_io::read_map_parts(
        &dir.join("maps.exr"),
        manifest.resolution,
        manifest.tile_mm,
        &present,
    )?;
    validate_maps(&dir.join("maps.exr"), &maps, manifest.yarns.len())?;
    Ok((manifest, maps))
}

/// Checks the values of the maps: finite, unit vectors, ids within the yarn table, coverage in
/// [0, 1].
pub fn validate_maps(path: &Path, maps: &Maps, yarn_count: usize) -> Result<(), BundleError> {
    let n = maps.resolution as usize;
    let at = |k: usize| format!("texel ({}, {})", k % n, k / n);
    for side in SIDES {
        let s = maps.side(side).expect("side");
        // Scanned in place (a copy of every channel would double a 4096² compile's memory).
        let floats: [(&str, &[f32], usize); 9] = [
            ("tangent", s.tangent.as_flattened(), 3),
            ("normal", s.normal.as_flattened(), 3),
            ("height", &s.height, 1),
            ("coverage", &s.coverage, 1),
            ("k_rs", s.k_rs.as_flattened(), 3),
            ("k_rd", s.k_rd.as_flattened(), 3),
            ("k_ts", s.k_ts.as_flattened(), 3),
            ("k_td", s.k_td.as_flattened(), 3),
            ("params", s.params.as_flattened(), 3),
        ];
        for (q, v, width) in floats {
            if let Some(k) = first_where(v, |v| !v.is_finite()) {
                return Err(BundleError::invalid(
                    path,
                    format!(
                        "part {side}.{q}, channel {}: non-finite value {} at {}",
                        k % width,
                        v[k],
                        at(k / width)
                    ),
                ));
            }
        }
        for (q, v) in [("tangent", &s.tangent), ("normal", &s.normal)] {
            if let Some(k) = first_where(v, |p| {
                let l2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
                (l2 - 1.0).abs() > 1e-3
            }) {
                return Err(BundleError::invalid(
                    path,
                    format!(
                        "part {side}.{q}: vector {:?} at {} is not unit length",
                        v[k],
                        at(k)
                    ),
                ));
            }
        }
        if let Some(k) = s.id.iter().position(|&id| id as usize > yarn_count) {
            return Err(BundleError::invalid(
                path,
                format!(
                    "part {side}.id: id {} at {} is not in the yarn table ({yarn_count} yarns)",
                    s.id[k],
                    at(k)
                ),
            ));
        }
        if let Some(k) = s.coverage.iter().position(|c| !(0.0..=1.0).contains(c)) {
            return Err(BundleError::invalid(
                path,
                format!(
                    "part {side}.coverage: {} at {} is outside [0, 1]",
                    s.coverage[k],
                    at(k)
                ),
            ));
        }
    }
    Ok(())
}

/// The index of the first element of `v` for which `bad` holds, searched in parallel blocks.
fn first_where<T: Sync>(v: &[T], bad: impl Fn(&T) -> bool + Sync) -> Option<usize> {
    use rayon::prelude::*;
    const BLOCK: usize = 1 << 16;
    v.par_chunks(BLOCK)
        .enumerate()
        .filter_map(|(b, c)| c.iter().position(&bad).map(|k| b * BLOCK + k))
        .min()
}

/// `out/NAME.bundle` for a pattern path, the default output of `clothc compile`.
pub fn default_bundle_path(pattern: &Path) -> PathBuf {
    let stem = pattern
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "pattern".into());
    PathBuf::from("out").join(format!("{stem}.bundle"))
}
