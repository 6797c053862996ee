//! The pattern language: what a `.ron` pattern file may say.
//!
//! A pattern file describes one periodic tile of fabric. The smallest useful file is
//!
//! ```ron
//! Woven(
//!     weave: Twill(over: 2, under: 1),
//! )
//! ```
//!
//! and everything else takes the defaults listed below. A fuller example:
//!
//! ```ron
//! Woven(
//!     name: "denim",
//!     weave: Twill(over: 3, under: 1, direction: Z), // or Plain, Basket(2), Satin(shafts: 5, step: 2),
//!                                                     // Matrix(["X..", ".X.", "..X"]), Wif("draft.wif")
//!     warp: (
//!         spacing: PerCm(24.0),        // or Pitch(0.42) in mm
//!         width: 0.40,                 // mm, across the yarn in the cloth plane
//!         thickness: 0.22,             // mm, through the cloth (elliptical cross-section)
//!         crimp: 0.1,                  // mm, amplitude of the centreline's undulation
//!         plies: 3, ply_twist: 15.0, ply_direction: S,
//!         fiber_twist: 20.0, fiber_direction: Z,
//!         appearance: (
//!             k_rs: (0.3, 0.3, 0.35), k_rd: (0.05, 0.08, 0.25),
//!             k_ts: (0.1, 0.1, 0.2), k_td: (0.05, 0.06, 0.2),
//!             sigma: 0.3, thickness: 2.0, w: 0.5,
//!         ),
//!     ),
//!     weft: (spacing: PerCm(18.0), appearance: (k_rd: (0.8, 0.8, 0.75))),
//!     yarns: { "red": (color: (0.6, 0.05, 0.04)) },   // named per-thread overrides
//!     weft_sequence: ["weft", "weft", "red"],          // repeats across the tile
//!     output: (resolution: 1024, supersampling: 4, seed: 7),
//! )
//! ```
//!
//! A WIF draft larger than one tile may be (4096 threads a set, 262 144 crossings) is cropped
//! with `threads`, numbered from 1 as in the draft:
//!
//! ```ron
//! Woven(weave: Wif("big.wif"), threads: (warp: (1, 512), weft: (1, 480)))
//! ```
//!
//! Conventions:
//! - Angles are in degrees, lengths in millimetres, colours are linear RGB albedos in [0, 1].
//! - `Matrix` rows are written as they appear in the cloth seen from the front: the first string
//!   is the top row (largest v), characters left to right are warp threads at increasing u.
//!   `X`, `x`, `#` or `1` = warp up (warp over weft); `.`, `-`, `o` or `0` = weft up.
//! - Twill `direction: Z` makes the float diagonal rise to the right (`/`), `S` to the left (`\`).
//! - Twist `S`/`Z` follows textile usage: a Z-twisted vertical yarn seen on its near face shows
//!   strands running up to the right (`/`, like the middle stroke of a Z), an S-twisted one up to
//!   the left (`\`). Seen from the other face the lean mirrors, as on a real yarn.
//! - A sequence names yarns: `"warp"`/`"weft"` are the base yarns, other names come from `yarns`.
//!   Each entry of `yarns` overrides only the fields it gives on the base yarn of the set it is
//!   used in; `color` sets both diffuse albedos `k_rd` and `k_td`.
//!
//! Knitted fabrics are `Knit(...)` patterns in the same language: see [`crate::spec_knit`].
//!
//! Unknown fields are errors. Out-of-range values are rejected while parsing, with the field's
//! path, its value and the allowed range.

use std::collections::BTreeMap;

use serde::{de::Error as _, Deserialize, Deserializer};

/// A linear RGB triple.
pub type Rgb = [f32; 3];

/// A pattern file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub enum PatternSpec {
    /// A woven fabric: a weave structure and its two yarn sets.
    Woven(WovenSpec),
    /// A knitted fabric: a stitch chart, a gauge and a yarn (see [`crate::spec_knit`]).
    Knit(crate::spec_knit::KnitSpec),
}

/// A woven fabric.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WovenSpec {
    /// A display name (defaults to the file name).
    #[serde(default)]
    pub name: Option<String>,
    /// The interlacement. `draft: Wif("file.wif")` is accepted as a synonym.
    #[serde(default, alias = "draft")]
    pub weave: Weave,
    /// The warp yarn (threads along v).
    #[serde(default)]
    pub warp: YarnSpec,
    /// The weft yarn (threads along u).
    #[serde(default)]
    pub weft: YarnSpec,
    /// Named overrides that sequences refer to.
    #[serde(default)]
    pub yarns: BTreeMap<String, YarnOverride>,
    /// Yarn names for successive warp threads, repeated across the tile.
    #[serde(default)]
    pub warp_sequence: Vec<String>,
    /// Yarn names for successive weft picks, repeated across the tile.
    #[serde(default)]
    pub weft_sequence: Vec<String>,
    /// A crop of a `Wif(..)` draft: the warp threads and picks to keep, first and last,
    /// numbered from 1 as the draft numbers them: `threads: (warp: (1, 400), weft: (1, 300))`
    /// (either set may be left out: all its threads). For drafts larger than one tile may be;
    /// the crop is taken before the search for a repeat.
    #[serde(default)]
    pub threads: Option<ThreadsSpec>,
    /// Rasterisation settings.
    #[serde(default)]
    pub output: OutputSpec,
}

/// Which threads of a WIF draft to keep (see [`WovenSpec::threads`]).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ThreadsSpec {
    #[serde(default)]
    pub warp: Option<(u32, u32)>,
    #[serde(default)]
    pub weft: Option<(u32, u32)>,
}

/// A weave structure.
#[derive(Debug, Clone, Deserialize, PartialEq, Default)]
pub enum Weave {
    /// Plain (tabby): over one, under one.
    #[default]
    Plain,
    /// Basket weave with `n` threads working together (2 gives the 2×2 basket).
    Basket(#[serde(deserialize_with = "de_basket")] u32),
    /// Twill: each warp passes over `over` picks and under `under`, shifted by one per pick.
    Twill(TwillSpec),
    /// Satin: one interlacement per thread in `shafts`, the next row shifted by `step`.
    Satin(SatinSpec),
    /// An explicit interlacement matrix, first string = top row. See the module doc.
    Matrix(Vec<String>),
    /// A WIF weaving draft, relative to the pattern file.
    Wif(String),
}

/// Twill parameters.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TwillSpec {
    #[serde(deserialize_with = "de_float_count")]
    pub over: u32,
    #[serde(deserialize_with = "de_float_count")]
    pub under: u32,
    /// `Z` (default): the diagonal rises to the right; `S`: to the left.
    #[serde(default = "default_twill_direction")]
    pub direction: Twist,
}

/// Satin parameters.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SatinSpec {
    #[serde(deserialize_with = "de_shafts")]
    pub shafts: u32,
    pub step: u32,
    /// `false` (default): warp-faced (the front shows warp floats); `true`: weft-faced.
    #[serde(default)]
    pub weft_faced: bool,
}

/// Twist or twill direction.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
pub enum Twist {
    S,
    Z,
}

fn default_twill_direction() -> Twist {
    Twist::Z
}

/// Thread spacing.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
pub enum Spacing {
    /// Threads per centimetre.
    PerCm(#[serde(deserialize_with = "de_positive")] f32),
    /// Centre-to-centre distance in mm.
    Pitch(#[serde(deserialize_with = "de_positive")] f32),
}

impl Spacing {
    /// Centre-to-centre distance in mm.
    pub fn pitch_mm(self) -> f32 {
        match self {
            Spacing::PerCm(n) => 10.0 / n,
            Spacing::Pitch(p) => p,
        }
    }
}

impl Default for Spacing {
    fn default() -> Self {
        Spacing::Pitch(0.5)
    }
}

/// One yarn: geometry, ply structure and appearance.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct YarnSpec {
    /// Thread spacing (default `Pitch(0.5)`).
    pub spacing: Spacing,
    /// Width in mm across the yarn in the cloth plane (default: the pitch, a dense weave).
    #[serde(deserialize_with = "de_opt_positive")]
    pub width: Option<f32>,
    /// Thickness in mm through the cloth (default: half the width).
    #[serde(deserialize_with = "de_opt_positive")]
    pub thickness: Option<f32>,
    /// Amplitude in mm of the centreline's undulation (default: the sum of the two yarn sets'
    /// half thicknesses, halved, so that crossing yarns touch).
    #[serde(deserialize_with = "de_opt_nonneg")]
    pub crimp: Option<f32>,
    /// Number of plies, 1 to 8 (default 3).
    #[serde(deserialize_with = "de_plies")]
    pub plies: u8,
    /// Angle in degrees of the plies around the yarn axis, in [0, 90) (default 15).
    #[serde(deserialize_with = "de_twist")]
    pub ply_twist: f32,
    /// Direction of the ply twist (default S).
    pub ply_direction: Twist,
    /// Angle in degrees of the fibers around each ply's axis, in [0, 90) (default 25).
    #[serde(deserialize_with = "de_twist")]
    pub fiber_twist: f32,
    /// Direction of the fiber twist (default Z, the opposite of the plies, as in real yarn).
    pub fiber_direction: Twist,
    /// Optical parameters carried into the maps.
    pub appearance: Appearance,
    /// Shortcut that sets `appearance.k_rd` and `appearance.k_td`.
    #[serde(deserialize_with = "de_opt_rgb")]
    pub color: Option<Rgb>,
}

impl Default for YarnSpec {
    fn default() -> Self {
        YarnSpec {
            spacing: Spacing::default(),
            width: None,
            thickness: None,
            crimp: None,
            plies: 3,
            ply_twist: 15.0,
            ply_direction: Twist::S,
            fiber_twist: 25.0,
            fiber_direction: Twist::Z,
            appearance: Appearance::default(),
            color: None,
        }
    }
}

/// The micro BSDF's parameters for one yarn.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Appearance {
    /// Specular reflection albedo (default 0.3 grey).
    #[serde(deserialize_with = "de_rgb")]
    pub k_rs: Rgb,
    /// Diffuse reflection albedo (default 0.6 grey).
    #[serde(deserialize_with = "de_rgb")]
    pub k_rd: Rgb,
    /// Specular transmission albedo (default 0.2 grey).
    #[serde(deserialize_with = "de_rgb")]
    pub k_ts: Rgb,
    /// Diffuse transmission albedo (default 0.4 grey).
    #[serde(deserialize_with = "de_rgb")]
    pub k_td: Rgb,
    /// SGGX fiber roughness in (0, 1] (default 0.3).
    #[serde(deserialize_with = "de_sigma")]
    pub sigma: f32,
    /// Optical thickness of the fiber slab, > 0 (default 2).
    #[serde(deserialize_with = "de_positive")]
    pub thickness: f32,
    /// Diffuse blend weight in [0, 1] (default 0.5).
    #[serde(deserialize_with = "de_unit")]
    pub w: f32,
}

impl Default for Appearance {
    fn default() -> Self {
        Appearance {
            k_rs: [0.3; 3],
            k_rd: [0.6; 3],
            k_ts: [0.2; 3],
            k_td: [0.4; 3],
            sigma: 0.3,
            thickness: 2.0,
            w: 0.5,
        }
    }
}

/// A named override: only the fields given replace the base yarn's.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct YarnOverride {
    pub spacing: Option<Spacing>,
    #[serde(deserialize_with = "de_opt_positive")]
    pub width: Option<f32>,
    #[serde(deserialize_with = "de_opt_positive")]
    pub thickness: Option<f32>,
    #[serde(deserialize_with = "de_opt_plies")]
    pub plies: Option<u8>,
    #[serde(deserialize_with = "de_opt_rgb")]
    pub color: Option<Rgb>,
    pub appearance: AppearanceOverride,
}

/// Optional appearance fields of an override.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AppearanceOverride {
    #[serde(deserialize_with = "de_opt_rgb")]
    pub k_rs: Option<Rgb>,
    #[serde(deserialize_with = "de_opt_rgb")]
    pub k_rd: Option<Rgb>,
    #[serde(deserialize_with = "de_opt_rgb")]
    pub k_ts: Option<Rgb>,
    #[serde(deserialize_with = "de_opt_rgb")]
    pub k_td: Option<Rgb>,
    #[serde(deserialize_with = "de_opt_sigma")]
    pub sigma: Option<f32>,
    #[serde(deserialize_with = "de_opt_positive")]
    pub thickness: Option<f32>,
    #[serde(deserialize_with = "de_opt_unit")]
    pub w: Option<f32>,
}

/// Rasterisation settings.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Texels per tile side, 1 to 16384 (default 1024).
    #[serde(deserialize_with = "de_resolution")]
    pub resolution: u32,
    /// Samples per texel on a square grid: 1, 4, 9, … 64 (default 4).
    #[serde(deserialize_with = "de_supersampling")]
    pub supersampling: u32,
    /// Enables small irregularities of yarn position and width, seeded by this number.
    pub seed: Option<u64>,
    /// Size of those irregularities.
    pub jitter: Jitter,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            resolution: 1024,
            supersampling: 4,
            seed: None,
            jitter: Jitter::default(),
        }
    }
}

/// Irregularities applied when a seed is given, as fractions of the pitch and width.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Jitter {
    /// Thread position offset, as a fraction of the pitch, in [0, 0.25] (default 0.03).
    #[serde(deserialize_with = "de_jitter")]
    pub position: f32,
    /// Relative width variation in [0, 0.25] (default 0.05).
    #[serde(deserialize_with = "de_jitter")]
    pub width: f32,
}

impl Default for Jitter {
    fn default() -> Self {
        Jitter {
            position: 0.03,
            width: 0.05,
        }
    }
}

pub const MAX_RESOLUTION: u32 = clothc_bundle::limits::MAX_MAP_RESOLUTION;

/// Range check shared by the deserializers and the CLI overrides.
pub fn check_range<T: PartialOrd + std::fmt::Display + Copy>(
    v: T,
    lo: T,
    hi: T,
    lo_open: bool,
    hi_open: bool,
    what: &str,
) -> Result<T, String> {
    let lo_ok = if lo_open { v > lo } else { v >= lo };
    let hi_ok = if hi_open { v < hi } else { v <= hi };
    if lo_ok && hi_ok {
        Ok(v)
    } else {
        let l = if lo_open { "(" } else { "[" };
        let h = if hi_open { ")" } else { "]" };
        let hi = match hi.to_string().as_str() {
            "inf" => "∞".to_string(),
            h => h.to_string(),
        };
        Err(format!(
            "{v} is out of range: {what} must be in {l}{lo}, {hi}{h}"
        ))
    }
}

fn finite<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
    let v = f32::deserialize(d)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(D::Error::custom(format!("{v} is not a finite number")))
    }
}

macro_rules! ranged_f32 {
    ($name:ident, $opt:ident, $lo:expr, $hi:expr, $lo_open:expr, $hi_open:expr, $what:expr) => {
        pub(crate) fn $name<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
            let v = finite(d)?;
            check_range(v, $lo, $hi, $lo_open, $hi_open, $what).map_err(D::Error::custom)
        }
        /// Present means given: the plain value, no `Some(..)` needed.
        #[allow(dead_code)]
        pub(crate) fn $opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f32>, D::Error> {
            $name(d).map(Some)
        }
    };
}

ranged_f32!(
    de_positive,
    de_opt_positive,
    0.0,
    f32::INFINITY,
    true,
    true,
    "the value"
);
ranged_f32!(
    de_nonneg,
    de_opt_nonneg,
    0.0,
    f32::INFINITY,
    false,
    true,
    "the value"
);
ranged_f32!(
    de_twist,
    de_opt_twist,
    0.0,
    90.0,
    false,
    true,
    "a twist angle (degrees)"
);
ranged_f32!(de_sigma, de_opt_sigma, 0.0, 1.0, true, false, "sigma");
ranged_f32!(de_unit, de_opt_unit, 0.0, 1.0, false, false, "the value");
ranged_f32!(
    de_jitter,
    de_opt_jitter,
    0.0,
    0.25,
    false,
    false,
    "a jitter fraction"
);

pub(crate) fn de_rgb<'de, D: Deserializer<'de>>(d: D) -> Result<Rgb, D::Error> {
    let v = <(f32, f32, f32)>::deserialize(d)?;
    for c in [v.0, v.1, v.2] {
        if !c.is_finite() || !(0.0..=1.0).contains(&c) {
            return Err(D::Error::custom(format!(
                "({}, {}, {}) is out of range: each albedo component must be in [0, 1]",
                v.0, v.1, v.2
            )));
        }
    }
    Ok([v.0, v.1, v.2])
}

pub(crate) fn de_opt_rgb<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Rgb>, D::Error> {
    de_rgb(d).map(Some)
}

macro_rules! ranged_uint {
    ($name:ident, $t:ty, $lo:expr, $hi:expr, $what:expr) => {
        pub(crate) fn $name<'de, D: Deserializer<'de>>(d: D) -> Result<$t, D::Error> {
            let v = u64::deserialize(d)?;
            let v = check_range(v, $lo, $hi, false, false, $what).map_err(D::Error::custom)?;
            Ok(v as $t)
        }
    };
}

ranged_uint!(de_plies, u8, 1, 8, "the number of plies");
ranged_f32!(
    de_compression,
    de_opt_compression,
    0.0,
    1.0,
    true,
    false,
    "compression"
);
ranged_uint!(de_basket, u32, 1, 64, "the basket size");
ranged_uint!(de_rib, u32, 1, 16, "the rib width");
ranged_uint!(de_float_count, u32, 1, 64, "a float length");
ranged_uint!(de_shafts, u32, 5, 64, "the number of satin shafts");
ranged_uint!(
    de_resolution,
    u32,
    1,
    MAX_RESOLUTION as u64,
    "the resolution"
);

fn de_opt_plies<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u8>, D::Error> {
    de_plies(d).map(Some)
}

fn de_supersampling<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u64::deserialize(d)?;
    check_supersampling(v).map_err(D::Error::custom)
}

/// Supersampling must be a perfect square from 1 to 64.
pub fn check_supersampling(v: u64) -> Result<u32, String> {
    let r = (v as f64).sqrt().round() as u64;
    if (1..=64).contains(&v) && r * r == v {
        Ok(v as u32)
    } else {
        Err(format!(
            "{v} is not allowed: supersampling must be a perfect square from 1 to 64 (1, 4, 9, 16, 25, 36, 49, 64)"
        ))
    }
}
