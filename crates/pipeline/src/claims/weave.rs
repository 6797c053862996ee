//! Claims 3 and 4: the weave's structure under front light, on the lamp's shade and on
//! swatches against their explicit references; and the grazing parts (claim 3's second half).
//!
//! - The weave's contrast: the RMS relative luminance in the band of the weave repeat's
//!   fundamental frequencies over a patch of the shade ([`weave_contrast`]).
//! - The grazing parts: how much brighter (or darker) the cloth looks seen at grazing
//!   angles than seen face on, under the same light: the ratio of its mean luminance in
//!   `grazing-swatch` (77–82° from the normal) to that in `facing-swatch` (10°), each model
//!   against the same ratio of the explicit reference, whose plies shadow and mask each
//!   other for real ([`grazing`]). The mean interreflection the meso model lacks
//!   (docs/trade.md) divides out of the ratio.

use super::measure::{self, erode, lum, mean_rgb};
use super::runner::Renders;
use super::{tile_axes, Claim, FAILS, GRAZING_TOL, WEAVE_MARGIN};
use crate::spec::ClothModel;
use crate::Error;
use std::collections::BTreeMap;

/// The models whose weave contrast claim 3 compares on the lamp, rendered at
/// [`super::WEAVE_MIN_SPP`] or more (Sadeghi, for claim 4, at the check's samples).
pub(super) const NEAR_FIELD: [ClothModel; 3] =
    [ClothModel::Clothc, ClothModel::Irawan, ClothModel::Jin];

/// What claims 3 and 4 are measured on.
pub(super) struct WeaveRenders {
    /// compare-lamp-sharp-front.
    pub(super) lamp: Renders,
    /// The samples per pixel of its [`NEAR_FIELD`] models.
    pub(super) lamp_spp: u32,
    /// raking-swatch and raking-swatch-explicit.
    pub(super) raking: [Renders; 2],
    /// grazing-swatch and grazing-swatch-explicit.
    pub(super) grazing: [Renders; 2],
    /// facing-swatch and facing-swatch-explicit.
    pub(super) facing: [Renders; 2],
}

/// The weave's contrast of every model of `r` on material `name`: the RMS relative
/// luminance in the band of the weave repeat's fundamental frequencies (0.75× the lower to
/// 1.25× the diagonal one), over the largest square patch (up to `max_n` px) around the
/// material's middle in the image that lies on it. With a line describing the measurement.
pub(super) fn weave_contrast(
    r: &Renders,
    name: &str,
    max_n: usize,
) -> Result<(BTreeMap<ClothModel, f64>, String), Error> {
    let v = &r.view;
    let shade = v.mask(name);
    let t = tile_axes(r, name, &shade)?;
    let weave = &r.tiles[name].weave;
    let (fu, fv) = (1.0 / (t.u_px * weave[0]), 1.0 / (t.v_px * weave[1]));
    let (f_lo, f_hi) = (0.75 * fu.min(fv), (1.25 * fu.hypot(fv)).min(0.5));
    // The largest patch (shrinking by 8 px) that lies on the material.
    let n = (16..=max_n)
        .rev()
        .step_by(8)
        .find(|&n| measure::patch_fits(&shade, v.width, v.height, t.centre, n))
        .unwrap_or(0);
    if n < 16 || (n as f64) < 3.0 / f_lo {
        return Err(Error::Other(format!(
            "{name:?} is too small in the image to measure its weave (a {n}-pixel patch, weave period {:.1} px)",
            1.0 / f_lo
        )));
    }
    let mut c = BTreeMap::new();
    for (&m, [a, b]) in &r.images {
        let p = measure::band_power(a, b, &shade, t.centre, n, f_lo, f_hi).ok_or_else(|| {
            Error::Other(format!(
                "{}'s {name:?} is black: no contrast to measure",
                m.label()
            ))
        })?;
        c.insert(m, p.max(0.0).sqrt());
    }
    let line = format!(
        "weave repeat {:.1} × {:.1} px; {n}×{n} patch at pixel ({}, {}); band {f_lo:.3}–{f_hi:.3} cycles/px; RMS contrast in it: {}",
        t.u_px * weave[0],
        t.v_px * weave[1],
        t.centre.0,
        t.centre.1,
        c.iter()
            .map(|(m, v)| format!("{} {v:.4}", m.label()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok((c, line))
}

/// Claims 3 and 4: the weave's contrast on the shade under sharp (raking) front light; for
/// claim 3 also on the raking-light swatch against its explicit reference, and the grazing
/// parts against theirs.
pub(super) fn claims_3_4(w: &WeaveRenders) -> Result<(Claim, Claim), Error> {
    let [swatch, reference] = &w.raking;
    let (c, lamp) = weave_contrast(&w.lamp, "shade", 96)?;
    let (sw, sw_line) = weave_contrast(swatch, "shade", 128)?;
    let (rf, rf_line) = weave_contrast(reference, "shade", 128)?;
    let c_ref = rf
        .get(&ClothModel::Clothc)
        .copied()
        .ok_or_else(|| Error::Other("the explicit reference rendered no image".into()))?;
    // The model whose weave contrast is nearest the reference's.
    let off: Vec<(ClothModel, f64)> = sw.iter().map(|(&m, &v)| (m, v / c_ref - 1.0)).collect();
    let nearest = off
        .iter()
        .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map(|x| x.0);
    let get = |m: ClothModel| c.get(&m).copied();
    let ours = get(ClothModel::Clothc);
    // Three parts, each marked when it fails.
    let lamp_ok = match (ours, get(ClothModel::Irawan), get(ClothModel::Jin)) {
        (Some(o), Some(i), Some(j)) => o > WEAVE_MARGIN * i && o > WEAVE_MARGIN * j,
        _ => false,
    };
    let raking_ok = nearest == Some(ClothModel::Clothc) && off.len() == 3;
    let g = grazing(&w.grazing, &w.facing)?;
    let h3 = lamp_ok && raking_ok && g.holds;
    let mark = |ok: bool| if ok { "" } else { FAILS };
    let ratios = match (ours, get(ClothModel::Irawan), get(ClothModel::Jin)) {
        (Some(o), Some(i), Some(j)) => {
            format!("; ours / Irawan {:.3}, ours / Jin {:.3}", o / i, o / j)
        }
        _ => String::new(),
    };
    let figures = format!("lamp: {lamp}{ratios}");
    let swatch_figures = format!(
        "raking swatch: {sw_line}\nexplicit reference: {rf_line}\noff the reference: {}{}\ngrazing: {}{}",
        off.iter()
            .map(|(m, v)| format!("{} {:+.1} %", m.label(), 100.0 * v))
            .collect::<Vec<_>>()
            .join(", "),
        mark(raking_ok),
        g.figures,
        mark(g.holds),
    );
    let h4 = match get(ClothModel::Sadeghi) {
        Some(s) => c.len() == 4 && c.iter().all(|(&m, &v)| m == ClothModel::Sadeghi || v > s),
        None => false,
    };
    Ok((
        Claim {
            number: 3,
            title: "front light: the weave structure more visible than with Irawan and Jin, the grazing parts natural",
            holds: h3,
            figures: format!(
                "{figures}{}\n{swatch_figures}\n(lamp, ours, Irawan and Jin at {lamp_spp} spp: ours above {WEAVE_MARGIN} × Irawan's and × Jin's; raking swatch: ours nearest the reference; grazing: ours nearest the reference and within {GRAZING_TOL} of it)",
                mark(lamp_ok),
                lamp_spp = w.lamp_spp,
            ),
        },
        Claim {
            number: 4,
            title: "Sadeghi et al. (far field): the least fine geometric detail",
            holds: h4,
            figures: format!("{figures}\n(Sadeghi below every other model)"),
        },
    ))
}

/// The grazing parts' verdict and its figures.
pub(super) struct Grazing {
    pub(super) holds: bool,
    pub(super) figures: String,
}

/// The grazing parts: per model, the cloth's mean luminance seen at grazing angles over its
/// mean luminance seen face on (`[meso, explicit]` renders of each), against the explicit
/// reference's same ratio. Holds when ours is the nearest to it and within [`GRAZING_TOL`].
pub(super) fn grazing(grazing: &[Renders; 2], facing: &[Renders; 2]) -> Result<Grazing, Error> {
    // Per model, the mean luminance of the shade (away from its outline) in each seed.
    let means = |r: &Renders| -> Result<BTreeMap<ClothModel, [f64; 2]>, Error> {
        let v = &r.view;
        let mask = erode(&v.mask("shade"), v.width, v.height, 2);
        let none = || Error::Other("the swatch's camera sees no `shade` pixel".into());
        r.images
            .iter()
            .map(|(&m, [a, b])| {
                let (la, lb) = (
                    lum(mean_rgb(a, &mask).ok_or_else(none)?),
                    lum(mean_rgb(b, &mask).ok_or_else(none)?),
                );
                Ok((m, [la, lb]))
            })
            .collect()
    };
    let ratio = |g: [f64; 2], f: [f64; 2]| -> Result<(f64, f64), Error> {
        let (gm, fm) = (0.5 * (g[0] + g[1]), 0.5 * (f[0] + f[1]));
        if fm.is_nan() || fm <= 0.0 {
            return Err(Error::Other(
                "the facing swatch is black: no ratio to measure".into(),
            ));
        }
        // The seeds' spread of the ratio, to first order.
        let spread = (gm / fm)
            * ((g[0] - g[1]).abs() / gm.max(f64::MIN_POSITIVE) + (f[0] - f[1]).abs() / fm);
        Ok((gm / fm, spread))
    };
    let (gm, fm) = (means(&grazing[0])?, means(&facing[0])?);
    let (gr, fr) = (means(&grazing[1])?, means(&facing[1])?);
    let refs = match (gr.get(&ClothModel::Clothc), fr.get(&ClothModel::Clothc)) {
        (Some(&g), Some(&f)) => ratio(g, f)?,
        _ => {
            return Err(Error::Other(
                "the explicit references rendered no image".into(),
            ))
        }
    };
    let mut off = BTreeMap::new();
    let mut parts = Vec::new();
    for (m, &g) in &gm {
        let Some(&f) = fm.get(m) else { continue };
        let (r, spread) = ratio(g, f)?;
        off.insert(*m, r / refs.0 - 1.0);
        parts.push(format!(
            "{} {r:.3} ± {spread:.3} ({:+.1} %)",
            m.label(),
            100.0 * (r / refs.0 - 1.0)
        ));
    }
    let nearest = off
        .iter()
        .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map(|x| *x.0);
    let ours = off.get(&ClothModel::Clothc).copied();
    let holds = off.len() == 3
        && nearest == Some(ClothModel::Clothc)
        && ours.is_some_and(|o| o.abs() <= GRAZING_TOL);
    Ok(Grazing {
        holds,
        figures: format!(
            "mean luminance seen at grazing angles over seen face on: explicit reference {:.3} ± {:.3}; {}",
            refs.0,
            refs.1,
            parts.join(", ")
        ),
    })
}
