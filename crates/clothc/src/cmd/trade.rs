//! `clothc trade SPEC.ron [-o out/trade/NAME] [--jobs N] [--threads N]`
//!
//! Measures the speed–accuracy trade (`clothc_trade`, spec syntax in `clothc_trade::spec`):
//! every setting of the spec's knob grid, for every fabric × lighting, against the explicit
//! reference, each stage cached so a rerun computes only what is new. Writes `trade.csv`,
//! `trade.json` and `pareto.png` to the output directory (default `out/trade/<spec name>`)
//! and prints the table.

use super::CliError;
use clothc_trade::{run_trade, TradeOptions};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Trade spec (.ron), e.g. pipelines/trade/quick.ron.
    pub spec: PathBuf,
    /// Output directory (default `out/trade/<spec name>`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Settings run at once (each with its share of the render threads).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Render threads in all (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

pub fn run(a: Args) -> Result<(), CliError> {
    let stem = a
        .spec
        .file_stem()
        .map_or("trade".into(), |s| s.to_string_lossy().to_string());
    let output = a
        .output
        .unwrap_or_else(|| PathBuf::from("out/trade").join(stem));
    let opts = TradeOptions {
        output,
        jobs: a.jobs.max(1),
        threads: a.threads,
        verbose: true,
    };
    run_trade(&a.spec, &opts).map_err(|e| CliError::from_error(&e))?;
    Ok(())
}
