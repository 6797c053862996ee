//! Precompute bundles on disk: `NAME.pre/` with `manifest.ron` ([`PrecomputeManifest`]) and
//! `precompute.exr`, a multi-part OpenEXR file (32-bit float channels, increasing line order, so
//! the same data always gives the same bytes; per-texel parts uncompressed, A_G tables ZIP16;
//! written by [`clothc_bundle::exr_write`]).
//!
//! | part | size | channels |
//! | --- | --- | --- |
//! | `front.visibility`, `back.visibility` | N × N | `amplitude`, `lambda1`, `lambda2`, `x.X`, `x.Y`, `x.Z`, `z.X`, `z.Y`, `z.Z`, `visible` |
//! | `front.ag`, `back.ag` | n_phi wide × n_theta high | `F`, `A` (ASG visibility) |
//! | `front.ag_exact`, `back.ag_exact` (exact only) | as `ag` | `F`, `A` (exact visibility) |
//! | `front.horizon`, `back.horizon` (exact only) | N × N | `h000` … one per azimuth: sine of the horizon elevation |
//!
//! Texels are in the maps' order (row 0 at the top); table row `i` is `θ_i`, column `j` is
//! `φ_j` (see [`crate::ag`]). `docs/bundle-format.md` is the full specification. Writing is
//! atomic ([`clothc_bundle::write_dir_atomically`]); reading checks the version, stage, part
//! list, sizes and values and says what is wrong.

use std::fs;
use std::path::{Path, PathBuf};

use clothc_bundle::exr_write::{write_parts, Packing, Part, Samples};
use clothc_bundle::{BundleError, Manifest, PartRecord, Stage, FORMAT_VERSION};
use exr::prelude::*;
use serde::{Deserialize, Serialize};
use std::result::Result;

use crate::{AgTable, Asg, FitStats, Horizons, Precomputed, Settings, SidePre, Sides};

/// Bumped whenever the algorithm changes its output, so cached bundles are rebuilt.
pub const ALGORITHM_VERSION: u32 = 1;

/// Channels of the `visibility` parts, in file (sorted) order.
pub const VISIBILITY_CHANNELS: [&str; 10] = [
    "amplitude",
    "lambda1",
    "lambda2",
    "visible",
    "x.X",
    "x.Y",
    "x.Z",
    "z.X",
    "z.Y",
    "z.Z",
];

/// What the compiled bundle was.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InputRecord {
    pub name: String,
    /// The compiled bundle's own `hash`.
    pub hash: String,
    pub resolution: u32,
    pub tile_mm: [f32; 2],
}

/// Per-side statistics, for people and for tests.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SideRecord {
    pub side: String,
    /// Mean exact visible fraction of the hemisphere over all texels.
    pub mean_visible: f32,
    /// L1 fit error of the ASG (fraction of the hemisphere), over the A_G sub-grid.
    pub fit_texels: usize,
    pub fit_error_mean: f32,
    pub fit_error_p95: f32,
    pub fit_error_max: f32,
    /// Range of `A / cos θ` over θ ≤ 70° (ASG, and exact when computed).
    pub a_over_cos_70: [f32; 2],
    pub a_over_cos_70_exact: Option<[f32; 2]>,
}

/// The manifest of a precompute bundle.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PrecomputeManifest {
    pub format_version: u32,
    pub stage: Stage,
    pub tool_version: String,
    /// Hash of the inputs: the compiled bundle's hash, the settings and [`ALGORITHM_VERSION`].
    pub hash: String,
    pub input: InputRecord,
    /// Mip level of these data: the input maps halved this many times. Always 0 now (the
    /// renderer filters coarse levels from level 0's data and refuses any other); older
    /// versions' `clothc precompute --level N` wrote coarse ones, which still read.
    pub level: u32,
    pub azimuths: usize,
    /// `[n_theta, n_phi]`.
    pub ag_size: [usize; 2],
    /// Most texels per axis the A_G sub-grid may have (the setting), and how many it had.
    pub ag_texels: usize,
    pub ag_texels_used: usize,
    pub exact: bool,
    /// A one-line description of the method.
    pub method: String,
    pub sides: Vec<SideRecord>,
    pub parts: Vec<PartRecord>,
}

/// The cache key of a precompute run.
pub fn precompute_hash(input_hash: &str, s: &Settings) -> String {
    let mut canon =
        format!(
        "precompute v{ALGORITHM_VERSION}; tool {}; azimuths {}; ag {}x{}; ag_texels {}; exact {}",
        env!("CARGO_PKG_VERSION"),
        s.azimuths, s.ag_theta, s.ag_phi, s.ag_texels, s.exact
    );
    // Both sides is the default and is left out, so its keys are those of earlier versions.
    if s.sides != Sides::Both {
        canon += &format!("; sides {}", s.sides.name());
    }
    clothc_bundle::input_hash(&[input_hash.as_bytes(), canon.as_bytes()])
}

/// `out/NAME.pre` for `out/NAME.bundle` (any other name gets `.pre` appended).
pub fn default_output(bundle: &Path) -> PathBuf {
    let name = bundle
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "bundle".into());
    let stem = name.strip_suffix(".bundle").unwrap_or(&name);
    bundle.with_file_name(format!("{stem}.pre"))
}

/// The parts a precompute bundle with these settings holds, in file order.
pub fn parts(s: &Settings) -> Vec<PartRecord> {
    let rec = |name: String, ch: Vec<String>| PartRecord {
        name,
        channels: ch,
        sample_type: "F32".into(),
    };
    let mut out = Vec::new();
    for side in s.sides.names() {
        out.push(rec(
            format!("{side}.visibility"),
            VISIBILITY_CHANNELS.iter().map(|c| c.to_string()).collect(),
        ));
        out.push(rec(format!("{side}.ag"), vec!["A".into(), "F".into()]));
        if s.exact {
            out.push(rec(
                format!("{side}.ag_exact"),
                vec!["A".into(), "F".into()],
            ));
            out.push(rec(format!("{side}.horizon"), horizon_channels(s.azimuths)));
        }
    }
    out
}

fn horizon_channels(azimuths: usize) -> Vec<String> {
    (0..azimuths).map(|k| format!("h{k:03}")).collect()
}

/// The manifest for data computed from the compiled bundle `input`.
pub fn manifest_for(input: &Manifest, pre: &Precomputed) -> PrecomputeManifest {
    let s = pre.settings;
    let th70 = 70f32.to_radians();
    let sides = pre
        .sides()
        .map(|(name, p)| {
            let r = p.ag.a_over_cos_range(th70);
            SideRecord {
                side: name.into(),
                mean_visible: (p.visible.iter().map(|&v| v as f64).sum::<f64>()
                    / p.visible.len().max(1) as f64) as f32,
                fit_texels: p.fit.texels,
                fit_error_mean: p.fit.mean,
                fit_error_p95: p.fit.p95,
                fit_error_max: p.fit.max,
                a_over_cos_70: [r.0, r.1],
                a_over_cos_70_exact: p.ag_exact.as_ref().map(|t| {
                    let r = t.a_over_cos_range(th70);
                    [r.0, r.1]
                }),
            }
        })
        .collect();
    PrecomputeManifest {
        format_version: FORMAT_VERSION,
        stage: Stage::Precompute,
        tool_version: env!("CARGO_PKG_VERSION").into(),
        hash: precompute_hash(&input.hash, &s),
        input: InputRecord {
            name: input.name.clone(),
            hash: input.hash.clone(),
            resolution: input.resolution,
            tile_mm: input.tile_mm,
        },
        level: 0,
        azimuths: s.azimuths,
        ag_size: [s.ag_theta, s.ag_phi],
        ag_texels: s.ag_texels,
        ag_texels_used: pre.ag_texels_used,
        exact: s.exact,
        method: format!(
            "exact horizons by convex-hull sweep ({} azimuths, periodic, ≥ 1 tile of occluders); ASG by closed-form moment fit (edge {}); A_G over a {}² texel sub-grid",
            s.azimuths,
            crate::asg::EDGE,
            pre.ag_texels_used
        ),
        sides,
        parts: parts(&s),
    }
}

fn invalid(path: &Path, m: impl Into<String>) -> BundleError {
    BundleError::Invalid {
        path: path.display().to_string(),
        message: m.into(),
    }
}

fn io(path: &Path, e: impl std::fmt::Display) -> BundleError {
    BundleError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// A part of `precompute.exr`. Per-texel lobes and horizons are fitted floats, noise to deflate
/// (stored raw, as the maps' geometry is); the small A_G tables are zipped.
fn layer(
    name: &str,
    w: usize,
    h: usize,
    packing: Packing,
    channels: Vec<(String, Vec<f32>)>,
) -> Part<'static> {
    Part {
        name: name.to_string(),
        width: w,
        height: h,
        packing,
        channels: channels
            .into_iter()
            .map(|(n, d)| (n, Samples::f32_owned(d)))
            .collect(),
    }
}

fn visibility_channels(p: &SidePre) -> Vec<(String, Vec<f32>)> {
    let g = |f: &dyn Fn(&Asg) -> f32| p.asg.iter().map(f).collect::<Vec<f32>>();
    vec![
        ("amplitude".into(), g(&|a| a.amplitude)),
        ("lambda1".into(), g(&|a| a.lambda1)),
        ("lambda2".into(), g(&|a| a.lambda2)),
        ("visible".into(), p.visible.clone()),
        ("x.X".into(), g(&|a| a.x[0])),
        ("x.Y".into(), g(&|a| a.x[1])),
        ("x.Z".into(), g(&|a| a.x[2])),
        ("z.X".into(), g(&|a| a.z[0])),
        ("z.Y".into(), g(&|a| a.z[1])),
        ("z.Z".into(), g(&|a| a.z[2])),
    ]
}

/// Writes `precompute.exr` (all parts of [`parts`]).
pub fn write_exr(path: &Path, pre: &Precomputed) -> Result<(), BundleError> {
    let n = pre.resolution as usize;
    let s = pre.settings;
    let mut layers = Vec::new();
    for (side, p) in pre.sides() {
        layers.push(layer(
            &format!("{side}.visibility"),
            n,
            n,
            Packing::Raw,
            visibility_channels(p),
        ));
        let t = |t: &AgTable| {
            vec![
                ("A".to_string(), t.a.clone()),
                ("F".to_string(), t.f.clone()),
            ]
        };
        layers.push(layer(
            &format!("{side}.ag"),
            s.ag_phi,
            s.ag_theta,
            Packing::Zip,
            t(&p.ag),
        ));
        if s.exact {
            let (Some(te), Some(hz)) = (&p.ag_exact, &p.horizons) else {
                return Err(invalid(path, "exact data requested but not computed"));
            };
            layers.push(layer(
                &format!("{side}.ag_exact"),
                s.ag_phi,
                s.ag_theta,
                Packing::Zip,
                t(te),
            ));
            let ch = horizon_channels(s.azimuths)
                .into_iter()
                .enumerate()
                .map(|(k, name)| {
                    (
                        name,
                        (0..n * n)
                            .map(|x| hz.sin_elev[x * s.azimuths + k])
                            .collect(),
                    )
                })
                .collect();
            layers.push(layer(&format!("{side}.horizon"), n, n, Packing::Raw, ch));
        }
    }
    write_parts(path, (n, n), &layers)
}

/// Writes a precompute bundle atomically: nothing appears at `dest` unless all of it is written.
pub fn write_precompute(
    dest: &Path,
    manifest: &PrecomputeManifest,
    pre: &Precomputed,
) -> Result<(), BundleError> {
    let text = ron::ser::to_string_pretty(manifest, ron::ser::PrettyConfig::default())
        .map_err(|e| invalid(dest, format!("cannot serialise the manifest: {e}")))?;
    clothc_bundle::write_dir_atomically(dest, |tmp| {
        write_exr(&tmp.join("precompute.exr"), pre)?;
        let m = tmp.join("manifest.ron");
        fs::write(&m, text + "\n").map_err(|e| io(&m, e))
    })
}

/// Reads and checks a precompute bundle's manifest only.
pub fn read_precompute_manifest(dir: &Path) -> Result<PrecomputeManifest, BundleError> {
    clothc_bundle::read_manifest_of(dir, Stage::Precompute, "a precompute bundle")
}

fn find<'a>(
    path: &Path,
    img: &'a FlatImage,
    part: &str,
    w: usize,
    h: usize,
) -> Result<&'a Layer<AnyChannels<FlatSamples>>, BundleError> {
    let l = clothc_bundle::exr_io::find_part(path, img, part)?;
    if l.size != Vec2(w, h) {
        return Err(invalid(
            path,
            format!(
                "part {part} is {}×{}, but the manifest says {w}×{h}",
                l.size.0, l.size.1
            ),
        ));
    }
    Ok(l)
}

fn channel(
    path: &Path,
    l: &Layer<AnyChannels<FlatSamples>>,
    part: &str,
    name: &str,
) -> Result<Vec<f32>, BundleError> {
    let c = l
        .channel_data
        .list
        .iter()
        .find(|c| c.name == *name)
        .ok_or_else(|| invalid(path, format!("part {part} has no channel {name}")))?;
    let v: Vec<f32> = match &c.sample_data {
        FlatSamples::F32(v) => v.clone(),
        _ => {
            return Err(invalid(
                path,
                format!("part {part}, channel {name} must hold 32-bit floats"),
            ))
        }
    };
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        return Err(invalid(
            path,
            format!(
                "part {part}, channel {name}: non-finite value {} at sample {k}",
                v[k]
            ),
        ));
    }
    Ok(v)
}

/// Reads a precompute bundle and validates it against its manifest.
pub fn read_precompute(dir: &Path) -> Result<(PrecomputeManifest, Precomputed), BundleError> {
    let m = read_precompute_manifest(dir)?;
    let mpath = dir.join("manifest.ron");
    // The side records say which sides the bundle holds.
    let has = |side: &str| m.sides.iter().any(|r| r.side == side);
    if let Some(r) = m
        .sides
        .iter()
        .find(|r| r.side != "front" && r.side != "back")
    {
        return Err(invalid(
            &mpath,
            format!("side record {:?}: expected \"front\" or \"back\"", r.side),
        ));
    }
    let sides = Sides::from_flags(has("front"), has("back"))
        .ok_or_else(|| invalid(&mpath, "the manifest records no side"))?;
    let settings = Settings {
        azimuths: m.azimuths,
        ag_theta: m.ag_size[0],
        ag_phi: m.ag_size[1],
        ag_texels: m.ag_texels,
        exact: m.exact,
        sides,
    };
    settings
        .validate()
        .map_err(|e| invalid(&mpath, e.to_string()))?;
    if m.parts != parts(&settings) {
        return Err(invalid(
            &mpath,
            "the manifest's part list is not the one this format version defines",
        ));
    }
    // A coarser level holds the maps halved `level` times.
    let n = m.input.resolution.checked_shr(m.level).unwrap_or(0) as usize;
    if n == 0 || (n as u64) << m.level != m.input.resolution as u64 {
        return Err(invalid(
            &mpath,
            format!(
                "level {} does not fit the input's {r}×{r} texels",
                m.level,
                r = m.input.resolution
            ),
        ));
    }
    let path = dir.join("precompute.exr");
    clothc_bundle::limits::check_resolution(m.input.resolution).map_err(|e| invalid(&mpath, e))?;
    clothc_bundle::limits::check_memory(
        // The decoded file and the lobes built from it.
        2 * (sides.names().len() * (VISIBILITY_CHANNELS.len() + settings.azimuths) * 4 * n * n)
            as u64,
        &format!("reading {n}×{n} visibility"),
    )
    .map_err(|e| invalid(&path, e))?;
    // What the manifest's settings allow the file to declare: its parts, the maps' size or
    // the tables', and the widest part's channels.
    let limits = clothc_bundle::limits::ExrLimits {
        parts: m.parts.len(),
        width: n.max(settings.ag_phi),
        height: n.max(settings.ag_theta),
        channels: VISIBILITY_CHANNELS.len().max(settings.azimuths).max(2),
    };
    let img = clothc_bundle::exr_io::read_exr(&path, &limits)?;
    let mut read = Vec::new();
    for side in clothc_bundle::SIDES {
        if !sides.has(side) {
            read.push(None);
            continue;
        }
        let part = format!("{side}.visibility");
        let l = find(&path, &img, &part, n, n)?;
        let ch: Vec<Vec<f32>> = VISIBILITY_CHANNELS
            .iter()
            .map(|c| channel(&path, l, &part, c))
            .collect::<Result<_, _>>()?;
        let asg: Vec<Asg> = (0..n * n)
            .map(|k| Asg {
                amplitude: ch[0][k],
                lambda1: ch[1][k],
                lambda2: ch[2][k],
                x: [ch[4][k], ch[5][k], ch[6][k]],
                z: [ch[7][k], ch[8][k], ch[9][k]],
            })
            .collect();
        if let Some(k) = asg.iter().position(|a| {
            let unit = |v: [f32; 3]| ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - 1.0).abs() < 1e-3;
            a.amplitude < 0.0 || a.lambda1 < 0.0 || a.lambda2 < 0.0 || !unit(a.x) || !unit(a.z)
        }) {
            return Err(invalid(
                &path,
                format!(
                    "part {part}: lobe {:?} at texel ({}, {}) is not a valid ASG",
                    asg[k],
                    k % n,
                    k / n
                ),
            ));
        }
        let visible = ch[3].clone();
        let table = |name: &str| -> Result<AgTable, BundleError> {
            let part = format!("{side}.{name}");
            let l = find(&path, &img, &part, settings.ag_phi, settings.ag_theta)?;
            let t = AgTable {
                n_theta: settings.ag_theta,
                n_phi: settings.ag_phi,
                f: channel(&path, l, &part, "F")?,
                a: channel(&path, l, &part, "A")?,
            };
            if let Some(k) = t.f.iter().position(|f| !(0.0..=1.0 + 1e-5).contains(f)) {
                return Err(invalid(
                    &path,
                    format!("part {part}: F = {} at cell {k} is outside [0, 1]", t.f[k]),
                ));
            }
            Ok(t)
        };
        let ag = table("ag")?;
        let (ag_exact, horizons) = if settings.exact {
            let part = format!("{side}.horizon");
            let l = find(&path, &img, &part, n, n)?;
            let mut sin_elev = vec![0.0f32; n * n * settings.azimuths];
            for (k, c) in horizon_channels(settings.azimuths).iter().enumerate() {
                for (x, v) in channel(&path, l, &part, c)?.into_iter().enumerate() {
                    sin_elev[x * settings.azimuths + k] = v;
                }
            }
            (
                Some(table("ag_exact")?),
                Some(Horizons {
                    n,
                    azimuths: settings.azimuths,
                    sin_elev,
                }),
            )
        } else {
            (None, None)
        };
        let r = m.sides.iter().find(|r| r.side == side);
        let fit = FitStats {
            texels: r.map_or(0, |r| r.fit_texels),
            mean: r.map_or(0.0, |r| r.fit_error_mean),
            p95: r.map_or(0.0, |r| r.fit_error_p95),
            max: r.map_or(0.0, |r| r.fit_error_max),
        };
        read.push(Some(SidePre {
            asg,
            visible,
            ag,
            ag_exact,
            horizons,
            fit,
        }));
    }
    let back = read.pop().expect("two sides");
    let front = read.pop().expect("two sides");
    let pre = Precomputed {
        resolution: n as u32,
        tile_mm: m.input.tile_mm,
        settings,
        ag_texels_used: m.ag_texels_used,
        front,
        back,
    };
    Ok((m, pre))
}
