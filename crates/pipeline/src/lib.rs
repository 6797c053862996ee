//! `clothc-pipeline`: runs clothc's three stages — compile, precompute, render — as one job,
//! keeping every stage's output in a content-hash cache so that a rerun computes only what
//! changed, and only what the scene needs.
//!
//! - [`spec`]: the pipeline file (RON), with its syntax.
//! - [`cache`]: the stage cache under `out/cache/` and when an entry is trusted.
//! - [`stages`]: the compile and precompute stages as functions (shared with `clothc compile`
//!   and `clothc precompute`).
//! - [`run`]: [`run_pipeline`], the model report and the stage timings.
//! - [`pieces`]: the render whole, as one piece of several, or merged from pieces (`clothc
//!   farm`).
//! - [`swatch`]: `clothc render BUNDLE`, a compiled bundle in a built-in swatch scene.
//! - [`figure`]: `clothc figure OUT.png PIPELINE...`, the labelled model × lighting grid and
//!   its timing tables.
//!
//! ```no_run
//! let summary = clothc_pipeline::run_pipeline(
//!     "pipelines/quickstart.ron".as_ref(),
//!     &clothc_pipeline::RunOptions { verbose: true, ..Default::default() },
//! )?;
//! println!("{}", summary.report);
//! # Ok::<(), clothc_pipeline::Error>(())
//! ```

pub mod cache;
mod cached;
pub mod claims;
pub mod figure;
mod outputs;
pub mod pieces;
pub mod progress;
pub mod quality;
mod report;
pub mod run;
pub mod spec;
pub mod stages;
pub mod swatch;

pub use run::{run_pipeline, run_spec, ModelRun, RunOptions, RunSummary, StageRecord};

/// Everything that can go wrong running a pipeline; each message says where and what.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value in a pipeline file (or a file it names) is wrong.
    #[error("{file}: {}{msg}", if field.is_empty() { String::new() } else { format!("{field}: ") })]
    Input {
        file: String,
        field: String,
        msg: String,
    },
    /// The pattern compiler's diagnostics (already formatted with file, line and column).
    #[error("{0}")]
    Pattern(String),
    /// A bundle that cannot be read or written.
    #[error("{0}")]
    Bundle(String),
    /// The scene or the render failed.
    #[error("{0}")]
    Render(String),
    /// An output that cannot be written.
    #[error("cannot write {path}: {msg}")]
    Output { path: String, msg: String },
    #[error("{0}")]
    Other(String),
}

/// An error and its `source()` chain on one line each.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s.push_str(&format!("\n  caused by: {c}"));
        cur = c.source();
    }
    s
}
