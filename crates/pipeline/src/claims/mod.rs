//! `clothc figure --check`: the paper's claims, measured on the figures' own renders.
//!
//! The seed's lamp (Fig. 2) and knit (Fig. 1) figures are drawn to show five effects of the
//! model. This module renders the figure pipelines (`pipelines/compare-lamp-*.ron`,
//! `pipelines/knit-{1,3}ply.ron`), usually at fewer samples, with two sampler seeds, and
//! measures each claim on the images; a claim that is lost fails the check. Regions and
//! scales come from the scenes' geometry ([`geometry`]): the light's projection, the pixels
//! whose primary ray hits the material named `shade`, `base` or `knit`, the tile's period
//! in pixels. The measures are in [`measure`]; docs/figures.md gives the figures.
//!
//! | claim | pipeline | measured | holds when |
//! | --- | --- | --- | --- |
//! | 1. cross highlight around a light behind the shade | compare-lamp-sharp-back | on-arm / off-arm mean luminance in a ring around the light's image, arms along the yarns' image directions | ours ≥ [`ARMS_OURS`], every baseline within [`ARMS_FLAT`] of 1 |
//! | 2. colour bled onto the base | compare-lamp-smooth-front | the base's mean chromaticity, along the direction of the shade's colour, and luminance | ours differs from every baseline towards the cloth's colour by at least [`BLEED_MIN`] and by more than [`NOISE_SIGMAS`] × the two seeds' difference, and is brighter by more than that |
//! | 3. weave structure more visible than Irawan and Jin | compare-lamp-sharp-front; raking-swatch and raking-swatch-explicit | the shade's RMS contrast in the band of the weave repeat's fundamental frequencies (a patch at its middle; noise removed with two seeds) | lamp (at least [`WEAVE_MIN_SPP`] spp): ours > [`WEAVE_MARGIN`] × Irawan and × Jin; swatch: ours the nearest to the explicit reference's |
//! | 3. the grazing parts look natural | grazing-swatch, facing-swatch and their explicit references | the cloth's mean luminance seen at 77–82° over that seen face on, same light (`claims/weave.rs`) | ours the nearest to the explicit reference's ratio, within [`GRAZING_TOL`] |
//! | 4. Sadeghi shows the least fine detail | compare-lamp-sharp-front | the same contrast | Sadeghi < every other model |
//! | 5. 3-ply highlights broken up | knit-1ply, knit-3ply | contrast finer than half a ply of the specular light (the colour axis the dye does not tint) in the highlight's brightest fifth (the highlight: normals facing the half vector of light and camera) | 3-ply ≥ [`PLY_RATIO`] × 1-ply |
//!
//! ```no_run
//! use clothc_pipeline::claims::{check, ClaimsOptions};
//! let claims = check(&ClaimsOptions { spp: 8, size: Some(256), ..ClaimsOptions::new("pipelines") })?;
//! for c in &claims { println!("{c}"); }
//! assert!(claims.iter().all(|c| c.holds));
//! # Ok::<(), clothc_pipeline::Error>(())
//! ```

pub mod geometry;
pub mod measure;
mod runner;
mod weave;

use crate::spec::ClothModel;
use crate::Error;
use geometry::View;
use glam::Vec3;
use measure::{arms, chroma, lum, mean_rgb, Image};
use runner::{Renders, Runner};
use std::fmt;
use std::path::PathBuf;

/// Claim 1: ours' on-arm / off-arm luminance ratio must reach this. (Without any
/// transmission the fibres' reflections of the bulb on the far wall, seen through the gaps,
/// still make a faint cross: 1.10 at the test's settings, against 1.27 with it.)
pub const ARMS_OURS: f64 = 1.18;
/// Claim 1: each baseline's ratio must lie within this of 1 (no arms).
pub const ARMS_FLAT: f64 = 0.05;
/// Claim 2: the differences must exceed this many times the seeds' difference.
pub const NOISE_SIGMAS: f64 = 4.0;
/// Claim 2: and the base's chromaticity must move at least this far towards the cloth's
/// colour. (Without transmission, light through the gaps after bouncing inside the warm
/// shade still tints it, by up to 0.023 at the test's settings, against 0.056–0.077 with
/// it.)
pub const BLEED_MIN: f64 = 0.035;
/// Claim 3: ours' weave contrast on the lamp must exceed Irawan's and Jin's by this factor
/// (against Jin 1.15–1.17 at 32 spp and 1.13 at 128, four seed pairs; 1.25–1.28 against
/// Irawan).
pub const WEAVE_MARGIN: f64 = 1.1;
/// Claim 3: the lamp whose weave contrast is measured is rendered at no fewer samples than
/// this, whatever the check's. Ours and Jin's contrast differ by 15 %, and at 8 spp the
/// two-seed estimate of ours over Jin's spreads from 1.08 to 1.33 between seed pairs (at 32
/// spp 1.15 to 1.17): below this the measure is noisier than the margin.
pub const WEAVE_MIN_SPP: u32 = 32;
/// Claim 3 (the grazing parts): ours' grazing-to-facing luminance ratio must lie within this
/// fraction of the explicit reference's (0.9 % off at 32 spp; 20 % off with shadowing off).
pub const GRAZING_TOL: f64 = 0.1;
/// Claim 5: 3-ply's fine contrast in the highlight over 1-ply's must reach this (1.16 at
/// the test's settings; exactly 1 with the 3-ply yarn knitted as one ply).
pub const PLY_RATIO: f64 = 1.08;

/// The mark after a figure whose part of a claim fails.
pub const FAILS: &str = "  ← fails";

/// What [`check`] renders and how.
#[derive(Clone, Debug)]
pub struct ClaimsOptions {
    /// The directory holding the figure pipelines (the repository's `pipelines/`).
    pub pipelines: PathBuf,
    /// Where the renders go (default `<pipelines>/../out/claims`).
    pub work: Option<PathBuf>,
    /// Samples per pixel of every render.
    pub spp: u32,
    /// Image width and height of the renders for claims 1 and 2 (default: the scenes' own,
    /// 512). Claims 3–5 measure the weave and the plies at the figures' own pixel scale, so
    /// their renders keep the scenes' size.
    pub size: Option<u32>,
    /// The two sampler seeds.
    pub seeds: [u32; 2],
    /// Map resolution of the knit fabrics (default: the figure's 1024).
    pub knit_maps: Option<u64>,
    pub threads: usize,
    pub verbose: bool,
    /// Break the model on purpose, to show that a check fails then.
    pub sabotage: Option<Sabotage>,
    /// Which claims to measure (1–5; empty: all). Only their pipelines are rendered.
    pub claims: Vec<u8>,
    /// The stage cache (default: the pipelines' own, `<pipelines>/../out/cache`).
    pub cache: Option<PathBuf>,
}

impl ClaimsOptions {
    /// The defaults: 32 spp at the figures' own size, seeds 0 and 1.
    pub fn new(pipelines: impl Into<PathBuf>) -> ClaimsOptions {
        ClaimsOptions {
            pipelines: pipelines.into(),
            work: None,
            spp: 32,
            size: None,
            seeds: [0, 1],
            knit_maps: None,
            threads: 0,
            verbose: false,
            sabotage: None,
            claims: Vec::new(),
            cache: None,
        }
    }

    fn wants(&self, claim: u8) -> bool {
        self.claims.is_empty() || self.claims.contains(&claim)
    }
}

/// A deliberate break of the model, for showing that the checks can fail.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sabotage {
    /// Every fabric's `k_ts` and `k_td` set to 0 (claims 1 and 2 must fail).
    NoTransmission,
    /// Shadowing and masking off (`V ≡ 1`, `A_G ≡ 1`; claim 3 should fail).
    NoShadowing,
    /// The 3-ply knit rendered with one ply (claim 5 must fail).
    OnePly,
}

impl std::str::FromStr for Sabotage {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "transmission" => Ok(Sabotage::NoTransmission),
            "shadowing" => Ok(Sabotage::NoShadowing),
            "plies" => Ok(Sabotage::OnePly),
            _ => Err(format!(
                "unknown sabotage {s:?}: expected transmission, shadowing or plies"
            )),
        }
    }
}

/// One claim's verdict and the figures behind it.
#[derive(Clone, Debug)]
pub struct Claim {
    pub number: u8,
    pub title: &'static str,
    pub holds: bool,
    /// The measured values, in words.
    pub figures: String,
}

impl fmt::Display for Claim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "claim {} ({}): {}\n    {}",
            self.number,
            self.title,
            if self.holds { "holds" } else { "LOST" },
            self.figures.replace('\n', "\n    ")
        )
    }
}

/// Renders the figure pipelines and measures the claims asked for (all five by default),
/// in order.
pub fn check(opts: &ClaimsOptions) -> Result<Vec<Claim>, Error> {
    if let Some(&c) = opts.claims.iter().find(|&&c| !(1..=5).contains(&c)) {
        return Err(Error::Other(format!(
            "there is no claim {c}: the claims are numbered 1 to 5"
        )));
    }
    let run = Runner::new(opts)?;
    let mut out = Vec::new();
    if opts.wants(1) {
        out.push(claim_1(
            &run.render("compare-lamp-sharp-back.ron", opts.size)?,
        )?);
    }
    if opts.wants(2) {
        out.push(claim_2(
            &run.render("compare-lamp-smooth-front.ron", opts.size)?,
        )?);
    }
    if opts.wants(3) || opts.wants(4) {
        let pair = |name: &str| -> Result<[Renders; 2], Error> {
            Ok([
                run.render(&format!("{name}.ron"), None)?,
                run.render(&format!("{name}-explicit.ron"), None)?,
            ])
        };
        // The weave's contrast against Irawan and Jin needs the lamp at WEAVE_MIN_SPP or
        // more; Sadeghi's (far below every other, claim 4) does not, and is the slowest.
        let lamp_spp = opts.spp.max(WEAVE_MIN_SPP);
        let file = "compare-lamp-sharp-front.ron";
        let mut lamp = run.render_at(file, None, lamp_spp, Some(&weave::NEAR_FIELD))?;
        lamp.images.extend(
            run.render_at(file, None, opts.spp, Some(&[ClothModel::Sadeghi]))?
                .images,
        );
        let (c3, c4) = weave::claims_3_4(&weave::WeaveRenders {
            lamp,
            lamp_spp,
            raking: pair("raking-swatch")?,
            grazing: pair("grazing-swatch")?,
            facing: pair("facing-swatch")?,
        })?;
        out.extend([c3, c4].into_iter().filter(|c| opts.wants(c.number)));
    }
    if opts.wants(5) {
        let one = run.render("knit-1ply.ron", None)?;
        let three = run.render("knit-3ply.ron", None)?;
        out.push(claim_5(&one, &three)?);
    }
    Ok(out)
}

/// Claim 1: the cross around the light seen through the shade.
fn claim_1(r: &Renders) -> Result<Claim, Error> {
    let v = &r.view;
    let (c, radius) = v
        .first_light()
        .ok_or_else(|| Error::Other("the sharp back-lit scene has no light".into()))?;
    let at = v
        .project(c)
        .ok_or_else(|| Error::Other("the light is not in front of the camera".into()))?;
    // Through the centre of the light's pixel (its exact projection may lie on a seam).
    let (hit, name) = v
        .hit(at.0.floor() + 0.5, at.1.floor() + 0.5)
        .ok_or_else(|| Error::Other("the camera sees nothing where the light projects".into()))?;
    let name = name.to_string();
    let mask = v.mask(&name);
    let du = hit.dpdu.normalize();
    let dv = hit.ns.cross(du);
    let dirs = [
        v.image_angle(hit.p, du).unwrap_or(0.0),
        v.image_angle(hit.p, dv)
            .unwrap_or(0.5 * std::f64::consts::PI),
    ];
    // The ring: from 3 bulb radii (past its disc and the gaps' glints of it) to 80 % of the
    // way to the shade's edge in the image.
    let r_px = radius as f64 / (c - v.camera.origin).length() as f64 / v.camera.pixel_spread as f64;
    let r0 = (3.0 * r_px).max(3.0);
    let r1 = 0.8 * measure::distance_to_edge(&mask, v.width, v.height, at.0, at.1);
    if r1 <= r0 + 2.0 {
        return Err(Error::Other(format!(
            "the shade around the light's image is too small to measure ({r0:.1} to {r1:.1} px)"
        )));
    }
    let mut figures = format!(
        "light at pixel ({:.1}, {:.1}) seen through {name:?}; ring {r0:.1}–{r1:.1} px; arms at {:.0}° and {:.0}°; on/off-arm luminance:",
        at.0,
        at.1,
        dirs[0].to_degrees(),
        dirs[1].to_degrees()
    );
    let mut holds = true;
    for (&m, [a, b]) in &r.images {
        let img = a.mean_with(b);
        let arm = arms(&img, &mask, at, dirs, r0, r1)
            .ok_or_else(|| Error::Other("no pixel of the ring lies on the shade".into()))?;
        let ok = if m == ClothModel::Clothc {
            arm.ratio >= ARMS_OURS
        } else {
            (arm.ratio - 1.0).abs() <= ARMS_FLAT
        };
        holds &= ok;
        figures += &format!(
            "\n{}: {:.3} ({:.4} / {:.4}){}",
            m.label(),
            arm.ratio,
            arm.on,
            arm.off,
            if ok { "" } else { FAILS }
        );
    }
    figures += &format!("\n(ours ≥ {ARMS_OURS}, baselines within ±{ARMS_FLAT} of 1)");
    Ok(Claim {
        number: 1,
        title: "sharp back light: a cross highlight around the light, from specular transmission",
        holds: holds && r.images.contains_key(&ClothModel::Clothc) && r.images.len() > 1,
        figures,
    })
}

/// Claim 2: the shade's colour bled onto the base under smooth front light.
fn claim_2(r: &Renders) -> Result<Claim, Error> {
    let v = &r.view;
    let base = v.mask("base");
    let shade = v.mask("shade");
    let [o0, o1] = r.pair(ClothModel::Clothc)?;
    let none = || Error::Other("the camera sees no `base` or `shade` pixel".into());
    let (m0, m1) = (
        mean_rgb(o0, &base).ok_or_else(none)?,
        mean_rgb(o1, &base).ok_or_else(none)?,
    );
    let ours = [0, 1, 2].map(|k| 0.5 * (m0[k] + m1[k]));
    // The cloth's colour as the image shows it: the shade's mean chromaticity, from grey.
    let sc = chroma(mean_rgb(&o0.mean_with(o1), &shade).ok_or_else(none)?);
    let dir = unit([sc[0] - 1.0 / 3.0, sc[1] - 1.0 / 3.0, sc[2] - 1.0 / 3.0]);
    let along = |c: [f64; 3]| dot(chroma(c), dir);
    let noise_c = (along(m0) - along(m1)).abs();
    let noise_l = (lum(m0) - lum(m1)).abs();
    let mut figures = format!(
        "base: {} pixels; cloth colour direction ({:.2}, {:.2}, {:.2}); ours: chromaticity along it {:.4} (seeds differ by {noise_c:.5}), luminance {:.4} (seeds differ by {noise_l:.5})",
        base.iter().filter(|&&b| b).count(),
        dir[0],
        dir[1],
        dir[2],
        along(ours),
        lum(ours)
    );
    let mut holds = r.images.len() > 1;
    for (&m, [a, b]) in &r.images {
        if m == ClothModel::Clothc {
            continue;
        }
        let c = mean_rgb(&a.mean_with(b), &base).ok_or_else(none)?;
        let dc = along(ours) - along(c);
        let dl = lum(ours) - lum(c);
        let ok = dc > BLEED_MIN.max(NOISE_SIGMAS * noise_c) && dl > NOISE_SIGMAS * noise_l;
        holds &= ok;
        figures += &format!(
            "\n{}: chromaticity {:.4} (ours {dc:+.4}), luminance {:.4} (ours {dl:+.4}){}",
            m.label(),
            along(c),
            lum(c),
            if ok { "" } else { FAILS }
        );
    }
    figures += &format!(
        "\n(ours warmer than each baseline by at least {BLEED_MIN} and by more than {NOISE_SIGMAS} × the seeds' difference, and brighter by more than that)"
    );
    Ok(Claim {
        number: 2,
        title: "smooth front light: colour bleeding onto the lamp base through the shade",
        holds,
        figures,
    })
}

/// Claim 5: the 3-ply knit's highlights broken up against the single-ply one's.
fn claim_5(one: &Renders, three: &Renders) -> Result<Claim, Error> {
    let v = &one.view;
    let knit = v.mask("knit");
    let (light, _) = v
        .first_light()
        .ok_or_else(|| Error::Other("the knit scene has no light".into()))?;
    // The highlight: where the surface normal is within 20° of the half vector of the light
    // and the camera (where a smooth yarn would glint), on the knit.
    let cos_max = 20f64.to_radians().cos();
    let highlight = v.mask_where("knit", |h| {
        let h_v = ((light - h.p).normalize() + (v.camera.origin - h.p).normalize()).normalize();
        h.ns.dot(h_v) as f64 >= cos_max
    });
    let n_hi = highlight.iter().filter(|&&b| b).count();
    if n_hi == 0 {
        return Err(Error::Other(
            "the knit shows no highlight region (no normal faces the light's half vector)".into(),
        ));
    }
    // The highlight's own light: each pixel's colour along the direction that white has
    // and the dye's colour (k_rd) has not, so the diffuse light, tinted by the dye,
    // drops out and the (white) specular remains.
    let tile = three.tiles["knit"].clone();
    let k = unit(tile.k_rd);
    let w = [1.0 / 3f64.sqrt(); 3];
    let wk = dot(w, k);
    let e = unit([w[0] - wk * k[0], w[1] - wk * k[1], w[2] - wk * k[2]]);
    // Finer than half a ply of the 3-ply yarn: what the plies change (the loops are the
    // same in both).
    let t = tile_axes(three, "knit", &knit)?;
    // (The claim is about a 3-ply yarn: a sabotaged run with one ply keeps the box.)
    let ply_px = t.u_px * (tile.yarn_mm / tile.mm[0]) as f64 / tile.plies.max(3) as f64;
    let radius = (0.25 * ply_px).round().max(1.0) as usize;
    let f = |r: &Renders| -> Result<f64, Error> {
        let [ra, rb] = r.pair(ClothModel::Clothc)?;
        let (a, b) = (ra.channel(e), rb.channel(e));
        // Where the highlight is: its brightest fifth, from the two renders' mean smoothed
        // over a ply and a half (so the choice hardly depends on either render's noise).
        let mean: Vec<f64> = a.mean_with(&b).rgb.iter().map(|c| c[0]).collect();
        let smooth = measure::box_mean(&mean, v.width, v.height, (1.5 * ply_px).round() as usize);
        let none = || Error::Other("the knit's highlight is too small to measure".into());
        let cut = measure::quantile(&smooth, &highlight, 0.8).ok_or_else(none)?;
        let bright: Vec<bool> = (0..smooth.len())
            .map(|i| highlight[i] && smooth[i] >= cut)
            .collect();
        let c = measure::fine_covariance(&a, &b, &knit, &bright, radius).ok_or_else(none)?;
        // Relative to the region's brightness (the specular axis alone can average near 0).
        let l = |img: &Image| mean_rgb(img, &bright).map(lum).unwrap_or(0.0);
        let norm = l(ra) * l(rb);
        Ok(if norm > 0.0 {
            c.cov.max(0.0).sqrt() / norm.sqrt()
        } else {
            0.0
        })
    };
    let (c1, c3) = (f(one)?, f(three)?);
    let ratio = if c1 > 0.0 { c3 / c1 } else { f64::INFINITY };
    Ok(Claim {
        number: 5,
        title: "knit: the 3-ply yarn's highlights broken up against the single-ply one's",
        holds: ratio >= PLY_RATIO,
        figures: format!(
            "highlight: {n_hi} pixels; specular colour axis ({:.2}, {:.2}, {:.2}); ply {ply_px:.1} px, box {b}×{b} px; RMS contrast finer than half a ply in its brightest fifth, relative to its luminance: 1-ply {c1:.4}, 3-ply {c3:.4}, ratio {ratio:.3}\n(3-ply ≥ {PLY_RATIO} × 1-ply)",
            e[0],
            e[1],
            e[2],
            b = 2 * radius + 1
        ),
    })
}

/// Where a cloth material sits in the image: the mask pixel nearest its centroid, the hit
/// there, and the tile's period in pixels along u and along v there.
struct TileAxes {
    centre: (usize, usize),
    u_px: f64,
    v_px: f64,
}

/// [`TileAxes`] of material `name`. The v period assumes the UV mapping keeps the fabric's
/// aspect (as `scale_mm` does): one tile spans `tile_mm.y` at the u direction's mm scale.
fn tile_axes(r: &Renders, name: &str, mask: &[bool]) -> Result<TileAxes, Error> {
    let v = &r.view;
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for (i, _) in mask.iter().enumerate().filter(|(_, &m)| m) {
        sx += (i % v.width) as f64 + 0.5;
        sy += (i / v.width) as f64 + 0.5;
        n += 1.0;
    }
    if n == 0.0 {
        return Err(Error::Other(format!("the camera sees no {name:?} pixel")));
    }
    // The pixel centre nearest the centroid (an exact pixel corner may fall on a seam of
    // the shape's triangles).
    let (px, py) = ((sx / n).floor(), (sy / n).floor());
    let (hit, seen) = v
        .hit(px + 0.5, py + 0.5)
        .ok_or_else(|| Error::Other(format!("the middle of {name:?} in the image sees nothing")))?;
    if seen != name {
        return Err(Error::Other(format!(
            "the middle of {name:?} in the image, pixel ({px}, {py}), sees {seen:?}"
        )));
    }
    let tile = r
        .tiles
        .get(name)
        .ok_or_else(|| Error::Other(format!("no compiled bundle for {name:?}")))?;
    let repeat = v
        .repeat_of(name, tile.mm)
        .ok_or_else(|| Error::Other(format!("{name:?} is not a cloth material")))?;
    let step_u: Vec3 = hit.dpdu / repeat.x;
    let step_v: Vec3 =
        hit.ns.cross(hit.dpdu.normalize()) * (step_u.length() * tile.mm[1] / tile.mm[0]);
    let px_len = |d: Vec3| match (v.project(hit.p), v.project(hit.p + d)) {
        (Some(a), Some(b)) => Ok(((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt()),
        _ => Err(Error::Other(format!("{name:?}'s tile does not project"))),
    };
    Ok(TileAxes {
        centre: (px as usize, py as usize),
        u_px: px_len(step_u)?,
        v_px: px_len(step_v)?,
    })
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    if n > 0.0 {
        a.map(|v| v / n)
    } else {
        a
    }
}
