//! The explicit reference (`model: Explicit`, `docs/model.md` section 4): flat maps agree
//! with the meso model, an analytic V-groove tile matches its derivation, the white furnace
//! neither creates nor loses light, renders are deterministic, bad scenes are refused.

mod common;
use clothc_bundle::Maps;
use common::bundles::{compile, flat_maps, write_flat_n, write_maps};
use common::meso::{load_err, panel_scene, params, scene_at};
use common::{assert_same_bytes_at_any_thread_count, assert_strategies_agree, image_mean, run};
use glam::Vec3;
use std::path::Path;

fn panel(mat: &str, spp: u32) -> String {
    panel_scene(mat, 16, spp)
}

/// Flat maps (constant heights, no gaps): the explicit reference and the meso estimator are
/// the same model, so their renders agree within noise, pixel by pixel, in both frames.
#[test]
fn flat_maps_render_as_the_meso_model() {
    let dir = tempfile::tempdir().unwrap();
    let front = params(Vec3::new(0.2, -0.1, 1.0).normalize());
    let back = params(Vec3::new(0.1, 0.3, -1.0).normalize());
    let mut maps = flat_maps(8, &front, &back);
    maps.front.height.fill(0.05);
    maps.back.height.fill(-0.05);
    write_maps(dir.path(), "flat", &maps, &front);
    let meso = panel(r#"Cloth(bundle: "flat.bundle", repeat: (40, 40))"#, 256);
    let outs: Vec<_> = [
        meso,
        panel(
            r#"Cloth(bundle: "flat.bundle", repeat: (40, 40), model: Explicit)"#,
            256,
        ),
        panel(
            r#"Cloth(bundle: "flat.bundle", repeat: (40, 40), model: Explicit, frame: Macro)"#,
            256,
        ),
    ]
    .iter()
    .map(|t| run(&scene_at(dir.path(), t), 2))
    .collect();
    assert_strategies_agree(
        &outs,
        "flat maps: meso, explicit local, explicit macro",
        0.01,
    );
}

/// A V-groove tile: heights `tan α · |x|` about each column's valley (piecewise linear, so
/// exactly the triangulated surface), diffuse albedo `ρ` (`w = 0`, opaque), single
/// scattering, a distant light at `β` from the normal across the grooves and the camera along
/// the normal. With `α + β < 90°` nothing is shadowed and the two walls give
/// `ρ E (cos(α − β) + cos(α + β)) / (2π)`; with `α = 45°`, `β = 60°` the wall facing away is
/// dark and the ridge shadows the lit wall near the valley: lit fraction
/// `2 − 2 tan α sin β / (cos β + tan α sin β)`.
#[test]
fn a_v_groove_tile_matches_its_derivation() {
    let dir = tempfile::tempdir().unwrap();
    for (alpha, beta) in [(30.0f32, 20.0f32), (45.0, 60.0)] {
        let (a, b) = (alpha.to_radians(), beta.to_radians());
        let n = 32u32;
        let mut p = params(Vec3::Z);
        p.k_rs = Vec3::ZERO;
        p.k_ts = Vec3::ZERO;
        p.k_td = Vec3::ZERO;
        p.k_rd = Vec3::splat(0.5);
        p.w = 0.0;
        p.thickness = 1e5;
        let mut maps: Maps = flat_maps(n, &p, &p);
        maps.tile_mm = [2.0, 2.0];
        let texel_mm = 2.0 / n as f32;
        for k in 0..(n * n) as usize {
            let i = (k as u32 % n) as f32;
            maps.front.height[k] = a.tan() * (i - n as f32 / 2.0).abs() * texel_mm;
            maps.back.height[k] = -1.0;
        }
        write_maps(dir.path(), "groove", &maps, &p);
        // World units are mm; the view spans exactly 8 tiles, the light is 1e5 mm away.
        let d = 1.0e5f32;
        let fov = 2.0 * (8.0f32 / 1000.0).atan().to_degrees();
        let text = format!(
            r#"Scene(
            camera: (from: (0.37, 0.21, 1000), to: (0.37, 0.21, 0), up: (0, 1, 0), fov: {fov},
                     fov_axis: X),
            film: (width: 32, height: 32, spp: 32),
            integrator: (max_depth: 1),
            materials: {{ "c": Cloth(bundle: "groove.bundle", scale_mm: (400, 400),
                                     model: Explicit) }},
            shapes: [ (shape: Rectangle(width: 400, height: 400), material: "c") ],
            lights: [ Point(position: ({}, 0, {}), intensity: ({e}, {e}, {e})) ],
        )"#,
            d * b.sin(),
            d * b.cos(),
            e = d * d,
        );
        let out = run(&scene_at(dir.path(), &text), 2);
        assert_eq!(out.nonfinite, 0);
        let (m, v) = image_mean(&out);
        let rho = 0.5;
        let want = if alpha + beta < 90.0 {
            rho * ((a - b).cos() + (a + b).cos()) / (2.0 * std::f32::consts::PI)
        } else {
            let lit = 2.0 - 2.0 * a.tan() * b.sin() / (b.cos() + a.tan() * b.sin());
            rho * 0.5 * lit * (a - b).cos() / std::f32::consts::PI
        };
        let z = (m.x - want) / v.x.sqrt();
        // The noise, plus 0.5 % for the camera's perspective (rays up to 0.46° off the axis).
        assert!(
            (m.x - want).abs() < 4.0 * v.x.sqrt() + 0.005 * want,
            "α {alpha}°, β {beta}°: mean {} vs derived {want} (z = {z})",
            m.x
        );
    }
}

/// The white furnace: with energy-conserving albedos (diffuse reflection plus transmission
/// 1, opaque slab, `w = 0`) every path ends in the environment with its weight intact, so
/// explicit cloth in the local frame renders the environment exactly, woven geometry, holes,
/// interreflection and crossing to the other side included: nothing created, nothing lost.
/// The specular slab loses what it would scatter more than once (SpongeCake's single
/// scattering, as in the meso model), so with `k_rs = k_ts = 1` it may only stay below.
#[test]
fn white_furnace_of_explicit_woven_cloth() {
    let dir = tempfile::tempdir().unwrap();
    for p in ["plain.ron", "sheer-plain.ron"] {
        compile(p, dir.path());
    }
    let diffuse = "k_rs: (0, 0, 0), k_ts: (0, 0, 0), k_rd: (0.5, 0.5, 0.5), \
                   k_td: (0.5, 0.5, 0.5), w: 0, thickness: 10000";
    let specular = "k_rs: (1, 1, 1), k_ts: (1, 1, 1), k_rd: (0, 0, 0), k_td: (0, 0, 0), \
                    sigma: 0.2";
    for (over, exact) in [(diffuse, true), (specular, false)] {
        let s = scene_at(
            dir.path(),
            &format!(
                r#"Scene(
            camera: (from: (0, -2, 3), to: (0, 0, 0), fov: 30, fov_axis: Y),
            film: (width: 12, height: 12, spp: 64),
            integrator: (max_depth: 200, rr_depth: 200),
            materials: {{
               "a": Cloth(bundle: "plain.bundle", repeat: (6, 6), model: Explicit,
                          overrides: ({over})),
               "b": Cloth(bundle: "sheer-plain.bundle", repeat: (5, 5), model: Explicit,
                          overrides: ({over})) }},
            shapes: [
                (shape: Rectangle(width: 1.2, height: 2), material: "a",
                 transform: [Translate((-0.6, 0, 0))]),
                (shape: Rectangle(width: 1.2, height: 2), material: "b",
                 transform: [RotateY(30), Translate((0.6, 0, 0))]),
            ],
            lights: [ Constant(radiance: (0.5, 0.5, 0.5)) ],
        )"#
            ),
        );
        let out = run(&s, 2);
        assert_eq!(out.nonfinite, 0);
        let env = 0.5f32;
        for (i, p) in out.film.pixels.iter().enumerate() {
            let (m, v) = (p.mean(), p.variance_of_mean());
            for c in 0..3 {
                let z = if v[c] > 0.0 {
                    (m[c] - env) / v[c].sqrt()
                } else {
                    (m[c] - env) * 1e5
                };
                let ok = if exact { z.abs() < 5.0 } else { z < 5.0 };
                assert!(ok, "{over}: pixel {i}: {m} vs env {env}, var {v}, z = {z}");
            }
        }
        let (m, v) = image_mean(&out);
        let z = (m - env) / v.map(f32::sqrt);
        if exact {
            assert!(z.abs().max_element() < 4.0, "image mean {m}, z = {z}");
        } else {
            assert!(
                z.max_element() < 4.0 && m.x > 0.3,
                "image mean {m}, z = {z}"
            );
        }
    }
}

#[test]
fn explicit_cloth_renders_identical_bytes_at_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    compile("sheer-plain.ron", dir.path());
    let s = scene_at(
        dir.path(),
        &panel(
            r#"Cloth(bundle: "sheer-plain.bundle", repeat: (8, 8), model: Explicit)"#,
            8,
        ),
    );
    assert_same_bytes_at_any_thread_count(&s);
}

fn shape_err(dir: &Path, mat: &str, shape: &str) -> String {
    let text = format!(
        r#"Scene(camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
            film: (width: 4, height: 4, spp: 1),
            materials: {{ "c": {mat} }}, shapes: [ {shape} ])"#
    );
    match clothc_render::Scene::from_str(&text, &dir.join("scene.ron")) {
        Ok(_) => panic!("{shape} loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn explicit_scenes_that_cannot_be_traced_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    write_flat_n(dir.path(), "flat", 4, &params(Vec3::Z), &params(-Vec3::Z));
    let m = r#"Cloth(bundle: "flat.bundle", model: Explicit)"#;
    let e = shape_err(
        dir.path(),
        m,
        r#"(shape: Sphere(radius: 1), material: "c")"#,
    );
    assert!(
        e.contains("shapes[0].shape") && e.contains("Rectangle"),
        "{e}"
    );
    let e = shape_err(
        dir.path(),
        m,
        r#"(shape: Rectangle(width: 1, height: 1), material: "c", flip_normals: true)"#,
    );
    assert!(e.contains("shapes[0].flip_normals"), "{e}");
    let e = load_err(
        dir.path(),
        r#"Cloth(bundle: "flat.bundle", model: Explicit, shadowing: false)"#,
    );
    assert!(
        e.contains(r#"materials["c"].shadowing"#) && e.contains("Explicit"),
        "{e}"
    );
    let e = load_err(dir.path(), r#"Cloth(bundle: "flat.bundle", frame: Macro)"#);
    assert!(e.contains(r#"materials["c"].frame"#), "{e}");
}
