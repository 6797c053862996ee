//! The `Cloth` material (first step: micro BSDF at the hit texel, `V ≡ 1`, `A_G ≡ 1`):
//! reduction to `ClothBsdf`, texel mapping, white furnace, MIS consistency, transmission
//! and bad input. Bundles are compiled into temp dirs at 32×32 (never from `out/`).

mod common;
use clothc_bsdf::{ClothBsdf, ClothParams};
use clothc_render::cloth::{Cloth, ClothMaps, ClothSurface, Overrides};
use clothc_render::material::{Bsdf, Material, ShadingContext};
use clothc_render::math::{Frame, Rgb};
use clothc_render::Scene;
use common::bundles::*;
use common::meso::{assert_mis_consistent, load_err};
use common::*;
use glam::{Vec2, Vec3};
use std::path::Path;
use std::sync::Arc;

fn scene_at(dir: &Path, text: &str) -> Scene {
    Scene::from_str(text, &dir.join("scene.ron")).unwrap_or_else(|e| panic!("{e}"))
}

fn front_params() -> ClothParams {
    ClothParams {
        tangent: Vec3::new(0.6, 0.8, 0.0),
        normal: Vec3::Z,
        sigma: 0.2,
        thickness: 2.0,
        w: 0.6,
        k_rs: Vec3::new(0.5, 0.4, 0.3),
        k_rd: Vec3::new(0.3, 0.2, 0.1),
        k_ts: Vec3::new(0.2, 0.3, 0.4),
        k_td: Vec3::new(0.1, 0.2, 0.3),
        coverage: 1.0,
    }
}

fn back_params() -> ClothParams {
    ClothParams {
        tangent: Vec3::new(0.0, 1.0, 0.0),
        normal: -Vec3::Z,
        sigma: 0.5,
        thickness: 1.0,
        w: 0.3,
        k_rs: Vec3::new(0.2, 0.2, 0.6),
        k_rd: Vec3::new(0.4, 0.1, 0.1),
        k_ts: Vec3::new(0.3, 0.1, 0.2),
        k_td: Vec3::new(0.2, 0.2, 0.1),
        coverage: 1.0,
    }
}

fn ctx(uv: Vec2, front: bool) -> ShadingContext {
    ShadingContext {
        p: Vec3::ZERO,
        uv,
        front,
        footprint: 0.0,
        dpdu_len: 1.0,
        u_level: 0.0,
        wo: if front { Vec3::Z } else { -Vec3::Z },
        frame: Frame::from_normal_tangent(Vec3::Z, Vec3::X),
        base: Frame::from_normal_tangent(Vec3::Z, Vec3::X),
    }
}

fn sphere_dirs(nz: usize, nphi: usize) -> Vec<Vec3> {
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

/// (a) Flat, fully covered maps: at any hit the material's eval equals `ClothBsdf` with the
/// same parameters exactly, on the front (front maps) and on the back (back maps); the pass-
/// through weight is the BSDF's delta transmittance; `pdf` is the non-delta mixture
/// conditioned on not passing (integrates to 1), and `sample` agrees with eval and pdf.
#[test]
fn flat_maps_reduce_to_the_micro_bsdf() {
    let dir = tempfile::tempdir().unwrap();
    write_flat(dir.path(), "flat", &front_params(), &back_params());
    let s = scene_at(
        dir.path(),
        r#"Scene(camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
            film: (width: 4, height: 4, spp: 1),
            materials: { "c": Cloth(bundle: "flat.bundle", repeat: (3, 2)) })"#,
    );
    let mat = &s.materials[0];
    assert!(matches!(mat, Material::Cloth(_)));
    let dirs = sphere_dirs(60, 120);
    for (front, p) in [(true, front_params()), (false, back_params())] {
        let want = ClothBsdf::new(&p);
        for uv in [
            Vec2::new(0.1, 0.2),
            Vec2::new(0.77, 0.93),
            Vec2::new(-1.3, 4.1),
        ] {
            let c = ctx(uv, front);
            let Some(Bsdf::Cloth(got)) = mat.bsdf(&c) else {
                panic!("no cloth BSDF")
            };
            assert_eq!(got.micro, want, "same BSDF on side front={front}");
            assert_eq!((got.weight, got.vis), (1.0, None), "no shadowing data");
            let b = Bsdf::Cloth(got);
            let side = if front { 1.0 } else { -1.0 };
            for wo in [
                Vec3::new(0.3, -0.2, 0.9 * side).normalize(),
                Vec3::new(-0.7, 0.1, 0.3 * side).normalize(),
            ] {
                // Straight-through weight.
                let tau = mat.pass_through(&c, c.frame.to_world(wo));
                assert_eq!(tau, Rgb::splat(want.delta_transmittance(wo)));
                let mut pdf_total = 0.0f64;
                let mut albedo = Rgb::ZERO;
                for &wi in &dirs {
                    assert_eq!(b.f(wo, wi), want.eval(wo, wi), "eval {wo} {wi}");
                    let pdf = b.pdf(wo, wi);
                    assert!(pdf >= 0.0 && pdf.is_finite());
                    assert!(pdf >= want.pdf(wo, wi), "conditioned pdf >= mixture pdf");
                    pdf_total += pdf as f64;
                    albedo += want.eval(wo, wi) * wi.z.abs();
                }
                let cell = 4.0 * std::f64::consts::PI / dirs.len() as f64;
                let pdf_total = pdf_total * cell;
                assert!((pdf_total - 1.0).abs() < 0.02, "∫pdf = {pdf_total}");
                albedo *= cell as f32;
                // Sampling: f and pdf match eval and pdf, and E[f cos / pdf] = ∫ f cos.
                let n = 20_000;
                let mut est = Rgb::ZERO;
                for k in 0..n {
                    let uc = ((k * 7919) % n) as f32 / n as f32;
                    let u = [
                        ((k % 141) as f32 + 0.5) / 141.0,
                        ((k / 141) as f32 + 0.5) / 142.0,
                    ];
                    let Some(smp) = b.sample(wo, uc, u) else {
                        continue;
                    };
                    assert!(
                        !smp.delta,
                        "the delta lobe is the pass-through, not sampled"
                    );
                    assert_eq!(smp.f, want.eval(wo, smp.wi));
                    let pdf = b.pdf(wo, smp.wi);
                    assert!((smp.pdf - pdf).abs() <= 1e-4 * pdf, "{} vs {pdf}", smp.pdf);
                    est += smp.f * smp.wi.z.abs() / smp.pdf;
                }
                est /= n as f32;
                assert!(
                    (est - albedo).abs().max_element() < 0.02 * albedo.max_element() + 1e-3,
                    "sampled albedo {est} vs quadrature {albedo} (front={front}, wo={wo})"
                );
            }
        }
    }
}

/// Texel lookup: `i = ⌊s N⌋`, `j = N − 1 − ⌊t N⌋` (row 0 at the top), periodic, with the
/// tile repeated `repeat` times per UV unit; gaps give no BSDF and full pass-through.
#[test]
fn texel_mapping_follows_the_bundle_convention() {
    let n = 4u32;
    let mut maps = flat_maps(n, &front_params(), &back_params());
    // sigma encodes the texel index; texel 5 is a gap.
    for k in 0..(n * n) as usize {
        maps.front.params[k][0] = 0.01 * (k + 1) as f32;
        maps.back.params[k][0] = 0.5 + 0.01 * (k + 1) as f32;
    }
    maps.front.id[5] = 0;
    maps.front.coverage[5] = 0.0;
    let cm = Arc::new(ClothMaps::new("t", &maps));
    let cloth = Cloth {
        maps: cm,
        repeat: Vec2::new(2.0, 1.0),
        overrides: Overrides::default(),
        shadowing: false,
        mip: true,
        model: Default::default(),
    };
    let sigma_at = |uv: Vec2, front: bool| cloth.params_at(uv, front).map(|p| p.sigma);
    let texel = |i: usize, j: usize| 0.01 * (j * n as usize + i + 1) as f32;
    // u = 0.05 → s = 0.1 → i = 0; v = 0.9 → j = 0 (top row).
    assert_eq!(sigma_at(Vec2::new(0.05, 0.9), true), Some(texel(0, 0)));
    // v = 0.1 → bottom row j = 3; u = 0.45 → s = 0.9 → i = 3.
    assert_eq!(sigma_at(Vec2::new(0.45, 0.1), true), Some(texel(3, 3)));
    // Periodic: s = 1.1 wraps to 0.1, t = −0.1 to 0.9.
    assert_eq!(sigma_at(Vec2::new(0.55, -0.1), true), Some(texel(0, 0)));
    // The back maps on the back side, same texel grid.
    assert_eq!(
        sigma_at(Vec2::new(0.05, 0.9), false),
        Some(0.5 + texel(0, 0))
    );
    // Texel 5 = (i 1, j 1): s ∈ [0.25, 0.5), t ∈ [0.5, 0.75).
    assert_eq!(sigma_at(Vec2::new(0.3 / 2.0, 0.6), true), None);
    let mat = Material::Cloth(cloth.clone());
    let c = ctx(Vec2::new(0.15, 0.6), true);
    assert!(mat.bsdf(&c).is_none());
    assert_eq!(mat.pass_through(&c, Vec3::new(0.0, 0.6, 0.8)), Rgb::ONE);
    // Overrides replace the yarn texels' values only.
    let over = Cloth {
        overrides: Overrides {
            sigma: Some(0.9),
            k_rd: Some(Rgb::splat(0.25)),
            ..Default::default()
        },
        ..cloth
    };
    let p = over.params_at(Vec2::new(0.05, 0.9), true).unwrap();
    assert_eq!((p.sigma, p.k_rd), (0.9, Rgb::splat(0.25)));
    assert_eq!(p.k_rs, front_params().k_rs);
    assert!(over.params_at(Vec2::new(0.15, 0.6), true).is_none());
}

/// A flat, thick (no straight-through light) cloth floor under a point light, with a
/// rotated fiber tangent: one bounce gives exactly `f(wo, wi) cos I / r²` in the cloth
/// frame `x = dP/du`, `y = +v`, `z = n` (here world `x`, `−z`, `y`).
#[test]
fn flat_cloth_under_point_light_matches_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let p = ClothParams {
        thickness: 1e3,
        ..front_params()
    };
    write_flat(dir.path(), "flat", &p, &back_params());
    let s = scene_at(
        dir.path(),
        r#"Scene(camera: (from: (0, 3, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
            film: (width: 4, height: 4, spp: 1), integrator: (max_depth: 1),
            materials: { "c": Cloth(bundle: "flat.bundle", repeat: (5, 5)) },
            shapes: [ (shape: Rectangle(width: 20, height: 20), material: "c", transform: [RotateX(-90)]) ],
            lights: [ Point(position: (0.5, 2, -0.25), intensity: (10, 20, 30)) ])"#,
    );
    let b = ClothBsdf::new(&p);
    let light = Vec3::new(0.5, 2.0, -0.25);
    let eye = Vec3::new(0.0, 3.0, 3.0);
    // World → cloth frame.
    let to_cloth = |w: Vec3| Vec3::new(w.x, -w.z, w.y);
    for x in [
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 0.5),
        Vec3::new(-2.0, 0.0, -1.0),
    ] {
        let d = light - x;
        let wi = to_cloth(d.normalize());
        let wo = to_cloth((eye - x).normalize());
        let expect = b.eval(wo, wi) * wi.z * Rgb::new(10.0, 20.0, 30.0) / d.length_squared();
        let (got, _) = trace(&s, eye, x - eye, 4);
        assert_close(got, expect, 2e-3, &format!("point {x}"));
    }
}

fn furnace_check(s: &Scene, env: f32, exact: bool) {
    let out = run(s, 2);
    assert_eq!(out.nonfinite, 0);
    let mut total = 0.0f64;
    for (i, p) in out.film.pixels.iter().enumerate() {
        let (m, v) = (p.mean(), p.variance_of_mean());
        for c in 0..3 {
            total += m[c] as f64;
            let z = if v[c] == 0.0 {
                if (m[c] - env).abs() < 1e-5 {
                    0.0
                } else {
                    f32::INFINITY.copysign(m[c] - env)
                }
            } else {
                (m[c] - env) / v[c].sqrt()
            };
            assert!(
                z < 5.0,
                "pixel {i}: mean {m} above env {env}, var {v}, z = {z}"
            );
            if exact {
                assert!(
                    z > -5.0,
                    "pixel {i}: mean {m} below env {env}, var {v}, z = {z}"
                );
            }
        }
    }
    let avg = total / (3 * out.film.pixels.len()) as f64;
    assert!(avg <= env as f64 * 1.01, "image mean {avg} > {env}");
    if exact {
        assert!(
            (avg - env as f64).abs() < 0.01 * env as f64,
            "image mean {avg}"
        );
    }
}

/// (b) White furnace. The micro BSDF conserves energy when the slab's albedos are at most
/// 1 (`k_rs = k_ts = 1`, no diffuse) or when the diffuse pair sums to at most 1 and the slab
/// lets nothing through unscattered (thick yarn); with every albedo 1 it does *not* (the
/// four lobes are summed; see docs/model.md). With flat maps and `k_rd + k_td = 1` the
/// furnace is exact; with the woven and sheer bundles (tilted ply normals, gaps) it is ≤.
#[test]
fn white_furnace() {
    let dir = tempfile::tempdir().unwrap();
    compile("plain.ron", dir.path());
    compile("sheer-plain.ron", dir.path());
    let white_diffuse = ClothParams {
        k_rs: Rgb::ZERO,
        k_ts: Rgb::ZERO,
        k_rd: Rgb::splat(0.6),
        k_td: Rgb::splat(0.4),
        thickness: 1e4,
        ..front_params()
    };
    let back = ClothParams {
        normal: -Vec3::Z,
        ..white_diffuse
    };
    write_flat(dir.path(), "flat", &white_diffuse, &back);
    let text = |mats: &str| {
        format!(
            r#"Scene(
        camera: (from: (0, 0, 4), to: (0, 0, 0), fov: 45, fov_axis: Y),
        film: (width: 12, height: 12, spp: 48),
        integrator: (max_depth: 12),
        materials: {{ {mats} }},
        shapes: [
            (shape: Sphere(radius: 1), material: "a", transform: [Translate((-0.6, 0, 0))]),
            (shape: Rectangle(width: 1, height: 1.5), material: "b",
             transform: [RotateY(60), Translate((1.0, 0, 0.5))]),
            (shape: Rectangle(width: 3, height: 3), material: "c", transform: [Translate((0, 0, 2))]),
        ],
        lights: [ Constant(radiance: (0.5, 0.5, 0.5)) ],
    )"#
        )
    };
    // Exact: flat maps, diffuse pair summing to 1, no straight-through light.
    let exact = text(
        r#""a": Cloth(bundle: "flat.bundle", repeat: (4, 4)),
           "b": Cloth(bundle: "flat.bundle"),
           "c": Cloth(bundle: "flat.bundle", scale_mm: (30, 30))"#,
    );
    furnace_check(&scene_at(dir.path(), &exact), 0.5, true);
    // Bounded: white slab (k_rs = k_ts = 1, no diffuse) and a thick white diffuse pair on
    // woven maps with tilted ply normals and gaps.
    let bounded = text(
        r#""a": Cloth(bundle: "plain.bundle", repeat: (6, 6),
                     overrides: (k_rs: (1, 1, 1), k_ts: (1, 1, 1), k_rd: (0, 0, 0), k_td: (0, 0, 0))),
           "b": Cloth(bundle: "sheer-plain.bundle", repeat: (3, 3),
                     overrides: (k_rs: (1, 1, 1), k_ts: (1, 1, 1), k_rd: (0, 0, 0), k_td: (0, 0, 0), sigma: 0.05)),
           "c": Cloth(bundle: "sheer-plain.bundle", repeat: (5, 5),
                     overrides: (k_rs: (0, 0, 0), k_ts: (0, 0, 0), k_rd: (0.5, 0.5, 0.5), k_td: (0.5, 0.5, 0.5), thickness: 10000))"#,
    );
    furnace_check(&scene_at(dir.path(), &bounded), 0.5, false);
}

/// (c) A cloth quad under an area light: BSDF sampling only, light sampling only and MIS
/// agree within noise, pixel by pixel and over the image.
#[test]
fn mis_consistency() {
    let dir = tempfile::tempdir().unwrap();
    compile("plain.ron", dir.path());
    assert_mis_consistent(
        dir.path(),
        r#"Cloth(bundle: "plain.bundle", repeat: (20, 20), overrides: (sigma: 0.3))"#,
        "cloth",
    );
}

/// Camera in front of a cloth quad (its front faces the camera) and a light behind it.
fn backlit(mats: &str, flip: bool, spp: u32) -> String {
    format!(
        r#"Scene(
        camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 10, fov_axis: X),
        film: (width: 6, height: 6, spp: {spp}),
        integrator: (max_depth: 3),
        materials: {{ {mats} }},
        shapes: [ (shape: Rectangle(width: 2, height: 2), material: "c", flip_normals: {flip}) ],
        lights: [ Rectangle(width: 4, height: 4, radiance: (2, 2, 2), transform: [Translate((0, 0, -1))]) ],
    )"#
    )
}

/// (d) Light behind the cloth is seen through it from the front (and from the back with the
/// quad flipped): through specular and diffuse transmission of opaque flat yarn, and through
/// the gaps of sheer-plain.ron, where black yarn leaves exactly the gap fraction.
#[test]
fn transmission_front_to_back_and_back_to_front() {
    let dir = tempfile::tempdir().unwrap();
    let trans = ClothParams {
        k_rs: Rgb::ZERO,
        k_rd: Rgb::ZERO,
        k_ts: Rgb::splat(0.6),
        k_td: Rgb::splat(0.3),
        thickness: 1e3,
        ..front_params()
    };
    write_flat(
        dir.path(),
        "trans",
        &trans,
        &ClothParams {
            normal: -Vec3::Z,
            ..trans
        },
    );
    let only = |k_ts: &str, k_td: &str, thickness: f32| {
        format!(
            r#""c": Cloth(bundle: "trans.bundle", overrides: (k_ts: {k_ts}, k_td: {k_td}, thickness: {thickness:?}))"#
        )
    };
    for flip in [false, true] {
        let render = |mats: &str, spp: u32| {
            image_mean(&run(&scene_at(dir.path(), &backlit(mats, flip, spp)), 2))
        };
        // Diffuse transmission through opaque yarn (T = 1000: no straight-through light, and
        // no single-scattered specular transmission either).
        let (m, _) = render(&only("(0, 0, 0)", "(0.3, 0.3, 0.3)", 1e3), 64);
        assert!(
            m.min_element() > 1e-3,
            "diffuse transmission (flip {flip}): {m}"
        );
        let (m, _) = render(&only("(0, 0, 0)", "(0, 0, 0)", 1e3), 64);
        assert_eq!(m, Rgb::ZERO, "black opaque cloth (flip {flip})");
        // Specular transmission needs a thin slab, which also lets light straight through:
        // it adds to what black yarn of the same thickness passes. Both renders draw the
        // same random numbers and have the same pass-through weight, so they make the same
        // pass/scatter choices and the difference is the scattered light alone (no noise
        // from the choice).
        let (m, _) = render(&only("(0.6, 0.6, 0.6)", "(0, 0, 0)", 3.0), 64);
        let (m0, _) = render(&only("(0, 0, 0)", "(0, 0, 0)", 3.0), 64);
        assert!(
            m0.min_element() > 0.05,
            "unscattered light through the slab: {m0}"
        );
        assert!(
            (m - m0).min_element() > 0.005,
            "specular transmission (flip {flip}): {m} vs black {m0}"
        );
    }

    // Gaps: black, opaque yarn; the light shows through the gaps only, by the open fraction.
    let b = compile("sheer-plain.ron", dir.path());
    let (_, maps) = clothc_bundle::read_map_bundle(&b).unwrap();
    for flip in [false, true] {
        let side = if flip { &maps.back } else { &maps.front };
        let open = side.coverage.iter().map(|c| 1.0 - c).sum::<f32>() / side.len() as f32;
        assert!(open > 0.05, "sheer-plain has gaps: {open}");
        let mats = r#""c": Cloth(bundle: "sheer-plain.bundle", repeat: (8, 8),
            overrides: (k_rs: (0, 0, 0), k_rd: (0, 0, 0), k_ts: (0, 0, 0), k_td: (0, 0, 0), thickness: 1000))"#;
        let out = run(&scene_at(dir.path(), &backlit(mats, flip, 64)), 2);
        let (m, v) = image_mean(&out);
        let want = 2.0 * open;
        assert!(
            (m.x - want).abs() < 0.05 * want + 4.0 * v.x.sqrt(),
            "gaps (flip {flip}): {m} vs {want}"
        );
    }
}

/// Materials naming the same bundle share its maps.
#[test]
fn materials_share_a_bundle() {
    let dir = tempfile::tempdir().unwrap();
    write_flat(dir.path(), "flat", &front_params(), &back_params());
    let s = scene_at(
        dir.path(),
        r#"Scene(camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
            film: (width: 4, height: 4, spp: 1),
            materials: { "a": Cloth(bundle: "flat.bundle"),
                         "b": Cloth(bundle: "./flat.bundle", repeat: (2, 2)),
                         "c": Cloth(bundle: "flat.bundle", scale_mm: (20, 30)) })"#,
    );
    let cloth = |i: usize| match &s.materials[i] {
        Material::Cloth(c) => c.clone(),
        _ => panic!("not cloth"),
    };
    assert!(Arc::ptr_eq(&cloth(0).maps, &cloth(2).maps));
    // scale_mm / tile_mm: 20 / 2, 30 / 3.
    assert_eq!(cloth(2).repeat, Vec2::new(10.0, 10.0));
    assert_eq!(cloth(0).repeat, Vec2::ONE);
    assert_eq!(cloth(1).repeat, Vec2::new(2.0, 2.0));
}

/// (e) Bad input: clear scene errors naming the scene file, the field and the bundle.
#[test]
fn bad_bundles_are_scene_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = d.join("scene.ron").display().to_string();
    let missing = d.join("missing.bundle").display().to_string();
    assert_eq!(
        load_err(d, r#"Cloth(bundle: "missing.bundle")"#),
        format!(
            "{sc}: materials[\"c\"].bundle: cannot load {missing}: not a clothc bundle: no such directory"
        )
    );
    std::fs::create_dir(d.join("empty.bundle")).unwrap();
    let e = load_err(d, r#"Cloth(bundle: "empty.bundle")"#);
    let empty = d.join("empty.bundle").display().to_string();
    assert!(
        e.starts_with(&format!(
            "{sc}: materials[\"c\"].bundle: cannot load {empty}: not a clothc bundle: cannot read manifest.ron"
        )),
        "{e}"
    );
    // A directory with a foreign manifest.
    std::fs::create_dir(d.join("foreign.bundle")).unwrap();
    std::fs::write(d.join("foreign.bundle/manifest.ron"), "(hello: 1)").unwrap();
    let e = load_err(d, r#"Cloth(bundle: "foreign.bundle")"#);
    assert!(
        e.starts_with(&format!("{sc}: materials[\"c\"].bundle: cannot load "))
            && e.contains("manifest"),
        "{e}"
    );
    // A bundle whose maps.exr is not an EXR.
    let b = write_flat(d, "flat", &front_params(), &back_params());
    std::fs::write(b.join("maps.exr"), b"not an exr").unwrap();
    let e = load_err(d, r#"Cloth(bundle: "flat.bundle")"#);
    assert!(
        e.starts_with(&format!("{sc}: materials[\"c\"].bundle: cannot load "))
            && e.contains("maps.exr"),
        "{e}"
    );
    write_flat(d, "good", &front_params(), &back_params());
    assert_eq!(
        load_err(
            d,
            r#"Cloth(bundle: "good.bundle", repeat: (1, 1), scale_mm: (5, 5))"#
        ),
        format!("{sc}: materials[\"c\"]: give either `repeat` or `scale_mm`, not both")
    );
    assert_eq!(
        load_err(d, r#"Cloth(bundle: "good.bundle", repeat: (0, 1))"#),
        format!("{sc}: materials[\"c\"].repeat.0: expected a finite number > 0, got 0")
    );
    assert_eq!(
        load_err(d, r#"Cloth(bundle: "good.bundle", overrides: (sigma: 2))"#),
        format!("{sc}: materials[\"c\"].overrides.sigma: expected 0.0001..=1, got 2")
    );
    let e = load_err(
        d,
        r#"Cloth(bundle: "good.bundle", overrides: (roughness: 2))"#,
    );
    assert!(e.contains("roughness"), "{e}");
}

/// A scene with cloth (gaps, transmission, MIS) renders the same bytes at 1, 2 and 3 threads.
#[test]
fn cloth_renders_identical_bytes_at_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    compile("sheer-plain.ron", dir.path());
    let s = scene_at(
        dir.path(),
        r#"Scene(
        camera: (from: (0, 0.5, 3), to: (0, 0, 0), fov: 30, fov_axis: X),
        film: (width: 20, height: 12, spp: 4, variance: true),
        materials: { "c": Cloth(bundle: "sheer-plain.bundle", repeat: (4, 4)),
                     "f": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },
        shapes: [ (shape: Sphere(radius: 0.6), material: "c"),
                  (shape: Rectangle(width: 6, height: 6), material: "f",
                   transform: [RotateX(-90), Translate((0, -0.6, 0))]) ],
        lights: [ Rectangle(width: 1, height: 1, radiance: (5, 5, 5),
                            transform: [RotateX(90), Translate((0.5, 2, 0.5))]),
                  Constant(radiance: (0.2, 0.2, 0.2)) ],
    )"#,
    );
    assert_same_bytes_at_any_thread_count(&s);
}

/// Chi-square test of the cloth BSDF's non-delta sampler (lobe number remapped past the
/// delta interval) against its conditional pdf, on both sides, for a sheer mixed texel.
#[test]
fn chi_square_of_conditional_sampler() {
    use clothc_bsdf::chi2::{run as chi2_run, sidak, Chi2Grid};
    let sheer = ClothParams {
        coverage: 0.6,
        normal: Vec3::new(0.3, 0.1, 0.9).normalize(),
        ..front_params()
    };
    let cases = [
        (sheer, Vec3::new(0.3, -0.2, 0.9).normalize()),
        (back_params(), Vec3::new(-0.5, 0.3, -0.6).normalize()),
    ];
    let alpha = sidak(1e-3, cases.len());
    for (k, (p, wo)) in cases.into_iter().enumerate() {
        let b = Bsdf::Cloth(ClothSurface::new(ClothBsdf::new(&p), 1.0, None, wo));
        let mut s = 0x9e37_79b9_7f4a_7c15u64 + k as u64;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        let grid = Chi2Grid {
            nz: 20,
            nphi: 40,
            sub: 4,
            tolerance: 0.05,
            max_depth: 6,
            pole: Vec3::Z,
            min_expected: 5.0,
        };
        let r = chi2_run(
            &grid,
            100_000,
            |_| {
                let (uc, u) = (rnd(), [rnd(), rnd()]);
                b.sample(wo, uc, u).map(|s| s.wi)
            },
            |wi| b.pdf(wo, wi) as f64,
        );
        r.assert_passes(alpha, &format!("cloth sampler case {k}"));
        if k == 0 {
            // The test has power: the unconditioned mixture pdf (missing the delta
            // probability's mass) is rejected.
            let Bsdf::Cloth(cb) = b else { unreachable!() };
            let cb = cb.micro;
            let mut s2 = 17u64;
            let mut rnd2 = move || {
                s2 = s2
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s2 >> 40) as f32 / (1u64 << 24) as f32
            };
            let wrong = chi2_run(
                &grid,
                100_000,
                |_| b.sample(wo, rnd2(), [rnd2(), rnd2()]).map(|s| s.wi),
                |wi| cb.pdf(wo, wi) as f64,
            );
            assert!(!wrong.passes(alpha), "unconditioned pdf not rejected");
        }
    }
}
