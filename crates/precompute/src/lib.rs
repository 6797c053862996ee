//! The precompute stage of clothc: from a compiled map bundle to the visibility and normaliser
//! data the meso-scale BSDF needs.
//!
//! For each side (front, seen from +z; back, seen from −z, its heights mirrored) and each texel:
//! 1. the exact horizon at `azimuths` evenly spaced azimuths, marched over the periodic height
//!    field with the neighbouring tiles' shadows ([`horizon`]);
//! 2. an anisotropic spherical Gaussian fitted in closed form to that visibility, and the
//!    exact visible fraction of the hemisphere ([`asg`]);
//! 3. per side, tables over outgoing directions of the normalisers `F` (visible fraction) and
//!    `A` (visible projected area), computed with the ASG — and, with `exact`, also with the
//!    exact horizons ([`ag`]). `A / cos θ` measures how good the visibility is (it is 1 for an
//!    exact, gapless height field).
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let (m, maps) = clothc_bundle::read_map_bundle("out/plain.bundle".as_ref())?;
//! let settings = clothc_precompute::Settings::default();
//! let pre = clothc_precompute::precompute(&maps, &settings, &|_| {})?;
//! let manifest = clothc_precompute::bundle::manifest_for(&m, &pre);
//! clothc_precompute::bundle::write_precompute("out/plain.pre".as_ref(), &manifest, &pre)?;
//! # Ok(()) }
//! ```
//!
//! Everything is a pure function of the maps and [`Settings`]: the output is the same bytes at
//! any thread count. For the renderer: evaluate visibility with [`Asg::eval`] (or
//! [`exact_visibility`] on the stored horizons when it is asked for exact visibility) and
//! normalise with the matching table (`ag` for the ASG, `ag_exact` for exact), `F` for
//! reading A of `MODEL-NOTES.md`, `A` for reading B. One precompute of the full-resolution
//! maps serves every mip level: the renderer filters the coarse levels from it
//! (`docs/model.md`, section 3), never from the visibility of a smoothed height field.
//! Files: [`bundle`] (`NAME.pre/`, documented in `docs/bundle-format.md`); pictures:
//! [`preview::preview_sheet`].

pub mod ag;
pub mod asg;
pub mod bundle;
pub mod horizon;
pub mod preview;

use clothc_bundle::{Maps, SideMaps};
use rayon::prelude::*;

pub use ag::AgTable;
pub use asg::{exact_visibility, fit_error, Asg};
pub use horizon::{HeightField, Horizons};

/// What the stage computes; every field is checked by [`Settings::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Settings {
    /// Horizon azimuths per texel: a multiple of 4 (so ±x and ±y are sampled), 4 to 1024.
    pub azimuths: usize,
    /// A_G table size: polar cells over [0, π/2) (1 to 1024) and azimuthal cells (1 to 4096).
    pub ag_theta: usize,
    pub ag_phi: usize,
    /// At most this many texels per axis enter the A_G integrals (one per cell of a
    /// stratified sub-grid, see [`ag::sample_texels`]), 1 to 16384.
    pub ag_texels: usize,
    /// Also keep the exact horizons and the A_G tables computed with them.
    pub exact: bool,
    /// Which cloth sides to compute. A side no ray reaches, of a cloth that lets no light
    /// through (no transmitting lobes, no gaps), needs nothing: `clothc run` leaves it out.
    pub sides: Sides,
}

/// The cloth sides a precompute covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sides {
    #[default]
    Both,
    Front,
    Back,
}

impl Sides {
    /// Whether `side` (`"front"` or `"back"`) is covered.
    pub fn has(self, side: &str) -> bool {
        match self {
            Sides::Both => side == "front" || side == "back",
            Sides::Front => side == "front",
            Sides::Back => side == "back",
        }
    }

    /// The covered sides in file order.
    pub fn names(self) -> Vec<&'static str> {
        clothc_bundle::SIDES
            .into_iter()
            .filter(|s| self.has(s))
            .collect()
    }

    /// The set of the given sides (`None` when empty).
    pub fn from_flags(front: bool, back: bool) -> Option<Sides> {
        match (front, back) {
            (true, true) => Some(Sides::Both),
            (true, false) => Some(Sides::Front),
            (false, true) => Some(Sides::Back),
            (false, false) => None,
        }
    }

    /// `both`, `front` or `back`.
    pub fn name(self) -> &'static str {
        match self {
            Sides::Both => "both",
            Sides::Front => "front",
            Sides::Back => "back",
        }
    }
}

impl std::str::FromStr for Sides {
    type Err = String;
    fn from_str(s: &str) -> Result<Sides, String> {
        match s {
            "both" => Ok(Sides::Both),
            "front" => Ok(Sides::Front),
            "back" => Ok(Sides::Back),
            _ => Err(format!("sides = {s:?}: expected both, front or back")),
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            azimuths: 32,
            ag_theta: 32,
            ag_phi: 64,
            ag_texels: 256,
            exact: false,
            sides: Sides::Both,
        }
    }
}

/// What can go wrong computing.
#[derive(Debug, thiserror::Error)]
pub enum PrecomputeError {
    #[error("{name} = {value}: {reason}")]
    Setting {
        name: &'static str,
        value: String,
        reason: String,
    },
    #[error("the maps cannot be precomputed: {0}")]
    Maps(String),
}

impl Settings {
    /// Checks every parameter; the error names the parameter, its value and the valid range.
    pub fn validate(&self) -> Result<(), PrecomputeError> {
        let bad = |name: &'static str, value: usize, reason: &str| {
            Err(PrecomputeError::Setting {
                name,
                value: value.to_string(),
                reason: reason.into(),
            })
        };
        if !(4..=1024).contains(&self.azimuths) || !self.azimuths.is_multiple_of(4) {
            return bad(
                "azimuths",
                self.azimuths,
                "must be a multiple of 4 from 4 to 1024",
            );
        }
        if !(1..=1024).contains(&self.ag_theta) {
            return bad("ag-size θ cells", self.ag_theta, "must be 1 to 1024");
        }
        if !(1..=4096).contains(&self.ag_phi) {
            return bad("ag-size φ cells", self.ag_phi, "must be 1 to 4096");
        }
        if !(1..=16384).contains(&self.ag_texels) {
            return bad("ag-texels", self.ag_texels, "must be 1 to 16384");
        }
        Ok(())
    }

    /// Units of work [`precompute`] reports through its progress callback for `n × n` maps.
    pub fn work_units(&self, n: usize) -> u64 {
        let ag = if self.exact { 2 } else { 1 } * self.ag_theta;
        self.sides.names().len() as u64 * (self.azimuths + n + ag) as u64
    }
}

/// Fit-error statistics of one side (L1, fraction of the hemisphere; see [`asg`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitStats {
    /// Texels measured (the A_G sub-grid).
    pub texels: usize,
    pub mean: f32,
    pub p95: f32,
    pub max: f32,
}

/// The precomputed data of one side.
#[derive(Debug, Clone, PartialEq)]
pub struct SidePre {
    /// Per texel (row-major like the maps): the visibility lobe.
    pub asg: Vec<Asg>,
    /// Per texel: exact visible fraction of the hemisphere (solid angle / 2π).
    pub visible: Vec<f32>,
    /// Normalisers with the ASG visibility.
    pub ag: AgTable,
    /// Normalisers with the exact visibility (`exact` only).
    pub ag_exact: Option<AgTable>,
    /// The exact horizons (`exact` only).
    pub horizons: Option<Horizons>,
    pub fit: FitStats,
}

/// The sides' precomputed data (those of [`Settings::sides`]), for maps of `resolution²`
/// texels.
#[derive(Debug, Clone, PartialEq)]
pub struct Precomputed {
    pub resolution: u32,
    pub tile_mm: [f32; 2],
    pub settings: Settings,
    /// Texels per axis the A_G sub-grid actually used.
    pub ag_texels_used: usize,
    /// `None`: not computed (see [`Settings::sides`]).
    pub front: Option<SidePre>,
    pub back: Option<SidePre>,
}

impl Precomputed {
    /// The data of `name` (`"front"` or `"back"`), if that side was computed.
    pub fn side(&self, name: &str) -> Option<&SidePre> {
        match name {
            "front" => self.front.as_ref(),
            "back" => self.back.as_ref(),
            _ => None,
        }
    }

    /// The computed sides with their names, in file order.
    pub fn sides(&self) -> impl Iterator<Item = (&'static str, &SidePre)> {
        [("front", self.front.as_ref()), ("back", self.back.as_ref())]
            .into_iter()
            .filter_map(|(n, s)| s.map(|s| (n, s)))
    }
}

/// Where the stage's time went (wall clock, both sides together): the visibility part
/// (horizons and ASG fits, "Pre (V)") and the normaliser tables ("Pre (A_G)").
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    pub v: std::time::Duration,
    pub ag: std::time::Duration,
}

/// Runs the stage on validated maps. `progress(units)` is called as work completes (total
/// [`Settings::work_units`]).
pub fn precompute(
    maps: &Maps,
    settings: &Settings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Precomputed, PrecomputeError> {
    precompute_timed(maps, settings, progress).map(|(p, _)| p)
}

/// [`precompute`], also saying how long the visibility and the `A_G` parts took.
pub fn precompute_timed(
    maps: &Maps,
    settings: &Settings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Precomputed, Timings), PrecomputeError> {
    settings.validate()?;
    let n = maps.resolution as usize;
    if n == 0 || maps.front.len() != n * n || maps.back.len() != n * n {
        return Err(PrecomputeError::Maps(format!(
            "the maps hold {} and {} texels, but resolution {n} needs {}",
            maps.front.len(),
            maps.back.len(),
            n * n
        )));
    }
    if !(maps.tile_mm[0].is_finite()
        && maps.tile_mm[1].is_finite()
        && maps.tile_mm[0] > 0.0
        && maps.tile_mm[1] > 0.0)
    {
        return Err(PrecomputeError::Maps(format!(
            "tile size {:?} mm is not positive",
            maps.tile_mm
        )));
    }
    for (name, s) in [("front", &maps.front), ("back", &maps.back)] {
        if let Some(k) = s.height.iter().position(|h| !h.is_finite()) {
            return Err(PrecomputeError::Maps(format!(
                "{name}.height at texel ({}, {}) is {}",
                k % n,
                k / n,
                s.height[k]
            )));
        }
    }
    let texels = ag::sample_texels(n, settings.ag_texels);
    let mut timings = Timings::default();
    let mut run =
        |s: &SideMaps, sign: f32| side(maps, s, sign, settings, &texels, progress, &mut timings);
    let front = settings.sides.has("front").then(|| run(&maps.front, 1.0));
    let back = settings.sides.has("back").then(|| run(&maps.back, -1.0));
    let pre = Precomputed {
        resolution: maps.resolution,
        tile_mm: maps.tile_mm,
        settings: *settings,
        ag_texels_used: n.div_ceil(n.div_ceil(settings.ag_texels)),
        front,
        back,
    };
    Ok((pre, timings))
}

/// A row of texels' lobes with their visible fractions, and the fit errors of its sampled
/// texels.
type RowFit = (Vec<(Asg, f32)>, Vec<f32>);

fn side(
    maps: &Maps,
    s: &SideMaps,
    sign: f32,
    settings: &Settings,
    texels: &[usize],
    progress: &(dyn Fn(u64) + Sync),
    timings: &mut Timings,
) -> SidePre {
    let t_v = std::time::Instant::now();
    let n = maps.resolution as usize;
    let up: Vec<f32> = s.height.iter().map(|&h| h * sign).collect();
    let hf = HeightField {
        n,
        px: maps.tile_mm[0] / n as f32,
        py: maps.tile_mm[1] / n as f32,
        height: &up,
    };
    let wedges = asg::Wedges::new(settings.azimuths);
    let az = settings.azimuths;
    // The sampled texels of each row, whose fit errors are measured there.
    let mut sampled_in_row = vec![Vec::new(); n];
    for &t in texels {
        sampled_in_row[t / n].push(t % n);
    }
    let fit_row = |j: usize, row: &[f32]| -> RowFit {
        let fits = asg::fit_texels(row, &wedges, sign);
        let errs: Vec<f32> = sampled_in_row[j]
            .iter()
            .map(|&i| asg::fit_error(&fits[i].0, &row[i * az..(i + 1) * az], sign))
            .collect();
        progress(1);
        (fits, errs)
    };
    // Without `exact` each row's horizons are fitted as they come and not kept.
    let (fitted, hz): (Vec<RowFit>, _) = if settings.exact {
        let hz = horizon::horizons(hf, az, &|| progress(1));
        let fitted = hz
            .sin_elev
            .par_chunks(n * az)
            .enumerate()
            .map(|(j, row)| fit_row(j, row))
            .collect();
        (fitted, Some(hz))
    } else {
        (
            horizon::horizon_rows(hf, az, &|| progress(1), fit_row),
            None,
        )
    };
    let (fits, errs): (Vec<_>, Vec<_>) = fitted.into_iter().unzip();
    let (lobes, visible): (Vec<Asg>, Vec<f32>) = fits.into_iter().flatten().unzip();
    let mut errs: Vec<f32> = errs.into_iter().flatten().collect();
    errs.sort_by(f32::total_cmp);
    let fit = FitStats {
        texels: errs.len(),
        mean: (errs.iter().map(|&e| e as f64).sum::<f64>() / errs.len().max(1) as f64) as f32,
        p95: errs
            .get((errs.len() * 95 / 100).min(errs.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0),
        max: errs.last().copied().unwrap_or(0.0),
    };

    timings.v += t_v.elapsed();
    let t_ag = std::time::Instant::now();
    let normals: Vec<[f32; 3]> = texels.iter().map(|&t| s.normal[t]).collect();
    let sampled = ag::Sampled::new(&normals, sign);
    let sub: Vec<Asg> = texels.iter().map(|&t| lobes[t]).collect();
    let tick = || progress(1);
    let ag = ag::table_asg(
        &sub,
        &sampled,
        settings.ag_theta,
        settings.ag_phi,
        sign,
        &tick,
    );
    let (ag_exact, horizons) = match hz {
        Some(hz) => {
            let hs: Vec<&[f32]> = texels.iter().map(|&t| hz.texel(t)).collect();
            let t = ag::table_exact(
                &hs,
                &sampled,
                settings.ag_theta,
                settings.ag_phi,
                sign,
                &tick,
            );
            (Some(t), Some(hz))
        }
        None => (None, None),
    };
    timings.ag += t_ag.elapsed();
    SidePre {
        asg: lobes,
        visible,
        ag,
        ag_exact,
        horizons,
        fit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fitting each row's horizons as they come (the default) and keeping them all (`exact`)
    /// give the same lobes, visible fractions and fit statistics.
    #[test]
    fn streamed_and_kept_horizons_fit_alike() {
        let n = 40;
        let mut front = SideMaps::new(n * n);
        let mut back = SideMaps::new(n * n);
        for k in 0..n * n {
            let (u, v) = ((k % n) as f32 / n as f32, (k / n) as f32 / n as f32);
            let h =
                0.1 * (std::f32::consts::TAU * u).sin() * (2.0 * std::f32::consts::TAU * v).cos();
            front.height[k] = h;
            front.normal[k] = [0.0, 0.0, 1.0];
            back.height[k] = -h;
            back.normal[k] = [0.0, 0.0, -1.0];
        }
        let maps = Maps {
            resolution: n as u32,
            tile_mm: [1.0, 0.7],
            front,
            back,
        };
        let s = Settings {
            ag_theta: 2,
            ag_phi: 4,
            ag_texels: 16,
            ..Settings::default()
        };
        let streamed = precompute(&maps, &s, &|_| {}).unwrap();
        let kept = precompute(&maps, &Settings { exact: true, ..s }, &|_| {}).unwrap();
        for ((_, a), (_, b)) in streamed.sides().zip(kept.sides()) {
            assert_eq!((&a.asg, &a.visible, a.fit), (&b.asg, &b.visible, b.fit));
            assert_eq!(a.ag, b.ag);
        }
    }
}
