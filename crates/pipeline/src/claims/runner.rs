//! Running the figure pipelines for [`super::check`]: each with the check's samples, size
//! and seeds into its own output directory, sabotaged when asked, and what the renders and
//! the compiled manifests give back ([`Renders`]).

use super::measure::Image;
use super::{ClaimsOptions, Sabotage, View};
use crate::run::{read_pipeline, run_spec, RunOptions};
use crate::spec::ClothModel;
use crate::Error;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One pipeline rendered with two seeds: per model the two images, and per fabric (scene
/// material) its compiled tile.
pub(super) struct Renders {
    pub(super) view: View,
    pub(super) images: BTreeMap<ClothModel, [Image; 2]>,
    pub(super) tiles: BTreeMap<String, Tile>,
}

/// What the compiled manifest says of a fabric's tile.
#[derive(Clone, Debug)]
pub(super) struct Tile {
    pub(super) mm: [f32; 2],
    /// The mean width of its yarns, mm.
    pub(super) yarn_mm: f32,
    /// The most plies of its yarns.
    pub(super) plies: u32,
    /// The weave's own repeat as a fraction of the tile `(u, v)`: the interlacement's
    /// smallest period over its size (a tile may hold several repeats, e.g. for ply twist).
    pub(super) weave: [f64; 2],
    /// The first yarn's diffuse albedo.
    pub(super) k_rd: [f64; 3],
}

/// The smallest periods (columns, rows) of an interlacement, as fractions of its size.
fn weave_repeat(rows: &[String]) -> [f64; 2] {
    let cells: Vec<Vec<char>> = rows.iter().map(|r| r.chars().collect()).collect();
    let (nr, nc) = (cells.len(), cells.first().map_or(0, |r| r.len()));
    if nr == 0 || nc == 0 || cells.iter().any(|r| r.len() != nc) {
        return [1.0, 1.0];
    }
    let cols = (1..=nc)
        .find(|&p| {
            nc % p == 0
                && cells
                    .iter()
                    .all(|r| (0..nc).all(|i| r[i] == r[(i + p) % nc]))
        })
        .unwrap_or(nc);
    let rws = (1..=nr)
        .find(|&p| nr % p == 0 && (0..nr).all(|i| cells[i] == cells[(i + p) % nr]))
        .unwrap_or(nr);
    [cols as f64 / nc as f64, rws as f64 / nr as f64]
}

impl Renders {
    pub(super) fn pair(&self, m: ClothModel) -> Result<&[Image; 2], Error> {
        self.images
            .get(&m)
            .ok_or_else(|| Error::Other(format!("the pipeline renders no {} image", m.name())))
    }
}

/// Runs the figure pipelines with the check's settings.
pub(super) struct Runner<'a> {
    opts: &'a ClaimsOptions,
    work: PathBuf,
}

impl<'a> Runner<'a> {
    pub(super) fn new(opts: &'a ClaimsOptions) -> Result<Runner<'a>, Error> {
        let work = match &opts.work {
            Some(w) => w.clone(),
            None => opts.pipelines.join("..").join("out").join("claims"),
        };
        let work = if work.is_absolute() {
            work
        } else {
            std::env::current_dir()
                .map_err(|e| Error::Other(format!("no current directory: {e}")))?
                .join(work)
        };
        Ok(Runner { opts, work })
    }

    pub(super) fn render(&self, file: &str, size: Option<u32>) -> Result<Renders, Error> {
        self.render_at(file, size, self.opts.spp, None)
    }

    /// [`Runner::render`] at `spp` samples per pixel instead of the check's, and only the
    /// pipeline's `models` among its own when given.
    pub(super) fn render_at(
        &self,
        file: &str,
        size: Option<u32>,
        spp: u32,
        models: Option<&[ClothModel]>,
    ) -> Result<Renders, Error> {
        let path = self.opts.pipelines.join(file);
        let base = read_pipeline(&path)?;
        let stem = file.trim_end_matches(".ron");
        let tag = sabotage_tag(self.opts.sabotage);
        let mut images: BTreeMap<ClothModel, Vec<Image>> = BTreeMap::new();
        let mut tiles = BTreeMap::new();
        let mut dims = None;
        for (k, &seed) in self.opts.seeds.iter().enumerate() {
            let mut spec = base.clone();
            spec.render.spp = Some(spp);
            if let Some(s) = size {
                spec.render.width = Some(s);
                spec.render.height = Some(s);
            }
            spec.render.seed = Some(seed);
            let out = self
                .work
                .join(format!("{stem}{tag}"))
                .join(format!("seed-{k}"));
            spec.output = Some(out.display().to_string());
            if let Some(c) = &self.opts.cache {
                spec.cache = Some(c.display().to_string());
            }
            if stem.starts_with("knit") {
                if let Some(r) = self.opts.knit_maps {
                    for f in spec.fabrics.values_mut() {
                        f.resolution = Some(r);
                    }
                }
            }
            if let Some(only) = models {
                spec.models.retain(|m| only.contains(m));
            }
            self.sabotage(&mut spec, &path, stem)?;
            let summary = run_spec(
                &spec,
                &path,
                &RunOptions {
                    spp: Some(spp),
                    threads: self.opts.threads,
                    verbose: self.opts.verbose,
                    ..RunOptions::default()
                },
            )?;
            if summary.cancelled {
                return Err(Error::Other(format!("{file}: the render was interrupted")));
            }
            for m in &summary.models {
                let img = Image::read(&m.image).map_err(Error::Render)?;
                dims = Some((img.width, img.height));
                images.entry(m.model).or_default().push(img);
            }
            for s in summary.stages.iter().filter(|s| s.stage == "compile") {
                let man = clothc_bundle::read_manifest(&s.path)
                    .map_err(|e| Error::Bundle(e.to_string()))?;
                let n = man.yarns.len().max(1) as f32;
                let yarn_mm = man.yarns.iter().map(|y| y.width_mm).sum::<f32>() / n;
                let k_rd = man
                    .yarns
                    .first()
                    .map_or([0.5; 3], |y| y.appearance.k_rd.map(|v| v as f64));
                tiles.insert(
                    s.name.clone(),
                    Tile {
                        mm: man.tile_mm,
                        yarn_mm,
                        plies: man.yarns.iter().map(|y| y.plies as u32).max().unwrap_or(1),
                        weave: weave_repeat(&man.interlacement),
                        k_rd,
                    },
                );
            }
        }
        let (w, h) = dims.ok_or_else(|| Error::Other(format!("{file} rendered no image")))?;
        let scene = crate::run::scene_path(&path, &base);
        let view = View::load(&scene, w, h).map_err(Error::Render)?;
        let images = images
            .into_iter()
            .filter_map(|(m, v)| <[Image; 2]>::try_from(v).ok().map(|p| (m, p)))
            .collect();
        Ok(Renders {
            view,
            images,
            tiles,
        })
    }

    /// Applies the sabotage, if any, to one pipeline's spec.
    fn sabotage(
        &self,
        spec: &mut crate::spec::PipelineSpec,
        pipeline: &Path,
        stem: &str,
    ) -> Result<(), Error> {
        let dir = pipeline.parent().unwrap_or(Path::new("."));
        match self.opts.sabotage {
            None => Ok(()),
            Some(Sabotage::NoShadowing) => {
                for f in spec.fabrics.values_mut() {
                    f.shadowing = Some(false);
                }
                Ok(())
            }
            Some(s) => {
                for f in spec.fabrics.values_mut() {
                    let Some(p) = f.pattern.clone() else { continue };
                    let src = dir.join(&p);
                    let text = std::fs::read_to_string(&src).map_err(|e| Error::Input {
                        file: src.display().to_string(),
                        field: String::new(),
                        msg: e.to_string(),
                    })?;
                    let text = match s {
                        Sabotage::NoTransmission => {
                            zero_tuples(&zero_tuples(&text, "k_ts"), "k_td")
                        }
                        Sabotage::OnePly if stem == "knit-3ply" => {
                            text.replace("plies: 3", "plies: 1")
                        }
                        _ => continue,
                    };
                    let dst = self
                        .work
                        .join(format!("sabotaged{tag}", tag = sabotage_tag(Some(s))))
                        .join(
                            Path::new(&p)
                                .file_name()
                                .unwrap_or(std::ffi::OsStr::new("pattern.ron")),
                        );
                    if let Some(d) = dst.parent() {
                        std::fs::create_dir_all(d).map_err(|e| Error::Output {
                            path: d.display().to_string(),
                            msg: e.to_string(),
                        })?;
                    }
                    crate::outputs::write_text(&dst, &text)?;
                    f.pattern = Some(dst.display().to_string());
                }
                Ok(())
            }
        }
    }
}

/// The suffix of a sabotaged run's directories (`""` for none).
fn sabotage_tag(s: Option<Sabotage>) -> String {
    match s {
        None => String::new(),
        Some(s) => format!("-sabotage-{s:?}").to_lowercase(),
    }
}

/// `text` with every `key: (a, b, c)` tuple replaced by `(0, 0, 0)`.
fn zero_tuples(text: &str, key: &str) -> String {
    let pat = format!("{key}:");
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(&pat) {
        out.push_str(&rest[..i + pat.len()]);
        rest = &rest[i + pat.len()..];
        let trimmed = rest.trim_start();
        if let (true, Some(end)) = (trimmed.starts_with('('), trimmed.find(')')) {
            out.push_str(" (0.0, 0.0, 0.0)");
            rest = &trimmed[end + 1..];
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weave_repeat_is_the_interlacement_s_smallest_period() {
        let rows = |r: &[&str]| r.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let plain = rows(&[".X.X.X", "X.X.X.", ".X.X.X", "X.X.X."]);
        assert_eq!(weave_repeat(&plain), [2.0 / 6.0, 0.5]);
        let twill = rows(&["XX..", ".XX.", "..XX", "X..X"]);
        assert_eq!(weave_repeat(&twill), [1.0, 1.0]);
        assert_eq!(weave_repeat(&rows(&["X.", "X"])), [1.0, 1.0]);
        assert_eq!(weave_repeat(&[]), [1.0, 1.0]);
    }

    #[test]
    fn zero_tuples_replaces_only_the_key() {
        let t = "a: (k_ts: (0.9, 0.8, 0.5), k_td:(0.4, 0.2, 0.1), k_rs: (1, 1, 1))";
        let z = zero_tuples(&zero_tuples(t, "k_ts"), "k_td");
        assert_eq!(
            z,
            "a: (k_ts: (0.0, 0.0, 0.0), k_td: (0.0, 0.0, 0.0), k_rs: (1, 1, 1))"
        );
        assert_eq!("plies".parse::<Sabotage>(), Ok(Sabotage::OnePly));
        assert!("x".parse::<Sabotage>().unwrap_err().contains("expected"));
    }
}
