//! The pipeline file: what to compile, how to precompute it, which scene to render it in.
//!
//! ```ron
//! // pipelines/quickstart.ron
//! Pipeline(
//!     // The scene, relative to this file. Its cloth materials may leave out `bundle`:
//!     // the pipeline supplies it from `fabrics`.
//!     scene: "scenes/quickstart.ron",
//!     // Scene material name → the pattern it is made of (relative to this file).
//!     fabrics: {
//!         "cloth": (pattern: "../patterns/denim.ron",
//!                   // Optional: override the pattern's output.resolution / supersampling.
//!                   resolution: 256, supersampling: 4,
//!                   // Optional: override the material's `shadowing` (V and A_G on or off).
//!                   shadowing: true),
//!         // Or an already compiled bundle instead of a pattern:
//!         // "panel": (bundle: "../out/sheer.bundle"),
//!     },
//!     // Optional, these are the defaults (as `clothc precompute`).
//!     precompute: (azimuths: 32, ag_size: (32, 64), ag_texels: 256),
//!     // Optional: a quality preset (Draft, Preview, Final, Reference; `crate::quality`),
//!     // the knobs chosen from the measured speed–accuracy trade (docs/trade.md). Settings
//!     // given here explicitly override it.
//!     quality: Preview,
//!     // Optional: override the scene's film and seed.
//!     render: (spp: 16, width: 320, height: 240, seed: 0),
//!     // Optional: which cloth models render the fabrics (default `[Clothc]`). Each model
//!     // renders the scene once, its fabrics' cloth materials replaced by that model converted
//!     // from the same pattern (`clothc_baselines::convert`; a fabric given as `bundle:` has
//!     // no pattern and works with `Clothc` only). One model writes `OUTPUT/image.*`; several
//!     // write `OUTPUT/<model>/image.*` (`clothc`, `irawan`, `jin`, `sadeghi`), each render
//!     // cached on its own, with one report section and one timings row per model.
//!     models: [Clothc, Irawan, Jin, Sadeghi],
//!     // Optional: where the image, its timings and the model report go (default
//!     // `../out/<pipeline name>`), and the stage cache (default `../out/cache`), both
//!     // relative to this file.
//!     output: "../out/quickstart",
//!     cache: "../out/cache",
//! )
//! ```
//! Unknown fields are errors; a malformed file names the file, line, column and field.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// A parsed pipeline file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename = "Pipeline")]
pub struct PipelineSpec {
    pub scene: String,
    #[serde(default)]
    pub fabrics: BTreeMap<String, FabricSpec>,
    /// `None`: the defaults, or the quality preset's knobs.
    #[serde(default)]
    pub precompute: Option<PrecomputeSpec>,
    #[serde(default)]
    pub render: RenderSpec,
    #[serde(default)]
    pub output: Option<String>,
    #[serde(default)]
    pub cache: Option<String>,
    #[serde(default = "default_models")]
    pub models: Vec<ClothModel>,
    /// A quality preset ([`crate::quality`]); what the pipeline states explicitly wins.
    #[serde(default)]
    pub quality: Option<crate::quality::Quality>,
}

/// A cloth model a pipeline renders its fabrics with.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ClothModel {
    /// clothc's own maps and meso-scale BSDF (compile → precompute → render).
    Clothc,
    /// Irawan & Marschner 2012, converted from the pattern.
    Irawan,
    /// Jin et al. 2022, converted from the pattern.
    Jin,
    /// Sadeghi et al. 2013, converted from the pattern.
    Sadeghi,
}

impl ClothModel {
    pub const ALL: [ClothModel; 4] = [
        ClothModel::Clothc,
        ClothModel::Irawan,
        ClothModel::Jin,
        ClothModel::Sadeghi,
    ];

    /// The lower-case name (output directory, report, tables).
    pub fn name(self) -> &'static str {
        match self {
            ClothModel::Clothc => "clothc",
            ClothModel::Irawan => "irawan",
            ClothModel::Jin => "jin",
            ClothModel::Sadeghi => "sadeghi",
        }
    }

    /// The label in figures and tables (`ours` for clothc).
    pub fn label(self) -> &'static str {
        match self {
            ClothModel::Clothc => "Ours (clothc)",
            ClothModel::Irawan => "Irawan",
            ClothModel::Jin => "Jin",
            ClothModel::Sadeghi => "Sadeghi",
        }
    }

    /// The baseline model, `None` for clothc.
    pub fn baseline(self) -> Option<clothc_baselines::Model> {
        match self {
            ClothModel::Clothc => None,
            ClothModel::Irawan => Some(clothc_baselines::Model::Irawan),
            ClothModel::Jin => Some(clothc_baselines::Model::Jin),
            ClothModel::Sadeghi => Some(clothc_baselines::Model::Sadeghi),
        }
    }
}

fn default_models() -> Vec<ClothModel> {
    vec![ClothModel::Clothc]
}

/// What one cloth material of the scene is made of.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FabricSpec {
    /// A pattern file to compile (`.ron` or `.wif`), relative to the pipeline file.
    #[serde(default)]
    pub pattern: Option<String>,
    /// Or: an already compiled `NAME.bundle` directory, relative to the pipeline file.
    #[serde(default)]
    pub bundle: Option<String>,
    #[serde(default)]
    pub resolution: Option<u64>,
    #[serde(default)]
    pub supersampling: Option<u64>,
    #[serde(default)]
    pub shadowing: Option<bool>,
}

/// The precompute settings (see `clothc_precompute::Settings`).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PrecomputeSpec {
    #[serde(default = "default_azimuths")]
    pub azimuths: usize,
    #[serde(default = "default_ag_size")]
    pub ag_size: (usize, usize),
    #[serde(default = "default_ag_texels")]
    pub ag_texels: usize,
}

fn default_azimuths() -> usize {
    clothc_precompute::Settings::default().azimuths
}
fn default_ag_size() -> (usize, usize) {
    let s = clothc_precompute::Settings::default();
    (s.ag_theta, s.ag_phi)
}
fn default_ag_texels() -> usize {
    clothc_precompute::Settings::default().ag_texels
}

impl Default for PrecomputeSpec {
    fn default() -> Self {
        PrecomputeSpec {
            azimuths: default_azimuths(),
            ag_size: default_ag_size(),
            ag_texels: default_ag_texels(),
        }
    }
}

impl PrecomputeSpec {
    pub fn settings(&self) -> clothc_precompute::Settings {
        clothc_precompute::Settings {
            azimuths: self.azimuths,
            ag_theta: self.ag_size.0,
            ag_phi: self.ag_size.1,
            ag_texels: self.ag_texels,
            exact: false,
            // `clothc run` narrows this per fabric to the sides the scene needs.
            sides: clothc_precompute::Sides::Both,
        }
    }
}

/// Overrides of the scene's film and sampler settings.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RenderSpec {
    #[serde(default)]
    pub spp: Option<u32>,
    #[serde(default)]
    pub width: Option<u32>,
    #[serde(default)]
    pub height: Option<u32>,
    #[serde(default)]
    pub seed: Option<u32>,
}

/// A pipeline file that does not parse: `file:line:col: field: message`.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}:{col}: {}{msg}", if field.is_empty() { String::new() } else { format!("{field}: ") })]
pub struct SpecError {
    pub file: String,
    pub line: usize,
    pub col: usize,
    pub field: String,
    pub msg: String,
}

impl SpecError {
    /// The error at `line:col` (1-based) of `file`, in `field` (empty: the file as a whole).
    pub fn new(file: &Path, line: usize, col: usize, field: String, msg: String) -> SpecError {
        SpecError {
            file: file.display().to_string(),
            line,
            col,
            field,
            msg,
        }
    }
}

/// Deserialises RON text into `T` (`IMPLICIT_SOME`, unknown fields refused by `T`), with the
/// error located: `file:line:col: field: message`. The pipeline and trade specs share it.
pub fn parse_ron<T: serde::de::DeserializeOwned>(text: &str, file: &Path) -> Result<T, SpecError> {
    use ron::extensions::Extensions;
    let opts = ron::Options::default().with_default_extension(Extensions::IMPLICIT_SOME);
    let err = |line, col, field: String, msg: String| SpecError::new(file, line, col, field, msg);
    let mut de = ron::Deserializer::from_str_with_options(text, &opts).map_err(|e| {
        err(
            e.span.start.line,
            e.span.start.col,
            String::new(),
            e.code.to_string(),
        )
    })?;
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        let field = if field == "." { String::new() } else { field };
        let s = de.span_error(e.into_inner());
        err(
            s.span.start.line,
            s.span.start.col,
            field,
            s.code.to_string(),
        )
    })?;
    de.end().map_err(|e| {
        let s = de.span_error(e);
        err(
            s.span.start.line,
            s.span.start.col,
            String::new(),
            s.code.to_string(),
        )
    })?;
    Ok(value)
}

/// Parses pipeline text; `file` names it in errors.
pub fn parse(text: &str, file: &Path) -> Result<PipelineSpec, SpecError> {
    let spec: PipelineSpec = parse_ron(text, file)?;
    let err = |line, col, field: String, msg: String| SpecError::new(file, line, col, field, msg);
    let at = |needle: &str| {
        text.find(needle)
            .map(|at| {
                let before = &text[..at];
                let line = before.matches('\n').count() + 1;
                let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
                (line, col)
            })
            .unwrap_or((1, 1))
    };
    if spec.models.is_empty() {
        let (line, col) = at("models");
        return Err(err(
            line,
            col,
            "models".into(),
            "give at least one model (Clothc, Irawan, Jin, Sadeghi)".into(),
        ));
    }
    for (i, m) in spec.models.iter().enumerate() {
        if spec.models[..i].contains(m) {
            let (line, col) = at("models");
            return Err(err(
                line,
                col,
                "models".into(),
                format!("{m:?} is listed twice"),
            ));
        }
    }
    for (name, f) in &spec.fabrics {
        if f.pattern.is_some() == f.bundle.is_some() {
            let (line, col) = at(&format!("\"{name}\""));
            return Err(err(
                line,
                col,
                format!("fabrics.{name}"),
                "give exactly one of `pattern` (a pattern file to compile) and `bundle` (a compiled bundle)".into(),
            ));
        }
    }
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_file_takes_the_defaults() {
        let p = parse(
            r#"Pipeline(scene: "s.ron", fabrics: { "c": (pattern: "p.ron") })"#,
            Path::new("x.ron"),
        )
        .unwrap();
        assert_eq!(p.scene, "s.ron");
        assert_eq!(p.fabrics["c"].resolution, None);
        assert_eq!(p.fabrics["c"].pattern.as_deref(), Some("p.ron"));
        assert_eq!(p.precompute, None);
        assert_eq!(
            p.precompute.unwrap_or_default().settings(),
            clothc_precompute::Settings::default()
        );
        assert_eq!(p.render, RenderSpec::default());
        assert_eq!(p.models, [ClothModel::Clothc]);
    }

    #[test]
    fn models_parse_and_are_checked() {
        let p = parse(
            r#"Pipeline(scene: "s.ron", models: [Clothc, Irawan, Jin, Sadeghi])"#,
            Path::new("x.ron"),
        )
        .unwrap();
        assert_eq!(p.models, ClothModel::ALL);
        let e = parse(
            "Pipeline(scene: \"s.ron\",\n models: [Irawan, Irawan])",
            Path::new("x.ron"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("x.ron:2:") && e.contains("twice"), "{e}");
        let e = parse(
            r#"Pipeline(scene: "s.ron", models: [])"#,
            Path::new("x.ron"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("models") && e.contains("at least one"), "{e}");
        let e = parse(
            r#"Pipeline(scene: "s.ron", models: [Mitsuba])"#,
            Path::new("x.ron"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("models") && e.contains("Mitsuba"), "{e}");
    }

    #[test]
    fn errors_name_line_column_and_field() {
        let e = parse(
            "Pipeline(\n  scene: \"s.ron\",\n  fabrics: { \"c\": (pattern: \"p.ron\", resolutoin: 5) },\n)",
            Path::new("p/x.ron"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("p/x.ron:3:"), "{e}");
        assert!(e.contains("fabrics.c") && e.contains("resolutoin"), "{e}");
        let e = parse("Pipeline(scene: 3)", Path::new("x.ron"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x.ron:1:") && e.contains("scene"), "{e}");
        let e = parse(
            "Pipeline(scene: \"s\",\n fabrics: { \"c\": (pattern: \"p\", bundle: \"b\") })",
            Path::new("x.ron"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("x.ron:2:") && e.contains("exactly one"),
            "{e}"
        );
        let e = parse("Pipeline(fabrics: {})", Path::new("x.ron"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("scene"), "{e}");
    }
}
