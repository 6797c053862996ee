//! `clothc precompute BUNDLE [-o OUT] [--azimuths N] [--ag-size NxM] [--ag-texels N] [--exact] [--force]`

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clothc_precompute::bundle::{
    default_output, manifest_for, precompute_hash, read_precompute_manifest, write_precompute,
};
use clothc_precompute::{precompute, Settings};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::CliError;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A compiled bundle directory (NAME.bundle).
    pub bundle: PathBuf,
    /// Output precompute bundle directory (default: NAME.pre beside the bundle).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Horizon azimuths per texel (a multiple of 4, 4 to 1024).
    #[arg(long, default_value_t = 32)]
    pub azimuths: usize,
    /// A_G table size, θ cells × φ cells (e.g. 32x64).
    #[arg(long, default_value = "32x64")]
    pub ag_size: String,
    /// Most texels per axis the A_G integrals visit (one per cell of a stratified sub-grid).
    #[arg(long, default_value_t = 256)]
    pub ag_texels: usize,
    /// Also store the exact horizons and the A_G tables computed with them.
    #[arg(long)]
    pub exact: bool,
    /// Recompute even if the output is up to date.
    #[arg(long)]
    pub force: bool,
    /// Mip level: compute for the maps halved this many times (0 = full resolution), for
    /// distant cloth. The default output is then NAME.L<level>.pre.
    #[arg(long, default_value_t = 0)]
    pub level: u32,
}

fn parse_size(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || {
        CliError(format!(
            "--ag-size {s:?}: expected θ cells × φ cells as NxM, e.g. 32x64"
        ))
    };
    let (a, b) = s.split_once(['x', 'X', '×']).ok_or_else(bad)?;
    Ok((
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    ))
}

pub fn run(a: Args) -> Result<(), CliError> {
    let started = Instant::now();
    let (ag_theta, ag_phi) = parse_size(&a.ag_size)?;
    let settings = Settings {
        azimuths: a.azimuths,
        ag_theta,
        ag_phi,
        ag_texels: a.ag_texels,
        exact: a.exact,
    };
    settings
        .validate()
        .map_err(|e| CliError(format!("--{e}")))?;
    let input = clothc_bundle::read_manifest(&a.bundle).map_err(|e| CliError::from_error(&e))?;
    let mut hash = precompute_hash(&input.hash, &settings);
    if a.level > 0 {
        hash = clothc_bundle::input_hash(&[hash.as_bytes(), b"level", &a.level.to_le_bytes()]);
    }
    let dest = a.output.unwrap_or_else(|| {
        let d = default_output(&a.bundle);
        if a.level == 0 {
            d
        } else {
            d.with_extension(format!("L{}.pre", a.level))
        }
    });
    if !a.force {
        if let Ok(m) = read_precompute_manifest(&dest) {
            if m.hash == hash && dest.join("precompute.exr").is_file() {
                println!(
                    "up to date: {} (bundle and settings unchanged, hash {}); use --force to recompute",
                    dest.display(),
                    &hash[..12]
                );
                return Ok(());
            }
        }
    }
    let (input, maps) =
        clothc_bundle::read_map_bundle(&a.bundle).map_err(|e| CliError::from_error(&e))?;
    let maps = maps
        .level(a.level)
        .map_err(|m| CliError(format!("--level {}: {m}", a.level)))?;

    let n = maps.resolution as usize;
    let pb =
        ProgressBar::with_draw_target(Some(settings.work_units(n)), ProgressDrawTarget::hidden());
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {percent}%, {eta} left")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_message(format!("precomputing {}", input.name));
    let shown = AtomicBool::new(false);
    let t0 = Instant::now();
    let pre = precompute(&maps, &settings, &|units| {
        if !shown.load(Ordering::Relaxed)
            && t0.elapsed() > Duration::from_secs(1)
            && !shown.swap(true, Ordering::Relaxed)
        {
            pb.set_draw_target(ProgressDrawTarget::stderr());
        }
        pb.inc(units);
    })
    .map_err(|e| CliError(format!("{}: {e}", a.bundle.display())))?;
    pb.finish_and_clear();
    let compute_s = t0.elapsed().as_secs_f64();
    let mut manifest = manifest_for(&input, &pre);
    manifest.level = a.level;
    manifest.hash = hash;
    write_precompute(&dest, &manifest, &pre).map_err(|e| CliError::from_error(&e))?;
    println!(
        "precomputed {}: {n}×{n} texels, {} azimuths, A_G {}×{} over {}² texels{} → {} ({compute_s:.2} s computing, {:.2} s in all)",
        input.name,
        settings.azimuths,
        ag_theta,
        ag_phi,
        pre.ag_texels_used,
        if settings.exact { ", with exact horizons" } else { "" },
        dest.display(),
        started.elapsed().as_secs_f64(),
    );
    for s in &manifest.sides {
        let exact = s
            .a_over_cos_70_exact
            .map(|r| format!(", exact {:.4}..{:.4}", r[0], r[1]))
            .unwrap_or_default();
        println!(
            "  {}: mean visible {:.3}; ASG L1 fit error mean {:.4}, p95 {:.4}, max {:.4}; A/cos θ (θ ≤ 70°) ASG {:.4}..{:.4}{exact}",
            s.side, s.mean_visible, s.fit_error_mean, s.fit_error_p95, s.fit_error_max, s.a_over_cos_70[0], s.a_over_cos_70[1]
        );
    }
    Ok(())
}
