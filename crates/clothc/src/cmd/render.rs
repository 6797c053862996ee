//! `clothc render SCENE [-o OUT] [--spp N] [--seed S] [--threads N] [--width W --height H]`
//! `clothc render BUNDLE [--lighting front|back|both | --scene SCENE [--material NAME]] [-o DIR] …`
//!
//! Given a compiled map bundle (`NAME.bundle`), renders it as it is: the precompute it needs
//! is taken from the stage cache (`out/cache/`) or computed into it, and the cloth is placed
//! in the built-in swatch scene (`clothc_pipeline::swatch`: a bolster and a standing panel
//! under a key light, a back light behind the panel, or both) or, with `--scene`, in that
//! scene file's cloth material. Output: `-o DIR` (default `out/NAME-swatch-LIGHTING/`) with
//! `image.exr`, `image.png`, the model report and the stage timings.
//!
//! Given a scene file, renders it (RON, see `clothc_render::scene`) to a linear HDR EXR
//! (with variance and sample-count channels when the scene's `film.variance`
//! is set) and an sRGB PNG preview next to it. Command-line values override the scene's film and integrator settings.
//! Ctrl-C stops early and still writes what is done (every pixel averaged over
//! the samples it got). Prints render time, samples/s and rays/s.
//!
//! A piece of a scene's render: `--samples A..B` renders only sample indices `A..B` of every
//! pixel, `--tile X,Y,W,H` only that window, `--piece` the whole as one piece; the output
//! (`-o`, default `out/<scene name>.piece-<A>-<B>-<X>-<Y>-<W>-<H>.exr`) is then a piece file
//! of exact per-pixel sums (`clothc_render::piece`), and `clothc merge` adds pieces into the
//! image this command writes without them, byte for byte. An interrupted piece is not written.

use super::CliError;
use clothc_render::{render, RenderOptions, Scene};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (.ron), or a compiled bundle directory (NAME.bundle) to render in a swatch scene.
    pub scene: PathBuf,
    /// Bundle only: the lights of the built-in swatch scene.
    #[arg(long, value_parser = ["front", "back", "both"])]
    pub lighting: Option<String>,
    /// Bundle only: put the bundle into this scene file's cloth material instead.
    #[arg(long = "scene", value_name = "SCENE")]
    pub in_scene: Option<PathBuf>,
    /// Bundle only, with --scene: which cloth material (default: the scene's only one).
    #[arg(long)]
    pub material: Option<String>,
    /// Bundle only: render with visibility and A_G off (V ≡ 1, A_G ≡ 1).
    #[arg(long)]
    pub no_shadowing: bool,
    /// Scene file: the output EXR path, with the PNG preview beside it (default
    /// `out/<scene name>.exr`). Bundle: the output directory, which gets image.exr, image.png,
    /// the model report and the timings (default `out/<bundle name>-swatch-<lighting>/`).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Samples per pixel (overrides the scene's `film.spp`).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Sampler seed (overrides `integrator.seed`).
    #[arg(long)]
    pub seed: Option<u32>,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Image width in pixels (with --height; overrides `film.width`).
    #[arg(long, requires = "height")]
    pub width: Option<u32>,
    /// Image height in pixels (with --width; overrides `film.height`).
    #[arg(long, requires = "width")]
    pub height: Option<u32>,
    /// Do not draw the progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Scene file: render only sample indices A..B of every pixel, as a piece (see `clothc merge`).
    #[arg(long, value_name = "A..B", value_parser = clothc_render::piece::parse_samples)]
    pub samples: Option<(u32, u32)>,
    /// Scene file: render only the window X,Y,W,H (pixels, top-left origin), as a piece.
    #[arg(long, value_name = "X,Y,W,H", value_parser = clothc_render::piece::Window::parse)]
    pub tile: Option<clothc_render::piece::Window>,
    /// Scene file: write the render as a piece even when it is whole (one piece of one).
    #[arg(long)]
    pub piece: bool,
}

fn output_paths(a: &Args) -> (PathBuf, PathBuf) {
    let exr = match &a.out {
        Some(p) if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) => p.clone(),
        Some(p) if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) => {
            p.with_extension("exr")
        }
        Some(p) => p.with_extension("exr"),
        None => {
            let stem = a
                .scene
                .file_stem()
                .map(|s| s.to_owned())
                .unwrap_or_else(|| "render".into());
            Path::new("out").join(stem).with_extension("exr")
        }
    };
    let png = exr.with_extension("png");
    (exr, png)
}

/// The content key a scene render's pieces carry: the scene text, the files it names, the
/// effective settings and the tool version.
pub fn scene_key(path: &Path, text: &str, s: &clothc_render::scene::Settings) -> String {
    let mut parts: Vec<Vec<u8>> = vec![
        b"render-scene".to_vec(),
        env!("CARGO_PKG_VERSION").as_bytes().to_vec(),
        text.as_bytes().to_vec(),
        format!("{s:?}").into_bytes(),
    ];
    parts.extend(clothc_render::scene::named_inputs(path, text));
    let refs: Vec<&[u8]> = parts.iter().map(|p| p.as_slice()).collect();
    clothc_bundle::input_hash(&refs)
}

fn piece_path(a: &Args, out: &clothc_render::RenderOutput) -> PathBuf {
    if let Some(p) = &a.out {
        return p.with_extension("exr");
    }
    let stem = a
        .scene
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "render".into());
    let (r, w) = (out.range, out.window);
    Path::new("out").join(format!(
        "{stem}.piece-{}-{}-{}-{}-{}-{}.exr",
        r.0, r.1, w.x, w.y, w.w, w.h
    ))
}

fn run_bundle(a: Args) -> Result<(), CliError> {
    if let Some(out) = a.out.as_deref().filter(|o| {
        o.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr") || e.eq_ignore_ascii_case("png"))
    }) {
        return Err(CliError(format!(
            "-o {}: rendering a bundle writes a directory (image.exr, image.png, report.txt, \
             timings); give a directory name such as `-o out/my-swatch`",
            out.display()
        )));
    }
    let o = clothc_pipeline::swatch::SwatchOptions {
        lighting: a
            .lighting
            .as_deref()
            .and_then(clothc_pipeline::swatch::Lighting::parse),
        scene: a.in_scene.clone(),
        material: a.material.clone(),
        output: a.out.clone(),
        cache: None,
        precompute: Default::default(),
        render: clothc_pipeline::spec::RenderSpec {
            spp: a.spp,
            width: a.width,
            height: a.height,
            seed: a.seed,
        },
        no_shadowing: a.no_shadowing,
    };
    let run = clothc_pipeline::RunOptions {
        force: false,
        spp: a.spp,
        threads: a.threads,
        verbose: true,
        cancel: Some(super::run::ctrl_c()),
        quality: None,
        ..Default::default()
    };
    let s = clothc_pipeline::swatch::render_bundle(&a.scene, &o, &run)
        .map_err(|e| CliError(e.to_string()))?;
    if s.cancelled {
        eprintln!("interrupted: the image is partial and was not cached");
    }
    Ok(())
}

pub fn run(a: Args) -> Result<(), CliError> {
    if a.scene.join("manifest.ron").is_file() {
        return run_bundle(a);
    }
    for (set, flag) in [
        (a.lighting.is_some(), "--lighting"),
        (a.in_scene.is_some(), "--scene"),
        (a.material.is_some(), "--material"),
        (a.no_shadowing, "--no-shadowing"),
    ] {
        if set {
            return Err(CliError(format!(
                "{flag} applies to rendering a compiled bundle, but {} is a scene file",
                a.scene.display()
            )));
        }
    }
    let as_piece = a.piece || a.samples.is_some() || a.tile.is_some();
    let scene = Scene::load(&a.scene).map_err(|e| CliError::from_error(&e))?;
    // The text the key hashes is read before rendering, beside the load.
    let text = if as_piece {
        clothc_bundle::limits::read_text_limited(
            &a.scene,
            clothc_bundle::limits::MAX_TEXT_FILE_BYTES,
            "a scene",
        )
        .map_err(|e| CliError(format!("{}: {e}", a.scene.display())))?
    } else {
        String::new()
    };
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // A second Ctrl-C while writing falls through to the default (exit).
        let _ = ctrlc::set_handler(move || {
            if c.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }
    let opts = RenderOptions {
        width: a.width,
        height: a.height,
        spp: a.spp,
        seed: a.seed,
        threads: a.threads,
        progress: !a.no_progress,
        cancel: Some(cancel),
        samples: a.samples,
        window: a.tile,
    };
    let out = render(&scene, &opts).map_err(|e| CliError::from_error(&e))?;
    if as_piece {
        if out.cancelled {
            return Err(CliError(
                "interrupted: no piece was written (a partial piece would leave the merge short of samples); run it again"
                    .into(),
            ));
        }
        let path = piece_path(&a, &out);
        out.piece(&scene_key(&a.scene, &text, &out.settings))
            .write(&path)
            .map_err(|e| CliError::from_error(&e))?;
        println!(
            "rendered samples {}..{} of {} in the window {} of {}x{} in {:.2} s: wrote the piece {}",
            out.range.0,
            out.range.1,
            out.settings.spp,
            out.window,
            out.settings.width,
            out.settings.height,
            out.elapsed.as_secs_f64(),
            path.display()
        );
        return Ok(());
    }
    let (exr, png) = output_paths(&a);
    out.film
        .write_exr(&exr, out.settings.variance)
        .map_err(|e| CliError::from_error(&e))?;
    out.film
        .write_png(&png, out.settings.exposure)
        .map_err(|e| CliError::from_error(&e))?;
    let s = &out.settings;
    if out.cancelled {
        eprintln!(
            "interrupted: wrote {} of {} samples",
            out.samples,
            s.width as u64 * s.height as u64 * s.spp as u64
        );
    }
    println!(
        "rendered {}x{} at {} spp in {:.2} s: {:.3} M samples/s, {:.2} M rays/s ({} camera/bounce + {} shadow)",
        s.width,
        s.height,
        s.spp,
        out.elapsed.as_secs_f64(),
        out.samples_per_sec() / 1e6,
        out.rays_per_sec() / 1e6,
        out.rays.closest,
        out.rays.shadow,
    );
    if out.nonfinite > 0 {
        println!("warning: {} non-finite samples were dropped", out.nonfinite);
    }
    println!("wrote {} and {}", exr.display(), png.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(out: Option<&str>) -> Args {
        Args {
            scene: "pipelines/scenes/sphere-on-plane.ron".into(),
            lighting: None,
            in_scene: None,
            material: None,
            no_shadowing: false,
            out: out.map(PathBuf::from),
            spp: None,
            seed: None,
            threads: 0,
            width: None,
            height: None,
            no_progress: true,
            samples: None,
            tile: None,
            piece: false,
        }
    }

    #[test]
    fn renders_a_small_scene_and_reports_bad_ones() {
        let dir = tempfile::tempdir().unwrap();
        let scene = dir.path().join("tiny.ron");
        std::fs::write(
            &scene,
            r#"Scene(
                camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
                film: (width: 64, height: 64, spp: 64, variance: true),
                materials: { "m": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },
                shapes: [ (shape: Sphere(radius: 1), material: "m") ],
                lights: [ Constant(radiance: (1, 1, 1)) ],
            )"#,
        )
        .unwrap();
        let mut a = args(Some(dir.path().join("o/tiny.exr").to_str().unwrap()));
        a.scene = scene.clone();
        (a.width, a.height, a.spp, a.threads) = (Some(6), Some(4), Some(2), 1);
        run(a).unwrap();
        assert!(dir.path().join("o/tiny.exr").is_file() && dir.path().join("o/tiny.png").is_file());
        std::fs::write(&scene, "Scene(camera: ()").unwrap();
        let mut a = args(None);
        a.scene = scene;
        let e = run(a).unwrap_err().to_string();
        assert!(e.starts_with("error: ") && e.contains("tiny.ron:1:"), "{e}");
    }

    #[test]
    fn output_paths_follow_the_scene_name_or_out() {
        assert_eq!(
            output_paths(&args(None)),
            (
                PathBuf::from("out/sphere-on-plane.exr"),
                PathBuf::from("out/sphere-on-plane.png")
            )
        );
        assert_eq!(
            output_paths(&args(Some("a/b.png"))),
            ("a/b.exr".into(), "a/b.png".into())
        );
        assert_eq!(
            output_paths(&args(Some("a/b.exr"))),
            ("a/b.exr".into(), "a/b.png".into())
        );
        assert_eq!(
            output_paths(&args(Some("a/b"))),
            ("a/b.exr".into(), "a/b.png".into())
        );
    }
}
