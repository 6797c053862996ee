//! Quality presets: named points of the knob grid that `clothc trade` measures, chosen from
//! the measured Pareto front (`docs/trade.md`, the sweep `pipelines/trade/fabrics.ron`).
//!
//! ```ron
//! Pipeline(scene: "scenes/quickstart.ron", fabrics: { … }, quality: Preview)
//! ```
//! or `clothc run PIPELINE --quality Final`. A preset sets each fabric's map resolution, the
//! precompute's azimuths and `A_G` table, the cloth's visibility and mip levels, and the
//! samples per pixel. Whatever the pipeline states explicitly wins: a fabric's `resolution`
//! or `shadowing`, a `precompute: (…)` section (all of its knobs), `render: (spp: …)` or
//! `--spp`, and the scene material's own `visibility`, `levels` or `model`. `Reference` is the
//! explicit model (`model: Explicit`, flat `Rectangle` shapes only). Without a preset nothing
//! changes: the pattern's resolution, the default precompute, the scene's spp.

use serde::Deserialize;

/// A quality preset.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Quality {
    Draft,
    Preview,
    Final,
    Reference,
}

/// The knobs a preset sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Knobs {
    pub resolution: u32,
    pub azimuths: usize,
    pub ag_size: (usize, usize),
    /// `None`: no shadowing (`V ≡ 1`, `F ≡ 1`); `Some(exact)`: ASG or exact visibility.
    pub visibility: Option<bool>,
    /// Footprint mip levels (`false`: level 0 everywhere).
    pub mip: bool,
    pub spp: u32,
    /// The explicit reference instead of the meso model.
    pub explicit: bool,
}

/// The relative RMSE band (noise removed, against the explicit reference, `docs/trade.md`)
/// measured for a preset over the sweep's fabrics, under each lighting: `(lighting, lowest,
/// highest)` in per cent.
pub type Band = [(&'static str, f64, f64); 3];

impl Quality {
    pub const ALL: [Quality; 4] = [
        Quality::Draft,
        Quality::Preview,
        Quality::Final,
        Quality::Reference,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Quality::Draft => "Draft",
            Quality::Preview => "Preview",
            Quality::Final => "Final",
            Quality::Reference => "Reference",
        }
    }

    /// Parses a preset name as `--quality` takes it (case-insensitive).
    pub fn parse(s: &str) -> Option<Quality> {
        Quality::ALL
            .into_iter()
            .find(|q| q.name().eq_ignore_ascii_case(s))
    }

    /// The preset's knobs (the values `docs/trade.md` chose and measured).
    pub fn knobs(self) -> Knobs {
        match self {
            Quality::Draft => Knobs {
                resolution: 128,
                azimuths: 32,
                ag_size: (32, 64),
                visibility: None,
                mip: true,
                spp: 16,
                explicit: false,
            },
            Quality::Preview => Knobs {
                resolution: 128,
                azimuths: 32,
                ag_size: (32, 64),
                visibility: Some(false),
                mip: true,
                spp: 64,
                explicit: false,
            },
            Quality::Final => Knobs {
                resolution: 128,
                azimuths: 32,
                ag_size: (32, 64),
                visibility: Some(false),
                mip: true,
                spp: 256,
                explicit: false,
            },
            Quality::Reference => Knobs {
                resolution: 512,
                azimuths: 32,
                ag_size: (32, 64),
                visibility: None,
                mip: false,
                spp: 512,
                explicit: true,
            },
        }
    }

    /// The measured error band of the preset: the per-pixel relative RMSE against the explicit
    /// reference (R2, noise removed), lowest and highest over the sweep's three fabrics, per
    /// lighting (`docs/trade.md`, "Presets"; a test checks that the two agree). The reference's
    /// own is its noise floor: 0.
    pub fn band(self) -> Band {
        match self {
            Quality::Draft => [
                ("front", 20.0, 37.0),
                ("back", 30.0, 53.0),
                ("grazing", 43.0, 73.0),
            ],
            Quality::Preview | Quality::Final => [
                ("front", 21.0, 44.0),
                ("back", 30.0, 63.0),
                ("grazing", 53.0, 85.0),
            ],
            Quality::Reference => [
                ("front", 0.0, 0.0),
                ("back", 0.0, 0.0),
                ("grazing", 0.0, 0.0),
            ],
        }
    }

    /// One line for the model report: the preset, its knobs and its measured error band.
    pub fn report_line(self) -> String {
        let k = self.knobs();
        let band: Vec<String> = self
            .band()
            .iter()
            .map(|(l, lo, hi)| format!("{l} {lo:.0}–{hi:.0} %"))
            .collect();
        let what = if k.explicit {
            format!("explicit reference at {}², {} spp", k.resolution, k.spp)
        } else {
            format!(
                "{}² maps, {} azimuths, A_G {}×{}, visibility {}, levels {}, {} spp",
                k.resolution,
                k.azimuths,
                k.ag_size.0,
                k.ag_size.1,
                match k.visibility {
                    None => "off",
                    Some(false) => "ASG",
                    Some(true) => "exact",
                },
                if k.mip { "all" } else { "finest" },
                k.spp
            )
        };
        format!(
            "quality {}: {what}; measured relative RMSE against the explicit reference \
             (docs/trade.md): {} (settings the pipeline states override the preset's)",
            self.name(),
            band.join(", ")
        )
    }
}
