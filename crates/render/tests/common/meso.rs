//! Helpers of the meso-scale cloth tests (`cloth_meso.rs`, `cloth_data.rs`).

use clothc_bsdf::ClothParams;
use clothc_render::cloth::Cloth;
use clothc_render::material::{Material, ShadingContext};
use clothc_render::math::Frame;
use clothc_render::Scene;
use glam::{Vec2, Vec3};
use std::path::Path;

pub fn scene_at(dir: &Path, text: &str) -> Scene {
    Scene::from_str(text, &dir.join("scene.ron")).unwrap_or_else(|e| panic!("{e}"))
}

/// A scene of one cloth rectangle filling the view, lit by a point light in front and a
/// dimmer environment (seen through the cloth), with the material `mat`, an `n × n` film at
/// `spp` samples per pixel.
pub fn panel_scene(mat: &str, n: u32, spp: u32) -> String {
    format!(
        r#"Scene(
        camera: (from: (0.3, -0.4, 2.0), to: (0, 0, 0), fov: 30, fov_axis: X),
        film: (width: {n}, height: {n}, spp: {spp}),
        integrator: (max_depth: 6),
        materials: {{ "c": {mat} }},
        shapes: [ (shape: Rectangle(width: 6, height: 6), material: "c") ],
        lights: [ Point(position: (-1, 1, 2), intensity: (6, 6, 6)),
                  Constant(radiance: (0.3, 0.25, 0.2)) ],
    )"#
    )
}

pub fn load_err(dir: &Path, mat: &str) -> String {
    let text = format!(
        r#"Scene(camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
            film: (width: 4, height: 4, spp: 1),
            materials: {{ "c": {mat} }})"#
    );
    match Scene::from_str(&text, &dir.join("scene.ron")) {
        Ok(_) => panic!("{mat} loaded"),
        Err(e) => e.to_string(),
    }
}

pub fn cloth_of(s: &Scene, i: usize) -> Cloth {
    match &s.materials[i] {
        Material::Cloth(c) => c.clone(),
        _ => panic!("not cloth"),
    }
}

pub fn params(normal: Vec3) -> ClothParams {
    ClothParams {
        tangent: Vec3::new(0.6, 0.8, 0.0),
        normal,
        sigma: 0.3,
        thickness: 2.0,
        w: 0.6,
        k_rs: Vec3::new(0.5, 0.4, 0.3),
        k_rd: Vec3::new(0.3, 0.2, 0.1),
        k_ts: Vec3::new(0.2, 0.3, 0.4),
        k_td: Vec3::new(0.1, 0.2, 0.3),
        coverage: 1.0,
    }
}

/// A shading context at `uv` seen from local direction `wo` (frame = world axes).
pub fn ctx_at(uv: Vec2, wo: Vec3) -> ShadingContext {
    ShadingContext {
        p: Vec3::ZERO,
        uv,
        front: wo.z > 0.0,
        footprint: 0.0,
        dpdu_len: 1.0,
        u_level: 0.0,
        wo,
        frame: Frame::from_normal_tangent(Vec3::Z, Vec3::X),
        base: Frame::from_normal_tangent(Vec3::Z, Vec3::X),
    }
}

pub fn sphere_dirs(nz: usize, nphi: usize) -> Vec<Vec3> {
    let mut v = Vec::new();
    for i in 0..nz {
        let z = -1.0 + 2.0 * (i as f32 + 0.5) / nz as f32;
        let r = (1.0 - z * z).sqrt();
        for j in 0..nphi {
            let p = 2.0 * std::f32::consts::PI * (j as f32 + 0.5) / nphi as f32;
            v.push(Vec3::new(r * p.cos(), r * p.sin(), z));
        }
    }
    v
}

/// A cloth quad (`cloth` is the material's text) under an area light, rendered with MIS, BSDF
/// sampling only and light sampling only; the three must agree within noise.
pub fn assert_mis_consistent(dir: &Path, cloth: &str, what: &str) {
    let text = |strategy: &str| {
        format!(
            r#"Scene(
        camera: (from: (0, 2.5, 2.5), to: (0, 0, 0), fov: 30, fov_axis: X),
        film: (width: 6, height: 6, spp: 384),
        integrator: (max_depth: 2, strategy: {strategy}),
        materials: {{ "c": {cloth} }},
        shapes: [ (shape: Rectangle(width: 3, height: 3), material: "c", transform: [RotateX(-90)]) ],
        lights: [ Rectangle(width: 1.5, height: 1.5, radiance: (4, 4, 4),
                            transform: [RotateX(90), Translate((0.5, 1.5, 0))]) ],
    )"#
        )
    };
    assert_strategies_agree_in(dir, text, what);
}

/// The scene `text(strategy)` (loaded in `dir`) renders the same, within noise, with MIS,
/// BSDF sampling only and light sampling only ([`super::assert_strategies_agree`]).
pub fn assert_strategies_agree_in(dir: &Path, text: impl Fn(&str) -> String, what: &str) {
    let outs = super::render_strategies(|st| scene_at(dir, &text(st)));
    super::assert_strategies_agree(&outs, what, 0.01);
}
