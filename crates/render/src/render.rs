//! The render driver: tiles over a local rayon pool, in rounds of samples.
//!
//! The image is cut into 16×16 tiles, each with its own accumulation buffer.
//! Samples are taken in rounds (every tile gets the next few samples per
//! pixel, then the next round starts), so a cancelled render (Ctrl-C) still
//! covers the whole image at a lower sample count. Every pixel adds its samples
//! in sample-index order and every sample is a pure function of
//! `(pixel, index, dimension, seed)`, so the bytes written do not depend on
//! the number of threads. Tile buffers are copied into the film at the end.

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::exact::BLOCK;
use crate::film::{BlockAcc, Film, PixelAcc};
use crate::integrator::{radiance, RayStats};
use crate::piece::{Piece, PieceHeader, Window, PIECE_FORMAT, TOOL};
use crate::sampler::Sampler;
use crate::scene::{Scene, Settings};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

const TILE: u32 = 16;

/// Overrides and run options. `None` keeps the scene's value.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    pub seed: Option<u32>,
    /// Worker threads; 0 = all cores.
    pub threads: usize,
    /// Draw a progress bar on stderr.
    pub progress: bool,
    /// Set to stop after the tiles in flight; the result is then partial.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Only sample indices `A..B` of every pixel (a piece; default all, `0..spp`).
    pub samples: Option<(u32, u32)>,
    /// Only this window of the image (a piece; default the whole image).
    pub window: Option<Window>,
}

/// What a render produced and how it went.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// The window's pixels (the whole image unless a window was asked for).
    pub film: Film,
    /// Where the film lies in the image.
    pub window: Window,
    /// The sample indices rendered, `A..B`.
    pub range: (u32, u32),
    pub settings: Settings,
    pub elapsed: Duration,
    /// Camera samples that reached the film.
    pub samples: u64,
    /// Samples dropped because they were NaN or infinite.
    pub nonfinite: u64,
    pub rays: RayStats,
    /// True when the render stopped early.
    pub cancelled: bool,
}

impl RenderOutput {
    pub fn samples_per_sec(&self) -> f64 {
        self.samples as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    pub fn rays_per_sec(&self) -> f64 {
        (self.rays.closest + self.rays.shadow) as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    /// The render as a piece (`key`: the content hash of its inputs, see [`crate::piece`]).
    pub fn piece(&self, key: &str) -> Piece {
        let s = &self.settings;
        Piece {
            header: PieceHeader {
                format: PIECE_FORMAT,
                tool: TOOL.into(),
                key: key.into(),
                width: s.width,
                height: s.height,
                spp: s.spp,
                exposure: s.exposure,
                variance: s.variance,
                samples: self.range,
                window: self.window,
                nonfinite: self.nonfinite,
                closest: self.rays.closest,
                shadow: self.rays.shadow,
                seconds: self.elapsed.as_secs_f64(),
            },
            pixels: self.film.pixels.clone(),
        }
    }

    /// Whether this is the whole render (every sample of every pixel).
    pub fn is_whole(&self) -> bool {
        self.range == (0, self.settings.spp)
            && self.window == Window::full(self.settings.width, self.settings.height)
    }
}

struct Tile {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
    px: Vec<PixelAcc>,
    /// Each pixel's sums of its current block of samples.
    block: Vec<BlockAcc>,
    rays: RayStats,
    nonfinite: u64,
}

/// Adds a finite sample to its pixel; counts and drops a non-finite one.
#[inline]
fn accumulate(acc: &mut BlockAcc, c: crate::math::Rgb, nonfinite: &mut u64) {
    if c.is_finite() {
        acc.add(c);
    } else {
        *nonfinite += 1;
    }
}

/// What one round of one tile renders: samples `s0..s1` of each of its pixels.
struct TileJob<'a> {
    scene: &'a Scene,
    camera: &'a Camera,
    seed: u32,
    s0: u32,
    s1: u32,
    /// The end of the render's sample range (where the last block ends).
    last: u32,
}

/// Renders one round of a tile into its buffer, with the whole path tracer inlined into
/// this loop (`radiance` and the hot code under it are `#[inline(always)]`).
fn render_tile(job: &TileJob, t: &mut Tile) {
    let (scene, camera) = (job.scene, job.camera);
    let lens = camera.has_lens();
    for ty in 0..t.h {
        for tx in 0..t.w {
            let (px, py) = (t.x0 + tx, t.y0 + ty);
            let i = (ty * t.w + tx) as usize;
            let (acc, block) = (&mut t.px[i], &mut t.block[i]);
            let pixel = Sampler::new(px, py, job.s0, job.seed);
            for si in job.s0..job.s1 {
                let mut smp = pixel.with_index(si);
                let j = smp.next_2d();
                // A pinhole never reads the lens pair: skip computing it.
                let lens = if lens {
                    smp.next_2d()
                } else {
                    smp.skip_2d();
                    [0.5; 2]
                };
                let ray = camera.ray(px as f32 + j[0], py as f32 + j[1], lens);
                let c = radiance(scene, ray, camera.pixel_spread, &mut smp, &mut t.rays);
                accumulate(block, c, &mut t.nonfinite);
                if (si + 1).is_multiple_of(BLOCK) || si + 1 == job.last {
                    acc.add_block(block);
                    *block = BlockAcc::default();
                }
            }
        }
    }
}

/// Applies overrides to the scene's settings, checking their ranges.
pub fn effective_settings(scene: &Scene, o: &RenderOptions) -> Result<Settings> {
    let mut s = scene.settings.clone();
    if let Some(w) = o.width {
        s.width = w;
    }
    if let Some(h) = o.height {
        s.height = h;
    }
    if let Some(n) = o.spp {
        s.spp = n;
    }
    if let Some(seed) = o.seed {
        s.seed = seed;
    }
    if s.width == 0 || s.height == 0 || s.width > 32768 || s.height > 32768 {
        return Err(Error::Option {
            option: "width/height",
            msg: format!("must be 1..=32768, got {}x{}", s.width, s.height),
        });
    }
    if s.spp == 0 || s.spp > crate::exact::MAX_SPP {
        return Err(Error::Option {
            option: "spp",
            msg: if s.spp == 0 {
                "must be >= 1".into()
            } else {
                format!("must be at most {}, got {}", crate::exact::MAX_SPP, s.spp)
            },
        });
    }
    Ok(s)
}

/// Renders the scene.
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<RenderOutput> {
    let settings = effective_settings(scene, opts)?;
    let camera = scene
        .camera_for(settings.width, settings.height)
        .map_err(|msg| Error::Option {
            option: "camera",
            msg,
        })?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| Error::Option {
            option: "threads",
            msg: e.to_string(),
        })?;
    let win = opts
        .window
        .unwrap_or(Window::full(settings.width, settings.height));
    win.check(settings.width, settings.height)
        .map_err(|msg| Error::Option {
            option: "tile",
            msg,
        })?;
    let (first, last) = opts.samples.unwrap_or((0, settings.spp));
    if first >= last || last > settings.spp {
        return Err(Error::Option {
            option: "samples",
            msg: format!(
                "{first}..{last} is not a range of sample indices inside 0..{} (A < B <= spp)",
                settings.spp
            ),
        });
    }
    if !first.is_multiple_of(BLOCK) || (!last.is_multiple_of(BLOCK) && last != settings.spp) {
        return Err(Error::Option {
            option: "samples",
            msg: format!(
                "{first}..{last}: a piece starts and ends on a multiple of {BLOCK} samples (or ends at the spp, {}), so that its sums merge exactly (crate::exact)",
                settings.spp
            ),
        });
    }
    let (w, h) = (win.w, win.h);
    let mut tiles: Vec<Tile> = Vec::new();
    for y0 in (win.y..win.y + h).step_by(TILE as usize) {
        for x0 in (win.x..win.x + w).step_by(TILE as usize) {
            let (tw, th) = (TILE.min(win.x + w - x0), TILE.min(win.y + h - y0));
            tiles.push(Tile {
                x0,
                y0,
                w: tw,
                h: th,
                px: vec![PixelAcc::default(); (tw * th) as usize],
                block: vec![BlockAcc::default(); (tw * th) as usize],
                rays: RayStats::default(),
                nonfinite: 0,
            });
        }
    }
    let spp = settings.spp;
    let round = (spp / 8).clamp(1, 16);
    let total = w as u64 * h as u64 * (last - first) as u64;
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{wide_bar}] {percent}% {human_pos}/{human_len} samples {per_sec} ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let cancelled = || {
        opts.cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
    };
    let start = Instant::now();
    let mut was_cancelled = false;
    let mut s0 = first;
    while s0 < last {
        let s1 = (s0 + round).min(last);
        if cancelled() {
            was_cancelled = true;
            break;
        }
        pool.install(|| {
            tiles.par_iter_mut().for_each(|t| {
                if cancelled() {
                    return;
                }
                let job = TileJob {
                    scene,
                    camera: &camera,
                    seed: settings.seed,
                    s0,
                    s1,
                    last,
                };
                render_tile(&job, t);
                bar.inc((t.w * t.h * (s1 - s0)) as u64);
            })
        });
        s0 = s1;
    }
    was_cancelled |= cancelled();
    let elapsed = start.elapsed();
    bar.finish_and_clear();

    let mut film = Film::new(w, h);
    let mut rays = RayStats::default();
    let mut nonfinite = 0;
    for t in tiles.iter_mut() {
        // A cancelled render leaves blocks part-way: their samples count too.
        for (acc, b) in t.px.iter_mut().zip(&t.block) {
            acc.add_block(b);
        }
        for ty in 0..t.h {
            let row = ((t.y0 - win.y + ty) * w + t.x0 - win.x) as usize;
            film.pixels[row..row + t.w as usize]
                .copy_from_slice(&t.px[(ty * t.w) as usize..((ty + 1) * t.w) as usize]);
        }
        rays.add(&t.rays);
        nonfinite += t.nonfinite;
    }
    let samples = film.pixels.iter().map(|p| p.n as u64).sum();
    Ok(RenderOutput {
        film,
        window: win,
        range: (first, last),
        settings,
        elapsed,
        samples,
        nonfinite,
        rays,
        cancelled: was_cancelled,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;
    use std::path::Path;

    const SCENE: &str = r#"Scene(
        camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
        film: (width: 20, height: 12, spp: 8),
        materials: { "m": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },
        shapes: [ (shape: Sphere(radius: 1, segments: 16), material: "m") ],
        lights: [ Constant(radiance: (1, 1, 1)) ],
    )"#;

    #[test]
    fn non_finite_samples_are_counted_not_written() {
        let mut block = BlockAcc::default();
        let mut bad = 0;
        accumulate(&mut block, Rgb::new(1.0, f32::NAN, 0.0), &mut bad);
        accumulate(&mut block, Rgb::splat(f32::INFINITY), &mut bad);
        accumulate(&mut block, Rgb::splat(2.0), &mut bad);
        let mut acc = PixelAcc::default();
        acc.add_block(&block);
        assert_eq!((bad, acc.n), (2, 1));
        assert_eq!(acc.mean(), Rgb::splat(2.0));
    }

    #[test]
    fn overrides_apply_and_are_checked() {
        let scene = Scene::from_str(SCENE, Path::new("t.ron")).unwrap();
        let o = RenderOptions {
            width: Some(7),
            height: Some(5),
            spp: Some(2),
            threads: 1,
            ..Default::default()
        };
        let out = render(&scene, &o).unwrap();
        assert_eq!((out.film.width, out.film.height, out.samples), (7, 5, 70));
        assert!(out.rays.closest >= 70);
        let e = render(
            &scene,
            &RenderOptions {
                spp: Some(0),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "invalid render option spp: must be >= 1");
        let e = render(
            &scene,
            &RenderOptions {
                width: Some(0),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("width/height"), "{e}");
    }

    #[test]
    fn cancelled_render_returns_what_is_done() {
        let scene = Scene::from_str(SCENE, Path::new("t.ron")).unwrap();
        let cancel = Arc::new(AtomicBool::new(true));
        let o = RenderOptions {
            threads: 1,
            cancel: Some(cancel),
            ..Default::default()
        };
        let out = render(&scene, &o).unwrap();
        assert!(out.cancelled);
        assert_eq!(out.samples, 0);
        assert!(out
            .film
            .pixels
            .iter()
            .all(|p| p.n == 0 && p.mean() == Rgb::ZERO));
        // Pixels with samples are plain means even when rounds were cut short.
        let full = render(
            &scene,
            &RenderOptions {
                threads: 1,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(!full.cancelled && full.samples == 20 * 12 * 8);
    }
}
