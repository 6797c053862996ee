//! `clothc run PIPELINE [--force] [--spp N] [--threads N] [--quality draft|preview|final|reference]
//!  [--cache DIR] [--prepare | --piece K/N | --merge-pieces N]`
//!
//! Runs a pipeline file (`clothc_pipeline::spec`): compile → precompute → render through the
//! stage cache under `out/cache/`, computing only what the scene needs and what changed.
//! Prints what each stage did (computed or cached), the model report and the stage timings;
//! writes `image.exr`, `image.png`, `report.txt`, `timings.md` and `timings.json` to the
//! pipeline's output directory. Ctrl-C stops the render and writes what is done (not cached).
//!
//! The render in pieces (what `clothc farm` runs on each node; `clothc_pipeline::pieces`):
//! `--prepare` compiles and precomputes only; `--piece K/N` renders piece K of N (a share of
//! the samples of every pixel) into `OUTPUT/pieces/piece-K-of-N.exr`; `--merge-pieces N`
//! merges those N pieces into the image, byte-identical to the whole render, and writes the
//! report and the timings.

use super::CliError;
use clothc_pipeline::pieces::PieceMode;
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
    /// The stage cache directory, overriding the pipeline's `cache`.
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Compile and precompute what the scene needs; render nothing.
    #[arg(long, conflicts_with_all = ["piece", "merge_pieces"])]
    pub prepare: bool,
    /// Render only piece K of N (from 0) into the output's pieces/ directory.
    #[arg(long, value_name = "K/N", value_parser = PieceMode::parse_piece, conflicts_with = "merge_pieces")]
    pub piece: Option<PieceMode>,
    /// Merge the N pieces in the output's pieces/ directory into the image.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub merge_pieces: Option<u32>,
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
        cache: a.cache,
        pieces: if a.prepare {
            PieceMode::Prepare
        } else if let Some(p) = a.piece {
            p
        } else if let Some(count) = a.merge_pieces {
            PieceMode::Merge { count }
        } else {
            PieceMode::Whole
        },
    };
    let s = run_pipeline(&a.pipeline, &opts).map_err(|e| CliError(e.to_string()))?;
    if s.cancelled {
        eprintln!("interrupted: the image is partial and was not cached");
    }
    Ok(())
}
