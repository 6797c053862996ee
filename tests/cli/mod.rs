//! What the CLI tests share: running the `clothc` binary and reading what it said.
#![allow(dead_code)] // each test file uses its own part of it

use std::path::Path;
use std::process::{Command, Output};

/// The `clothc` binary with `args`, run in `dir` (not started yet).
pub fn command(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_clothc"));
    c.args(args).current_dir(dir);
    c
}

/// Runs `clothc args` in `dir`.
pub fn clothc(dir: &Path, args: &[&str]) -> Output {
    command(dir, args).output().expect("clothc runs")
}

/// Standard output and standard error, one after the other.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Asserts the run succeeded; what it said.
pub fn ok(o: Output) -> String {
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    t
}

/// Asserts the run failed as clothc fails on bad input — exit 1 for its own errors, 2 for a
/// usage error clap reports — and did not panic; what it said.
pub fn fails(o: Output) -> String {
    let t = text(&o);
    assert!(
        matches!(o.status.code(), Some(1 | 2)),
        "expected a failure ({:?}): {t}",
        o.status
    );
    assert!(!t.contains("panicked"), "{t}");
    t
}
