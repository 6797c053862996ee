//! Woven patterns → [`Fabric`]: checks the yarns, resolves per-thread yarns, and builds the warp
//! and weft centrelines from the interlacement.
//!
//! Geometry: warp thread `j` runs along +y at `x_j`, weft pick `i` along +x at `y_i` (thread
//! centres at cumulative pitches, the first at half a pitch). Where the warp is up its centre is
//! at `+crimp_warp` and the weft's at `−crimp_weft`, and vice versa; between crossings the
//! centreline follows a half cosine, so floats stay flat and crossings are smooth.
//!
//! Yarns from a WIF draft: the draft's spacing, thickness and colours win; the pattern file (or
//! the defaults) supplies the rest. WIF thickness is the yarn's diameter `D` before weaving; a
//! woven yarn is taken to flatten to width `min(D, pitch)` and thickness `D / 2`, unless the
//! pattern gives `width` or `thickness`.

use glam::{DVec2, DVec3};

use crate::error::{Diagnostic, PatternError};
use crate::fabric::{Fabric, PlyStructure, YarnCurve, YarnKind};
use crate::parse::locate_field;
use crate::spec::{Appearance, Rgb, Weave, WovenSpec, YarnOverride, YarnSpec};
use crate::weave::{lcm, Interlacement};
use crate::wif::WifDraft;

/// Points per crossing along a centreline.
const POINTS_PER_CROSSING: usize = 16;
/// The largest tile, in threads per set and in crossings (the centrelines' size grows with
/// crossings × points per crossing).
const MAX_THREADS: usize = 4096;
const MAX_CROSSINGS: usize = 1 << 18;
/// The largest pitch, width, thickness or crimp, in mm.
const MAX_LENGTH_MM: f64 = 100.0;

/// One thread's resolved yarn.
#[derive(Debug, Clone)]
struct Thread {
    name: String,
    pitch: f64,
    width: f64,
    thickness: f64,
    crimp: Option<f64>,
    plies: PlyStructure,
    appearance: Appearance,
}

/// Where the text of the pattern came from, for locating problems.
pub struct Source<'a> {
    pub file: &'a str,
    pub text: &'a str,
}

impl Source<'_> {
    fn diag(&self, path: &[&str], msg: String) -> Diagnostic {
        let d = Diagnostic::new(self.file, msg).field(path.join("."));
        match locate_field(self.text, path) {
            Some((l, c)) => d.at(self.text, l, c),
            None => d,
        }
    }
}

/// Lowers a woven pattern. `draft` is the parsed WIF draft when the weave is `Wif(..)`.
pub fn lower_woven(
    spec: &WovenSpec,
    src: &Source,
    draft: Option<&WifDraft>,
) -> Result<Fabric, PatternError> {
    let mut problems = Vec::new();
    let base = match &spec.weave {
        Weave::Plain => Interlacement::plain(),
        Weave::Basket(n) => Interlacement::basket(*n as usize),
        Weave::Twill(t) => Interlacement::twill(t),
        Weave::Satin(s) => Interlacement::satin(s).map_err(|m| src.diag(&["weave", "step"], m))?,
        Weave::Matrix(rows) => Interlacement::from_rows(rows)
            .map_err(|m| src.diag(&["weave"], format!("Matrix: {m}")))?,
        Weave::Wif(_) => draft
            .expect("a Wif weave comes with its parsed draft")
            .interlacement(),
    };

    let warp_base = resolve_base(&spec.warp, "warp", src, &mut problems);
    let weft_base = resolve_base(&spec.weft, "weft", src, &mut problems);
    let warp_seq = resolve_sequence(spec, "warp", &warp_base, src, &mut problems);
    let weft_seq = resolve_sequence(spec, "weft", &weft_base, src, &mut problems);
    if !problems.is_empty() {
        return Err(PatternError {
            diagnostics: problems,
        });
    }

    let warps = lcm(base.warps(), warp_seq.len());
    let picks = lcm(base.picks(), weft_seq.len());
    if warps > MAX_THREADS || picks > MAX_THREADS || warps * picks > MAX_CROSSINGS {
        if let Some(d) = draft {
            let seqs = if (warps, picks) == (d.warp.count, d.weft.count) {
                String::new()
            } else {
                format!(" (with the pattern's yarn sequences, the tile needs {warps} × {picks})")
            };
            let w = d.warp.count.min(MAX_THREADS);
            let p = d.weft.count.min(MAX_THREADS).min(MAX_CROSSINGS / w.max(1));
            let file = match &spec.weave {
                Weave::Wif(f) => f.as_str(),
                _ => "draft.wif",
            };
            return Err(src
                .diag(
                    &["weave"],
                    format!(
                        "the draft has {} warp threads × {} picks with no shorter repeat{seqs}: \
                         more than the {MAX_THREADS} threads per set and {MAX_CROSSINGS} \
                         crossings one tile may have (the size check that bounds the compile's \
                         memory and time); crop it in a RON pattern, e.g. \
                         `Woven(weave: Wif(\"{file}\"), threads: (warp: (1, {w}), weft: (1, {p})))`, \
                         or reduce it to one repeat in the weaving program",
                        d.warp.count, d.weft.count
                    ),
                )
                .into());
        }
        let (field, why) = (
            "warp_sequence",
            "the weave repeat and the yarn sequences repeat together",
        );
        return Err(src
            .diag(
                &[field],
                format!(
                    "the tile would need {warps} warp threads × {picks} picks ({why}); at most {MAX_THREADS} per set and {MAX_CROSSINGS} crossings are allowed"
                ),
            )
            .into());
    }
    let inter = base.tiled(picks, warps);
    let mut warp_threads: Vec<Thread> = (0..warps)
        .map(|j| warp_seq[j % warp_seq.len()].clone())
        .collect();
    let mut weft_threads: Vec<Thread> = (0..picks)
        .map(|i| weft_seq[i % weft_seq.len()].clone())
        .collect();
    if let Some(d) = draft {
        apply_draft(&mut warp_threads, &d.warp, &spec.warp);
        apply_draft(&mut weft_threads, &d.weft, &spec.weft);
    }
    for (set, threads) in [("warp", &warp_threads), ("weft", &weft_threads)] {
        for (k, t) in threads.iter().enumerate() {
            let lengths = [
                ("pitch", t.pitch),
                ("width", t.width),
                ("thickness", t.thickness),
                ("crimp", t.crimp.unwrap_or(0.0)),
            ];
            if let Some((what, v)) = lengths
                .iter()
                .find(|(_, v)| !(v.is_finite() && *v <= MAX_LENGTH_MM && *v >= 0.0))
            {
                problems.push(src.diag(
                    &yarn_path(set, &t.name, if *what == "pitch" { "spacing" } else { what }),
                    format!(
                        "{set} thread {} (yarn `{}`) has a {what} of {v} mm: out of range, it must be in (0, {MAX_LENGTH_MM}] mm",
                        k + 1,
                        t.name
                    ),
                ));
                break;
            }
        }
        if !problems.is_empty() {
            continue;
        }
        if let Some((k, t)) = threads
            .iter()
            .enumerate()
            .find(|(_, t)| t.width > t.pitch * (1.0 + 1e-6))
        {
            problems.push(src.diag(
                &yarn_path(set, &t.name, "width"),
                format!(
                    "{} mm is wider than its spacing allows: {set} thread {} (yarn `{}`) has a pitch of {} mm, and a yarn may be at most as wide as its pitch",
                    fmt_mm(t.width),
                    k + 1,
                    t.name,
                    fmt_mm(t.pitch)
                ),
            ));
        }
    }
    if !problems.is_empty() {
        return Err(PatternError {
            diagnostics: problems,
        });
    }

    let mut rng = spec.output.seed.map(SplitMix::new);
    let jitter = spec.output.jitter;
    let mut place = |threads: &[Thread]| -> Vec<(f64, f64)> {
        let mut pos = 0.0;
        threads
            .iter()
            .map(|t| {
                let centre = pos + 0.5 * t.pitch;
                pos += t.pitch;
                match rng.as_mut() {
                    Some(r) => (
                        centre + r.signed() * jitter.position as f64 * t.pitch,
                        1.0 + r.signed() * jitter.width as f64,
                    ),
                    None => (centre, 1.0),
                }
            })
            .collect()
    };
    let warp_pos = place(&warp_threads);
    let weft_pos = place(&weft_threads);
    let tile = DVec2::new(
        warp_threads.iter().map(|t| t.pitch).sum(),
        weft_threads.iter().map(|t| t.pitch).sum(),
    );

    let mean_half_thickness =
        |ts: &[Thread]| ts.iter().map(|t| t.thickness).sum::<f64>() / ts.len() as f64 * 0.5;
    let default_crimp =
        0.5 * (mean_half_thickness(&warp_threads) + mean_half_thickness(&weft_threads));

    let mut yarns = Vec::with_capacity(warps + picks);
    for (j, t) in warp_threads.iter().enumerate() {
        let c = t.crimp.unwrap_or(default_crimp);
        let (x, wscale) = warp_pos[j];
        let heights: Vec<f64> = (0..picks)
            .map(|i| if inter.up(i, j) { c } else { -c })
            .collect();
        let along: Vec<f64> = weft_pos.iter().map(|p| p.0).collect();
        let pts = centreline(&along, &heights, tile.y, |s, z| DVec3::new(x, s, z));
        yarns.push(curve(
            YarnKind::Warp,
            j,
            t,
            wscale,
            pts,
            DVec2::new(0.0, tile.y),
        ));
    }
    for (i, t) in weft_threads.iter().enumerate() {
        let c = t.crimp.unwrap_or(default_crimp);
        let (y, wscale) = weft_pos[i];
        let heights: Vec<f64> = (0..warps)
            .map(|j| if inter.up(i, j) { -c } else { c })
            .collect();
        let along: Vec<f64> = warp_pos.iter().map(|p| p.0).collect();
        let pts = centreline(&along, &heights, tile.x, |s, z| DVec3::new(s, y, z));
        yarns.push(curve(
            YarnKind::Weft,
            i,
            t,
            wscale,
            pts,
            DVec2::new(tile.x, 0.0),
        ));
    }
    Ok(Fabric {
        name: spec.name.clone().unwrap_or_default(),
        tile,
        yarns,
        interlacement_rows: inter.to_rows(),
    })
}

/// Where a yarn's field is written: `warp.width` for the base yarn, `yarns.NAME.width` for a
/// named one.
fn yarn_path<'a>(set: &'a str, name: &'a str, field: &'a str) -> Vec<&'a str> {
    if name == set {
        vec![set, field]
    } else {
        vec!["yarns", name, field]
    }
}

fn fmt_mm(v: f64) -> String {
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn curve(
    kind: YarnKind,
    thread: usize,
    t: &Thread,
    wscale: f64,
    points: Vec<DVec3>,
    period: DVec2,
) -> YarnCurve {
    YarnCurve {
        kind,
        thread,
        yarn_name: t.name.clone(),
        points,
        period,
        half_width: 0.5 * t.width * wscale,
        half_thickness: 0.5 * t.thickness,
        plies: t.plies,
        appearance: t.appearance,
        ply_rate: 0.0,
        effective_ply_twist: 0.0,
        segment_colors: Vec::new(),
    }
    .finish()
}

/// Centreline through crossing heights `z[k]` at positions `s[k]` along the yarn, periodic with
/// `period`: half-cosine steps between crossings.
fn centreline(s: &[f64], z: &[f64], period: f64, point: impl Fn(f64, f64) -> DVec3) -> Vec<DVec3> {
    let n = s.len();
    let mut pts = Vec::with_capacity(n * POINTS_PER_CROSSING + 1);
    for k in 0..n {
        let (s0, z0) = (s[k], z[k]);
        let (s1, z1) = if k + 1 < n {
            (s[k + 1], z[k + 1])
        } else {
            (s[0] + period, z[0])
        };
        for m in 0..POINTS_PER_CROSSING {
            let f = m as f64 / POINTS_PER_CROSSING as f64;
            let blend = 0.5 * (1.0 - (std::f64::consts::PI * f).cos());
            pts.push(point(s0 + (s1 - s0) * f, z0 + (z1 - z0) * blend));
        }
    }
    pts.push(point(s[0] + period, z[0]));
    pts
}

fn resolve_base(y: &YarnSpec, set: &str, src: &Source, problems: &mut Vec<Diagnostic>) -> Thread {
    let pitch = y.spacing.pitch_mm() as f64;
    let width = y.width.map_or(pitch, |w| w as f64);
    let thickness = y.thickness.map_or(0.5 * width, |t| t as f64);
    if !pitch.is_finite() {
        problems.push(src.diag(
            &[set, "spacing"],
            "the spacing gives a non-finite pitch".into(),
        ));
    }
    let mut appearance = y.appearance;
    if let Some(c) = y.color {
        set_color(&mut appearance, c);
    }
    Thread {
        name: set.to_string(),
        pitch,
        width,
        thickness,
        crimp: y.crimp.map(|c| c as f64),
        plies: PlyStructure {
            count: y.plies,
            twist: (y.ply_twist as f64).to_radians(),
            direction: y.ply_direction,
            fiber_twist: (y.fiber_twist as f64).to_radians(),
            fiber_direction: y.fiber_direction,
        },
        appearance,
    }
}

fn set_color(a: &mut Appearance, c: Rgb) {
    a.k_rd = c;
    a.k_td = c;
}

fn apply_override(base: &Thread, name: &str, o: &YarnOverride) -> Thread {
    let mut t = base.clone();
    t.name = name.to_string();
    if let Some(s) = o.spacing {
        t.pitch = s.pitch_mm() as f64;
    }
    if let Some(w) = o.width {
        t.width = w as f64;
    }
    if let Some(th) = o.thickness {
        t.thickness = th as f64;
    }
    if let Some(p) = o.plies {
        t.plies.count = p;
    }
    if let Some(c) = o.color {
        set_color(&mut t.appearance, c);
    }
    let a = &o.appearance;
    let dst = &mut t.appearance;
    for (field, v) in [
        (&mut dst.k_rs, a.k_rs),
        (&mut dst.k_rd, a.k_rd),
        (&mut dst.k_ts, a.k_ts),
        (&mut dst.k_td, a.k_td),
    ] {
        if let Some(v) = v {
            *field = v;
        }
    }
    for (field, v) in [
        (&mut dst.sigma, a.sigma),
        (&mut dst.thickness, a.thickness),
        (&mut dst.w, a.w),
    ] {
        if let Some(v) = v {
            *field = v;
        }
    }
    t
}

fn resolve_sequence(
    spec: &WovenSpec,
    set: &str,
    base: &Thread,
    src: &Source,
    problems: &mut Vec<Diagnostic>,
) -> Vec<Thread> {
    let seq = if set == "warp" {
        &spec.warp_sequence
    } else {
        &spec.weft_sequence
    };
    let field = format!("{set}_sequence");
    if seq.is_empty() {
        return vec![base.clone()];
    }
    seq.iter()
        .map(|name| {
            if name == set {
                base.clone()
            } else if let Some(o) = spec.yarns.get(name) {
                apply_override(base, name, o)
            } else {
                let mut known: Vec<String> = vec![format!("`{set}`")];
                known.extend(spec.yarns.keys().map(|k| format!("`{k}`")));
                problems.push(src.diag(
                    &[&field],
                    format!(
                        "unknown yarn `{name}`, expected one of {}",
                        known.join(", ")
                    ),
                ));
                base.clone()
            }
        })
        .collect()
}

fn apply_draft(threads: &mut [Thread], d: &crate::wif::WifThreads, y: &YarnSpec) {
    for (j, t) in threads.iter_mut().enumerate() {
        // The tile may hold several repeats of the draft.
        let k = j % d.count.max(1);
        if let Some(p) = d.spacing_mm.get(k).copied().flatten() {
            t.pitch = p as f64;
        }
        if let Some(diam) = d.thickness_mm.get(k).copied().flatten() {
            let diam = diam as f64;
            if y.width.is_none() {
                t.width = diam.min(t.pitch);
            }
            if y.thickness.is_none() {
                t.thickness = 0.5 * diam;
            }
        } else if y.width.is_none() {
            t.width = t.width.min(t.pitch);
        }
        if let Some(c) = d.colors.get(k).copied().flatten() {
            set_color(&mut t.appearance, c);
        }
    }
}

/// A small deterministic generator (SplitMix64) for the seeded irregularities.
struct SplitMix(u64);

impl SplitMix {
    fn new(seed: u64) -> Self {
        SplitMix(seed)
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    fn signed(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}
