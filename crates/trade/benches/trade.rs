//! The trade's figures as a bench: runs a trade spec (default `pipelines/trade/tiny.ron`,
//! seconds; `TRADE_SPEC=pipelines/trade/fabrics.ron` for the sweep behind `docs/trade.md`,
//! about 40 minutes on 2 cores) into `out/trade/bench-<name>` and prints its table: per
//! setting the stage times, the relative RMSE against the explicit reference (noise removed)
//! and FLIP. Its stages are cached like `clothc run`'s, so a second run prints at once.
//!
//! ```text
//! cargo bench -p clothc-trade --bench trade
//! TRADE_SPEC=pipelines/trade/fabrics.ron cargo bench -p clothc-trade --bench trade
//! ```

use clothc_trade::{run_trade, table, TradeOptions};
use std::path::PathBuf;

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let spec = std::env::var("TRADE_SPEC").unwrap_or_else(|_| "pipelines/trade/tiny.ron".into());
    let spec = root.join(spec);
    let name = spec
        .file_stem()
        .map_or("trade".into(), |s| s.to_string_lossy().to_string());
    let opts = TradeOptions {
        output: root.join("out/trade").join(format!("bench-{name}")),
        jobs: 1,
        threads: 0,
        verbose: false,
    };
    let t = run_trade(&spec, &opts).unwrap_or_else(|e| panic!("{e}"));
    println!("{}", table(&t.rows));
    println!(
        "{} of {} runs computed; output in {}",
        t.runs_computed,
        t.runs,
        opts.output.display()
    );
}
