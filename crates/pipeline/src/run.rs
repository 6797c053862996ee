//! `clothc run PIPELINE`: compile → precompute → render through the stage cache, computing
//! only what the scene needs.
//!
//! 1. **Compile** every fabric the pipeline names (cache key: pattern text, draft, raster
//!    settings, tool version, the parts left out), writing only the map parts the scene
//!    reads ([`unread_parts`]: no `ply`; no `height` without shadowing; no albedo or
//!    `params` the material overrides).
//! 2. **Decide what the scene needs.** A cloth material with shadowing off needs no
//!    precompute at all. For the others the scene is loaded with the compiled maps and a
//!    coarse grid of camera rays measures which mip levels its footprints reach
//!    (`Scene::cloth_levels`, for the report; a material no camera ray reaches is not
//!    precomputed). A seen material gets one precompute of its full-resolution maps (key: the
//!    compiled key and the settings), which every mip level reads (`docs/model.md`, section
//!    3). Random probe paths (`Scene::cloth_sides`) find which sides
//!    rays reach: cloth that lets no light through gets only those sides precomputed;
//!    cloth that lets light through gets both (crossing it reads the other side).
//! 3. **Render** (key: the scene text, the bytes of every file it names, the render settings
//!    and every upstream key). An up-to-date image is not rendered again.
//! 4. **Other models.** With `models:` naming baselines ([`crate::spec::ClothModel`]), the
//!    scene is rendered once per model, every fabric's cloth material replaced by the model
//!    converted from its pattern (`clothc_baselines::convert::from_pattern`, through
//!    [`ClothSource::baseline`]); the precompute runs only for `Clothc`. Each render is
//!    cached on its own (key: as above with the model's name and parameters instead of the
//!    precompute keys) in `OUTPUT/<model>/`; a single `Clothc` model keeps `OUTPUT/image.*`.
//!
//! Beside the image go `report.txt` (the model report: what was modelled, what was skipped
//! and why; with baselines, the converter's notes per model), `timings.md` / `timings.json`
//! (compile, Pre (A_G), Pre (V), render, as in the published model's Table 1, one row per
//! model, `—` where a baseline has no such stage; a cached stage reports the time it took
//! when it was computed) and `render.key` (per model directory).

use crate::cache::Cache;
use crate::cached::{compile_fabric, precompute_fabric};
use crate::outputs::{read_seconds, render_key, write_seconds, write_text};
use crate::pieces::{render_step, PieceMode};
use crate::quality::{Knobs, Quality};
use crate::report::{model_report, timings_table};
use crate::spec::{self, ClothModel, PipelineSpec, PrecomputeSpec};
use crate::Error;
use clothc_render::scene::desc::{ClothModelDesc, LevelsDesc, MaterialDesc, VisibilityDesc};
use clothc_render::scene::{ClothSource, Scene, ScenePreset};
use clothc_render::RenderOptions;
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// How to run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Recompute every stage even when the cache has it.
    pub force: bool,
    /// Samples per pixel, overriding the pipeline and the scene.
    pub spp: Option<u32>,
    /// Render threads; 0 = all cores.
    pub threads: usize,
    /// Draw progress bars and print what happens.
    pub verbose: bool,
    /// Set to stop the render early; the partial image is written but not cached.
    pub cancel: Option<Arc<AtomicBool>>,
    /// A quality preset, overriding the pipeline's `quality` ([`crate::quality`]).
    pub quality: Option<Quality>,
    /// The stage cache, overriding the pipeline's `cache` (a farm's shared directory).
    pub cache: Option<PathBuf>,
    /// Whole render, prepare only, one piece, or a merge of pieces ([`crate::pieces`]).
    pub pieces: PieceMode,
}

/// One stage of one fabric (or the render), and whether it was computed or reused.
#[derive(Clone, Debug, PartialEq)]
pub struct StageRecord {
    /// `compile`, `precompute` or `render`.
    pub stage: String,
    /// The fabric (scene material) name; the pipeline name for the render.
    pub name: String,
    pub computed: bool,
    /// The cache entry or output directory.
    pub path: PathBuf,
    /// Time it took when it was computed (this run or an earlier one), if known.
    pub seconds: Option<f64>,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub stages: Vec<StageRecord>,
    /// The first model's `image.exr`.
    pub image: PathBuf,
    pub report: String,
    /// The render was cancelled; the image is partial and was not cached.
    pub cancelled: bool,
    /// One entry per model rendered, in the pipeline's order.
    pub models: Vec<ModelRun>,
    /// Seconds of the compile stages (when they were computed).
    pub compile_s: f64,
    /// Seconds of Pre (A_G) and Pre (V) over every precomputed level (clothc only).
    pub pre_ag_s: f64,
    pub pre_v_s: f64,
}

/// One model's render in a run.
#[derive(Clone, Debug)]
pub struct ModelRun {
    pub model: ClothModel,
    /// Its `image.exr` (`image.png` beside it).
    pub image: PathBuf,
    /// Render seconds (this run or when the cached image was made), if known.
    pub render_s: Option<f64>,
    /// Rendered in this run (not taken from the cache).
    pub computed: bool,
    /// The converter's notes per fabric (empty for clothc).
    pub notes: Vec<String>,
    /// Bytes of cloth data the renderer loaded ([`Scene::cloth_bytes`]).
    pub cloth_bytes: usize,
    /// Samples per pixel of the render.
    pub spp: u32,
}

impl RunSummary {
    /// The stages that were computed in this run, as `stage name` strings.
    pub fn computed(&self) -> Vec<String> {
        self.stages
            .iter()
            .filter(|s| s.computed)
            .map(|s| format!("{} {}", s.stage, s.name))
            .collect()
    }
}

/// Paths of a pipeline, resolved against its file.
pub(crate) struct Paths {
    pub(crate) name: String,
    pub(crate) scene: PathBuf,
    pub(crate) output: PathBuf,
    pub(crate) cache: PathBuf,
}

/// `a/b/../c` → `a/c`, lexically (for shorter messages; `..` at the start is kept).
fn normalize(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir if !out.is_empty() => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

pub(crate) fn resolve(pipeline: &Path, spec: &PipelineSpec) -> Paths {
    let dir = pipeline.parent().unwrap_or(Path::new("."));
    let name = pipeline
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "pipeline".into());
    let rel = |s: &str| {
        let p = Path::new(s);
        normalize(&if p.is_absolute() {
            p.to_path_buf()
        } else {
            dir.join(p)
        })
    };
    Paths {
        scene: rel(&spec.scene),
        output: spec
            .output
            .as_deref()
            .map(rel)
            .unwrap_or_else(|| normalize(&dir.join("..").join("out").join(&name))),
        cache: spec
            .cache
            .as_deref()
            .map(rel)
            .unwrap_or_else(|| normalize(&dir.join("..").join("out").join("cache"))),
        name,
    }
}

/// The scene file a pipeline spec names, resolved against the pipeline file's directory.
pub(crate) fn scene_path(pipeline: &Path, spec: &PipelineSpec) -> PathBuf {
    resolve(pipeline, spec).scene
}

/// A scene or pipeline file's text, within [`clothc_bundle::limits::MAX_TEXT_FILE_BYTES`].
pub fn read_text(path: &Path, what: &str) -> Result<String, String> {
    clothc_bundle::limits::read_text_limited(path, clothc_bundle::limits::MAX_TEXT_FILE_BYTES, what)
}

/// Reads and checks a pipeline file.
pub fn read_pipeline(path: &Path) -> Result<PipelineSpec, Error> {
    let text = read_text(path, "a pipeline").map_err(|e| Error::Input {
        file: path.display().to_string(),
        field: String::new(),
        msg: format!("cannot read the pipeline file: {e}"),
    })?;
    spec::parse(&text, path).map_err(|e| Error::Other(e.to_string()))
}

/// `spec` with a quality preset's knobs filled in where the pipeline leaves them open: each
/// fabric's resolution and shadowing, the precompute, the samples per pixel (unless
/// `--spp` gives them). The scene-level knobs (visibility, levels, model) go through the
/// [`ClothSource`]s.
pub(crate) fn with_preset(
    spec: &PipelineSpec,
    preset: Option<Knobs>,
    cli_spp: bool,
) -> PipelineSpec {
    let mut s = spec.clone();
    let Some(k) = preset else {
        return s;
    };
    for f in s.fabrics.values_mut() {
        if f.pattern.is_some() {
            f.resolution.get_or_insert(k.resolution as u64);
        }
        if k.visibility.is_none() {
            f.shadowing.get_or_insert(false);
        }
    }
    s.precompute.get_or_insert(PrecomputeSpec {
        azimuths: k.azimuths,
        ag_size: k.ag_size,
        ..PrecomputeSpec::default()
    });
    if !cli_spp {
        s.render.spp.get_or_insert(k.spp);
    }
    s
}

/// The map parts no stage reads for the scene material `m`: `ply` (nothing downstream reads
/// it), `height` without shadowing (only the precompute reads it), and each albedo, or the
/// `sigma`/`thickness`/`w` triple, that the material's overrides replace.
pub(crate) fn unread_parts(
    m: &MaterialDesc,
    shadowing: Option<bool>,
    preset_explicit: bool,
) -> Vec<String> {
    let MaterialDesc::Cloth {
        overrides: o,
        shadowing: scene_shadowing,
        model,
        ..
    } = m
    else {
        return Vec::new();
    };
    // The explicit reference traces the heights itself.
    let explicit = model.map_or(preset_explicit, |m| m == ClothModelDesc::Explicit);
    let shadowing = shadowing.or(*scene_shadowing).unwrap_or(true) || explicit;
    let unread = |q: &str| match q {
        "ply" => true,
        "height" => !shadowing,
        q => o.replaces(q),
    };
    clothc_bundle::SIDES
        .iter()
        .flat_map(|side| {
            clothc_bundle::QUANTITIES
                .iter()
                .filter(|(q, _)| unread(q))
                .map(move |(q, _)| format!("{side}.{q}"))
        })
        .collect()
}

/// A compiled fabric on its way through the run.
pub(crate) struct Fabric {
    pub(crate) material: String,
    pub(crate) pattern: PathBuf,
    /// The pattern (for the baseline converters); `None` for a fabric given as a bundle.
    pub(crate) loaded: Option<clothc_pattern::Loaded>,
    pub(crate) key: String,
    pub(crate) bundle: PathBuf,
    pub(crate) resolution: u32,
    pub(crate) shadowing: bool,
    /// The scene reads exact visibility (`visibility: Exact`): precompute the horizons.
    pub(crate) exact: bool,
    pub(crate) transmits: bool,
    pub(crate) gaps: f64,
    pub(crate) precompute: Option<PathBuf>,
    pub(crate) pre_keys: Vec<String>,
    /// What the side probe found (`None`: not probed, shadowing off or clothc not run).
    pub(crate) sides: Option<clothc_render::scene::SidesSeen>,
    /// The map parts the compiled bundle leaves out ([`unread_parts`]).
    pub(crate) omitted: Vec<String>,
}

#[derive(Default)]
pub(crate) struct Times {
    pub(crate) compile: f64,
    pub(crate) pre_v: f64,
    pub(crate) pre_ag: f64,
}

/// Runs a pipeline file.
pub fn run_pipeline(pipeline: &Path, opts: &RunOptions) -> Result<RunSummary, Error> {
    let spec = read_pipeline(pipeline)?;
    run_spec(&spec, pipeline, opts)
}

/// Runs a pipeline given as a value; `pipeline` is the file it stands for (its paths are
/// relative to that file's directory, and messages name it).
pub fn run_spec(
    spec: &PipelineSpec,
    pipeline: &Path,
    opts: &RunOptions,
) -> Result<RunSummary, Error> {
    let quality = opts.quality.or(spec.quality);
    let preset = quality.map(|q| q.knobs());
    let spec = &with_preset(spec, preset, opts.spp.is_some());
    let mut paths = resolve(pipeline, spec);
    if let Some(c) = &opts.cache {
        paths.cache = c.clone();
    }
    let pfile = pipeline.display().to_string();
    let scene_text = read_text(&paths.scene, "a scene").map_err(|e| Error::Input {
        file: pfile.clone(),
        field: "scene".into(),
        msg: format!("cannot read {}: {e}", paths.scene.display()),
    })?;
    let desc = clothc_render::scene::parse(&scene_text, &paths.scene)
        .map_err(|e| Error::Render(crate::chain(&e)))?;
    let cloth_names: Vec<&String> = desc
        .materials
        .iter()
        .filter(|(_, m)| matches!(m, MaterialDesc::Cloth { .. }))
        .map(|(n, _)| n)
        .collect();
    for name in spec.fabrics.keys() {
        if !cloth_names.contains(&name) {
            return Err(Error::Input {
                file: pfile.clone(),
                field: format!("fabrics[\"{name}\"]"),
                msg: format!(
                    "the scene {} has no Cloth material named `{name}` (its cloth materials: {})",
                    paths.scene.display(),
                    if cloth_names.is_empty() {
                        "none".to_string()
                    } else {
                        cloth_names
                            .iter()
                            .map(|s| format!("`{s}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                ),
            });
        }
    }
    if spec.models.is_empty() {
        return Err(Error::Input {
            file: pfile.clone(),
            field: "models".into(),
            msg: "give at least one model (Clothc, Irawan, Jin, Sadeghi)".into(),
        });
    }
    for (name, f) in &spec.fabrics {
        let baseline = spec.models.iter().find(|m| m.baseline().is_some());
        if let (Some(m), Some(_)) = (baseline, &f.bundle) {
            return Err(Error::Input {
                file: pfile.clone(),
                field: format!("fabrics[\"{name}\"].bundle"),
                msg: format!(
                    "the {} model is converted from a pattern, and a compiled bundle has none: \
                     give `pattern:` for this fabric, or leave {m:?} out of `models`",
                    m.name()
                ),
            });
        }
    }
    let with_clothc = spec.models.contains(&ClothModel::Clothc);
    let cache = Cache::new(&paths.cache);
    let settings = spec.precompute.unwrap_or_default().settings();
    settings.validate().map_err(|e| Error::Input {
        file: pfile.clone(),
        field: "precompute".into(),
        msg: e.to_string(),
    })?;
    let say = |s: String| {
        if opts.verbose {
            println!("{s}");
        }
    };
    let mut stages_done = Vec::new();
    let mut times = Times::default();

    // 1. Compile.
    let base = pipeline.parent().unwrap_or(Path::new("."));
    let mut fabrics = Vec::new();
    for (material, f) in &spec.fabrics {
        let field = format!("fabrics[\"{material}\"]");
        let (dir, key, resolution, source, loaded) = if let Some(b) = &f.bundle {
            let dir = normalize(&base.join(b));
            let m = clothc_bundle::read_manifest(&dir).map_err(|e| Error::Input {
                file: pfile.clone(),
                field: format!("{field}.bundle"),
                msg: e.to_string(),
            })?;
            say(format!(
                "compile {material}: using the compiled bundle {} (key {})",
                dir.display(),
                &m.hash[..m.hash.len().min(12)]
            ));
            stages_done.push(StageRecord {
                stage: "compile".into(),
                name: material.clone(),
                computed: false,
                path: dir.clone(),
                seconds: None,
            });
            (dir.clone(), m.hash, m.resolution, dir, None)
        } else {
            let pattern = normalize(&base.join(f.pattern.as_deref().unwrap_or_default()));
            let omit = unread_parts(
                &desc.materials[material],
                f.shadowing,
                preset.is_some_and(|k| k.explicit),
            );
            let (dir, key, resolution, loaded) = compile_fabric(
                &cache,
                &pattern,
                f,
                &field,
                &pfile,
                material,
                &omit,
                opts,
                &mut stages_done,
                &mut times,
                &say,
            )?;
            (dir, key, resolution, pattern, Some(loaded))
        };
        let (compiled, maps) =
            clothc_bundle::read_map_bundle(&dir).map_err(|e| Error::Bundle(crate::chain(&e)))?;
        // A transmitting lobe on either side, after the material's overrides.
        let over = match &desc.materials[material] {
            MaterialDesc::Cloth { overrides, .. } => overrides.clone(),
            _ => Default::default(),
        };
        let lobe = |o: Option<(f32, f32, f32)>,
                    map: fn(&clothc_bundle::SideMaps) -> &[[f32; 3]]| {
            match o {
                Some((r, g, b)) => r > 0.0 || g > 0.0 || b > 0.0,
                None => [&maps.front, &maps.back]
                    .iter()
                    .any(|s| map(s).iter().any(|k| k.iter().any(|&x| x > 0.0))),
            }
        };
        let transmits = lobe(over.k_ts, |s| &s.k_ts) || lobe(over.k_td, |s| &s.k_td);
        let gaps = 1.0
            - maps.front.coverage.iter().map(|&c| c as f64).sum::<f64>()
                / maps.front.coverage.len().max(1) as f64;
        let (scene_shadowing, explicit, exact) = match &desc.materials[material] {
            MaterialDesc::Cloth {
                shadowing,
                model,
                visibility,
                ..
            } => (
                *shadowing,
                model.map_or(preset.is_some_and(|k| k.explicit), |m| {
                    m == ClothModelDesc::Explicit
                }),
                visibility.map_or(preset.is_some_and(|k| k.visibility == Some(true)), |v| {
                    v == VisibilityDesc::Exact
                }),
            ),
            _ => (None, false, false),
        };
        fabrics.push(Fabric {
            material: material.clone(),
            pattern: source,
            loaded,
            key,
            bundle: dir,
            resolution,
            // The explicit reference reads no precompute.
            shadowing: f.shadowing.or(scene_shadowing).unwrap_or(true) && !explicit,
            exact,
            transmits,
            gaps,
            precompute: None,
            pre_keys: Vec::new(),
            sides: None,
            omitted: compiled.omitted_parts(),
        });
    }

    // 2. What the scene needs: the levels its footprints reach.
    let sources = |fabrics: &[Fabric]| -> HashMap<String, ClothSource> {
        fabrics
            .iter()
            .map(|f| {
                (
                    f.material.clone(),
                    ClothSource {
                        bundle: f.bundle.clone(),
                        precompute: f.precompute.clone(),
                        shadowing: Some(f.shadowing && f.precompute.is_some()),
                        baseline: None,
                        preset: preset.map(|k| ScenePreset {
                            model: k.explicit.then_some(ClothModelDesc::Explicit),
                            visibility: (k.visibility == Some(true))
                                .then_some(VisibilityDesc::Exact),
                            levels: (!k.mip).then_some(LevelsDesc::Finest),
                        }),
                    },
                )
            })
            .collect()
    };
    let render_opts = RenderOptions {
        width: spec.render.width,
        height: spec.render.height,
        spp: opts.spp.or(spec.render.spp),
        seed: spec.render.seed,
        threads: opts.threads,
        progress: opts.verbose,
        cancel: opts.cancel.clone(),
        samples: None,
        window: None,
    };
    let mut levels_needed = BTreeMap::new();
    if with_clothc && fabrics.iter().any(|f| f.shadowing) {
        let probe = Scene::load_with(&paths.scene, &sources(&fabrics))
            .map_err(|e| Error::Render(crate::chain(&e)))?;
        let s = clothc_render::render::effective_settings(&probe, &render_opts)
            .map_err(|e| Error::Render(crate::chain(&e)))?;
        levels_needed = probe.cloth_levels(s.width, s.height);
        let seen = probe.cloth_sides(s.width, s.height);
        for f in fabrics.iter_mut() {
            f.sides = seen.get(&f.material).copied();
        }
    }

    // 3. Precompute what the scene sees (clothc only: the baselines have no precompute).
    for f in fabrics.iter_mut().filter(|f| with_clothc && f.shadowing) {
        if !levels_needed.contains_key(&f.material) {
            say(format!(
                "precompute {}: skipped (the camera does not see it)",
                f.material
            ));
            continue;
        };
        // Only the sides whose visibility the renderer reads: both for cloth that lets light
        // through, else those that rays reach (a side the probe missed is shaded without
        // shadowing, and the render says so).
        let [front, back] = f.sides.map_or([true, true], |s| s.needed());
        let sides = clothc_precompute::Sides::from_flags(front, back)
            .unwrap_or(clothc_precompute::Sides::Both);
        if sides != clothc_precompute::Sides::Both {
            say(format!(
                "precompute {}: the {} side only (no light goes through this cloth and no probe ray reached the other side)",
                f.material,
                sides.name()
            ));
        }
        let settings = clothc_precompute::Settings {
            sides,
            exact: settings.exact || f.exact,
            ..settings
        };
        precompute_fabric(
            &cache,
            f,
            &settings,
            opts,
            &mut stages_done,
            &mut times,
            &say,
        )?;
    }

    if opts.pieces == PieceMode::Prepare {
        say(format!(
            "prepared: {} stage(s) computed, the cache {} holds what the render needs",
            stages_done.iter().filter(|s| s.computed).count(),
            paths.cache.display()
        ));
        return Ok(RunSummary {
            stages: stages_done,
            image: paths.output.join("image.exr"),
            report: String::new(),
            cancelled: false,
            models: Vec::new(),
            compile_s: times.compile,
            pre_ag_s: times.pre_ag,
            pre_v_s: times.pre_v,
        });
    }

    // 4. Render, once per model.
    let multi = spec.models.as_slice() != [ClothModel::Clothc];
    let mut report = format!("model report — {}\n", paths.name);
    let mut runs: Vec<ModelRun> = Vec::new();
    let mut cancelled = false;
    for &model in &spec.models {
        let out_dir = if multi {
            paths.output.join(model.name())
        } else {
            paths.output.clone()
        };
        let mut srcs = sources(&fabrics);
        let mut notes = Vec::new();
        let mut model_parts = Vec::new();
        if let Some(bm) = model.baseline() {
            let _ = writeln!(report, "  model {}:", model.name());
            for f in &fabrics {
                let loaded = f.loaded.as_ref().expect("bundles were rejected above");
                let c = clothc_baselines::convert::from_pattern(loaded, bm).map_err(|e| {
                    Error::Input {
                        file: pfile.clone(),
                        field: format!("fabrics[\"{}\"].pattern", f.material),
                        msg: format!(
                            "cannot convert {} to the {} model: {e}",
                            f.pattern.display(),
                            model.name()
                        ),
                    }
                })?;
                let _ = writeln!(
                    report,
                    "    {}: {} converted, tile {:.3} × {:.3} mm",
                    f.material,
                    f.pattern.display(),
                    c.tile_mm[0],
                    c.tile_mm[1]
                );
                for n in &c.notes {
                    let _ = writeln!(report, "      {n}");
                    notes.push(format!("{}: {n}", f.material));
                }
                model_parts.push(format!(
                    "{}|{}|{:?}|{:?}",
                    f.material,
                    model.name(),
                    c.tile_mm,
                    c.baseline
                ));
                if let Some(s) = srcs.get_mut(&f.material) {
                    s.baseline = Some((Arc::new(c.baseline), c.tile_mm));
                }
            }
        }
        let scene =
            Scene::load_with(&paths.scene, &srcs).map_err(|e| Error::Render(crate::chain(&e)))?;
        let s = clothc_render::render::effective_settings(&scene, &render_opts)
            .map_err(|e| Error::Render(crate::chain(&e)))?;
        // A preset's scene-level knobs (visibility, levels, model) change the render without
        // changing the scene file: they are part of its key.
        let keyed_text = match quality {
            Some(q) => format!("{scene_text}\n// quality {}", q.name()),
            None => scene_text.clone(),
        };
        let render_key = if model == ClothModel::Clothc {
            render_key(&paths.scene, &keyed_text, &s, &fabrics, None)
        } else {
            render_key(&paths.scene, &keyed_text, &s, &fabrics, Some(&model_parts))
        };
        if model == ClothModel::Clothc {
            if multi {
                let _ = writeln!(report, "  model clothc:");
            }
            if let Some(q) = quality {
                let _ = writeln!(report, "  {}", q.report_line());
            }
            report.push_str(&model_report(&fabrics, &levels_needed, &settings));
        }
        for line in scene.cloth_report() {
            let _ = writeln!(report, "  renderer: {line}");
        }
        let image = out_dir.join("image.exr");
        let key_file = out_dir.join("render.key");
        // A piece or a merge is always done when asked (a piece already there is kept).
        let whole = opts.pieces == PieceMode::Whole;
        let up_to_date = !opts.force
            && whole
            && image.is_file()
            && read_text(&key_file, "a cache key").is_ok_and(|k| k.trim() == render_key);
        let what = if multi {
            format!("render {}", model.name())
        } else {
            "render".to_string()
        };
        let render_s;
        if up_to_date {
            render_s = read_seconds(&out_dir);
            say(format!("{what}: up to date ({})", image.display()));
        } else {
            std::fs::create_dir_all(&out_dir).map_err(|e| Error::Output {
                path: out_dir.display().to_string(),
                msg: e.to_string(),
            })?;
            let out = render_step(
                &scene,
                &render_opts,
                opts.pieces,
                &render_key,
                &out_dir,
                opts.force,
            )?;
            cancelled = out.cancelled;
            let secs = out.seconds;
            render_s = Some(secs);
            if let Some(film) = &out.film {
                let _ = std::fs::remove_file(&key_file);
                // Both write through a temporary file and a rename.
                film.write_exr(&image, out.variance)
                    .map_err(|e| Error::Render(crate::chain(&e)))?;
                film.write_png(&image.with_extension("png"), out.exposure)
                    .map_err(|e| Error::Render(crate::chain(&e)))?;
            }
            let rays_line = format!(
                "{:.2} M camera/bounce + {:.2} M shadow rays{}",
                out.rays.0 as f64 / 1e6,
                out.rays.1 as f64 / 1e6,
                if out.nonfinite > 0 {
                    format!(", {} non-finite samples dropped", out.nonfinite)
                } else {
                    String::new()
                }
            );
            if out.line.is_empty() {
                say(format!(
                    "{what}: {}×{} at {} spp in {secs:.2} s ({:.2} M rays/s: {rays_line})",
                    s.width,
                    s.height,
                    s.spp,
                    (out.rays.0 + out.rays.1) as f64 / secs.max(1e-9) / 1e6,
                ));
            } else if out.rays == (0, 0) {
                say(format!("{what}: {}", out.line));
            } else {
                say(format!("{what}: {} ({rays_line})", out.line));
            }
            for (name, hits) in scene.cloth_missing_side_hits() {
                let line = format!(
                    "  warning: cloth {name:?}: {hits} hits on a side the precompute left out (shaded without shadowing); rerun with that side precomputed if it shows"
                );
                say(line.trim_start().to_owned());
                let _ = writeln!(report, "{line}");
            }
            if !cancelled && out.film.is_some() {
                write_seconds(&out_dir, secs, None);
                write_text(&key_file, &render_key)?;
            }
        }
        stages_done.push(StageRecord {
            stage: "render".into(),
            name: if multi {
                format!("{}/{}", paths.name, model.name())
            } else {
                paths.name.clone()
            },
            computed: !up_to_date,
            path: out_dir.clone(),
            seconds: render_s,
        });
        runs.push(ModelRun {
            model,
            image,
            render_s,
            computed: !up_to_date,
            notes,
            cloth_bytes: scene.cloth_bytes(),
            spp: s.spp,
        });
        if cancelled {
            break;
        }
    }
    let piece = matches!(opts.pieces, PieceMode::Piece { .. });
    let (md, json) = timings_table(&paths.name, multi, &stages_done, &times, &runs);
    // A piece leaves the report and the timings to the merge (several pieces run at once).
    if !piece {
        write_text(&paths.output.join("report.txt"), &report)?;
        write_text(&paths.output.join("timings.md"), &md)?;
        write_text(&paths.output.join("timings.json"), &json)?;
    }
    if opts.verbose && !piece {
        print!("{report}");
        print!("{md}");
        for r in &runs {
            println!(
                "wrote {} and {}",
                r.image.display(),
                r.image.with_extension("png").display()
            );
        }
    }
    Ok(RunSummary {
        stages: stages_done,
        image: runs[0].image.clone(),
        report,
        cancelled,
        models: runs,
        compile_s: times.compile,
        pre_ag_s: times.pre_ag,
        pre_v_s: times.pre_v,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_drops_dot_dot_after_names_only() {
        assert_eq!(
            normalize(Path::new("pipelines/../out/x")),
            PathBuf::from("out/x")
        );
        assert_eq!(
            normalize(Path::new("../a/./b/../c")),
            PathBuf::from("../a/c")
        );
        assert_eq!(normalize(Path::new("/a/../b")), PathBuf::from("/b"));
        assert_eq!(normalize(Path::new("a/..")), PathBuf::from("."));
    }
}
