//! `clothc trade`: the speed–accuracy trade of the meso model, measured against the explicit
//! reference (`docs/trade.md`).
//!
//! A spec ([`spec`]) names fabrics, lightings and a knob grid. For every fabric × lighting
//! the sweep renders the explicit reference (`model: Explicit` at the reference's resolution
//! and spp, seeds 1 and 2) in the local frame (R2, the reference errors are measured
//! against) and in the macro frame (R1, the meso estimator's own target), and every setting of
//! the grid (seeds 3 and 4), each through `clothc run`'s machinery ([`clothc_pipeline::run_spec`]): its compile
//! and precompute stages are cached by content hash under `OUT/cache/`, its render under
//! `OUT/runs/…/seedK/` with its key, so a rerun, an interrupted sweep resumed, or a grid with
//! one more value computes only what is new, and the reference is never rendered twice.
//!
//! Per setting it records the time of each stage (as measured when the stage was computed),
//! the error against the reference with the noise of both removed ([`metrics`]), and the
//! bytes of cloth data the renderer loaded, in `OUT/trade.csv` and `OUT/trade.json`, draws
//! `OUT/pareto.png` ([`plot`]) and prints the table. The images stay under `OUT/runs/` and
//! `OUT/reference/`.
//!
//! Settings run one after another, or `--jobs N` at a time: jobs that share a compile
//! (same fabric and resolution) stay in one queue, so no two processes write one cache entry.

pub mod metrics;
pub mod plot;
pub mod scenes;
pub mod spec;

use clothc_pipeline::spec::{FabricSpec, PipelineSpec, PrecomputeSpec, RenderSpec};
use clothc_pipeline::{run_spec, RunOptions};
use spec::{Lighting, Model, Setting, TradeSpec, Visibility};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// What went wrong in a sweep.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{0}")]
    Spec(#[from] spec::SpecError),
    #[error("{0}")]
    Input(String),
    #[error("{what}: {msg}")]
    Stage { what: String, msg: String },
    #[error("{path}: {msg}")]
    Output { path: String, msg: String },
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct TradeOptions {
    /// Output directory (`trade.csv`, `trade.json`, `pareto.png`, `runs/`, `reference/`,
    /// `cache/`).
    pub output: PathBuf,
    /// Settings run at once (each with `threads / jobs` render threads).
    pub jobs: usize,
    /// Render threads in all; 0 = all cores.
    pub threads: usize,
    /// Progress bar and the final table on stderr / stdout.
    pub verbose: bool,
}

/// One row of the table: a setting of one fabric under one lighting.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    pub fabric: String,
    pub lighting: Lighting,
    pub setting: String,
    pub knobs: Setting,
    pub compile_s: f64,
    pub pre_v_s: f64,
    pub pre_ag_s: f64,
    /// Render seconds of one image (the mean of its two seeds).
    pub render_s: f64,
    pub total_s: f64,
    /// Against the local-frame reference (R2).
    #[serde(flatten)]
    pub errors: metrics::Errors,
    /// Against the macro-frame reference (R1): the relative RMSE and FLIP.
    pub rel_rmse_r1: f64,
    pub flip_r1: f64,
    /// Against R1 with single scattering (the meso estimator's own target on a flat panel):
    /// the relative RMSE and the mean error per channel.
    pub rel_rmse_r1_single: f64,
    pub mean_rel_r1_single: [f64; 3],
    pub cloth_mb: f64,
    /// The first seed's image.
    pub image: PathBuf,
}

/// The CSV header of `trade.csv`.
pub const CSV_COLUMNS: &str = "fabric,lighting,setting,model,resolution,azimuths,ag_theta,ag_phi,visibility,levels,spp,compile_s,pre_v_s,pre_ag_s,render_s,total_s,rel_rmse,rel_rmse_4x,noisy_rel_rmse,noise_rel,mean_rel_r,mean_rel_g,mean_rel_b,flip,rel_rmse_r1,flip_r1,rel_rmse_r1_single,mean_rel_r1_single_r,mean_rel_r1_single_g,mean_rel_r1_single_b,cloth_mb";

impl Row {
    fn csv(&self) -> String {
        let k = &self.knobs;
        let e = &self.errors;
        format!(
            "{},{},{},{:?},{},{},{},{},{:?},{:?},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.2}",
            self.fabric,
            self.lighting.name(),
            self.setting,
            k.model,
            k.resolution,
            k.azimuths,
            k.ag_size.0,
            k.ag_size.1,
            k.visibility,
            k.levels,
            k.spp,
            self.compile_s,
            self.pre_v_s,
            self.pre_ag_s,
            self.render_s,
            self.total_s,
            e.rel_rmse,
            e.rel_rmse_4x,
            e.noisy_rel_rmse,
            e.noise_rel,
            e.mean_rel[0],
            e.mean_rel[1],
            e.mean_rel[2],
            e.flip,
            self.rel_rmse_r1,
            self.flip_r1,
            self.rel_rmse_r1_single,
            self.mean_rel_r1_single[0],
            self.mean_rel_r1_single[1],
            self.mean_rel_r1_single[2],
            self.cloth_mb
        )
    }
}

/// One pipeline run of the sweep.
#[derive(Clone, Debug)]
struct Job {
    fabric: String,
    pattern: PathBuf,
    lighting: Lighting,
    setting: Setting,
    /// `reference` or the setting's id.
    id: String,
    seed: u32,
}

/// What a job left.
#[derive(Clone, Debug)]
struct Done {
    image: PathBuf,
    compile_s: f64,
    pre_v_s: f64,
    pre_ag_s: f64,
    render_s: f64,
    cloth_bytes: usize,
    computed: bool,
}

/// What a sweep produced: the table's rows and how many of its pipeline runs computed
/// something (the others came whole from the cache).
#[derive(Clone, Debug)]
pub struct Trade {
    pub rows: Vec<Row>,
    pub runs: usize,
    pub runs_computed: usize,
}

/// The id of the single-scattering R1 reference: the macro-frame explicit model with paths of
/// one bounce, which is what the meso estimator approximates (its plane has no
/// interreflection to lose), so that its error isolates the estimator's own approximations.
const SINGLE: &str = "reference-r1-single";

/// The reference's setting: the explicit model (`model`: R2 or R1) at the reference's
/// resolution and spp.
fn reference_setting(s: &TradeSpec, model: Model) -> Setting {
    Setting {
        model,
        resolution: s.reference.resolution,
        azimuths: 0,
        ag_size: (0, 0),
        visibility: Visibility::Off,
        levels: spec::Levels::Finest,
        spp: s.reference.spp,
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let out = |e: std::io::Error| Error::Output {
        path: path.display().to_string(),
        msg: e.to_string(),
    };
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(out)?;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(out)?;
    std::fs::rename(&tmp, path).map_err(out)
}

/// The scene file of a lighting × material, written once under `OUT/scenes/`.
fn scene_file(
    spec: &TradeSpec,
    out: &Path,
    lighting: Lighting,
    s: &Setting,
    depth: u32,
) -> Result<PathBuf, Error> {
    let panel = 40.0 * spec.swatch_mm;
    let mat = scenes::material(s, panel);
    let film = (spec.film.width, spec.film.height);
    let text = scenes::scene(lighting, &mat, film, spec.swatch_mm, panel, depth);
    let variant = match s.model {
        Model::Explicit => "explicit".to_string(),
        Model::ExplicitMacro => "explicit-macro".to_string(),
        Model::Meso => format!("{:?}-{:?}", s.visibility, s.levels).to_lowercase(),
    } + if depth == 1 { "-single" } else { "" };
    let path = out
        .join("scenes")
        .join(format!("{}-{variant}.ron", lighting.name()));
    if clothc_pipeline::run::read_text(&path, "a scene")
        .ok()
        .as_deref()
        != Some(text.as_str())
    {
        write_atomic(&path, text.as_bytes())?;
    }
    Ok(path)
}

fn run_job(spec: &TradeSpec, out: &Path, job: &Job, threads: usize) -> Result<Done, Error> {
    let s = &job.setting;
    let depth = if job.id == SINGLE { 1 } else { 8 };
    let scene = scene_file(spec, out, job.lighting, s, depth)?;
    let dir = if job.id.starts_with("reference") {
        out.join(&job.id)
    } else {
        out.join("runs").join(&job.id)
    }
    .join(&job.fabric)
    .join(job.lighting.name())
    .join(format!("seed{}", job.seed));
    let mut fabrics = BTreeMap::new();
    fabrics.insert(
        "cloth".to_string(),
        FabricSpec {
            pattern: Some(job.pattern.display().to_string()),
            bundle: None,
            resolution: Some(s.resolution as u64),
            supersampling: None,
            shadowing: (s.model == Model::Meso && s.visibility == Visibility::Off).then_some(false),
        },
    );
    let mut precompute = PrecomputeSpec::default();
    if s.azimuths > 0 {
        precompute.azimuths = s.azimuths;
        precompute.ag_size = s.ag_size;
    }
    let pspec = PipelineSpec {
        scene: scene.display().to_string(),
        fabrics,
        precompute: Some(precompute),
        render: RenderSpec {
            spp: Some(s.spp),
            width: Some(spec.film.width),
            height: Some(spec.film.height),
            seed: Some(job.seed),
        },
        output: Some(dir.display().to_string()),
        cache: Some(out.join("cache").display().to_string()),
        models: vec![clothc_pipeline::spec::ClothModel::Clothc],
        quality: None,
    };
    let what = format!(
        "{} {} {} seed {}",
        job.fabric,
        job.lighting.name(),
        job.id,
        job.seed
    );
    let opts = RunOptions {
        force: false,
        spp: None,
        threads,
        verbose: false,
        cancel: None,
        quality: None,
        ..Default::default()
    };
    let r = run_spec(&pspec, &out.join("trade.ron"), &opts).map_err(|e| Error::Stage {
        what: what.clone(),
        msg: e.to_string(),
    })?;
    let m = r.models.first().ok_or_else(|| Error::Stage {
        what: what.clone(),
        msg: "the pipeline rendered nothing".into(),
    })?;
    Ok(Done {
        image: m.image.clone(),
        compile_s: r.compile_s,
        pre_v_s: r.pre_v_s,
        pre_ag_s: r.pre_ag_s,
        render_s: m.render_s.unwrap_or(0.0),
        cloth_bytes: m.cloth_bytes,
        computed: r.stages.iter().any(|s| s.computed),
    })
}

/// Reads and checks a spec file.
pub fn read_spec(path: &Path) -> Result<TradeSpec, Error> {
    Ok(read_spec_text(path)?.0)
}

/// The spec and its text (which locates later errors).
fn read_spec_text(path: &Path) -> Result<(TradeSpec, String), Error> {
    let text = clothc_pipeline::run::read_text(path, "a trade spec")
        .map_err(|e| Error::Input(format!("{}: cannot read: {e}", path.display())))?;
    Ok((spec::parse(&text, path)?, text))
}

/// Runs the sweep of the spec file `path`; returns the rows in the table's order (fabric,
/// lighting, setting as the grid lists them).
pub fn run_trade(path: &Path, opts: &TradeOptions) -> Result<Trade, Error> {
    let (spec, text) = read_spec_text(path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut patterns = BTreeMap::new();
    for (name, p) in &spec.fabrics {
        let pat = base.join(p);
        if !pat.is_file() {
            let line = text
                .lines()
                .position(|l| l.contains(&format!("\"{name}\"")))
                .map_or(1, |i| i + 1);
            return Err(Error::Input(format!(
                "{}:{line}: fabrics[\"{name}\"]: no pattern file {} (paths are relative to the spec file)",
                path.display(),
                pat.display()
            )));
        }
        let pat = std::fs::canonicalize(&pat).unwrap_or(pat);
        patterns.insert(name.clone(), pat);
    }
    let out = &opts.output;
    std::fs::create_dir_all(out).map_err(|e| Error::Output {
        path: out.display().to_string(),
        msg: e.to_string(),
    })?;
    let out = std::fs::canonicalize(out).unwrap_or_else(|_| out.clone());
    let settings = spec.settings();
    let refs = [
        ("reference", reference_setting(&spec, Model::Explicit)),
        (
            "reference-r1",
            reference_setting(&spec, Model::ExplicitMacro),
        ),
        (SINGLE, reference_setting(&spec, Model::ExplicitMacro)),
    ];
    // The queues: one per fabric × resolution (jobs that share a compile), the reference
    // first.
    let mut queues: BTreeMap<(String, u32), Vec<Job>> = BTreeMap::new();
    for (fabric, pattern) in &patterns {
        for &lighting in &spec.lightings {
            let mut add = |setting: Setting, id: String, seed: u32| {
                queues
                    .entry((fabric.clone(), setting.resolution))
                    .or_default()
                    .push(Job {
                        fabric: fabric.clone(),
                        pattern: pattern.clone(),
                        lighting,
                        setting,
                        id,
                        seed,
                    })
            };
            for (id, r) in refs {
                for seed in [1, 2] {
                    add(r, id.into(), seed);
                }
            }
            for s in &settings {
                for seed in [3, 4] {
                    add(*s, s.id(), seed);
                }
            }
        }
    }
    let total: usize = queues.values().map(Vec::len).sum();
    let bar = if opts.verbose {
        let b = indicatif::ProgressBar::new(total as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "trade [{bar:30}] {pos}/{len} runs, {elapsed} ({eta} left) {msg}",
            )
            .expect("template")
            .progress_chars("=> "),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let all = if opts.threads == 0 {
        cores
    } else {
        opts.threads
    };
    let jobs = opts.jobs.clamp(1, queues.len().max(1));
    let per_job = (all / jobs).max(1);
    let queues = Mutex::new(queues.into_values().collect::<Vec<_>>());
    let done: Mutex<BTreeMap<(String, Lighting, String, u32), Done>> = Mutex::new(BTreeMap::new());
    let failed: Mutex<Option<Error>> = Mutex::new(None);
    std::thread::scope(|sc| {
        for _ in 0..jobs {
            sc.spawn(|| loop {
                if failed.lock().expect("lock").is_some() {
                    return;
                }
                let Some(queue) = queues.lock().expect("lock").pop() else {
                    return;
                };
                for job in queue {
                    bar.set_message(format!("{} {} {}", job.fabric, job.lighting.name(), job.id));
                    match run_job(&spec, &out, &job, per_job) {
                        Ok(d) => {
                            done.lock().expect("lock").insert(
                                (job.fabric.clone(), job.lighting, job.id.clone(), job.seed),
                                d,
                            );
                        }
                        Err(e) => {
                            *failed.lock().expect("lock") = Some(e);
                            return;
                        }
                    }
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = failed.into_inner().expect("lock") {
        return Err(e);
    }
    let done = done.into_inner().expect("lock");
    let mut rows = Vec::new();
    let mut images: BTreeMap<PathBuf, metrics::Image> = BTreeMap::new();
    let mut load = |p: &Path| -> Result<metrics::Image, Error> {
        if let Some(i) = images.get(p) {
            return Ok(i.clone());
        }
        let i = metrics::Image::read(p).map_err(Error::Input)?;
        images.insert(p.to_owned(), i.clone());
        Ok(i)
    };
    for fabric in patterns.keys() {
        for &lighting in &spec.lightings {
            let get = |id: &str, seed: u32| {
                done.get(&(fabric.clone(), lighting, id.to_string(), seed))
                    .expect("every job ran")
            };
            let r = [
                load(&get("reference", 1).image)?,
                load(&get("reference", 2).image)?,
            ];
            let r1 = [
                load(&get("reference-r1", 1).image)?,
                load(&get("reference-r1", 2).image)?,
            ];
            let r1s = [load(&get(SINGLE, 1).image)?, load(&get(SINGLE, 2).image)?];
            for s in &settings {
                let id = s.id();
                let (d1, d2) = (get(&id, 3), get(&id, 4));
                let a = [load(&d1.image)?, load(&d2.image)?];
                let err =
                    |m: String| Error::Input(format!("{fabric} {} {id}: {m}", lighting.name()));
                let errors = metrics::errors([&a[0], &a[1]], [&r[0], &r[1]]).map_err(err)?;
                let e1 = metrics::errors([&a[0], &a[1]], [&r1[0], &r1[1]]).map_err(err)?;
                let e1s = metrics::errors([&a[0], &a[1]], [&r1s[0], &r1s[1]]).map_err(err)?;
                let render_s = 0.5 * (d1.render_s + d2.render_s);
                rows.push(Row {
                    fabric: fabric.clone(),
                    lighting,
                    setting: id,
                    knobs: *s,
                    compile_s: d1.compile_s,
                    pre_v_s: d1.pre_v_s,
                    pre_ag_s: d1.pre_ag_s,
                    render_s,
                    total_s: d1.compile_s + d1.pre_v_s + d1.pre_ag_s + render_s,
                    errors,
                    rel_rmse_r1: e1.rel_rmse,
                    flip_r1: e1.flip,
                    rel_rmse_r1_single: e1s.rel_rmse,
                    mean_rel_r1_single: e1s.mean_rel,
                    cloth_mb: d1.cloth_bytes as f64 / 1e6,
                    image: d1.image.clone(),
                });
            }
        }
    }
    let mut csv = String::from(CSV_COLUMNS);
    csv.push('\n');
    for r in &rows {
        csv.push_str(&r.csv());
        csv.push('\n');
    }
    write_atomic(&out.join("trade.csv"), csv.as_bytes())?;
    let json = serde_json::to_string_pretty(&rows).map_err(|e| Error::Output {
        path: out.join("trade.json").display().to_string(),
        msg: e.to_string(),
    })?;
    write_atomic(&out.join("trade.json"), json.as_bytes())?;
    let names: Vec<String> = rows
        .iter()
        .map(|r| format!("{} / {}", r.fabric, r.lighting.name()))
        .collect();
    let points: Vec<plot::Point> = rows
        .iter()
        .zip(&names)
        .map(|(r, n)| plot::Point {
            series: n,
            seconds: r.total_s,
            error: r.errors.rel_rmse,
            label: &r.setting,
        })
        .collect();
    let png = plot::png(&points).map_err(|msg| Error::Output {
        path: out.join("pareto.png").display().to_string(),
        msg,
    })?;
    write_atomic(&out.join("pareto.png"), &png)?;
    if opts.verbose {
        println!("{}", table(&rows));
        println!(
            "{} of {} runs computed, the rest from the cache; wrote {}/trade.csv, trade.json and pareto.png",
            done.values().filter(|d| d.computed).count(),
            done.len(),
            out.display()
        );
    }
    let runs_computed = done.values().filter(|d| d.computed).count();
    Ok(Trade {
        rows,
        runs: done.len(),
        runs_computed,
    })
}

/// The final table (Markdown).
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| fabric | lighting | setting | total s | render s | rel. RMSE (R2) | 4×4 | mean (R, G, B) | FLIP | rel. RMSE (R1) | rel. RMSE (R1, single) | cloth MB |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let e = &r.errors;
        s.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} % | {:.2} % | {:+.1} %, {:+.1} %, {:+.1} % | {:.3} | {:.2} % | {:.2} % | {:.0} |\n",
            r.fabric,
            r.lighting.name(),
            r.setting,
            r.total_s,
            r.render_s,
            100.0 * e.rel_rmse,
            100.0 * e.rel_rmse_4x,
            100.0 * e.mean_rel[0],
            100.0 * e.mean_rel[1],
            100.0 * e.mean_rel[2],
            e.flip,
            100.0 * r.rel_rmse_r1,
            100.0 * r.rel_rmse_r1_single,
            r.cloth_mb
        ));
    }
    s
}
