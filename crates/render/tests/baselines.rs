//! The baseline cloth models in the renderer (`clothc_render::baseline`): every preset renders
//! without NaN, energy in a constant environment, BSDF-only / light-only / MIS agreement,
//! scene errors, and a pipeline's `ClothSource` replacing a `Cloth` material by a baseline.

mod common;
use common::{assert_strategies_agree, image_mean, render_strategies, scene};

use clothc_baselines::{Baseline, Model};
use clothc_render::material::{Bsdf, Material, ShadingContext};
use clothc_render::math::{Frame, Rgb};
use clothc_render::scene::ClothSource;
use clothc_render::{RenderOutput, Scene};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

const MODELS: [Model; 3] = [Model::Irawan, Model::Sadeghi, Model::Jin];

fn run(s: &Scene) -> RenderOutput {
    common::run(s, 2)
}

fn material(model: Model, preset: &str) -> String {
    format!(
        r#"Baseline(model: "{}", preset: "{preset}", repeat: (6, 6))"#,
        model.name()
    )
}

#[test]
fn every_preset_of_every_model_renders_without_nan() {
    for model in MODELS {
        for preset in model.presets() {
            let s = scene(&format!(
                r#"Scene(
                camera: (from: (0, 1.2, 3), to: (0, 0.3, 0), fov: 40, fov_axis: X),
                film: (width: 10, height: 8, spp: 4),
                materials: {{ "b": {}, "floor": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) }},
                shapes: [
                    (shape: Sphere(radius: 0.5), material: "b", transform: [Translate((0, 0.5, 0))]),
                    (shape: Rectangle(width: 2, height: 2), material: "b",
                     transform: [RotateX(-60), Translate((0.8, 0.5, -0.5))]),
                    (shape: Rectangle(width: 6, height: 6), material: "floor", transform: [RotateX(-90)]),
                ],
                lights: [
                    Sphere(center: (1, 2, 1), radius: 0.2, radiance: (50, 50, 50)),
                    Point(position: (-1, 2, 2), intensity: (3, 3, 3)),
                    Constant(radiance: (0.2, 0.2, 0.2)),
                ],
            )"#,
                material(model, preset)
            ));
            assert!(matches!(s.materials[0], Material::Baseline(_)));
            let out = run(&s);
            assert_eq!(out.nonfinite, 0, "{} {preset}", model.name());
            let (m, _) = image_mean(&out);
            assert!(
                m.is_finite() && m.min_element() > 0.0,
                "{} {preset}: {m}",
                model.name()
            );
        }
    }
}

/// A convex baseline sphere in a constant environment of radiance 1: every pixel is the
/// directional albedo (≤ 1) or the environment itself, so nothing may exceed 1 beyond noise.
#[test]
fn white_furnace_albedo_at_most_one() {
    let env = 1.0f32;
    for model in MODELS {
        for preset in model.presets() {
            let s = scene(&format!(
                r#"Scene(
                camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 45, fov_axis: X),
                film: (width: 8, height: 8, spp: 48),
                integrator: (max_depth: 8),
                materials: {{ "b": {} }},
                shapes: [ (shape: Sphere(radius: 1), material: "b") ],
                lights: [ Constant(radiance: ({env}, {env}, {env})) ],
            )"#,
                material(model, preset)
            ));
            let out = run(&s);
            assert_eq!(out.nonfinite, 0);
            for (i, p) in out.film.pixels.iter().enumerate() {
                let (m, v) = (p.mean(), p.variance_of_mean());
                for c in 0..3 {
                    let excess = m[c] - env;
                    assert!(
                        excess <= 1e-4 || excess <= 5.0 * v[c].sqrt(),
                        "{} {preset}: pixel {i} mean {m} above the environment (var {v})",
                        model.name()
                    );
                }
            }
            let (m, _) = image_mean(&out);
            assert!(
                m.max_element() <= env * 1.01,
                "{} {preset}: image mean {m}",
                model.name()
            );
        }
    }
}

/// BSDF sampling only, light sampling only and MIS give the same image within noise.
#[test]
fn mis_consistency() {
    for (model, preset) in [
        (Model::Irawan, "cotton-denim"),
        (Model::Irawan, "silk-charmeuse"),
        (Model::Sadeghi, "linen-plain"),
        (Model::Jin, "twill"),
    ] {
        let text = |strategy: &str| {
            format!(
                r#"Scene(
            camera: (from: (0, 2.5, 2.5), to: (0, 0, 0), fov: 30, fov_axis: X),
            film: (width: 6, height: 6, spp: 384),
            integrator: (max_depth: 2, strategy: {strategy}),
            materials: {{ "b": {} }},
            shapes: [ (shape: Rectangle(width: 3, height: 3), material: "b", transform: [RotateX(-90)]) ],
            lights: [ Rectangle(width: 1.5, height: 1.5, radiance: (4, 4, 4),
                                transform: [RotateX(90), Translate((0.5, 1.5, 0))]) ],
        )"#,
                material(model, preset)
            )
        };
        let outs = render_strategies(|st| scene(&text(st)));
        assert_strategies_agree(&outs, preset, 1e-3);
    }
}

fn ctx(uv: Vec2) -> ShadingContext {
    ShadingContext {
        p: Vec3::ZERO,
        uv,
        front: true,
        footprint: 0.0,
        dpdu_len: 1.0,
        u_level: 0.0,
        wo: Vec3::Z,
        frame: Frame::from_normal_tangent(Vec3::Z, Vec3::X),
        base: Frame::from_normal_tangent(Vec3::Z, Vec3::X),
    }
}

/// The renderer's BSDF is the model at `uv · repeat`, reflection only on both sides, with
/// sampling that agrees with eval and pdf and no lobe passing through.
#[test]
fn the_bsdf_is_the_model_at_the_tile_coordinate() {
    let s = scene(
        r#"Scene(camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
            film: (width: 2, height: 2, spp: 1),
            materials: { "b": Baseline(model: "irawan", preset: "cotton-denim", repeat: (3, 2)) })"#,
    );
    let Material::Baseline(bm) = &s.materials[0] else {
        panic!("not a baseline")
    };
    assert_eq!(bm.repeat, Vec2::new(3.0, 2.0));
    let reference = Baseline::preset(Model::Irawan, "cotton-denim").unwrap();
    let mat = &s.materials[0];
    assert!(!mat.has_pass_through() && !mat.is_cloth());
    let uv = Vec2::new(0.13, 0.71);
    let c = ctx(uv);
    assert_eq!(mat.pass_through(&c, Vec3::Z), Rgb::ZERO);
    let Some(b @ Bsdf::Baseline(_)) = mat.bsdf(&c) else {
        panic!("no baseline BSDF")
    };
    let st = uv * Vec2::new(3.0, 2.0);
    for wo in [
        Vec3::new(0.3, -0.2, 0.9).normalize(),
        Vec3::new(-0.6, 0.1, -0.4).normalize(),
    ] {
        for k in 0..64 {
            let u = [(k % 8) as f32 / 8.0 + 0.06, (k / 8) as f32 / 8.0 + 0.03];
            let Some(smp) = b.sample(wo, 0.37, u) else {
                continue;
            };
            assert!(!smp.delta && smp.wi.z * wo.z > 0.0, "reflection only");
            assert!((b.f(wo, smp.wi) - smp.f).abs().max_element() <= 1e-6);
            assert!((b.pdf(wo, smp.wi) - smp.pdf).abs() <= 1e-4 * smp.pdf.max(1.0));
            assert_eq!(b.f(wo, smp.wi), reference.eval(st, wo, smp.wi));
            let below = Vec3::new(smp.wi.x, smp.wi.y, -smp.wi.z);
            assert_eq!(b.f(wo, below), Rgb::ZERO);
        }
    }
}

fn err(text: &str) -> String {
    match Scene::from_str(text, Path::new("scenes/bad.ron")) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    }
}

fn with_material(m: &str) -> String {
    format!(
        r#"Scene(camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
            film: (width: 2, height: 2, spp: 1), materials: {{ "shirt": {m} }})"#
    )
}

#[test]
fn bad_input_names_the_file_and_field() {
    let e = err(&with_material(
        r#"Baseline(model: "irawan", preset: "cotton-denin")"#,
    ));
    assert!(
        e.starts_with("scenes/bad.ron: ")
            && e.contains("materials[\"shirt\"].preset")
            && e.contains("cotton-denin")
            && e.contains("cotton-denim")
            && e.contains("polyester-lining"),
        "{e}"
    );
    let e = err(&with_material(
        r#"Baseline(model: "marschner", preset: "cotton-denim")"#,
    ));
    assert!(
        e.contains("materials[\"shirt\"].model")
            && e.contains("marschner")
            && e.contains("irawan, sadeghi, jin"),
        "{e}"
    );
    let e = err(&with_material(
        r#"Baseline(model: "jin", preset: "twill", repeat: (2, 2), scale_mm: (10, 10))"#,
    ));
    assert!(
        e.contains("materials[\"shirt\"]") && e.contains("not both"),
        "{e}"
    );
    let e = err(&with_material(
        r#"Baseline(model: "jin", preset: "twill", scale_mm: (10, 10))"#,
    ));
    assert!(
        e.contains("materials[\"shirt\"].scale_mm") && e.contains("tile_mm"),
        "{e}"
    );
    let e = err(&with_material(
        r#"Baseline(model: "jin", preset: "twill", repeat: (2, 2), tile_mm: (1, 1))"#,
    ));
    assert!(e.contains("materials[\"shirt\"].tile_mm"), "{e}");
    let e = err(&with_material(
        r#"Baseline(model: "sadeghi", preset: "velvet", repeat: (0, 2))"#,
    ));
    assert!(e.contains("materials[\"shirt\"].repeat.0"), "{e}");
    let e = err(&with_material(
        r#"Baseline(model: "sadeghi", preset: "velvet", roughness: 2)"#,
    ));
    assert!(
        e.starts_with("scenes/bad.ron:2:") && e.contains("roughness"),
        "{e}"
    );
    let e = err(&with_material(r#"Baseline(model: "sadeghi")"#));
    assert!(e.contains("preset"), "{e}");
    // scale_mm with a tile size is fine: 300 mm over a 2 mm tile repeats 150 times.
    let s = scene(&with_material(
        r#"Baseline(model: "irawan", preset: "polyester-lining", scale_mm: (300, 200), tile_mm: (2, 4))"#,
    ));
    let Material::Baseline(b) = &s.materials[0] else {
        panic!()
    };
    assert_eq!(b.repeat, Vec2::new(150.0, 50.0));
}

fn lampshade_pattern() -> clothc_pattern::Loaded {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../patterns/lampshade-linen.ron");
    clothc_pattern::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// A pipeline replaces a `Cloth` material by a baseline converted from a pattern; the
/// material's own mapping is kept at the same physical scale (`scale_mm / tile_mm`, or
/// `repeat` compiled tiles per UV unit, each holding `bundle tile / baseline tile` weave tiles).
#[test]
fn a_cloth_source_baseline_replaces_the_cloth_material() {
    let loaded = lampshade_pattern();
    let text = |mapping: &str| {
        format!(
            r#"Scene(
        camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 30, fov_axis: X),
        film: (width: 8, height: 6, spp: 4),
        materials: {{ "shade": Cloth({mapping}, overrides: (sigma: 0.2)) }},
        shapes: [ (shape: Rectangle(width: 1.5, height: 1.5), material: "shade") ],
        lights: [ Rectangle(width: 1, height: 1, radiance: (5, 5, 5), transform: [Translate((0, 0, 2))]),
                  Rectangle(width: 1, height: 1, radiance: (5, 5, 5), transform: [RotateX(180), Translate((0, 0, -2))]),
                  Constant(radiance: (0.1, 0.1, 0.1)) ],
    )"#
        )
    };
    // Without a source the bundle is missing.
    let e = Scene::from_str(&text("repeat: (3, 4)"), Path::new("s.ron"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("materials[\"shade\"].bundle"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let bundle = common::bundles::compile_at("lampshade-linen.ron", dir.path(), 16);
    let bundle_tile = Vec2::from(clothc_bundle::read_manifest(&bundle).unwrap().tile_mm);
    for model in MODELS {
        let c = clothc_baselines::convert::from_pattern(&loaded, model)
            .unwrap_or_else(|e| panic!("{}: {e}", model.name()));
        let tile = c.tile_mm;
        let model_arc = Arc::new(c.baseline);
        let sources = HashMap::from([(
            "shade".to_string(),
            ClothSource {
                bundle: bundle.clone(),
                baseline: Some((model_arc.clone(), tile)),
                ..Default::default()
            },
        )]);
        for (mapping, want) in [
            (
                "repeat: (3, 4)",
                Vec2::new(3.0, 4.0) * bundle_tile / Vec2::from(tile),
            ),
            (
                "scale_mm: (100, 50)",
                Vec2::new(100.0 / tile[0], 50.0 / tile[1]),
            ),
        ] {
            let s = Scene::from_str_with(&text(mapping), Path::new("s.ron"), &sources)
                .unwrap_or_else(|e| panic!("{e}"));
            let Material::Baseline(b) = &s.materials[0] else {
                panic!("{}: not replaced", model.name())
            };
            assert!(Arc::ptr_eq(&b.model, &model_arc));
            assert!((b.repeat - want).abs().max_element() < 1e-4 * want.max_element());
            let report = s.cloth_report();
            assert!(
                report.len() == 1
                    && report[0].starts_with("baseline \"shade\": ")
                    && report[0].contains(model.name())
                    && report[0].contains("overrides"),
                "{report:?}"
            );
            let out = run(&s);
            assert_eq!(out.nonfinite, 0);
            let (m, _) = image_mean(&out);
            assert!(m.min_element() > 0.0, "{}: {m}", model.name());
        }
    }
}
