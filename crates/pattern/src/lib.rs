//! clothc's pattern compiler: a fabric description → ply-level maps of both cloth sides.
//!
//! The stages are typed and each can be used alone:
//! 1. **parse** ([`parse`], [`wif`]): pattern text (RON, see [`spec`]) or a WIF draft → spec,
//!    with errors that name file, line, column and field;
//! 2. **check and lower** ([`woven`]): ranges and cross-field rules, per-thread yarns →
//!    [`fabric::Fabric`], a periodic set of 3D yarn centrelines with ply structure;
//! 3. **rasterise** ([`raster`]): fabric → [`clothc_bundle::Maps`].
//!
//! [`load`] runs 1, [`Loaded::lower`] runs 2, and [`raster::rasterise`] runs 3.

// Diagnostics are large (they carry the source line) but only travel on the error path.
#![allow(clippy::result_large_err)]

pub mod error;
pub mod fabric;
mod fastmath;
pub mod knit;
pub mod parse;
pub mod raster;
mod segments;
pub mod spec;
pub mod spec_knit;
pub mod weave;
pub mod wif;
pub mod woven;

use std::path::{Path, PathBuf};

use clothc_bundle::{AppearanceRecord, SourceFile, YarnRecord};

pub use error::{Diagnostic, PatternError};
pub use fabric::Fabric;
pub use raster::{memory_estimate, rasterise, RasterSettings};
pub use spec::{OutputSpec, PatternSpec, WovenSpec};

/// A pattern read from disk, with the text of every file it was made from.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub spec: PatternSpec,
    pub source: SourceFile,
    pub draft: Option<(SourceFile, wif::WifDraft)>,
}

/// Reads a pattern: a `.wif` draft (or any file that starts with a WIF section), or a RON
/// pattern file, with the draft it references.
pub fn load(path: &Path) -> Result<Loaded, PatternError> {
    let name = path.display().to_string();
    let bytes = read_bytes(path, &name)?;
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(64)]).to_ascii_uppercase();
    let is_wif = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("wif"))
        || head
            .trim_start_matches('\u{feff}')
            .trim_start()
            .starts_with("[WIF]");
    if is_wif {
        let (text, draft) = wif::parse_wif_bytes(&bytes, &name)?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        let spec = PatternSpec::Woven(WovenSpec {
            name: Some(stem),
            weave: spec::Weave::Wif(name.clone()),
            warp: Default::default(),
            weft: Default::default(),
            yarns: Default::default(),
            warp_sequence: Vec::new(),
            weft_sequence: Vec::new(),
            threads: None,
            output: Default::default(),
        });
        return Ok(Loaded {
            spec,
            source: SourceFile {
                name: name.clone(),
                text: text.clone(),
            },
            draft: Some((SourceFile { name, text }, draft)),
        });
    }
    let text = String::from_utf8(bytes).map_err(|_| {
        PatternError::one(Diagnostic::new(
            &name,
            "cannot read the file: not UTF-8 text",
        ))
    })?;
    load_str(&text, &name, path.parent().unwrap_or(Path::new(".")))
}

/// Reads a RON pattern from text; `name` is used in messages and `base` resolves the path of a
/// referenced WIF draft.
pub fn load_str(text: &str, name: &str, base: &Path) -> Result<Loaded, PatternError> {
    let spec = parse::parse_pattern(text, name)?;
    let weave = match &spec {
        PatternSpec::Woven(w) => Some(&w.weave),
        PatternSpec::Knit(_) => None,
    };
    let draft = match weave {
        Some(spec::Weave::Wif(rel)) => {
            let p = if Path::new(rel).is_absolute() {
                PathBuf::from(rel)
            } else {
                base.join(rel)
            };
            let dname = p.display().to_string();
            let dbytes = read_bytes(&p, &dname).map_err(|mut e| {
                if let Some((l, c)) = parse::locate_field(text, &["weave"])
                    .or_else(|| parse::locate_field(text, &["draft"]))
                {
                    e.diagnostics.push(
                        Diagnostic::new(name, format!("the draft `{rel}` is referenced here"))
                            .at(text, l, c),
                    );
                }
                e
            })?;
            let (dtext, mut d) = wif::parse_wif_bytes_whole(&dbytes, &dname)?;
            if let PatternSpec::Woven(w) = &spec {
                if let Some(t) = &w.threads {
                    crop_draft(&mut d, t, text, name, &dname)?;
                }
            }
            let d = d.reduce_to_repeat(&dname);
            Some((
                SourceFile {
                    name: rel.clone(),
                    text: dtext,
                },
                d,
            ))
        }
        _ => {
            if let PatternSpec::Woven(w) = &spec {
                if w.threads.is_some() {
                    let mut d = Diagnostic::new(
                        name,
                        "`threads` crops a WIF draft, but this weave is not `Wif(\"file.wif\")`"
                            .to_string(),
                    )
                    .field("threads");
                    if let Some((l, c)) = parse::locate_field(text, &["threads"]) {
                        d = d.at(text, l, c);
                    }
                    return Err(d.into());
                }
            }
            None
        }
    };
    Ok(Loaded {
        spec,
        source: SourceFile {
            name: name.to_string(),
            text: text.to_string(),
        },
        draft,
    })
}

/// Applies a pattern's `threads` crop to its draft, refusing ranges outside the draft with the
/// field located in the pattern.
fn crop_draft(
    d: &mut wif::WifDraft,
    t: &spec::ThreadsSpec,
    text: &str,
    name: &str,
    draft_name: &str,
) -> Result<(), PatternError> {
    let mut ranges = [(1, d.warp.count), (1, d.weft.count)];
    for (k, (set, given, count, what)) in [
        ("warp", t.warp, d.warp.count, "warp threads"),
        ("weft", t.weft, d.weft.count, "picks"),
    ]
    .into_iter()
    .enumerate()
    {
        let Some((first, last)) = given else { continue };
        let (first, last) = (first as usize, last as usize);
        if first < 1 || last < first || last > count {
            let mut diag = Diagnostic::new(
                name,
                format!(
                    "threads.{set} = ({first}, {last}) is out of range: the draft {draft_name} \
                     has {count} {what}, so a crop is (first, last) with 1 ≤ first ≤ last ≤ {count}"
                ),
            )
            .field(format!("threads.{set}"));
            if let Some((l, c)) = parse::locate_field(text, &["threads", set]) {
                diag = diag.at(text, l, c);
            }
            return Err(diag.into());
        }
        ranges[k] = (first, last);
    }
    d.crop(ranges[0], ranges[1], draft_name);
    Ok(())
}

/// The largest pattern or WIF file read, in bytes (the largest real draft here is under 100 kB):
/// reading stops there, so a path to a device or a huge file costs at most this much memory.
pub const MAX_PATTERN_FILE_BYTES: u64 = 64 << 20;

fn read_bytes(path: &Path, name: &str) -> Result<Vec<u8>, PatternError> {
    clothc_bundle::limits::read_limited(path, MAX_PATTERN_FILE_BYTES, "a pattern or WIF draft")
        .map_err(|why| {
            PatternError::one(Diagnostic::new(
                name,
                format!("cannot read the file: {why}"),
            ))
        })
}

impl Loaded {
    /// What the readers accepted beyond the specification or assumed (the WIF draft's
    /// warnings), one sentence each.
    pub fn warnings(&self) -> Vec<String> {
        self.draft
            .as_ref()
            .map(|d| d.1.warnings.clone())
            .unwrap_or_default()
    }

    /// The pattern's output settings.
    pub fn output(&self) -> OutputSpec {
        match &self.spec {
            PatternSpec::Woven(w) => w.output,
            PatternSpec::Knit(k) => k.output,
        }
    }

    /// Checks the pattern and lowers it to the yarn intermediate form.
    pub fn lower(&self) -> Result<Fabric, PatternError> {
        let src = woven::Source {
            file: &self.source.name,
            text: &self.source.text,
        };
        let f = match &self.spec {
            PatternSpec::Woven(w) => {
                woven::lower_woven(w, &src, self.draft.as_ref().map(|d| &d.1))?
            }
            PatternSpec::Knit(k) => knit::lower_knit(k, &src)?,
        };
        // Enough repeats along the yarns for the ply twist to come within 1.5° of the request
        // (the ply pattern must wrap with the tile), then near-square texels; both within
        // the tile's point bound, checked before anything is repeated.
        let (nx, ny) = self.repeats(&f)?;
        let f = if (nx, ny) == (1, 1) {
            f
        } else {
            f.repeated(nx, ny).refinished()
        };
        let mut f = f.squared();
        if f.name.is_empty() {
            f.name = Path::new(&self.source.name)
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
        }
        Ok(f)
    }

    /// The ply-twist repeats of `f` that, with the near-square repeats after them, keep the
    /// tile within [`fabric::MAX_TILE_POINTS`]: the best twist that fits (fewer repeats,
    /// a coarser twist, when the best one would not). An error when not even the tile
    /// itself, squared, fits.
    fn repeats(&self, f: &Fabric) -> Result<(usize, usize), PatternError> {
        let points = f.points().max(1);
        let total = |nx: usize, ny: usize| {
            let t = glam::DVec2::new(f.tile.x * nx as f64, f.tile.y * ny as f64);
            points.saturating_mul(nx * ny * fabric::square_repeats_of(t))
        };
        for budget in (1..=16usize).rev() {
            let (nx, ny) = f.twist_repeats_within(budget);
            if total(nx, ny) <= fabric::MAX_TILE_POINTS {
                return Ok((nx, ny));
            }
        }
        let k = f.square_repeats();
        let hint = if self.draft.is_some() {
            "; a draft whose warp and weft differ that much often lacks a `Units=` line in \
             [WARP] or [WEFT] (a spacing then reads as decipoints): check the draft's spacing \
             and units"
        } else {
            ""
        };
        let msg = if k > 1 {
            format!(
                "the tile is {:.4} × {:.4} mm, and repeated {k}× along its shorter side for \
                 near-square texels it would hold {} centreline points, more than the {} one \
                 tile may have (the bound on the compile's memory){hint}",
                f.tile.x,
                f.tile.y,
                points.saturating_mul(k),
                fabric::MAX_TILE_POINTS
            )
        } else {
            format!(
                "the tile holds {points} centreline points, more than the {} one tile may have \
                 (the bound on the compile's memory): make the pattern's repeat smaller{hint}",
                fabric::MAX_TILE_POINTS
            )
        };
        Err(PatternError {
            diagnostics: vec![error::Diagnostic::new(self.source.name.clone(), msg)],
        })
    }

    /// Content hash of everything a compile depends on (the compiler's code through
    /// [`COMPILER_REVISION`]).
    pub fn hash(&self, settings: RasterSettings) -> String {
        let draft = self.draft.as_ref().map_or("", |d| d.0.text.as_str());
        clothc_bundle::input_hash(&[
            b"compile",
            env!("CARGO_PKG_VERSION").as_bytes(),
            &COMPILER_REVISION.to_le_bytes(),
            self.source.text.as_bytes(),
            draft.as_bytes(),
            &settings.resolution.to_le_bytes(),
            &settings.supersampling.to_le_bytes(),
        ])
    }
}

/// The revision of the compiler's lowering and rasterising, part of every compile's content
/// hash: bump it with any change that alters the maps of some pattern, so that a stage cache
/// made before never serves the old maps under the new code (the crate version alone changes
/// only at releases). 2: the ply groove is capped at a round ply (a ply twist near 90°).
pub const COMPILER_REVISION: u32 = 2;

/// The manifest's yarn table for a fabric; `id` = 1 + index.
pub fn yarn_records(f: &Fabric) -> Vec<YarnRecord> {
    let dir = |t: spec::Twist| format!("{t:?}");
    f.yarns
        .iter()
        .enumerate()
        .map(|(k, y)| YarnRecord {
            id: k as u32 + 1,
            kind: y.kind.name().into(),
            thread: y.thread,
            name: y.yarn_name.clone(),
            width_mm: (2.0 * y.half_width) as f32,
            thickness_mm: (2.0 * y.half_thickness) as f32,
            plies: y.plies.count,
            ply_twist_deg: y.plies.twist.to_degrees() as f32,
            effective_ply_twist_deg: y.effective_ply_twist.to_degrees() as f32,
            ply_direction: dir(y.plies.direction),
            fiber_twist_deg: y.plies.fiber_twist.to_degrees() as f32,
            fiber_direction: dir(y.plies.fiber_direction),
            appearance: AppearanceRecord {
                k_rs: y.appearance.k_rs,
                k_rd: y.appearance.k_rd,
                k_ts: y.appearance.k_ts,
                k_td: y.appearance.k_td,
                sigma: y.appearance.sigma,
                thickness: y.appearance.thickness,
                w: y.appearance.w,
            },
        })
        .collect()
}
