//! Copies each fuzz target's seed corpus ([`clothc_fuzzing::seeds`]) into
//! `DIR/TARGET/` (default `fuzz/corpus`), for `cargo fuzz run TARGET fuzz/corpus/TARGET`.
//!
//!     cargo run -p clothc-fuzzing --bin fuzz-seed [DIR]

use clothc_fuzzing::{seeds, Target};
use std::path::PathBuf;

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("fuzz/corpus"));
    for t in Target::ALL {
        let out = dir.join(t.name());
        if let Err(e) = std::fs::create_dir_all(&out) {
            eprintln!("error: cannot create {}: {e}", out.display());
            std::process::exit(1);
        }
        let s = seeds(t);
        for (k, p) in s.iter().enumerate() {
            let name = format!(
                "seed-{k:03}-{}",
                p.file_name()
                    .map_or("x".into(), |n| n.to_string_lossy().to_string())
            );
            if let Err(e) = std::fs::copy(p, out.join(name)) {
                eprintln!("error: cannot copy {}: {e}", p.display());
                std::process::exit(1);
            }
        }
        println!("{}: {} seeds in {}", t.name(), s.len(), out.display());
    }
}
