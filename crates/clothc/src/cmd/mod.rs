//! One module per subcommand. Each has `Args` (clap) and `run(Args) -> Result<(), CliError>`.

pub mod bsdf;
pub mod compile;
pub mod farm;
pub mod figure;
pub mod inspect;
pub mod merge;
pub mod precompute;
pub mod preview;
pub mod render;
pub mod run;
pub mod trade;

/// The error a subcommand returns: already formatted for the user.
#[derive(Debug)]
pub struct CliError(pub String);

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "error: {}", self.0)
    }
}

impl CliError {
    /// Formats an error and its `source()` chain.
    pub fn from_error(e: &dyn std::error::Error) -> Self {
        let mut s = e.to_string();
        let mut cur = e.source();
        while let Some(c) = cur {
            s.push_str(&format!("\n  caused by: {c}"));
            cur = c.source();
        }
        CliError(s)
    }
}
