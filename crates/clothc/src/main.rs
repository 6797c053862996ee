//! `clothc`: the command-line front door of the cloth pipeline.
//!
//! This crate only parses arguments and calls the stage libraries; every
//! subcommand lives in its own module under `cmd/` with an `Args` struct and a
//! `run(args) -> Result<(), CliError>` function.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;

/// Procedural woven and knitted fabric → ply-level maps → physically based renders.
#[derive(Parser, Debug)]
#[command(name = "clothc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate, sample and plot the micro cloth BSDF.
    Bsdf(cmd::bsdf::Args),
    /// Compile a pattern (RON or WIF) into a ply-level map bundle.
    Compile(cmd::compile::Args),
    /// Run a pipeline on a Slurm cluster: prepare, a job array of pieces, an exact merge.
    Farm(cmd::farm::Args),
    /// Run pipelines and assemble the labelled model × lighting comparison grid and timings.
    Figure(cmd::figure::Args),
    /// Print a bundle's manifest and per-part statistics.
    Inspect(cmd::inspect::Args),
    /// Merge render pieces (`render --samples/--tile`, `run --piece`) into the image, bit for bit.
    Merge(cmd::merge::Args),
    /// Precompute visibility (ASG) and A_G tables for a compiled bundle.
    Precompute(cmd::precompute::Args),
    /// Draw a labelled contact sheet of every map in a bundle.
    Preview(cmd::preview::Args),
    /// Render a scene file, or a compiled bundle in a swatch scene, to HDR EXR and PNG.
    Render(cmd::render::Args),
    /// Run a pipeline: compile → precompute → render, with a stage cache.
    Run(cmd::run::Args),
    /// Measure the speed–accuracy trade: settings of the meso model against the explicit
    /// reference, with times, errors and a Pareto plot.
    Trade(cmd::trade::Args),
}

fn main() -> ExitCode {
    // A write past the file-size limit (RLIMIT_FSIZE: a quota, `ulimit -f`) then fails with
    // EFBIG, which the writers report with the path, instead of killing the process.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to "ignore" before any thread starts.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bsdf(a) => cmd::bsdf::run(a),
        Command::Compile(a) => cmd::compile::run(a),
        Command::Farm(a) => cmd::farm::run(a),
        Command::Figure(a) => cmd::figure::run(a),
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Merge(a) => cmd::merge::run(a),
        Command::Precompute(a) => cmd::precompute::run(a),
        Command::Preview(a) => cmd::preview::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Trade(a) => cmd::trade::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
