//! `clothc figure OUT.png PIPELINE... [--force] [--spp N] [--threads N]`
//! `clothc figure --check [--spp N] [--size S] [--knit-maps N] [--claims 1,2] [--sabotage WHAT]`
//!
//! Runs each pipeline (through the stage cache) and assembles the comparison figure: one
//! column per pipeline, one row per model, labelled (`clothc_pipeline::figure`). Writes
//! `OUT.png` and, beside it, `OUT.md` and `OUT.csv` with the render time per model and
//! pipeline and clothc's Pre (A_G), Pre (V).
//!
//! With `--check`, renders the figure pipelines of `pipelines/` (two seeds each, into
//! `out/claims/`) and measures the paper's five claims on them (`clothc_pipeline::claims`,
//! docs/figures.md): prints each claim's figures and exits non-zero when one is lost.

use super::run::ctrl_c;
use super::CliError;
use clothc_pipeline::claims::{check, ClaimsOptions, Sabotage};
use clothc_pipeline::figure::make_figure;
use clothc_pipeline::RunOptions;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The figure to write (.png); the tables go beside it as .md and .csv.
    #[arg(required_unless_present = "check")]
    pub out: Option<PathBuf>,
    /// Pipeline files, one column each, e.g. pipelines/compare-lamp-sharp-front.ron.
    #[arg(required_unless_present = "check")]
    pub pipelines: Vec<PathBuf>,
    /// Measure the paper's claims on the figure pipelines instead (docs/figures.md).
    #[arg(long, conflicts_with_all = ["out", "force"])]
    pub check: bool,
    /// With --check: the directory of the figure pipelines.
    #[arg(long, default_value = "pipelines")]
    pub pipelines_dir: PathBuf,
    /// With --check: image width and height for claims 1 and 2 (default: the scenes' own,
    /// 512; claims 3–5 always render at the figures' own size).
    #[arg(long)]
    pub size: Option<u32>,
    /// With --check: map resolution of the knit fabrics (default: the figure's 1024).
    #[arg(long)]
    pub knit_maps: Option<u64>,
    /// With --check: break the model on purpose (transmission, shadowing or plies) to see a
    /// claim fail.
    #[arg(long)]
    pub sabotage: Option<Sabotage>,
    /// With --check: measure only these claims (1–5, comma-separated; default all).
    #[arg(long, value_delimiter = ',')]
    pub claims: Vec<u8>,
    /// Recompute every stage, ignoring the cache.
    #[arg(long)]
    pub force: bool,
    /// Samples per pixel, overriding the pipelines' and the scenes' (with --check: default 32).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Render threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

pub fn run(a: Args) -> Result<(), CliError> {
    // (clap's `requires` is always met by a `bool` flag, so the check-only options are
    // checked here.)
    if !a.check {
        let given = [
            (a.size.is_some(), "--size"),
            (a.knit_maps.is_some(), "--knit-maps"),
            (a.sabotage.is_some(), "--sabotage"),
            (!a.claims.is_empty(), "--claims"),
            (
                a.pipelines_dir != std::path::Path::new("pipelines"),
                "--pipelines-dir",
            ),
        ];
        if let Some((_, name)) = given.iter().find(|(g, _)| *g) {
            return Err(CliError(format!(
                "{name} is an option of `clothc figure --check`; give --check too"
            )));
        }
    }
    if a.check {
        let mut o = ClaimsOptions::new(&a.pipelines_dir);
        o.spp = a.spp.unwrap_or(o.spp);
        o.size = a.size;
        o.knit_maps = a.knit_maps;
        o.sabotage = a.sabotage;
        o.claims = a.claims;
        o.threads = a.threads;
        o.verbose = true;
        let claims = check(&o).map_err(|e| CliError(e.to_string()))?;
        for c in &claims {
            println!("{c}");
        }
        let lost: Vec<String> = claims
            .iter()
            .filter(|c| !c.holds)
            .map(|c| c.number.to_string())
            .collect();
        if !lost.is_empty() {
            return Err(CliError(format!(
                "claim(s) {} lost: the figures no longer show them",
                lost.join(", ")
            )));
        }
        println!("all {} claims hold", claims.len());
        return Ok(());
    }
    let out = a.out.expect("clap requires OUT without --check");
    let opts = RunOptions {
        force: a.force,
        spp: a.spp,
        threads: a.threads,
        verbose: true,
        cancel: Some(ctrl_c()),
        quality: None,
        ..Default::default()
    };
    let f = make_figure(&out, &a.pipelines, &opts).map_err(|e| CliError(e.to_string()))?;
    print!("{}", f.table);
    println!(
        "wrote {}, {} and {}",
        f.png.display(),
        f.markdown.display(),
        f.csv.display()
    );
    Ok(())
}
