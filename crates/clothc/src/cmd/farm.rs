//! `clothc farm PIPELINE --slurm [--pieces N] [--partition P] [--cache DIR] [--cpus-per-task C]
//!  [--spp N] [--quality Q] [--dry-run]`, `clothc farm status PIPELINE`,
//! `clothc farm resume PIPELINE [--dry-run]`
//!
//! Runs a pipeline on a Slurm cluster (`clothc_farm`, docs/farm.md): a prepare job fills the
//! shared cache, a job array renders the pieces, a merge job writes the image — the same
//! bytes as `clothc run`. `status` shows each job and piece; `resume` resubmits what failed.

use super::CliError;
use clothc_pipeline::quality::Quality;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    pub action: Option<Action>,
    /// Pipeline file (.ron) to submit.
    #[arg(required = true)]
    pub pipeline: Option<PathBuf>,
    /// Submit to Slurm with `sbatch` (the farm's only scheduler, required).
    #[arg(long)]
    pub slurm: bool,
    /// Pieces to split the render into (one array task each; at most the spp).
    #[arg(long, default_value_t = 4)]
    pub pieces: u32,
    /// The Slurm partition (default: the cluster's default).
    #[arg(long)]
    pub partition: Option<String>,
    /// The stage cache, on storage every node sees (default: the pipeline's `cache`).
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// CPUs per job (each job renders with that many threads).
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: u32,
    /// Samples per pixel, overriding the pipeline's and the scene's.
    #[arg(long)]
    pub spp: Option<u32>,
    /// A quality preset (draft, preview, final, reference).
    #[arg(long, value_parser = parse_quality)]
    pub quality: Option<Quality>,
    /// Print the job scripts and the sbatch commands; submit nothing.
    #[arg(long)]
    pub dry_run: bool,
}

#[derive(clap::Subcommand, Debug)]
pub enum Action {
    /// Where a farmed render stands: each job and piece (pending, running, done, failed).
    Status {
        /// The pipeline file that was farmed.
        pipeline: PathBuf,
    },
    /// Resubmit the pieces whose output is missing or invalid, and a merge after them.
    Resume {
        /// The pipeline file that was farmed.
        pipeline: PathBuf,
        /// Say what would be resubmitted; submit nothing.
        #[arg(long)]
        dry_run: bool,
    },
}

fn parse_quality(s: &str) -> Result<Quality, String> {
    Quality::parse(s).ok_or_else(|| {
        format!("unknown quality {s:?}: expected one of draft, preview, final, reference")
    })
}

pub fn run(a: Args) -> Result<(), CliError> {
    match a.action {
        Some(Action::Status { pipeline }) => {
            let s = clothc_farm::status(&pipeline).map_err(CliError)?;
            print!("{}", s.render());
            Ok(())
        }
        Some(Action::Resume { pipeline, dry_run }) => {
            print!(
                "{}",
                clothc_farm::resume(&pipeline, dry_run).map_err(CliError)?
            );
            Ok(())
        }
        None => {
            let pipeline = a.pipeline.expect("clap requires it without a subcommand");
            if !a.slurm {
                return Err(CliError(
                    "choose the scheduler: --slurm (clothc farms to Slurm only; `clothc run --piece K/N` renders a piece anywhere)"
                        .into(),
                ));
            }
            let exe = std::env::current_exe()
                .map_err(|e| CliError(format!("cannot find the clothc executable: {e}")))?;
            let s = clothc_farm::submit(&clothc_farm::FarmOptions {
                pipeline,
                pieces: a.pieces,
                partition: a.partition,
                cache: a.cache,
                cpus_per_task: a.cpus_per_task,
                spp: a.spp,
                quality: a.quality,
                dry_run: a.dry_run,
                exe,
            })
            .map_err(CliError)?;
            for w in &s.warnings {
                eprintln!("warning: {w}");
            }
            println!("{}", s.text.trim_end());
            Ok(())
        }
    }
}
