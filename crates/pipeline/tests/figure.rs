//! Pipelines with `models:` (clothc and the three baselines converted from the same pattern)
//! and the comparison figure (`clothc_pipeline::figure`), on tiny inputs: 16×12 px, 2 spp.

use clothc_pipeline::figure::make_figure;
use clothc_pipeline::spec::ClothModel;
use clothc_pipeline::{run_pipeline, RunOptions};
use std::path::{Path, PathBuf};

mod common;
use common::PATTERN;

fn scene(light_z: f32) -> String {
    format!(
        r#"Scene(
    camera: (from: (0, 0.6, 2), to: (0, 0, 0), fov: 30, fov_axis: X),
    film: (width: 16, height: 12, spp: 2),
    materials: {{ "cloth": Cloth(scale_mm: (200, 200)), "floor": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) }},
    shapes: [
        (shape: Rectangle(width: 1, height: 1), material: "cloth"),
        (shape: Rectangle(width: 4, height: 4), material: "floor", transform: [RotateX(-90), Translate((0, -0.5, 0))]),
    ],
    lights: [ Sphere(center: (0.5, 0.8, {light_z}), radius: 0.1, radiance: (40, 40, 40)),
              Constant(radiance: (0.1, 0.1, 0.1)) ],
)"#
    )
}

fn pipeline(scene: &str, out: &str, models: &str) -> String {
    format!(
        r#"Pipeline(
    scene: "{scene}",
    fabrics: {{ "cloth": (pattern: "pattern.ron") }},
    precompute: (azimuths: 8, ag_size: (4, 8), ag_texels: 8),
    output: "out/{out}",
    cache: "out/cache",
    models: {models},
)"#
    )
}

const ALL: &str = "[Clothc, Irawan, Jin, Sadeghi]";

struct Setup {
    _dir: tempfile::TempDir,
    root: PathBuf,
}

impl Setup {
    fn new() -> Setup {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        std::fs::write(root.join("pattern.ron"), PATTERN).unwrap();
        std::fs::write(root.join("front.ron"), scene(1.5)).unwrap();
        std::fs::write(root.join("back.ron"), scene(-1.5)).unwrap();
        std::fs::write(
            root.join("p-front.ron"),
            pipeline("front.ron", "front", ALL),
        )
        .unwrap();
        std::fs::write(root.join("p-back.ron"), pipeline("back.ron", "back", ALL)).unwrap();
        Setup { _dir: dir, root }
    }

    fn path(&self, p: &str) -> PathBuf {
        self.root.join(p)
    }
}

fn computed(s: &clothc_pipeline::RunSummary) -> Vec<String> {
    let mut c = s.computed();
    c.sort();
    c
}

#[test]
fn every_model_renders_into_its_own_directory_and_is_cached() {
    let s = Setup::new();
    let sum = run_pipeline(&s.path("p-front.ron"), &RunOptions::default()).unwrap();
    let out = s.path("out/front");
    let models: Vec<ClothModel> = sum.models.iter().map(|m| m.model).collect();
    assert_eq!(models, ClothModel::ALL);
    for m in ClothModel::ALL {
        for f in ["image.exr", "image.png", "render.key"] {
            assert!(out.join(m.name()).join(f).is_file(), "{}/{f}", m.name());
        }
    }
    assert!(
        !out.join("image.exr").exists(),
        "several models: no top-level image"
    );
    assert_eq!(sum.image, out.join("clothc/image.exr"));
    let c = computed(&sum);
    for m in ["clothc", "irawan", "jin", "sadeghi"] {
        assert!(c.contains(&format!("render p-front/{m}")), "{c:?}");
    }
    // The keys differ per model, the images too.
    let key = |m: &str| std::fs::read_to_string(out.join(m).join("render.key")).unwrap();
    assert_ne!(key("irawan"), key("jin"));
    assert_ne!(key("clothc"), key("sadeghi"));
    let png = |m: &str| std::fs::read(out.join(m).join("image.png")).unwrap();
    assert_ne!(png("irawan"), png("clothc"));
    // The report has the converter's notes per model; the timings one row per model.
    let report = std::fs::read_to_string(out.join("report.txt")).unwrap();
    for m in [
        "model irawan:",
        "model jin:",
        "model sadeghi:",
        "model clothc:",
    ] {
        assert!(report.contains(m), "{m}: {report}");
    }
    assert!(
        report.contains("baseline \"cloth\": irawan") && report.contains("cloth \"cloth\""),
        "{report}"
    );
    let irawan_notes = &sum.models[1].notes;
    assert!(!irawan_notes.is_empty());
    assert!(report.contains(irawan_notes[0].split_once(": ").unwrap().1));
    let t = std::fs::read_to_string(out.join("timings.md")).unwrap();
    assert!(t.contains("| model |"), "{t}");
    assert_eq!(t.matches("| p-front |").count(), 4, "{t}");
    assert!(t.contains("| p-front | irawan | — | — | — |"), "{t}");
    // Nothing changed: nothing is computed. A new seed renders every model again.
    let again = run_pipeline(&s.path("p-front.ron"), &RunOptions::default()).unwrap();
    assert!(computed(&again).is_empty(), "{:?}", computed(&again));
    let text =
        pipeline("front.ron", "front", ALL).replace("models:", "render: (seed: 3),\n    models:");
    std::fs::write(s.path("p-front.ron"), text).unwrap();
    let c = computed(&run_pipeline(&s.path("p-front.ron"), &RunOptions::default()).unwrap());
    assert_eq!(c.len(), 4, "{c:?}");
    assert!(c.iter().all(|x| x.starts_with("render ")), "{c:?}");
}

#[test]
fn baselines_only_skip_the_precompute() {
    let s = Setup::new();
    std::fs::write(
        s.path("p.ron"),
        pipeline("front.ron", "only", "[Jin, Irawan]"),
    )
    .unwrap();
    let sum = run_pipeline(&s.path("p.ron"), &RunOptions::default()).unwrap();
    let c = computed(&sum);
    assert!(!c.iter().any(|x| x.starts_with("precompute")), "{c:?}");
    assert!(s.path("out/only/jin/image.png").is_file());
    assert_eq!(sum.models[0].model, ClothModel::Jin);
    let t = std::fs::read_to_string(s.path("out/only/timings.md")).unwrap();
    assert!(!t.contains("clothc"), "{t}");
}

#[test]
fn a_bundle_fabric_cannot_be_converted() {
    let s = Setup::new();
    std::fs::write(
        s.path("p.ron"),
        r#"Pipeline(scene: "front.ron", fabrics: { "cloth": (bundle: "x.bundle") },
           models: [Clothc, Sadeghi])"#,
    )
    .unwrap();
    let e = run_pipeline(&s.path("p.ron"), &RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("p.ron")
            && e.contains("fabrics[\"cloth\"].bundle")
            && e.contains("sadeghi")
            && e.contains("pattern"),
        "{e}"
    );
}

fn rgb(img: &image::RgbImage, x: u32, y: u32) -> [u8; 3] {
    img.get_pixel(x, y).0
}

#[test]
fn the_figure_is_a_labelled_grid_with_timing_tables() {
    let s = Setup::new();
    let out = s.path("fig/lamp.png");
    let pipelines = [s.path("p-front.ron"), s.path("p-back.ron")];
    let f = make_figure(&out, &pipelines, &RunOptions::default()).unwrap();
    assert!(f.png.is_file() && f.markdown.is_file() && f.csv.is_file());
    assert_eq!(f.markdown, s.path("fig/lamp.md"));
    let grid = image::open(&out).unwrap().to_rgb8();
    // Two columns wider than their labels' text, four rows of 12 px images.
    let (pad, line, label_w) = (6, 12, 8 * "Ours (clothc)".len() as u32);
    let col_w = 8 * "render 0.00 s".len() as u32;
    assert!(grid.width() >= pad + label_w + pad + 2 * (col_w + pad));
    assert_eq!(grid.height(), pad + line + 4 * (12 + line + pad) + pad);
    // Each cell is the model's image, pixel for pixel.
    let x0 = pad + label_w + pad;
    for (c, name) in ["front", "back"].iter().enumerate() {
        let col_x = x0 + c as u32 * (grid.width() - x0) / 2;
        for (r, m) in ["clothc", "irawan", "jin", "sadeghi"].iter().enumerate() {
            let img = image::open(s.path(&format!("out/{name}/{m}/image.png")))
                .unwrap()
                .to_rgb8();
            assert_eq!((img.width(), img.height()), (16, 12));
            let y0 = pad + line + r as u32 * (12 + line + pad);
            for (x, y) in [(0, 0), (7, 5), (15, 11)] {
                assert_eq!(
                    rgb(&grid, col_x + x, y0 + y),
                    rgb(&img, x, y),
                    "{name}/{m} at {x},{y}"
                );
            }
        }
    }
    // Labels are drawn: the row-label strip and the header are not all background.
    let lit = |xs: std::ops::Range<u32>, ys: std::ops::Range<u32>| {
        xs.flat_map(|x| ys.clone().map(move |y| (x, y)))
            .filter(|&(x, y)| rgb(&grid, x, y) != [24, 24, 24])
            .count()
    };
    assert!(lit(pad..pad + label_w, pad + line..grid.height()) > 40);
    assert!(lit(x0..grid.width(), 0..pad + line) > 40);
    // Tables: one row per pipeline, clothc's precompute and every model's render time.
    let md = std::fs::read_to_string(&f.markdown).unwrap();
    assert!(
        md.starts_with(
            "| pipeline | Pre (A_G) | Pre (V) | Ours (clothc) render | Irawan render | Jin render | Sadeghi render |"
        ),
        "{md}"
    );
    assert!(
        md.contains("| p-front |") && md.contains("| p-back |"),
        "{md}"
    );
    let csv = std::fs::read_to_string(&f.csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "pipeline,pre_ag_s,pre_v_s,clothc_render_s,irawan_render_s,jin_render_s,sadeghi_render_s"
    );
    assert_eq!(lines.len(), 3, "{csv}");
    for l in &lines[1..] {
        let cols: Vec<&str> = l.split(',').collect();
        assert_eq!(cols.len(), 7, "{l}");
        assert!(
            cols[1..]
                .iter()
                .all(|c| c.parse::<f64>().is_ok_and(|x| x >= 0.0)),
            "{l}"
        );
    }
    // From the cache the second time, and the same grid.
    let f2 = make_figure(&out, &pipelines, &RunOptions::default()).unwrap();
    assert!(f2.runs.iter().all(|(_, r)| r.computed().is_empty()));
    assert_eq!(image::open(&out).unwrap().to_rgb8(), grid);
    // Not a PNG path: an error before anything runs.
    let e = make_figure(Path::new("fig.jpg"), &pipelines, &RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains(".png"), "{e}");
}

/// The shipped comparison pipelines are the lamp pipelines with all four models.
#[test]
fn the_comparison_pipelines_are_the_lamp_pipelines_with_every_model() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../pipelines");
    for l in ["sharp-front", "sharp-back", "smooth-front"] {
        let lamp = clothc_pipeline::run::read_pipeline(&dir.join(format!("lamp-{l}.ron"))).unwrap();
        let cmp = clothc_pipeline::run::read_pipeline(&dir.join(format!("compare-lamp-{l}.ron")))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(cmp.models, ClothModel::ALL);
        assert_eq!(
            clothc_pipeline::spec::PipelineSpec {
                models: lamp.models.clone(),
                ..cmp
            },
            lamp
        );
    }
}
