//! `clothc compile PATTERN [-o OUT] [--resolution N] [--supersampling S] [--force]`

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clothc_bundle::{map_parts, Manifest, Stage, FORMAT_VERSION};
use clothc_pattern::spec::{check_range, check_supersampling, MAX_RESOLUTION};
use clothc_pattern::{load, rasterise, yarn_records, RasterSettings};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::CliError;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Pattern file: `.ron` (Woven(...) or Knit(...), see README's documentation list) or a `.wif` weaving draft.
    pub pattern: PathBuf,
    /// Output bundle directory (default: out/NAME.bundle).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Texels per tile side, overriding the pattern's `output.resolution` (1 to 16384).
    #[arg(long)]
    pub resolution: Option<u64>,
    /// Samples per texel, a perfect square (1, 4, 9, … 64), overriding the pattern's.
    #[arg(long)]
    pub supersampling: Option<u64>,
    /// Rebuild even if the output is up to date.
    #[arg(long)]
    pub force: bool,
    /// Also write the contact sheet of the maps beside the bundle (NAME.sheet.png).
    #[arg(long)]
    pub preview: bool,
}

pub fn run(a: Args) -> Result<(), CliError> {
    let started = Instant::now();
    let loaded = load(&a.pattern).map_err(|e| CliError(e.to_string()))?;
    let out = loaded.output();
    let resolution = match a.resolution {
        Some(r) => check_range(r, 1, MAX_RESOLUTION as u64, false, false, "--resolution")
            .map_err(|m| CliError(format!("--resolution: {m}")))? as u32,
        None => out.resolution,
    };
    let supersampling = match a.supersampling {
        Some(s) => check_supersampling(s).map_err(|m| CliError(format!("--supersampling: {m}")))?,
        None => out.supersampling,
    };
    let settings = RasterSettings {
        resolution,
        supersampling,
    };
    let hash = loaded.hash(settings);
    let dest = a
        .output
        .unwrap_or_else(|| clothc_bundle::default_bundle_path(&a.pattern));
    if !a.force {
        if let Ok(m) = clothc_bundle::read_manifest(&dest) {
            if m.hash == hash && dest.join("maps.exr").is_file() {
                println!(
                    "up to date: {} (inputs unchanged, hash {}); use --force to rebuild",
                    dest.display(),
                    &hash[..12]
                );
                return write_preview(a.preview, &dest);
            }
        }
    }
    let fabric = loaded.lower().map_err(|e| CliError(e.to_string()))?;
    check_memory(resolution)?;

    let pb = ProgressBar::with_draw_target(Some(resolution as u64), ProgressDrawTarget::hidden());
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} rows, {eta} left")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_message(format!("compiling {}", fabric.name));
    let shown = AtomicBool::new(false);
    let t0 = Instant::now();
    let maps = rasterise(&fabric, settings, &|n| {
        if !shown.load(Ordering::Relaxed)
            && t0.elapsed() > Duration::from_secs(1)
            && !shown.swap(true, Ordering::Relaxed)
        {
            pb.set_draw_target(ProgressDrawTarget::stderr());
        }
        pb.inc(n as u64);
    });
    pb.finish_and_clear();
    let raster_s = t0.elapsed().as_secs_f64();

    let manifest = Manifest {
        format_version: FORMAT_VERSION,
        stage: Stage::Compile,
        tool_version: env!("CARGO_PKG_VERSION").into(),
        hash,
        name: fabric.name.clone(),
        source: loaded.source.clone(),
        draft: loaded.draft.as_ref().map(|d| d.0.clone()),
        resolution,
        supersampling,
        tile_mm: maps.tile_mm,
        interlacement: fabric.interlacement_rows.clone(),
        yarns: yarn_records(&fabric),
        parts: map_parts(),
    };
    // Never write (and later trust by its hash) maps the reader would refuse.
    clothc_bundle::validate_maps(&dest.join("maps.exr"), &maps, manifest.yarns.len()).map_err(|e| {
        CliError(format!(
            "the compiled maps failed validation, nothing was written (please report this with the pattern): {e}"
        ))
    })?;
    let spinner = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
    if shown.load(Ordering::Relaxed) || resolution >= 1024 {
        spinner.set_draw_target(ProgressDrawTarget::stderr());
        spinner.set_message(format!("writing {}", dest.join("maps.exr").display()));
        spinner.enable_steady_tick(Duration::from_millis(120));
    }
    let written = clothc_bundle::write_map_bundle(&dest, &manifest, &maps);
    spinner.finish_and_clear();
    written.map_err(|e| CliError::from_error(&e))?;
    let cov = |c: &[f32]| 100.0 * c.iter().map(|&x| x as f64).sum::<f64>() / c.len() as f64;
    println!(
        "compiled {}: {n}×{n} texels, {ss} samples/texel, tile {:.3}×{:.3} mm, {} yarns, coverage {:.1}% front / {:.1}% back → {} (rasterised in {raster_s:.2} s, {:.2} s in all)",
        fabric.name,
        maps.tile_mm[0],
        maps.tile_mm[1],
        fabric.yarns.len(),
        cov(&maps.front.coverage),
        cov(&maps.back.coverage),
        dest.display(),
        started.elapsed().as_secs_f64(),
        n = resolution,
        ss = supersampling,
    );
    write_preview(a.preview, &dest)
}

fn write_preview(preview: bool, bundle: &std::path::Path) -> Result<(), CliError> {
    if !preview {
        return Ok(());
    }
    super::preview::run(super::preview::Args {
        bundle: bundle.to_path_buf(),
        output: None,
        cell: 256,
    })
}

/// Refuses a resolution whose maps cannot fit in this machine's available memory, before
/// spending minutes on it (Linux: `MemAvailable` in /proc/meminfo; elsewhere no check).
fn check_memory(resolution: u32) -> Result<(), CliError> {
    let need = clothc_pattern::memory_estimate(resolution);
    let Some(avail) = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    }) else {
        return Ok(());
    };
    if need > avail {
        let gb = |b: u64| b as f64 / (1u64 << 30) as f64;
        return Err(CliError(format!(
            "resolution {resolution}: a {resolution}×{resolution} compile needs about {:.1} GiB of memory, but {:.1} GiB are available; use a lower resolution",
            gb(need),
            gb(avail)
        )));
    }
    Ok(())
}
