//! Replays, on stable, every input the fuzz targets start from and everything they found:
//! the repository's own files of each target's kind (its seed corpus, [`seeds`], which
//! `cargo run -p clothc-fuzzing --bin fuzz-seed` copies for the fuzzers) and
//! `fuzz/regressions/TARGET/*`. Each must return, accepted or
//! refused with a message, without a panic (docs/robustness.md).

use clothc_fuzzing::{files, run, seeds, Target};
use std::path::PathBuf;

fn replay(t: Target, inputs: &[PathBuf]) -> (usize, usize) {
    let mut accepted = 0;
    for p in inputs {
        let data = std::fs::read(p).unwrap();
        let r = std::panic::catch_unwind(|| run(t, &data));
        match r {
            Ok(Some(true)) => accepted += 1,
            Ok(_) => {}
            Err(_) => panic!("{} panicked on {}", t.name(), p.display()),
        }
    }
    (accepted, inputs.len())
}

/// Every seed of every target returns without a panic, and the seeds that are valid inputs
/// are accepted (each target accepts at least one of its seeds, so a target that refused
/// everything would fail here).
#[test]
fn the_seed_corpora_replay() {
    for t in Target::ALL {
        let s = seeds(t);
        let (ok, n) = replay(t, &s);
        println!("{}: {ok} of {n} seeds accepted", t.name());
        assert!(ok > 0, "{} accepted none of its {n} seeds", t.name());
    }
}

/// Every input a fuzzer found (kept in `fuzz/regressions/TARGET/`) returns without a panic.
#[test]
fn the_fuzzers_findings_replay() {
    let mut total = 0;
    for t in Target::ALL {
        let r = files(&format!("fuzz/regressions/{}", t.name()), "", false);
        total += replay(t, &r).1;
    }
    println!("{total} regression inputs replayed");
}
