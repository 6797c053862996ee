//! The compile and precompute stages as functions from inputs to a bundle on disk, shared by
//! `clothc compile`, `clothc precompute` and pipelines. Each writes atomically (a temporary
//! directory renamed into place), so an interrupted stage never leaves a bundle that a later
//! run would trust.

use crate::progress::{spinner, LazyBar};
use crate::Error;
use clothc_bundle::{map_parts_without, Manifest, Stage, FORMAT_VERSION};
use clothc_pattern::{rasterise, yarn_records, Loaded, RasterSettings};
use clothc_precompute::bundle::{
    manifest_for, precompute_hash, write_precompute, PrecomputeManifest,
};
use clothc_precompute::{precompute_timed, Settings, Timings};
use std::path::Path;
use std::time::{Duration, Instant};

/// What a compile wrote.
#[derive(Debug, Clone)]
pub struct Compiled {
    pub manifest: Manifest,
    /// Rasterising time (without lowering and writing).
    pub raster: Duration,
    /// Mean coverage of the front and back, in [0, 1].
    pub coverage: [f64; 2],
    pub yarns: usize,
}

/// Compiles `loaded` at `settings` into the bundle directory `dest` (replacing an older
/// bundle there; refusing to replace anything that is not a bundle).
pub fn compile(loaded: &Loaded, settings: RasterSettings, dest: &Path) -> Result<Compiled, Error> {
    compile_parts(loaded, settings, &[], dest)
}

/// The hash of a compile that leaves out the parts `omit` (`side.quantity`): the pattern's
/// own with nothing left out, so full bundles keep the keys they always had.
pub fn compile_hash(loaded: &Loaded, settings: RasterSettings, omit: &[String]) -> String {
    let hash = loaded.hash(settings);
    if omit.is_empty() {
        hash
    } else {
        clothc_bundle::input_hash(&[hash.as_bytes(), b"omit", omit.join(",").as_bytes()])
    }
}

/// [`compile`], writing all parts but those in `omit` (which no stage downstream reads;
/// the manifest lists the parts written, [`Manifest::omitted_parts`] the others).
pub fn compile_parts(
    loaded: &Loaded,
    settings: RasterSettings,
    omit: &[String],
    dest: &Path,
) -> Result<Compiled, Error> {
    let parts = map_parts_without(omit).map_err(Error::Other)?;
    let hash = compile_hash(loaded, settings, omit);
    let fabric = loaded.lower().map_err(|e| Error::Pattern(e.to_string()))?;
    check_memory(settings.resolution, fabric.points())?;
    let resolution = settings.resolution;
    let bar = LazyBar::new(
        resolution as u64,
        format!("compiling {}", fabric.name),
        "rows",
    );
    let t0 = Instant::now();
    let maps = rasterise(&fabric, settings, &|n| bar.inc(n as u64));
    bar.finish();
    let raster = t0.elapsed();
    let manifest = Manifest {
        format_version: FORMAT_VERSION,
        stage: Stage::Compile,
        tool_version: env!("CARGO_PKG_VERSION").into(),
        hash,
        name: fabric.name.clone(),
        source: loaded.source.clone(),
        draft: loaded.draft.as_ref().map(|d| d.0.clone()),
        resolution,
        supersampling: settings.supersampling,
        tile_mm: maps.tile_mm,
        interlacement: fabric.interlacement_rows.clone(),
        yarns: yarn_records(&fabric),
        parts,
        warnings: loaded.warnings(),
    };
    // Never write (and later trust by its hash) maps the reader would refuse.
    clothc_bundle::validate_maps(&dest.join("maps.exr"), &maps, manifest.yarns.len()).map_err(|e| {
        Error::Other(format!(
            "the compiled maps failed validation, nothing was written (please report this with the pattern): {e}"
        ))
    })?;
    let s = spinner(
        bar.was_shown() || resolution >= 1024,
        format!("writing {}", dest.join("maps.exr").display()),
    );
    let written = clothc_bundle::write_map_bundle(dest, &manifest, &maps);
    s.finish_and_clear();
    written.map_err(|e| Error::Bundle(crate::chain(&e)))?;
    let cov = |c: &[f32]| c.iter().map(|&x| x as f64).sum::<f64>() / c.len().max(1) as f64;
    Ok(Compiled {
        coverage: [cov(&maps.front.coverage), cov(&maps.back.coverage)],
        yarns: fabric.yarns.len(),
        manifest,
        raster,
    })
}

/// Refuses a compile at `resolution` of a tile with `points` centreline points whose maps and
/// segments cannot fit in this machine's available memory, before spending minutes on it
/// (Linux: `MemAvailable` in /proc/meminfo; elsewhere no check).
pub fn check_memory(resolution: u32, points: usize) -> Result<(), Error> {
    let need = clothc_pattern::memory_estimate(resolution)
        + clothc_pattern::raster::centreline_memory(points);
    clothc_bundle::limits::check_memory(
        need,
        &format!("resolution {resolution}: a {resolution}×{resolution} compile of this tile ({points} centreline points)"),
    )
    .map_err(|e| Error::Other(format!("{e}; use a lower resolution or a smaller repeat")))
}

/// The cache key of precomputing the bundle with hash `input_hash`.
pub fn precompute_key(input_hash: &str, settings: &Settings) -> String {
    precompute_hash(input_hash, settings)
}

/// What a precompute wrote.
#[derive(Debug, Clone)]
pub struct Precomputed {
    pub manifest: PrecomputeManifest,
    /// Texels per side of the maps it ran on (the bundle's resolution).
    pub resolution: u32,
    pub timings: Timings,
}

/// Precomputes the bundle `bundle` into the directory `dest`. Every mip level the renderer
/// uses reads this one precompute (`docs/model.md`, section 3).
pub fn precompute(bundle: &Path, settings: &Settings, dest: &Path) -> Result<Precomputed, Error> {
    settings
        .validate()
        .map_err(|e| Error::Other(format!("precompute setting {e}")))?;
    let (input, maps) =
        clothc_bundle::read_map_bundle(bundle).map_err(|e| Error::Bundle(crate::chain(&e)))?;
    // The stage reads the heights and normals of the sides it computes.
    for side in settings.sides.names() {
        if !input.has_part(&format!("{side}.height")) {
            return Err(Error::Other(format!(
                "{}: it has no part {side}.height (it was compiled for a render without \
                 shadowing, which needs no precompute); compile it with all parts \
                 (`clothc compile`) to precompute it",
                bundle.display()
            )));
        }
    }
    let n = maps.resolution as usize;
    let bar = LazyBar::new(
        settings.work_units(n),
        format!("precomputing {}", input.name),
        "%",
    );
    let (pre, timings) = precompute_timed(&maps, settings, &|u| bar.inc(u))
        .map_err(|e| Error::Other(format!("{}: {e}", bundle.display())))?;
    bar.finish();
    let mut manifest = manifest_for(&input, &pre);
    manifest.hash = precompute_key(&input.hash, settings);
    write_precompute(dest, &manifest, &pre).map_err(|e| Error::Bundle(crate::chain(&e)))?;
    Ok(Precomputed {
        manifest,
        resolution: maps.resolution,
        timings,
    })
}
