//! `clothc figure OUT.png PIPELINE... [--force] [--spp N] [--threads N]`
//!
//! Runs each pipeline (through the stage cache) and assembles the comparison figure: one
//! column per pipeline, one row per model, labelled (`clothc_pipeline::figure`). Writes
//! `OUT.png` and, beside it, `OUT.md` and `OUT.csv` with the render time per model and
//! pipeline and clothc's Pre (A_G), Pre (V).

use super::run::ctrl_c;
use super::CliError;
use clothc_pipeline::figure::make_figure;
use clothc_pipeline::RunOptions;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The figure to write (.png); the tables go beside it as .md and .csv.
    pub out: PathBuf,
    /// Pipeline files, one column each, e.g. pipelines/compare-lamp-sharp-front.ron.
    #[arg(required = true)]
    pub pipelines: Vec<PathBuf>,
    /// Recompute every stage, ignoring the cache.
    #[arg(long)]
    pub force: bool,
    /// Samples per pixel, overriding the pipelines' and the scenes'.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Render threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

pub fn run(a: Args) -> Result<(), CliError> {
    let opts = RunOptions {
        force: a.force,
        spp: a.spp,
        threads: a.threads,
        verbose: true,
        cancel: Some(ctrl_c()),
        quality: None,
    };
    let f = make_figure(&a.out, &a.pipelines, &opts).map_err(|e| CliError(e.to_string()))?;
    print!("{}", f.table);
    println!(
        "wrote {}, {} and {}",
        f.png.display(),
        f.markdown.display(),
        f.csv.display()
    );
    Ok(())
}
