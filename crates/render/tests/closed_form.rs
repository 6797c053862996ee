//! Renders whose answer is known in closed form.

mod common;
use clothc_render::math::Rgb;
use common::*;
use glam::Vec3;
use std::f32::consts::PI;

/// Diffuse plane (albedo ρ, y = 0) under a point light of intensity I at height h:
/// L = ρ/π · I cos θ / r².
#[test]
fn diffuse_plane_under_point_light() {
    let s = scene(
        r#"Scene(
        camera: (from: (0, 3, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
        film: (width: 16, height: 16, spp: 4),
        materials: { "m": Diffuse(albedo: Rgb(0.6, 0.5, 0.4)) },
        shapes: [ (shape: Rectangle(width: 20, height: 20), material: "m", transform: [RotateX(-90)]) ],
        lights: [ Point(position: (0.5, 2, -0.25), intensity: (10, 20, 30)) ],
    )"#,
    );
    let albedo = Rgb::new(0.6, 0.5, 0.4);
    let light = Vec3::new(0.5, 2.0, -0.25);
    let eye = Vec3::new(0.0, 3.0, 3.0);
    for x in [
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 0.5),
        Vec3::new(-2.0, 0.0, -1.0),
    ] {
        let d = light - x;
        let expect =
            albedo / PI * Rgb::new(10.0, 20.0, 30.0) * (d.y / d.length()) / d.length_squared();
        let (got, _) = trace(&s, eye, x - eye, 4);
        assert_close(got, expect, 1e-4, &format!("point {x}"));
    }
    // The whole image too: each pixel against the formula at its centre.
    let out = run(&s, 2);
    assert_eq!(out.nonfinite, 0);
    let cam = s.camera_for(16, 16).unwrap();
    for (py, px) in [(8, 8), (3, 12), (14, 2)] {
        let r = cam.ray(px as f32 + 0.5, py as f32 + 0.5, [0.5, 0.5]);
        let x = r.o + r.d * (-r.o.y / r.d.y);
        let d = light - x;
        let expect =
            albedo / PI * Rgb::new(10.0, 20.0, 30.0) * (d.y / d.length()) / d.length_squared();
        assert_close(
            out.film.pixel(px, py).mean(),
            expect,
            0.02,
            &format!("pixel {px},{py}"),
        );
    }
}

fn furnace_check(text: &str, env: f32) {
    let s = scene(text);
    let out = run(&s, 2);
    assert_eq!(out.nonfinite, 0);
    let mut total = 0.0f64;
    for (i, p) in out.film.pixels.iter().enumerate() {
        let (m, v) = (p.mean(), p.variance_of_mean());
        for c in 0..3 {
            total += m[c] as f64;
            if v[c] == 0.0 {
                assert!(
                    (m[c] - env).abs() < 1e-5,
                    "pixel {i}: {m} with zero variance"
                );
            } else {
                let z = (m[c] - env) / v[c].sqrt();
                assert!(z.abs() < 5.0, "pixel {i}: mean {m}, var {v}, z = {z}");
            }
        }
    }
    let avg = total / (3 * out.film.pixels.len()) as f64;
    assert!(
        (avg - env as f64).abs() < 0.01 * env as f64,
        "image mean {avg}"
    );
}

/// White furnace: an albedo-1 diffuse sphere, an R + T = 1 transmitter sheet and two
/// sheer (coverage < 1: scattering plus a delta pass-through lobe) sheets inside a
/// constant environment render the environment radiance everywhere (z-test per pixel).
#[test]
fn white_furnace() {
    furnace_check(
        r#"Scene(
        camera: (from: (0, 0, 4), to: (0, 0, 0), fov: 45, fov_axis: Y),
        film: (width: 16, height: 16, spp: 64),
        integrator: (max_depth: 16),
        materials: {
            "white": Diffuse(albedo: Rgb(1, 1, 1)),
            "sheet": DiffuseTransmitter(reflectance: Rgb(0.4, 0.4, 0.4), transmittance: Rgb(0.6, 0.6, 0.6)),
            "sheer": DiffuseTransmitter(reflectance: Rgb(0.3, 0.3, 0.3), transmittance: Rgb(0.7, 0.7, 0.7), coverage: 0.6),
            "veil": Diffuse(albedo: Rgb(1, 1, 1), coverage: 0.3),
        },
        shapes: [
            (shape: Sphere(radius: 1), material: "white", transform: [Translate((-0.6, 0, 0))]),
            (shape: Rectangle(width: 1, height: 1.5), material: "sheet",
             transform: [RotateY(60), Translate((1.0, 0, 0.5))]),
            (shape: Rectangle(width: 1.2, height: 1.2), material: "sheer",
             transform: [RotateX(20), Translate((0.3, -0.6, 1.5))]),
            (shape: Rectangle(width: 3, height: 3), material: "veil", transform: [Translate((0, 0, 2))]),
        ],
        lights: [ Constant(radiance: (0.5, 0.5, 0.5)) ],
    )"#,
        0.5,
    );
}

/// An emitter seen directly shows its radiance; one-sided emitters are black from behind.
#[test]
fn area_light_seen_directly() {
    let text = r#"Scene(
        camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 20, fov_axis: X),
        film: (width: 8, height: 8, spp: 2),
        lights: [ Rectangle(width: 4, height: 4, radiance: (2, 3, 4)) ],
    )"#;
    let out = run(&scene(text), 1);
    for p in &out.film.pixels {
        assert_close(p.mean(), Rgb::new(2.0, 3.0, 4.0), 1e-6, "front");
    }
    let back = text.replace("from: (0, 0, 3)", "from: (0, 0, -3)");
    let out = run(&scene(&back), 1);
    assert!(out.film.pixels.iter().all(|p| p.mean() == Rgb::ZERO));
    let two = back.replace(
        "radiance: (2, 3, 4)",
        "radiance: (2, 3, 4), two_sided: true",
    );
    let out = run(&scene(&two), 1);
    assert!(out
        .film
        .pixels
        .iter()
        .all(|p| (p.mean() - Rgb::new(2.0, 3.0, 4.0)).abs().max_element() < 1e-6));
    // Seen through a Null (pass-through) sheet: unchanged.
    let null = text.replace(
        "lights:",
        r#"materials: { "air": Null }, shapes: [ (shape: Rectangle(width: 9, height: 9), material: "air", transform: [Translate((0, 0, 1))]) ], lights:"#,
    );
    let out = run(&scene(&null), 1);
    assert!(out
        .film
        .pixels
        .iter()
        .all(|p| (p.mean() - Rgb::new(2.0, 3.0, 4.0)).abs().max_element() < 1e-6));
}

/// A diffuse plane right below a spherical area light (radius R, centre at distance d):
/// E = π L (R/d)², so L_out = ρ L (R/d)². Exercises light sampling and MIS together.
#[test]
fn diffuse_plane_under_sphere_light() {
    let s = scene(
        r#"Scene(
        camera: (from: (0, 3, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
        film: (width: 8, height: 8, spp: 1),
        integrator: (max_depth: 1),
        materials: { "m": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },
        shapes: [ (shape: Rectangle(width: 20, height: 20), material: "m", transform: [RotateX(-90)]) ],
        lights: [ Sphere(center: (0, 2, 0), radius: 0.5, radiance: (4, 4, 4)) ],
    )"#,
    );
    let (got, var) = trace(
        &s,
        Vec3::new(0.0, 3.0, 3.0),
        -Vec3::new(0.0, 3.0, 3.0),
        1 << 14,
    );
    let expect = Rgb::splat(0.5 * 4.0 * 0.0625);
    // 0.1%: grazing shadow rays towards a tessellated light once cost 0.8% here.
    assert_close(got, expect, 0.001, "sphere light");
    assert!(var.x > 0.0);
}

/// A two-sided transmitter (T only) between a point light and the camera:
/// L = T/π · I / h² on the light's axis; reflectance-only shows nothing from the far side.
#[test]
fn transmitter_between_light_and_camera() {
    let text = r#"Scene(
        camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 20, fov_axis: X),
        film: (width: 8, height: 8, spp: 1),
        materials: { "sheet": DiffuseTransmitter(reflectance: Rgb(0, 0, 0), transmittance: Rgb(0.7, 0.5, 0.3)) },
        shapes: [ (shape: Rectangle(width: 10, height: 10), material: "sheet") ],
        lights: [ Point(position: (0, 0, -2), intensity: (8, 8, 8)) ],
    )"#;
    let s = scene(text);
    let (got, _) = trace(&s, Vec3::new(0.0, 0.0, 3.0), -Vec3::Z, 16);
    assert_close(
        got,
        Rgb::new(0.7, 0.5, 0.3) / PI * 8.0 / 4.0,
        1e-4,
        "transmitted",
    );
    // Off axis: cos θ / r².
    let x = Vec3::new(1.0, 0.5, 0.0);
    let d = Vec3::new(0.0, 0.0, -2.0) - x;
    let (got, _) = trace(
        &s,
        Vec3::new(0.0, 0.0, 3.0),
        x - Vec3::new(0.0, 0.0, 3.0),
        4,
    );
    let expect = Rgb::new(0.7, 0.5, 0.3) / PI * 8.0 * (2.0 / d.length()) / d.length_squared();
    assert_close(got, expect, 1e-4, "transmitted off axis");
    // Same sheet viewed from the light's side, light behind the camera: reflectance 0 → black.
    let s = scene(&text.replace("Point(position: (0, 0, -2)", "Point(position: (0, 0, 2)"));
    let (got, _) = trace(&s, Vec3::new(0.0, 0.0, 3.0), -Vec3::Z, 4);
    assert_eq!(got, Rgb::ZERO);
}

/// A Null sheet between a point light and a diffuse plane casts no shadow.
#[test]
fn null_sheet_casts_no_shadow() {
    let s = scene(
        r#"Scene(
        camera: (from: (0, 3, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
        film: (width: 8, height: 8, spp: 1),
        materials: { "m": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)), "air": Null },
        shapes: [
            (shape: Rectangle(width: 20, height: 20), material: "m", transform: [RotateX(-90)]),
            (shape: Rectangle(width: 20, height: 20), material: "air", transform: [RotateX(-90), Translate((0, 1, 0))]),
        ],
        lights: [ Point(position: (0, 2, 0), intensity: (4, 4, 4)) ],
    )"#,
    );
    let (got, _) = trace(&s, Vec3::new(0.0, 3.0, 3.0), -Vec3::new(0.0, 3.0, 3.0), 4);
    assert_close(got, Rgb::splat(0.5 / PI * 4.0 / 4.0), 1e-4, "through null");
}

/// An environment map: a uniform EXR behaves like the same constant environment,
/// and a furnace inside it integrates to the map's radiance.
#[test]
fn uniform_envmap_furnace() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = image::Rgb32FImage::new(16, 8);
    for p in img.pixels_mut() {
        *p = image::Rgb([0.25, 0.25, 0.25]);
    }
    img.save(dir.path().join("env.exr")).unwrap();
    let text = r#"Scene(
        camera: (from: (0, 0, 4), to: (0, 0, 0), fov: 40, fov_axis: Y),
        film: (width: 12, height: 12, spp: 64),
        materials: { "white": Diffuse(albedo: Rgb(1, 1, 1)) },
        shapes: [ (shape: Sphere(radius: 1), material: "white") ],
        lights: [ EnvMap(path: "env.exr", scale: 2.0, transform: [RotateY(30)]) ],
    )"#;
    let s = clothc_render::Scene::from_str(text, &dir.path().join("s.ron")).unwrap();
    let out = run(&s, 2);
    let mean: f32 =
        out.film.pixels.iter().map(|p| p.mean().x).sum::<f32>() / out.film.pixels.len() as f32;
    assert!((mean - 0.5).abs() < 0.005, "{mean}");
}

/// Error against a high-spp reference falls like 1/√spp (or faster: the sampler is
/// stratified) as the sample count grows 16×.
#[test]
fn convergence_rate() {
    let text = r#"Scene(
        camera: (from: (0, 2, 4), to: (0, 0.5, 0), fov: 40, fov_axis: X),
        film: (width: 12, height: 12, spp: 1),
        integrator: (max_depth: 4),
        materials: { "white": Diffuse(albedo: Rgb(0.8, 0.8, 0.8)) },
        shapes: [
            (shape: Sphere(radius: 0.5, segments: 32), material: "white", transform: [Translate((0, 0.5, 0))]),
            (shape: Rectangle(width: 10, height: 10), material: "white", transform: [RotateX(-90)]),
        ],
        lights: [
            Sphere(center: (1, 2.5, 1), radius: 0.3, radiance: (10, 10, 10)),
            Constant(radiance: (0.2, 0.2, 0.2)),
        ],
    )"#;
    let s = scene(text);
    let render_at = |spp: u32, seed: u32| {
        clothc_render::render(
            &s,
            &clothc_render::RenderOptions {
                spp: Some(spp),
                seed: Some(seed),
                threads: 2,
                ..Default::default()
            },
        )
        .unwrap()
        .film
        .mean_image()
    };
    let reference = render_at(1024, 99);
    let rmse = |spp: u32| {
        // Average over seeds so one lucky seed does not decide.
        let mut acc = 0.0f64;
        for seed in 0..4 {
            let img = render_at(spp, seed);
            let e: f64 = img
                .iter()
                .zip(&reference)
                .map(|(a, b)| ((*a - *b).length_squared()) as f64)
                .sum();
            acc += e / img.len() as f64;
        }
        (acc / 4.0).sqrt()
    };
    let (e4, e64) = (rmse(4), rmse(64));
    let ratio = e4 / e64;
    // 1/√spp predicts 4 (the 1024-spp reference's own noise lowers it a little). The
    // Owen-scrambled Sobol pairs do better, up to spp^-3/4 (ratio 8) on pixels with
    // edges, measured ≈ 7.4; a ratio of 16 (1/spp) would mean the errors are not
    // independent of the reference.
    eprintln!("convergence: rmse(4) = {e4}, rmse(64) = {e64}, ratio {ratio}");
    assert!(
        (3.0..16.0).contains(&ratio),
        "rmse(4) = {e4}, rmse(64) = {e64}, ratio {ratio}"
    );
}

/// A spot light is a point light inside its cone and dark outside it.
#[test]
fn spot_light_cone() {
    let s = scene(
        r#"Scene(
        camera: (from: (0, 3, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
        film: (width: 8, height: 8, spp: 1),
        materials: { "m": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },
        shapes: [ (shape: Rectangle(width: 20, height: 20), material: "m", transform: [RotateX(-90)]) ],
        lights: [ Spot(from: (0, 2, 0), to: (0, 0, 0), intensity: (4, 4, 4), cone_angle: 30, cone_delta: 10) ],
    )"#,
    );
    let eye = Vec3::new(0.0, 3.0, 3.0);
    let (got, _) = trace(&s, eye, -eye, 2);
    assert_close(got, Rgb::splat(0.5 / PI * 4.0 / 4.0), 1e-4, "centre");
    // 2 m off-axis at height 2 is 45° > 30°: dark.
    let (got, _) = trace(&s, eye, Vec3::new(2.0, 0.0, 0.0) - eye, 2);
    assert_eq!(got, Rgb::ZERO);
    // 15° is inside the full-intensity core (30° − 10°).
    let x = Vec3::new(2.0 * 15f32.to_radians().tan(), 0.0, 0.0);
    let d = Vec3::new(0.0, 2.0, 0.0) - x;
    let (got, _) = trace(&s, eye, x - eye, 2);
    assert_close(
        got,
        Rgb::splat(0.5 / PI * 4.0 * (d.y / d.length()) / d.length_squared()),
        1e-4,
        "core",
    );
}

/// A textured diffuse plane and an OBJ mesh loaded through the scene file.
#[test]
fn textured_plane_and_obj_mesh() {
    let dir = tempfile::tempdir().unwrap();
    // 2×1 PNG: left half sRGB 255 (linear 1), right half black.
    let mut img = image::RgbImage::new(2, 1);
    img.put_pixel(0, 0, image::Rgb([255, 255, 255]));
    img.save(dir.path().join("tex.png")).unwrap();
    std::fs::write(
        dir.path().join("quad.obj"),
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 4/4 3/3 2/2\n",
    )
    .unwrap();
    let text = r#"Scene(
        camera: (from: (0, 3, 0.001), to: (0, 0, 0), up: (0, 0, -1), fov: 40, fov_axis: X),
        film: (width: 8, height: 8, spp: 1),
        materials: { "tex": Diffuse(albedo: Image(path: "tex.png", scale: (0.5, 0.5, 0.5))) },
        shapes: [ (shape: Obj(path: "quad.obj"), material: "tex", transform: [Scale((4, 1, 4))]) ],
        lights: [ Point(position: (0, 2, 0), intensity: (4, 4, 4)) ],
    )"#;
    let s = clothc_render::Scene::from_str(text, &dir.path().join("s.ron")).unwrap();
    let eye = Vec3::new(0.0, 3.0, 0.0);
    // Point at x = -2 (u = 0.25, left texel) and x = +2 (u = 0.75, right texel).
    let lit = |x: f32| {
        let p = Vec3::new(x, 0.0, 0.3);
        let d = Vec3::new(0.0, 2.0, 0.0) - p;
        (d.y / d.length()) / d.length_squared() * 4.0 / PI
    };
    let (got, _) = trace(&s, eye, Vec3::new(-2.0, 0.0, 0.3) - eye, 1);
    assert_close(got, Rgb::splat(0.5 * lit(-2.0)), 1e-3, "left texel");
    let (got, _) = trace(&s, eye, Vec3::new(2.0, 0.0, 0.3) - eye, 1);
    assert!(got.max_element() < 1e-6, "right texel {got}");
}

/// A sheer black sheet (coverage c) between a point light and a diffuse floor, with the
/// camera above it too: L = (1 − c)² ρ/π · I cos θ / r² (crossed once by the camera
/// path, stochastically, and once by the shadow ray, deterministically).
#[test]
fn sheer_sheet_attenuates_by_coverage() {
    let s = scene(
        r#"Scene(
        camera: (from: (0, 3, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
        film: (width: 8, height: 8, spp: 1),
        materials: { "m": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)), "gauze": Diffuse(albedo: Rgb(0, 0, 0), coverage: 0.25) },
        shapes: [
            (shape: Rectangle(width: 20, height: 20), material: "m", transform: [RotateX(-90)]),
            (shape: Rectangle(width: 20, height: 20), material: "gauze", transform: [RotateX(-90), Translate((0, 1, 0))]),
        ],
        lights: [ Point(position: (0, 2, 0), intensity: (4, 4, 4)) ],
    )"#,
    );
    let eye = Vec3::new(0.0, 3.0, 3.0);
    let (got, var) = trace(&s, eye, -eye, 1 << 14);
    let expect = Rgb::splat(0.75 * 0.75 * 0.5 / PI * 4.0 / 4.0);
    assert!(var.x > 0.0);
    assert_close(got, expect, 0.01, "through gauze");
}

/// Ray offsets scale with the coordinates: the same lit plane and sphere 10 km from
/// the origin give the same radiance (no self-shadowing acne, no light leaks).
#[test]
fn far_from_origin_no_self_shadowing() {
    for off in [0.0f32, 1000.0, 10000.0] {
        let s = scene(&format!(
            r#"Scene(
            camera: (from: ({0}, 3, {1}), to: ({0}, 0, {2}), fov: 40, fov_axis: X),
            film: (width: 8, height: 8, spp: 1),
            materials: {{ "m": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) }},
            shapes: [
                (shape: Rectangle(width: 20, height: 20), material: "m",
                 transform: [RotateX(-90), Translate(({0}, 0, {2}))]),
                (shape: Sphere(radius: 0.5), material: "m", transform: [Translate(({0}, 0.5, {3}))]),
            ],
            lights: [ Point(position: ({0}, 2, {2}), intensity: (4, 4, 4)) ],
        )"#,
            off,
            off + 3.0,
            off,
            off - 2.0
        ));
        let eye = Vec3::new(off, 3.0, off + 3.0);
        let (got, _) = trace(&s, eye, Vec3::new(off, 0.0, off) - eye, 4);
        assert_close(
            got,
            Rgb::splat(0.5 / PI * 4.0 / 4.0),
            1e-3,
            &format!("plane at {off}"),
        );
        let (got, _) = trace(&s, eye, Vec3::new(off, 1.0, off - 2.0) - eye, 4);
        let d = Vec3::new(0.0, 1.0, 2.0);
        let expect = 0.5 / PI * 4.0 * d.normalize().y / d.length_squared();
        assert_close(
            got,
            Rgb::splat(expect),
            1e-3,
            &format!("sphere top at {off}"),
        );
    }
}
