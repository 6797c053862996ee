//! `clothc run PIPELINE [--force] [--spp N] [--threads N] [--quality draft|preview|final|reference]`
//!
//! Runs a pipeline file (`clothc_pipeline::spec`): compile → precompute → render through the
//! stage cache under `out/cache/`, computing only what the scene needs and what changed.
//! Prints what each stage did (computed or cached), the model report and the stage timings;
//! writes `image.exr`, `image.png`, `report.txt`, `timings.md` and `timings.json` to the
//! pipeline's output directory. Ctrl-C stops the render and writes what is done (not cached).

use super::CliError;
use clothc_pipeline::quality::Quality;
use clothc_pipeline::{run_pipeline, RunOptions};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Pipeline file (.ron), e.g. pipelines/quickstart.ron.
    pub pipeline: PathBuf,
    /// Recompute every stage, ignoring the cache.
    #[arg(long)]
    pub force: bool,
    /// Samples per pixel, overriding the pipeline's and the scene's.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Render threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// A quality preset: draft, preview, final or reference (docs/trade.md), overriding the
    /// pipeline's `quality`; what the pipeline states explicitly still wins over it.
    #[arg(long, value_parser = parse_quality)]
    pub quality: Option<Quality>,
}

fn parse_quality(s: &str) -> Result<Quality, String> {
    Quality::parse(s).ok_or_else(|| {
        format!("unknown quality {s:?}: expected one of draft, preview, final, reference")
    })
}

/// A cancel flag set by Ctrl-C (a second Ctrl-C exits at once).
pub fn ctrl_c() -> Arc<AtomicBool> {
    let cancel = Arc::new(AtomicBool::new(false));
    let c = cancel.clone();
    let _ = ctrlc::set_handler(move || {
        if c.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    cancel
}

pub fn run(a: Args) -> Result<(), CliError> {
    let opts = RunOptions {
        force: a.force,
        spp: a.spp,
        threads: a.threads,
        verbose: true,
        cancel: Some(ctrl_c()),
        quality: a.quality,
    };
    let s = run_pipeline(&a.pipeline, &opts).map_err(|e| CliError(e.to_string()))?;
    if s.cancelled {
        eprintln!("interrupted: the image is partial and was not cached");
    }
    Ok(())
}
