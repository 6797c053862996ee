//! `clothc preview BUNDLE [-o sheet.png]`: a labelled contact sheet of every map.

use std::path::PathBuf;

use clothc_bundle::read_map_bundle;

use super::CliError;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A compiled bundle directory (NAME.bundle).
    pub bundle: PathBuf,
    /// Output PNG (default: NAME.sheet.png beside the bundle).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Largest size in pixels of one map on the sheet.
    #[arg(long, default_value_t = 256)]
    pub cell: u32,
}

pub fn run(a: Args) -> Result<(), CliError> {
    let (m, maps) = read_map_bundle(&a.bundle).map_err(|e| CliError::from_error(&e))?;
    let out = a.output.unwrap_or_else(|| {
        let stem = a
            .bundle
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "bundle".into());
        a.bundle.with_file_name(format!("{stem}.sheet.png"))
    });
    let sheet = clothc_preview::contact_sheet(&maps, &m.name, a.cell.clamp(16, 4096));
    clothc_preview::save_png(&sheet, &out).map_err(|e| CliError::from_error(&e))?;
    println!(
        "wrote {} ({}×{} px)",
        out.display(),
        sheet.width(),
        sheet.height()
    );
    Ok(())
}
