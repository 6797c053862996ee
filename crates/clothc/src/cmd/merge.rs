//! `clothc merge PIECES... -o IMAGE.exr`
//!
//! Adds render pieces (`clothc render SCENE --samples A..B --tile X,Y,W,H`, or the pieces of
//! `clothc run --piece K/N` and `clothc farm`) into the image, written as the single-process
//! render writes it — the same bytes — with its PNG preview beside it. The pieces must be of
//! one render (same content key, settings and clothc version) and cover every pixel's
//! samples exactly once; otherwise the error names the pieces that overlap, or a pixel and the
//! samples that no piece holds. Nothing is written then.

use super::CliError;
use clothc_render::piece::{merge, Piece};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The piece files (EXR).
    #[arg(required = true)]
    pub pieces: Vec<PathBuf>,
    /// The image to write (EXR; the PNG preview goes beside it).
    #[arg(short, long)]
    pub out: PathBuf,
}

pub fn run(a: Args) -> Result<(), CliError> {
    let mut pieces = Vec::with_capacity(a.pieces.len());
    for p in &a.pieces {
        pieces.push((p.display().to_string(), Piece::read(p).map_err(CliError)?));
    }
    let m = merge(&pieces).map_err(CliError)?;
    let exr = a.out.with_extension("exr");
    let png = exr.with_extension("png");
    m.film
        .write_exr(&exr, m.header.variance)
        .map_err(|e| CliError::from_error(&e))?;
    m.film
        .write_png(&png, m.header.exposure)
        .map_err(|e| CliError::from_error(&e))?;
    let longest = m.seconds.iter().cloned().fold(0.0, f64::max);
    println!(
        "merged {} pieces into {}x{} at {} spp: {:.2} s of rendering in all (the longest piece {:.2} s), {} camera/bounce + {} shadow rays{}",
        pieces.len(),
        m.header.width,
        m.header.height,
        m.header.spp,
        m.header.seconds,
        longest,
        m.header.closest,
        m.header.shadow,
        if m.header.nonfinite > 0 {
            format!(", {} non-finite samples dropped", m.header.nonfinite)
        } else {
            String::new()
        }
    );
    println!("wrote {} and {}", exr.display(), png.display());
    Ok(())
}
