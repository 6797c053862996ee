//! Lowering of `Cloth` materials: the compiled bundle and its precompute bundles (from the
//! scene file or from a pipeline's [`ClothSource`]), checked to belong together, resolved
//! into [`ClothMaps`] and shared between materials that name the same files.

use super::desc::{
    ClothModelDesc, ClothOverridesDesc, ExplicitFrameDesc, LevelsDesc, VisibilityDesc, V3,
};
use super::parts::Ctx;
use crate::cloth::{Cloth, ClothMaps, ClothModel, Overrides};
use crate::error::Result;
use crate::math::Rgb;
use clothc_bundle::{Manifest, Maps};
use glam::Vec2;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Bundles for cloth materials, supplied by a pipeline instead of (or overriding) the scene
/// file's paths ([`super::Scene::load_with`]). Paths are used as given (not relative to the
/// scene file).
///
/// With `baseline` set the material is rendered with that baseline model instead
/// ([`crate::baseline`]); `bundle`, `precompute` and `shadowing` are then unused, and the
/// Cloth material's `repeat` or `scale_mm` maps the model's tile (`repeat = scale_mm /
/// tile_mm` with the baseline's `tile_mm`).
#[derive(Clone, Debug, Default)]
pub struct ClothSource {
    /// The compiled `NAME.bundle` directory.
    pub bundle: PathBuf,
    /// The `NAME.pre` directory (`clothc precompute`); `None` = no shadowing data. Every mip
    /// level reads it (`docs/model.md`, section 3).
    pub precompute: Option<PathBuf>,
    /// `None`: the scene's setting (whose default is "on when precompute data exist").
    pub shadowing: Option<bool>,
    /// A baseline model to render instead, and the size in mm `(u, v)` of its tile (as
    /// `clothc_baselines::convert::Converted` gives them).
    pub baseline: Option<(Arc<clothc_baselines::Baseline>, [f32; 2])>,
    /// A pipeline's quality preset: the material's `model`, `visibility` and `levels` where
    /// the scene leaves them out.
    pub preset: Option<ScenePreset>,
}

/// The scene-level knobs of a quality preset (`clothc_pipeline::quality`): each replaces the
/// material's default, never a value the scene file states.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ScenePreset {
    pub model: Option<ClothModelDesc>,
    pub visibility: Option<VisibilityDesc>,
    pub levels: Option<LevelsDesc>,
}

/// Equal when the same files are named and the same baseline (the same `Arc`) is used.
impl PartialEq for ClothSource {
    fn eq(&self, o: &ClothSource) -> bool {
        let same_baseline = match (&self.baseline, &o.baseline) {
            (None, None) => true,
            (Some((a, ta)), Some((b, tb))) => Arc::ptr_eq(a, b) && ta == tb,
            _ => false,
        };
        self.bundle == o.bundle
            && self.precompute == o.precompute
            && self.shadowing == o.shadowing
            && self.preset == o.preset
            && same_baseline
    }
}

impl Eq for ClothSource {}

/// The fields of a `Cloth` material as the scene file gives them.
pub(super) struct ClothDesc<'a> {
    pub(super) bundle: &'a Option<String>,
    pub(super) precompute: &'a Option<String>,
    pub(super) shadowing: Option<bool>,
    pub(super) repeat: &'a Option<(f32, f32)>,
    pub(super) scale_mm: &'a Option<(f32, f32)>,
    pub(super) overrides: &'a ClothOverridesDesc,
    pub(super) model: Option<ClothModelDesc>,
    pub(super) frame: Option<ExplicitFrameDesc>,
    pub(super) visibility: Option<VisibilityDesc>,
    pub(super) levels: Option<LevelsDesc>,
}

/// Loaded files, shared between materials.
#[derive(Default)]
pub(super) struct ClothCache {
    bundles: HashMap<PathBuf, Arc<(Manifest, Maps)>>,
    built: HashMap<(PathBuf, Option<PathBuf>, bool), Arc<ClothMaps>>,
    sheets: HashMap<PathBuf, Arc<crate::geometry::sheet::SheetTile>>,
}

/// Strips the reader's leading `PATH: ` (the scene error names the path already).
fn reader_msg(p: &Path, e: impl ToString) -> String {
    let msg = e.to_string();
    let prefix = format!("{}: ", p.display());
    msg.strip_prefix(&prefix).map(str::to_owned).unwrap_or(msg)
}

pub(super) fn cloth_material(
    ctx: &Ctx,
    name: &str,
    d: &ClothDesc,
    source: Option<&ClothSource>,
    cache: &mut ClothCache,
) -> Result<Cloth> {
    // A preset fills what the scene leaves out; an explicit model has no visibility or levels.
    let preset = source.and_then(|s| s.preset).unwrap_or_default();
    let model = d.model.or(preset.model);
    let meso = model != Some(ClothModelDesc::Explicit);
    let d = &ClothDesc {
        model,
        visibility: d.visibility.or(preset.visibility.filter(|_| meso)),
        levels: d.levels.or(preset.levels.filter(|_| meso)),
        ..*d
    };
    let field = format!("materials[{name:?}]");
    let bfield = format!("{field}.bundle");
    let pfield = format!("{field}.precompute");
    let bundle = match (source, d.bundle) {
        (Some(s), _) => s.bundle.clone(),
        (None, Some(b)) => ctx.resolve(b),
        (None, None) => {
            return Err(ctx.invalid(
                &bfield,
                "no compiled bundle: give `bundle: \"NAME.bundle\"` in the scene, or run the \
                 scene from a pipeline, which supplies it",
            ))
        }
    };
    let loaded = match cache.bundles.get(&bundle) {
        Some(l) => l.clone(),
        None => {
            let l = clothc_bundle::read_map_bundle(&bundle)
                .map_err(|e| ctx.asset(&bfield, &bundle, reader_msg(&bundle, e)))?;
            let l = Arc::new(l);
            cache.bundles.insert(bundle.clone(), l.clone());
            l
        }
    };
    let (manifest, maps) = (&loaded.0, &loaded.1);
    // A compile for a scene that overrides some appearance maps may have left them out: then
    // this material must override them too.
    for (q, what) in [
        ("k_rs", "k_rs"),
        ("k_rd", "k_rd"),
        ("k_ts", "k_ts"),
        ("k_td", "k_td"),
        ("params", "sigma, thickness and w"),
    ] {
        for side in clothc_bundle::SIDES {
            if !d.overrides.replaces(q) && !manifest.has_part(&format!("{side}.{q}")) {
                return Err(ctx.asset(
                    &bfield,
                    &bundle,
                    format!(
                        "it has no part {side}.{q} (it was compiled for a scene that overrides \
                         it): give `overrides: ({what}: …)` here, or compile the pattern with \
                         all parts (`clothc compile`)"
                    ),
                ));
            }
        }
    }
    let explicit = d.model == Some(ClothModelDesc::Explicit);
    if !explicit && d.frame.is_some() {
        return Err(ctx.invalid(
            format!("{field}.frame"),
            "`frame` chooses the explicit reference's shading frame: it needs `model: Explicit`",
        ));
    }
    if explicit {
        for (f, given) in [
            ("precompute", d.precompute.is_some()),
            ("shadowing", d.shadowing.is_some()),
            ("visibility", d.visibility.is_some()),
            ("levels", d.levels.is_some()),
        ] {
            if given {
                return Err(ctx.invalid(
                    format!("{field}.{f}"),
                    "the explicit reference traces the height fields themselves and reads no \
                     precompute: leave `precompute`, `shadowing`, `visibility` and `levels` out with `model: Explicit`",
                ));
            }
        }
        for side in clothc_bundle::SIDES {
            if !manifest.has_part(&format!("{side}.height")) {
                return Err(ctx.asset(
                    &bfield,
                    &bundle,
                    format!(
                        "it has no part {side}.height (it was compiled for a render without \
                         shadowing), which `model: Explicit` needs: compile the pattern with \
                         all parts (`clothc compile`)"
                    ),
                ));
            }
        }
        let max = crate::geometry::sheet::MAX_RESOLUTION;
        if maps.resolution > max {
            return Err(ctx.asset(
                &bfield,
                &bundle,
                format!(
                    "its maps are {0}×{0}, but `model: Explicit` takes at most {max}×{max}",
                    maps.resolution
                ),
            ));
        }
    }
    let pre_path: Option<PathBuf> = match (source, d.precompute) {
        _ if explicit => None,
        (Some(s), _) => s.precompute.clone(),
        (None, Some(p)) => Some(ctx.resolve(p)),
        (None, None) => None,
    };
    let shadowing = source
        .and_then(|s| s.shadowing)
        .or(d.shadowing)
        .unwrap_or(pre_path.is_some())
        && !explicit;
    if shadowing && pre_path.is_none() {
        return Err(ctx.invalid(
            format!("{field}.shadowing"),
            format!(
                "shadowing needs precompute data for {}: give `precompute: \"NAME.pre\"` \
                 (made by `clothc precompute`) or set `shadowing: false`",
                bundle.display()
            ),
        ));
    }
    // Without shadowing the visibility is unused: an error when the scene file says so, not
    // when a pipeline turns shadowing off (its level probe runs before the precompute).
    let exact = d.visibility == Some(VisibilityDesc::Exact) && shadowing;
    if d.visibility == Some(VisibilityDesc::Exact) && !shadowing && source.is_none() {
        return Err(ctx.invalid(
            format!("{field}.visibility"),
            "`visibility: Exact` chooses the shadowing data, but shadowing is off for this \
             material",
        ));
    }
    let key = (bundle.clone(), pre_path.clone(), exact);
    let cm = match cache.built.get(&key) {
        Some(c) => c.clone(),
        None => {
            let mut pre = None;
            if let Some(p) = &pre_path {
                let (pm, data) = clothc_precompute::bundle::read_precompute(p)
                    .map_err(|e| ctx.asset(&pfield, p, reader_msg(p, e)))?;
                if pm.input.hash != manifest.hash {
                    return Err(ctx.asset(
                        &pfield,
                        p,
                        format!(
                            "it was computed from a bundle with hash {}, but {} has hash {}: \
                             they do not belong together (rerun `clothc precompute {}`)",
                            pm.input.hash,
                            bundle.display(),
                            manifest.hash,
                            bundle.display()
                        ),
                    ));
                }
                if pm.level != 0 {
                    return Err(ctx.asset(
                        &pfield,
                        p,
                        format!(
                            "it holds level {} of {}, but `precompute` takes level 0 (the \
                             coarse levels are filtered from level 0's data at load): run \
                             `clothc precompute {}` without a level",
                            pm.level,
                            bundle.display(),
                            bundle.display()
                        ),
                    ));
                }
                if pm.input.resolution != maps.resolution {
                    return Err(ctx.asset(
                        &pfield,
                        p,
                        format!(
                            "it was computed for {0}×{0} maps, but {1} has {2}×{2}",
                            pm.input.resolution,
                            bundle.display(),
                            maps.resolution
                        ),
                    ));
                }
                pre = Some(data);
            }
            let mut cm = match &pre {
                Some(pre) => ClothMaps::with_precompute_vis(&manifest.name, maps, pre, exact)
                    .map_err(|m| match (exact, &pre_path) {
                        (true, Some(p)) => ctx.asset(format!("{field}.visibility"), p, m),
                        _ => ctx.invalid(&pfield, m),
                    })?,
                None => ClothMaps::new(&manifest.name, maps),
            };
            cm.bundle = bundle.clone();
            cm.precompute = pre_path;
            let cm = Arc::new(cm);
            cache.built.insert(key, cm.clone());
            cm
        }
    };

    let pair = |f: &str, v: (f32, f32)| -> Result<Vec2> {
        let f = format!("{field}.{f}");
        Ok(Vec2::new(
            ctx.positive(&format!("{f}.0"), v.0)?,
            ctx.positive(&format!("{f}.1"), v.1)?,
        ))
    };
    let repeat = match (d.repeat, d.scale_mm) {
        (Some(_), Some(_)) => {
            return Err(ctx.invalid(&field, "give either `repeat` or `scale_mm`, not both"))
        }
        (Some(r), None) => pair("repeat", *r)?,
        (None, Some(s)) => pair("scale_mm", *s)? / Vec2::new(cm.tile_mm[0], cm.tile_mm[1]),
        (None, None) => Vec2::ONE,
    };
    if !repeat.is_finite() {
        return Err(ctx.invalid(&field, "the tile repeat is not finite"));
    }
    let cloth = Cloth {
        maps: cm,
        repeat,
        overrides: cloth_overrides(ctx, &format!("{field}.overrides"), d.overrides)?,
        shadowing,
        mip: d.levels != Some(LevelsDesc::Finest),
        model: if explicit {
            let tile = cache
                .sheets
                .entry(bundle.clone())
                .or_insert_with(|| Arc::new(crate::cloth::explicit::sheet_tile(maps)))
                .clone();
            ClothModel::Explicit {
                tile,
                facet: d.frame != Some(ExplicitFrameDesc::Macro),
            }
        } else {
            ClothModel::Meso
        },
    };
    let sides = cloth.maps.shadowed_sides();
    if shadowing && sides != [true, true] && cloth.lets_light_through() {
        return Err(ctx.invalid(
            &pfield,
            format!(
                "the precompute covers only the {} side, but this cloth lets light through \
                 (gaps, transmitting lobes or thin yarn), and light crossing it reads both \
                 sides' visibility: precompute both sides",
                if sides[0] { "front" } else { "back" }
            ),
        ));
    }
    Ok(cloth)
}

fn cloth_overrides(ctx: &Ctx, field: &str, o: &ClothOverridesDesc) -> Result<Overrides> {
    let rgb = |n: &str, v: Option<V3>| -> Result<Option<Rgb>> {
        v.map(|v| ctx.non_negative_rgb(&format!("{field}.{n}"), v))
            .transpose()
    };
    let range = |n: &str, v: Option<f32>, lo: f32, hi: f32| -> Result<Option<f32>> {
        match v {
            Some(x) if !(x.is_finite() && (lo..=hi).contains(&x)) => Err(ctx.invalid(
                format!("{field}.{n}"),
                format!("expected {lo}..={hi}, got {x}"),
            )),
            v => Ok(v),
        }
    };
    Ok(Overrides {
        k_rs: rgb("k_rs", o.k_rs)?,
        k_rd: rgb("k_rd", o.k_rd)?,
        k_ts: rgb("k_ts", o.k_ts)?,
        k_td: rgb("k_td", o.k_td)?,
        sigma: range("sigma", o.sigma, clothc_bsdf::sggx::SIGMA_MIN, 1.0)?,
        thickness: range(
            "thickness",
            o.thickness,
            0.0,
            clothc_bsdf::params::THICKNESS_MAX,
        )?,
        w: range("w", o.w, 0.0, 1.0)?,
    })
}
