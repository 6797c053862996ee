//! The trade spec: which fabrics, lightings and settings to measure against the explicit
//! reference.
//!
//! ```ron
//! // pipelines/trade/quick.ron
//! Trade(
//!     // Fabric name → pattern file (relative to this file).
//!     fabrics: { "denim": "../../patterns/denim.ron", "sheer": "../../patterns/sheer-plain.ron" },
//!     // Front: light beside the camera, 30° off the normal. Back: the light behind the
//!     // cloth, seen through it. Grazing: the camera 80° off the normal.
//!     lightings: [Front, Back, Grazing],
//!     // The film and the width of the swatch the camera sees, in mm (physical scale).
//!     film: (width: 64, height: 64),
//!     swatch_mm: 30,
//!     // The explicit reference: its map resolution and samples per pixel (at least every
//!     // setting's). Rendered in the local frame (R2, what errors are measured against) and
//!     // the macro frame (R1, the meso estimator's own target, the `_r1` columns).
//!     reference: (resolution: 512, spp: 256),
//!     // The knob grid: every combination is one setting. A knob left out keeps its
//!     // default (shown); a list must not be empty. `grids: [(…), (…)]` adds more grids
//!     // (the settings are the union).
//!     grid: (
//!         model: [Meso],               // or Explicit / ExplicitMacro (no precompute knobs)
//!         resolution: [256],           // map texels per tile side
//!         azimuths: [32],              // horizon azimuths of the precompute
//!         ag_size: [(32, 64)],         // A_G table (θ, φ) cells
//!         visibility: [Asg],           // Off (V ≡ 1, F ≡ 1), Asg, Exact
//!         levels: [All],               // All (footprint mip levels) or Finest
//!         spp: [64],
//!     ),
//! )
//! ```
//! Unknown fields are errors; a malformed file names the file, line, column and field.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A parsed trade spec.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename = "Trade")]
pub struct TradeSpec {
    pub fabrics: BTreeMap<String, String>,
    #[serde(default = "default_lightings")]
    pub lightings: Vec<Lighting>,
    #[serde(default)]
    pub film: Film,
    #[serde(default = "default_swatch")]
    pub swatch_mm: f32,
    #[serde(default)]
    pub reference: Reference,
    #[serde(default)]
    pub grid: Option<Grid>,
    /// More grids: the settings are the union of `grid` and these (a sweep of the
    /// precompute knobs at one resolution beside a sweep of resolutions, say).
    #[serde(default)]
    pub grids: Vec<Grid>,
}

impl TradeSpec {
    /// Every grid of the spec: `grid` (the default grid when neither it nor `grids` is given)
    /// and `grids`.
    pub fn all_grids(&self) -> Vec<Grid> {
        let mut v: Vec<Grid> = self.grid.iter().cloned().collect();
        v.extend(self.grids.iter().cloned());
        if v.is_empty() {
            v.push(Grid::default());
        }
        v
    }

    /// The settings of every grid, each once, in order.
    pub fn settings(&self) -> Vec<Setting> {
        let mut out: Vec<Setting> = Vec::new();
        for g in self.all_grids() {
            for s in g.settings() {
                if !out.contains(&s) {
                    out.push(s);
                }
            }
        }
        out
    }
}

fn default_lightings() -> Vec<Lighting> {
    vec![Lighting::Front, Lighting::Back, Lighting::Grazing]
}
fn default_swatch() -> f32 {
    30.0
}

/// A lighting set-up of the swatch.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Lighting {
    Front,
    Back,
    Grazing,
}

impl Lighting {
    pub fn name(self) -> &'static str {
        match self {
            Lighting::Front => "front",
            Lighting::Back => "back",
            Lighting::Grazing => "grazing",
        }
    }
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Film {
    pub width: u32,
    pub height: u32,
}

impl Default for Film {
    fn default() -> Self {
        Film {
            width: 64,
            height: 64,
        }
    }
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    #[serde(default = "default_ref_resolution")]
    pub resolution: u32,
    #[serde(default = "default_ref_spp")]
    pub spp: u32,
}

fn default_ref_resolution() -> u32 {
    512
}
fn default_ref_spp() -> u32 {
    256
}

impl Default for Reference {
    fn default() -> Self {
        Reference {
            resolution: default_ref_resolution(),
            spp: default_ref_spp(),
        }
    }
}

/// How a setting renders the cloth: the meso model, or the explicit model in the local
/// frame (R2, the reference) or the macro frame (R1, the meso estimator's own target).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Model {
    Meso,
    Explicit,
    ExplicitMacro,
}

impl Model {
    pub fn is_explicit(self) -> bool {
        self != Model::Meso
    }
}

/// The visibility of the meso model.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Visibility {
    Off,
    Asg,
    Exact,
}

/// Which mip levels the meso model uses.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Levels {
    All,
    Finest,
}

/// The knob grid (each list one knob's values).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    #[serde(default = "d_model")]
    pub model: Vec<Model>,
    #[serde(default = "d_resolution")]
    pub resolution: Vec<u32>,
    #[serde(default = "d_azimuths")]
    pub azimuths: Vec<usize>,
    #[serde(default = "d_ag_size")]
    pub ag_size: Vec<(usize, usize)>,
    #[serde(default = "d_visibility")]
    pub visibility: Vec<Visibility>,
    #[serde(default = "d_levels")]
    pub levels: Vec<Levels>,
    #[serde(default = "d_spp")]
    pub spp: Vec<u32>,
}

fn d_model() -> Vec<Model> {
    vec![Model::Meso]
}
fn d_resolution() -> Vec<u32> {
    vec![256]
}
fn d_azimuths() -> Vec<usize> {
    vec![32]
}
fn d_ag_size() -> Vec<(usize, usize)> {
    vec![(32, 64)]
}
fn d_visibility() -> Vec<Visibility> {
    vec![Visibility::Asg]
}
fn d_levels() -> Vec<Levels> {
    vec![Levels::All]
}
fn d_spp() -> Vec<u32> {
    vec![64]
}

impl Default for Grid {
    fn default() -> Self {
        Grid {
            model: d_model(),
            resolution: d_resolution(),
            azimuths: d_azimuths(),
            ag_size: d_ag_size(),
            visibility: d_visibility(),
            levels: d_levels(),
            spp: d_spp(),
        }
    }
}

/// One point of the grid.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Setting {
    pub model: Model,
    pub resolution: u32,
    pub azimuths: usize,
    pub ag_size: (usize, usize),
    pub visibility: Visibility,
    pub levels: Levels,
    pub spp: u32,
}

impl Setting {
    /// A short name of the setting (its output directory and plot label), e.g.
    /// `meso-r256-a32-ag32x64-asg-all-s64` or `explicit-r512-s256`.
    pub fn id(&self) -> String {
        match self.model {
            Model::Explicit => format!("explicit-r{}-s{}", self.resolution, self.spp),
            Model::ExplicitMacro => format!("explicit-macro-r{}-s{}", self.resolution, self.spp),
            Model::Meso => format!(
                "meso-r{}-a{}-ag{}x{}-{}-{}-s{}",
                self.resolution,
                self.azimuths,
                self.ag_size.0,
                self.ag_size.1,
                match self.visibility {
                    Visibility::Off => "off",
                    Visibility::Asg => "asg",
                    Visibility::Exact => "exact",
                },
                match self.levels {
                    Levels::All => "all",
                    Levels::Finest => "finest",
                },
                self.spp
            ),
        }
    }
}

impl Grid {
    /// Every combination of the knobs, in a fixed order, without duplicates (the explicit
    /// model ignores the precompute and level knobs, so its combinations collapse). With
    /// `visibility: Off` the precompute knobs do not apply either.
    pub fn settings(&self) -> Vec<Setting> {
        let mut out = Vec::new();
        for &model in &self.model {
            for &resolution in &self.resolution {
                for &azimuths in &self.azimuths {
                    for &ag_size in &self.ag_size {
                        for &visibility in &self.visibility {
                            for &levels in &self.levels {
                                for &spp in &self.spp {
                                    let mut s = Setting {
                                        model,
                                        resolution,
                                        azimuths,
                                        ag_size,
                                        visibility,
                                        levels,
                                        spp,
                                    };
                                    if model.is_explicit() || visibility == Visibility::Off {
                                        s.azimuths = 0;
                                        s.ag_size = (0, 0);
                                    }
                                    if model.is_explicit() {
                                        s.visibility = Visibility::Off;
                                        s.levels = Levels::Finest;
                                    }
                                    if !out.contains(&s) {
                                        out.push(s);
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

/// A trade spec that is wrong: `file:line:col: field: message` (the pipeline spec's error).
pub use clothc_pipeline::spec::SpecError;

/// The line and column (1-based) of the first `key:` in `text`, for values checked after
/// parsing; the file's start when it does not appear.
fn locate(text: &str, key: &str) -> (usize, usize) {
    let pat = format!("{key}:");
    for (i, line) in text.lines().enumerate() {
        if let Some(c) = line.find(&pat) {
            let before = &line[..c];
            let boundary = before
                .chars()
                .last()
                .is_none_or(|ch| !ch.is_alphanumeric() && ch != '_');
            if boundary && !before.trim_start().starts_with("//") {
                return (i + 1, c + 1);
            }
        }
    }
    (1, 1)
}

/// Parses and checks a trade spec; `file` names it in errors.
pub fn parse(text: &str, file: &Path) -> Result<TradeSpec, SpecError> {
    let spec: TradeSpec = clothc_pipeline::spec::parse_ron(text, file)?;
    let err = |line, col, field: String, msg: String| SpecError::new(file, line, col, field, msg);
    let at = |key: &str, field: &str, msg: String| {
        let (l, c) = locate(text, key);
        err(l, c, field.to_owned(), msg)
    };
    if spec.fabrics.is_empty() {
        return Err(at("fabrics", "fabrics", "name at least one fabric".into()));
    }
    if spec.lightings.is_empty() {
        return Err(at(
            "lightings",
            "lightings",
            "name at least one lighting".into(),
        ));
    }
    for (gi, g) in spec.all_grids().iter().enumerate() {
        let name = if spec.grid.is_some() && gi == 0 {
            "grid".to_string()
        } else {
            format!("grids[{}]", gi - usize::from(spec.grid.is_some()))
        };
        for (knob, len) in [
            ("model", g.model.len()),
            ("resolution", g.resolution.len()),
            ("azimuths", g.azimuths.len()),
            ("ag_size", g.ag_size.len()),
            ("visibility", g.visibility.len()),
            ("levels", g.levels.len()),
            ("spp", g.spp.len()),
        ] {
            if len == 0 {
                return Err(at(
                knob,
                &format!("{name}.{knob}"),
                "an empty list: give at least one value (or leave the knob out for its default)"
                    .into(),
            ));
            }
        }
    }
    let range = |key: &str, field: &str, v: u64, lo: u64, hi: u64| {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(at(key, field, format!("{v} is out of range {lo}..={hi}")))
        }
    };
    range(
        "resolution",
        "reference.resolution",
        spec.reference.resolution as u64,
        8,
        4096,
    )?;
    for g in spec.all_grids() {
        for &r in &g.resolution {
            range("resolution", "grid.resolution", r as u64, 8, 4096)?;
        }
        for &s in &g.spp {
            range("spp", "grid.spp", s as u64, 1, 1 << 20)?;
        }
        for &a in &g.azimuths {
            range("azimuths", "grid.azimuths", a as u64, 4, 256)?;
        }
        for &(t, p) in &g.ag_size {
            range("ag_size", "grid.ag_size", t as u64, 2, 1024)?;
            range("ag_size", "grid.ag_size", p as u64, 2, 2048)?;
        }
    }
    range("width", "film.width", spec.film.width as u64, 4, 4096)?;
    range("height", "film.height", spec.film.height as u64, 4, 4096)?;
    if !(spec.swatch_mm > 0.0 && spec.swatch_mm.is_finite()) {
        return Err(at(
            "swatch_mm",
            "swatch_mm",
            format!("{} must be finite and > 0", spec.swatch_mm),
        ));
    }
    let max_spp = spec
        .all_grids()
        .iter()
        .flat_map(|g| g.spp.clone())
        .max()
        .unwrap_or(1);
    if spec.reference.spp < max_spp {
        let (l, c) = locate(text, "reference");
        return Err(err(
            l,
            c,
            "reference.spp".into(),
            format!(
                "the reference has {} spp, fewer than the settings' {max_spp}: it must be the \
                 least noisy image of the sweep",
                spec.reference.spp
            ),
        ));
    }
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> Result<TradeSpec, SpecError> {
        parse(text, Path::new("t.ron"))
    }

    #[test]
    fn defaults_and_the_grid_product() {
        let s =
            p(r#"Trade(fabrics: {"a": "a.ron"}, grid: (spp: [16, 64], visibility: [Off, Asg]))"#)
                .unwrap();
        assert_eq!(s.lightings.len(), 3);
        let set = s.settings();
        // Off ignores the precompute knobs; the product is 2 × 2 = 4.
        assert_eq!(set.len(), 4);
        assert!(set
            .iter()
            .any(|x| x.id() == "meso-r256-a0-ag0x0-off-all-s16"));
        assert!(set
            .iter()
            .any(|x| x.id() == "meso-r256-a32-ag32x64-asg-all-s64"));
        let s =
            p(r#"Trade(fabrics: {"a": "a.ron"}, grid: (model: [Explicit], azimuths: [8, 16]))"#)
                .unwrap();
        assert_eq!(
            s.settings().len(),
            1,
            "explicit collapses the precompute knobs"
        );
    }

    #[test]
    fn grids_add_up_without_duplicates() {
        let s = p(r#"Trade(fabrics: {"a": "a.ron"}, grid: (spp: [16, 64]),
                       grids: [(spp: [64, 256]), (visibility: [Off])])"#)
        .unwrap();
        let ids: Vec<String> = s.settings().iter().map(Setting::id).collect();
        assert_eq!(ids.len(), 4, "{ids:?}");
        assert!(ids.contains(&"meso-r256-a32-ag32x64-asg-all-s256".to_string()));
        assert!(ids.contains(&"meso-r256-a0-ag0x0-off-all-s64".to_string()));
        let e = p(r#"Trade(fabrics: {"a": "a.ron"}, grids: [(spp: [])])"#).unwrap_err();
        assert_eq!(e.field, "grids[0].spp", "{e}");
    }

    #[test]
    fn bad_specs_are_located() {
        let e = p("Trade(\n  fabrics: {\"a\": \"a.ron\"},\n  grid: (sp: [4]),\n)").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (3, "grid.sp"), "{e}");
        assert!(e.msg.contains("`spp`"), "{e}");
        let e = p("Trade(\n  fabrics: {\"a\": \"a.ron\"},\n  grid: (spp: []),\n)").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (3, "grid.spp"), "{e}");
        assert!(e.msg.contains("empty"), "{e}");
        let e = p(
            "Trade(\n  fabrics: {\"a\": \"a.ron\"},\n  reference: (spp: 16),\n  grid: (spp: [64]),\n)",
        )
        .unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (3, "reference.spp"), "{e}");
        let e = p("Trade(fabrics: {})").unwrap_err();
        assert_eq!(e.field, "fabrics");
        let e = p("Trade(fabrics: {\"a\": \"a.ron\"}, film: (width: 0, height: 8))").unwrap_err();
        assert_eq!(e.field, "film.width", "{e}");
    }
}
