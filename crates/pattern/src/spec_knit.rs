//! The pattern language for knits: what a `Knit(...)` pattern file may say.
//!
//! ```ron
//! Knit(
//!     name: "cable panel",
//!     chart: Rows([                       // bottom row first; see the conventions below
//!         "PP KKKK PP",
//!         "PP C4F PP",
//!         "PP KKKK PP",
//!         "PP KKKK PP",
//!     ]),
//!     // or a shortcut: Stockinette, ReverseStockinette, Garter, Rib(1), Rib(2), Seed, CablePanel
//!     gauge: PerTenCm(stitches: 22.0, rows: 30.0),   // or Loop(width: 4.5, height: 3.3) in mm
//!     yarn: (
//!         diameter: 1.1, compression: 0.85,
//!         plies: 3, ply_twist: 15.0, ply_direction: S, fiber_twist: 20.0, fiber_direction: Z,
//!         appearance: (k_rd: (0.7, 0.2, 0.2)),
//!     ),
//!     row_colors: [(0.7, 0.2, 0.2), (0.8, 0.8, 0.75)],   // optional stripes, repeated
//!     colorwork: (palette: {"R": (0.7, 0.1, 0.1), "W": (0.9, 0.9, 0.85)},
//!                 rows: ["RWWR", "WRRW"]),              // optional per-stitch colours
//!     output: (resolution: 1024),
//! )
//! ```
//!
//! Chart conventions (as printed knitting charts): each symbol shows the stitch as it looks on
//! the right side (the front, +z); rows are listed bottom row first (the first row knitted), and
//! within a row symbols run left to right as seen on the front (u increasing). White space is
//! ignored. Symbols: `K` knit, `P` purl, and cables `C4F`, `C4B` (2 over 2), `C6F`, `C6B`
//! (3 over 3). A cable is worked in its row over 4 or 6 knit stitches: `F` holds the right half
//! in front and moves it left over the left half (a left-leaning cross), `B` crosses the right
//! half behind (a right-leaning cross). The loops that cross are those of the row below, whose
//! heads the cable row pulls through in their new places.
//!
//! The chart is one periodic tile: its columns repeat along u and its rows along v, so a cable
//! in the bottom row crosses the loops of the top row of the tile below.

use serde::{Deserialize, Deserializer};

use crate::spec::{
    de_compression, de_opt_rgb, de_plies, de_positive, de_rgb, de_rib, de_twist, Appearance,
    OutputSpec, Rgb, Twist,
};

/// A knitted fabric.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct KnitSpec {
    #[serde(default)]
    pub name: Option<String>,
    /// The stitch chart (default: stockinette).
    #[serde(default)]
    pub chart: Chart,
    /// Stitches and rows per 10 cm, or the loop size (default 22 stitches, 30 rows per 10 cm).
    #[serde(default)]
    pub gauge: Gauge,
    #[serde(default)]
    pub yarn: KnitYarn,
    /// Colours of successive rows (setting `k_rd` and `k_td`), repeated over the chart's rows.
    #[serde(default, deserialize_with = "de_rgb_list")]
    pub row_colors: Vec<Rgb>,
    /// Per-stitch colours (colourwork), overriding `row_colors`.
    #[serde(default)]
    pub colorwork: Option<Colorwork>,
    #[serde(default)]
    pub output: OutputSpec,
}

/// A stitch chart.
#[derive(Debug, Clone, Deserialize, PartialEq, Default)]
pub enum Chart {
    /// Stockinette (jersey): knit every stitch; V-shaped legs on the front.
    #[default]
    Stockinette,
    /// Reverse stockinette: purl every stitch; purl bumps on the front.
    ReverseStockinette,
    /// Garter: rows of knit and purl alternating (as seen on the front).
    Garter,
    /// n × n rib: n knit columns, n purl columns.
    Rib(#[serde(deserialize_with = "de_rib")] u32),
    /// Seed (moss): knit and purl alternating in both directions.
    Seed,
    /// A 14-stitch, 8-row panel with a left- and a right-crossing 2/2 cable.
    CablePanel,
    /// An explicit chart, bottom row first.
    Rows(Vec<String>),
}

impl Chart {
    /// The chart as rows of symbols, bottom row first.
    pub fn rows(&self) -> Vec<String> {
        let v = |r: &[&str]| r.iter().map(|s| s.to_string()).collect();
        match self {
            Chart::Stockinette => v(&["K"]),
            Chart::ReverseStockinette => v(&["P"]),
            Chart::Garter => v(&["K", "P"]),
            Chart::Rib(n) => {
                let n = *n as usize;
                vec![format!("{}{}", "K".repeat(n), "P".repeat(n))]
            }
            Chart::Seed => v(&["KP", "PK"]),
            Chart::CablePanel => v(&[
                "PP KKKK PP KKKK PP",
                "PP KKKK PP KKKK PP",
                "PP C4F  PP C4B  PP",
                "PP KKKK PP KKKK PP",
                "PP KKKK PP KKKK PP",
                "PP KKKK PP KKKK PP",
                "PP C4F  PP C4B  PP",
                "PP KKKK PP KKKK PP",
            ]),
            Chart::Rows(r) => r.clone(),
        }
    }
}

/// Per-stitch colours: a chart of palette symbols, bottom row first, one symbol per stitch,
/// left to right as seen on the front. It repeats on its own; the tile covers both it and the
/// stitch chart (the least common multiple of their sizes).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Colorwork {
    /// Single-character names → linear RGB albedos (`k_rd` and `k_td`).
    #[serde(deserialize_with = "de_palette")]
    pub palette: std::collections::BTreeMap<String, Rgb>,
    pub rows: Vec<String>,
}

fn de_palette<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<std::collections::BTreeMap<String, Rgb>, D::Error> {
    use serde::de::Error;
    let m = std::collections::BTreeMap::<String, (f32, f32, f32)>::deserialize(d)?;
    m.into_iter()
        .map(|(k, v)| {
            if k.chars().count() != 1 {
                return Err(D::Error::custom(format!(
                    "palette name `{k}` must be a single character"
                )));
            }
            let [r, g, b] = [v.0, v.1, v.2];
            if [r, g, b].iter().any(|c| !c.is_finite() || !(0.0..=1.0).contains(c)) {
                return Err(D::Error::custom(format!(
                    "palette colour `{k}` ({r}, {g}, {b}) is out of range: each component must be in [0, 1]"
                )));
            }
            Ok((k, [r, g, b]))
        })
        .collect()
}

/// Knitting gauge.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
pub enum Gauge {
    /// Stitches and rows per 10 cm.
    PerTenCm {
        #[serde(deserialize_with = "de_positive")]
        stitches: f32,
        #[serde(deserialize_with = "de_positive")]
        rows: f32,
    },
    /// Loop width and height (course spacing) in mm.
    Loop {
        #[serde(deserialize_with = "de_positive")]
        width: f32,
        #[serde(deserialize_with = "de_positive")]
        height: f32,
    },
}

impl Default for Gauge {
    fn default() -> Self {
        Gauge::PerTenCm {
            stitches: 22.0,
            rows: 30.0,
        }
    }
}

impl Gauge {
    /// Loop width and course spacing in mm.
    pub fn loop_mm(self) -> (f32, f32) {
        match self {
            Gauge::PerTenCm { stitches, rows } => (100.0 / stitches, 100.0 / rows),
            Gauge::Loop { width, height } => (width, height),
        }
    }
}

/// The knitting yarn.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct KnitYarn {
    /// Diameter in mm of the relaxed yarn (default 1.1).
    #[serde(deserialize_with = "de_positive")]
    pub diameter: f32,
    /// Flattening in (0, 1]: the cross-section becomes `d/√c` wide and `d·√c` thick (default 0.85).
    #[serde(deserialize_with = "de_compression")]
    pub compression: f32,
    #[serde(deserialize_with = "de_plies")]
    pub plies: u8,
    #[serde(deserialize_with = "de_twist")]
    pub ply_twist: f32,
    pub ply_direction: Twist,
    #[serde(deserialize_with = "de_twist")]
    pub fiber_twist: f32,
    pub fiber_direction: Twist,
    pub appearance: Appearance,
    /// Shortcut that sets `appearance.k_rd` and `appearance.k_td`.
    #[serde(deserialize_with = "de_opt_rgb")]
    pub color: Option<Rgb>,
}

impl Default for KnitYarn {
    fn default() -> Self {
        KnitYarn {
            diameter: 1.1,
            compression: 0.85,
            plies: 3,
            ply_twist: 15.0,
            ply_direction: Twist::S,
            fiber_twist: 20.0,
            fiber_direction: Twist::Z,
            appearance: Appearance::default(),
            color: None,
        }
    }
}

fn de_rgb_list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Rgb>, D::Error> {
    struct C(Rgb);
    impl<'de> Deserialize<'de> for C {
        fn deserialize<D2: Deserializer<'de>>(d: D2) -> Result<Self, D2::Error> {
            de_rgb(d).map(C)
        }
    }
    Ok(Vec::<C>::deserialize(d)?.into_iter().map(|c| c.0).collect())
}
