//! How `clothc run` renders: whole, or as one piece of several, or by merging pieces made
//! elsewhere (`clothc farm` runs each on its own Slurm job; docs/farm.md).
//!
//! A whole render is one piece merged into the image (the same code as merging many), so the
//! image of `clothc run` and the merge of any split are the same bytes. Piece `K` of `N`
//! renders about `spp/N` sample indices of every pixel, whole blocks of 8
//! (`clothc_render::exact::BLOCK`; every piece the whole image, so the pieces take about equally
//! long), into
//! `OUTPUT/pieces/piece-K-of-N.exr` (`OUTPUT/MODEL/pieces/…` with several models); the
//! merge reads exactly those `N` files, checks that each belongs to the render the pipeline
//! describes now (its content key), and writes the image, the report and the timings.

use crate::Error;
use clothc_render::exact::BLOCK;
use clothc_render::piece::{merge, Piece};
use clothc_render::{render, RenderOptions, Scene};
use std::path::{Path, PathBuf};

/// What `clothc run` does with the render stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PieceMode {
    /// Render the whole image (as one piece merged into it).
    #[default]
    Whole,
    /// Compile and precompute what the scene needs, render nothing (a farm's first job).
    Prepare,
    /// Render piece `index` of `count` into the pieces directory.
    Piece { index: u32, count: u32 },
    /// Merge the `count` pieces of the pieces directory into the image.
    Merge { count: u32 },
}

impl PieceMode {
    /// Parses `K/N` (piece `K` of `N`, from 0).
    pub fn parse_piece(s: &str) -> Result<PieceMode, String> {
        let bad = || format!("`{s}`: expected K/N, piece K (0..N) of N (e.g. 3/8)");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            k.trim().parse::<u32>().map_err(|_| bad())?,
            n.trim().parse::<u32>().map_err(|_| bad())?,
        );
        if count == 0 {
            return Err(format!("`{s}`: the number of pieces must be at least 1"));
        }
        if index >= count {
            return Err(format!("`{s}`: pieces are numbered 0..{count}"));
        }
        Ok(PieceMode::Piece { index, count })
    }
}

/// Blocks of [`BLOCK`] sample indices at `spp` samples per pixel (the last may be short).
fn blocks(spp: u32) -> u32 {
    spp.div_ceil(BLOCK)
}

/// The sample range of piece `index` of `count` at `spp` samples per pixel: whole blocks of
/// [`BLOCK`] samples, as even as they go.
pub fn piece_range(index: u32, count: u32, spp: u32) -> (u32, u32) {
    let at = |k: u32| ((k as u64 * blocks(spp) as u64 / count as u64) as u32 * BLOCK).min(spp);
    (at(index), at(index + 1))
}

/// Checks that `count` pieces can split `spp`: each must get at least one block of samples.
pub fn check_count(count: u32, spp: u32) -> Result<(), String> {
    if count == 0 {
        return Err("the number of pieces must be at least 1".into());
    }
    if count > blocks(spp) {
        return Err(format!(
            "{count} pieces for {spp} samples per pixel: each piece renders whole blocks of {BLOCK} samples of every pixel (so that the merge is exact), so at most {} pieces (or raise spp)",
            blocks(spp)
        ));
    }
    Ok(())
}

/// Where piece `index` of `count` of a render whose image goes to `out_dir` lives.
pub fn piece_path(out_dir: &Path, index: u32, count: u32) -> PathBuf {
    out_dir
        .join("pieces")
        .join(format!("piece-{index}-of-{count}.exr"))
}

/// Whether a valid piece of the render `key` is already at `path` (a rerun of a piece job
/// after it finished, or `farm resume`).
pub fn piece_done(path: &Path, key: &str, range: (u32, u32)) -> bool {
    Piece::read(path).is_ok_and(|p| p.header.key == key && p.header.samples == range)
}

/// Where a pipeline's render goes and how many samples it takes: what `clothc farm` needs
/// to plan pieces without running anything.
#[derive(Clone, Debug)]
pub struct RenderPlan {
    pub name: String,
    pub output: PathBuf,
    pub cache: PathBuf,
    pub spp: u32,
    /// Each model's image directory (its pieces under `pieces/`).
    pub model_dirs: Vec<PathBuf>,
}

/// Reads a pipeline and its scene far enough to plan its pieces.
pub fn plan(pipeline: &Path, opts: &crate::RunOptions) -> Result<RenderPlan, Error> {
    let spec = crate::run::read_pipeline(pipeline)?;
    let quality = opts.quality.or(spec.quality);
    let spec = crate::run::with_preset(&spec, quality.map(|q| q.knobs()), opts.spp.is_some());
    let mut paths = crate::run::resolve(pipeline, &spec);
    if let Some(c) = &opts.cache {
        paths.cache = c.clone();
    }
    let text = crate::run::read_text(&paths.scene, "a scene").map_err(|e| Error::Input {
        file: pipeline.display().to_string(),
        field: "scene".into(),
        msg: format!("cannot read {}: {e}", paths.scene.display()),
    })?;
    let desc = clothc_render::scene::parse(&text, &paths.scene)
        .map_err(|e| Error::Render(crate::chain(&e)))?;
    let spp = opts.spp.or(spec.render.spp).unwrap_or(desc.film.spp);
    let multi = spec.models.as_slice() != [crate::spec::ClothModel::Clothc];
    let model_dirs = spec
        .models
        .iter()
        .map(|m| {
            if multi {
                paths.output.join(m.name())
            } else {
                paths.output.clone()
            }
        })
        .collect();
    Ok(RenderPlan {
        name: paths.name,
        output: paths.output,
        cache: paths.cache,
        spp,
        model_dirs,
    })
}

/// What the render step made.
pub(crate) struct Rendered {
    /// The image, unless a piece was rendered.
    pub film: Option<clothc_render::Film>,
    pub variance: bool,
    pub exposure: f32,
    /// Seconds of rendering (the sum over the pieces when merged).
    pub seconds: f64,
    pub rays: (u64, u64),
    pub nonfinite: u64,
    pub cancelled: bool,
    /// What to say about it.
    pub line: String,
}

/// Renders the whole image, one piece of it, or merges pieces, as `mode` says.
pub(crate) fn render_step(
    scene: &Scene,
    opts: &RenderOptions,
    mode: PieceMode,
    key: &str,
    out_dir: &Path,
    force: bool,
) -> Result<Rendered, Error> {
    let render_err = |e: clothc_render::Error| Error::Render(crate::chain(&e));
    match mode {
        PieceMode::Whole | PieceMode::Prepare => {
            let out = render(scene, opts).map_err(render_err)?;
            // One piece merged: the same path as a farm's merge, so the same bytes.
            let piece = out.piece(key);
            let film = if out.cancelled {
                // Partial: a plain mean of what each pixel got (not cached).
                out.film.clone()
            } else {
                merge(&[("the render".into(), piece)])
                    .map_err(Error::Render)?
                    .film
            };
            Ok(Rendered {
                film: Some(film),
                variance: out.settings.variance,
                exposure: out.settings.exposure,
                seconds: out.elapsed.as_secs_f64(),
                rays: (out.rays.closest, out.rays.shadow),
                nonfinite: out.nonfinite,
                cancelled: out.cancelled,
                line: String::new(),
            })
        }
        PieceMode::Piece { index, count } => {
            let s = clothc_render::render::effective_settings(scene, opts).map_err(render_err)?;
            check_count(count, s.spp).map_err(Error::Render)?;
            let range = piece_range(index, count, s.spp);
            let path = piece_path(out_dir, index, count);
            if !force && piece_done(&path, key, range) {
                return Ok(Rendered {
                    film: None,
                    variance: s.variance,
                    exposure: s.exposure,
                    seconds: 0.0,
                    rays: (0, 0),
                    nonfinite: 0,
                    cancelled: false,
                    line: format!("piece {index} of {count}: up to date ({})", path.display()),
                });
            }
            let o = RenderOptions {
                samples: Some(range),
                ..opts.clone()
            };
            let out = render(scene, &o).map_err(render_err)?;
            if out.cancelled {
                return Err(Error::Render(format!(
                    "interrupted: piece {index} of {count} was not written (a partial piece would leave the merge short of samples)"
                )));
            }
            out.piece(key)
                .write(&path)
                .map_err(|e| Error::Render(crate::chain(&e)))?;
            Ok(Rendered {
                film: None,
                variance: s.variance,
                exposure: s.exposure,
                seconds: out.elapsed.as_secs_f64(),
                rays: (out.rays.closest, out.rays.shadow),
                nonfinite: out.nonfinite,
                cancelled: false,
                line: format!(
                    "piece {index} of {count}: samples {}..{} of {} in {:.2} s, wrote {}",
                    range.0,
                    range.1,
                    s.spp,
                    out.elapsed.as_secs_f64(),
                    path.display()
                ),
            })
        }
        PieceMode::Merge { count } => {
            let s = clothc_render::render::effective_settings(scene, opts).map_err(render_err)?;
            check_count(count, s.spp).map_err(Error::Render)?;
            let mut pieces = Vec::new();
            let mut missing = Vec::new();
            for k in 0..count {
                let path = piece_path(out_dir, k, count);
                match Piece::read(&path) {
                    Ok(p) if p.header.key != key => {
                        return Err(Error::Render(format!(
                            "{} is a piece of another render (its content key differs from this pipeline's now: the inputs or settings changed since it was made); render it again",
                            path.display()
                        )))
                    }
                    Ok(p) => pieces.push((path.display().to_string(), p)),
                    Err(e) if !path.exists() => {
                        let _ = e;
                        missing.push(k.to_string());
                    }
                    Err(e) => return Err(Error::Render(e)),
                }
            }
            if !missing.is_empty() {
                return Err(Error::Render(format!(
                    "cannot merge: piece{} {} of {count} missing in {}",
                    if missing.len() > 1 { "s" } else { "" },
                    missing.join(", "),
                    out_dir.join("pieces").display()
                )));
            }
            let m = merge(&pieces).map_err(Error::Render)?;
            let longest = m.seconds.iter().cloned().fold(0.0, f64::max);
            Ok(Rendered {
                film: Some(m.film),
                variance: m.header.variance,
                exposure: m.header.exposure,
                seconds: m.header.seconds,
                rays: (m.header.closest, m.header.shadow),
                nonfinite: m.header.nonfinite,
                cancelled: false,
                line: format!(
                    "merged {count} pieces ({:.2} s of rendering in all, the longest {longest:.2} s)",
                    m.header.seconds
                ),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_split_the_samples_exactly_once() {
        for (n, spp) in [(1, 1), (1, 8), (3, 24), (4, 128), (7, 60), (2, 12), (5, 33)] {
            let mut at = 0;
            for k in 0..n {
                let (a, b) = piece_range(k, n, spp);
                assert_eq!(a, at);
                assert!(b > a, "{k}/{n} of {spp}");
                assert!(a.is_multiple_of(BLOCK) && (b.is_multiple_of(BLOCK) || b == spp));
                at = b;
            }
            assert_eq!(at, spp);
        }
        assert!(check_count(0, 8).is_err());
        assert!(check_count(2, 8).unwrap_err().contains("at most 1 pieces"));
        assert!(check_count(4, 25).is_ok() && check_count(5, 25).is_err());
    }

    #[test]
    fn piece_option_is_checked() {
        assert_eq!(
            PieceMode::parse_piece("2/5"),
            Ok(PieceMode::Piece { index: 2, count: 5 })
        );
        assert!(PieceMode::parse_piece("5/5").unwrap_err().contains("0..5"));
        assert!(PieceMode::parse_piece("0/0")
            .unwrap_err()
            .contains("at least 1"));
        assert!(PieceMode::parse_piece("x").unwrap_err().contains("K/N"));
    }
}
