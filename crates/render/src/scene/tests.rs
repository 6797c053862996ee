use super::*;

pub(crate) const MINIMAL: &str = r#"Scene(
    camera: (from: (0, 1, 4), to: (0, 0, 0), fov: 40, fov_axis: X),
    film: (width: 8, height: 8, spp: 1),
    materials: { "white": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },
    shapes: [ (shape: Sphere(radius: 1), material: "white") ],
    lights: [ Point(position: (0, 3, 0), intensity: (1, 1, 1)) ],
)"#;

fn err(text: &str) -> String {
    match Scene::from_str(text, Path::new("scenes/t.ron")) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn minimal_scene_loads() {
    let s = Scene::from_str(MINIMAL, Path::new("t.ron")).unwrap();
    assert_eq!(s.settings.max_depth, 8);
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.accel.primitive_count(), 1, "the sphere is analytic");
}

#[test]
fn syntax_error_has_line_and_column() {
    let bad = MINIMAL.replace("fov: 40,", "fov: 40,,");
    let e = err(&bad);
    assert!(e.starts_with("scenes/t.ron:2:"), "{e}");
}

#[test]
fn unknown_field_is_named() {
    let bad = MINIMAL.replace("fov: 40,", "fov: 40, fob: 3,");
    let e = err(&bad);
    assert!(e.starts_with("scenes/t.ron:2:"), "{e}");
    assert!(e.contains("fob"), "{e}");
}

#[test]
fn missing_field_is_named() {
    let bad = MINIMAL.replace("fov_axis: X", "");
    let e = err(&bad);
    assert!(e.contains("fov_axis"), "{e}");
}

#[test]
fn wrong_type_says_what_was_expected() {
    let bad = MINIMAL.replace("spp: 1", "spp: \"many\"");
    let e = err(&bad);
    assert!(e.starts_with("scenes/t.ron:3:"), "{e}");
    assert!(e.to_lowercase().contains("expected"), "{e}");
}

#[test]
fn unknown_material_lists_known_ones() {
    let bad = MINIMAL.replace("material: \"white\"", "material: \"whit\"");
    let e = err(&bad);
    assert_eq!(
        e,
        "scenes/t.ron: shapes[0].material: unknown material \"whit\"; defined materials: [white]"
    );
}

#[test]
fn duplicate_material_names_are_an_error() {
    let bad = MINIMAL.replace(
        "materials: { \"white\": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },",
        "materials: {\n \"white\": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)),\n \"white\": Null },",
    );
    let e = err(&bad);
    assert!(e.starts_with("scenes/t.ron:6:"), "{e}");
    assert!(e.contains("material \"white\" is defined twice"), "{e}");
}

#[test]
fn unknown_material_kind_is_an_error() {
    let bad = MINIMAL.replace("Diffuse(albedo", "Glossy(albedo");
    let e = err(&bad);
    assert!(
        e.starts_with("scenes/t.ron:4:") && e.contains("Glossy"),
        "{e}"
    );
}

#[test]
fn missing_files_are_reported() {
    let bad = MINIMAL.replace("Sphere(radius: 1)", "Obj(path: \"nope.obj\")");
    let e = err(&bad);
    assert!(
        e.starts_with("scenes/t.ron: shapes[0].shape.path: cannot load scenes/nope.obj"),
        "{e}"
    );
    let bad = MINIMAL.replace(
        "Point(position: (0, 3, 0), intensity: (1, 1, 1))",
        "EnvMap(path: \"sky.exr\")",
    );
    let e = err(&bad);
    assert!(
        e.starts_with("scenes/t.ron: lights[0].path: cannot load scenes/sky.exr"),
        "{e}"
    );
}

#[test]
fn degenerate_camera_is_rejected() {
    let e = err(&MINIMAL.replace("to: (0, 0, 0)", "to: (0, 1, 4)"));
    assert!(e.contains("camera: `from` and `to` coincide"), "{e}");
    let e = err(&MINIMAL.replace(
        "from: (0, 1, 4), to: (0, 0, 0)",
        "from: (0, 4, 0), to: (0, 0, 0)",
    ));
    assert!(e.contains("camera: `up` is parallel"), "{e}");
    let e = err(&MINIMAL.replace("fov: 40", "fov: 0"));
    assert!(e.contains("fov must be in (0, 180)"), "{e}");
    let e = err(&MINIMAL.replace("width: 8", "width: 0"));
    assert!(e.contains("film: width and height"), "{e}");
}

#[test]
fn zero_area_lights_and_negative_radiance_are_rejected() {
    let rect = "Rectangle(width: 0, height: 1, radiance: (1, 1, 1))";
    let e = err(&MINIMAL.replace("Point(position: (0, 3, 0), intensity: (1, 1, 1))", rect));
    assert_eq!(
        e,
        "scenes/t.ron: lights[0].width: expected a finite number > 0, got 0"
    );
    let sph = "Sphere(center: (0, 2, 0), radius: 0, radiance: (1, 1, 1))";
    let e = err(&MINIMAL.replace("Point(position: (0, 3, 0), intensity: (1, 1, 1))", sph));
    assert!(e.contains("lights[0].radius"), "{e}");
    let neg = "Sphere(center: (0, 2, 0), radius: 1, radiance: (1, -1, 1))";
    let e = err(&MINIMAL.replace("Point(position: (0, 3, 0), intensity: (1, 1, 1))", neg));
    assert!(
        e.contains("lights[0].radiance: expected finite values >= 0"),
        "{e}"
    );
    let e = err(&MINIMAL.replace("intensity: (1, 1, 1)", "intensity: (-1, 1, 1)"));
    assert!(e.contains("lights[0].intensity"), "{e}");
    let squashed =
        "Rectangle(width: 1, height: 1, radiance: (1, 1, 1), transform: [Scale((1, 0, 1))])";
    let e = err(&MINIMAL.replace("Point(position: (0, 3, 0), intensity: (1, 1, 1))", squashed));
    assert!(e.contains("lights[0].transform[0]"), "{e}");
}

#[test]
fn energy_gaining_albedo_is_rejected() {
    let e = err(&MINIMAL.replace("Rgb(0.5, 0.5, 0.5)", "Rgb(1.5, 0.5, 0.5)"));
    assert!(e.contains("materials[\"white\"].albedo"), "{e}");
}

#[test]
fn coverage_out_of_range_is_rejected() {
    let e = err(&MINIMAL.replace("Rgb(0.5, 0.5, 0.5))", "Rgb(0.5, 0.5, 0.5), coverage: 1.5)"));
    assert_eq!(
        e,
        "scenes/t.ron: materials[\"white\"].coverage: expected 0..=1, got 1.5"
    );
}

#[test]
fn two_environments_are_rejected() {
    let two = "Constant(radiance: (1, 1, 1)), Constant(radiance: (1, 1, 1))";
    let e = err(&MINIMAL.replace("Point(position: (0, 3, 0), intensity: (1, 1, 1))", two));
    assert!(e.contains("lights[1]: only one environment"), "{e}");
}

#[test]
fn missing_scene_file() {
    let e = Scene::load(Path::new("/nonexistent/scene.ron"))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.starts_with("cannot read scene /nonexistent/scene.ron"),
        "{e}"
    );
}

#[test]
fn transforms_compose_first_to_last() {
    let text = MINIMAL.replace(
        "(shape: Sphere(radius: 1), material: \"white\")",
        "(shape: Rectangle(width: 2, height: 2), material: \"white\", transform: [RotateX(-90), Translate((0, 1, 0))])",
    );
    let s = Scene::from_str(&text, Path::new("t.ron")).unwrap();
    let h = s
        .accel
        .intersect(Vec3::new(0.3, 5.0, 0.2), -Vec3::Y, f32::INFINITY)
        .unwrap();
    assert!((h.t - 4.0).abs() < 1e-5 && h.ng.y > 0.999);
}

#[test]
fn envmap_transform_must_be_a_rotation() {
    let dir = tempfile::tempdir().unwrap();
    image::Rgb32FImage::from_pixel(4, 2, image::Rgb([1.0, 1.0, 1.0]))
        .save(dir.path().join("env.exr"))
        .unwrap();
    let text = MINIMAL.replace(
        "Point(position: (0, 3, 0), intensity: (1, 1, 1))",
        "EnvMap(path: \"env.exr\", transform: [Scale((2, 1, 1))])",
    );
    let e = Scene::from_str(&text, &dir.path().join("t.ron"))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.ends_with("lights[0].transform: an environment map transform must be a rotation"),
        "{e}"
    );
    let ok = MINIMAL.replace(
        "Point(position: (0, 3, 0), intensity: (1, 1, 1))",
        "EnvMap(path: \"env.exr\", transform: [RotateY(30), RotateX(10)])",
    );
    assert!(Scene::from_str(&ok, &dir.path().join("t.ron")).is_ok());
}

/// A lampshade-like open cone of a light-passing material, a light inside it and one outside.
const SHADE: &str = r#"Scene(
    camera: (from: (0, 1, 4), to: (0, 0, 0), fov: 40, fov_axis: X),
    film: (width: 8, height: 8, spp: 1),
    materials: { "veil": Null, "white": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },
    shapes: [
        (shape: Cone(radius0: 0.4, radius1: 0.22, height: 0.38, segments: 64), material: "veil",
         transform: [RotateX(-90), Translate((0, 0.78, 0))]),
        (shape: Rectangle(width: 8, height: 8), material: "white", transform: [RotateX(-90)]),
    ],
    lights: [
        Sphere(center: (0, 0.95, 0), radius: 0.03, radiance: (1, 1, 1)),
        Sphere(center: (0.7, 1.3, 1.4), radius: 0.03, radiance: (1, 1, 1)),
        Point(position: (0, 0.9, 0.3), intensity: (1, 1, 1)),
    ],
)"#;

#[test]
fn a_convex_light_passing_shape_is_a_shell_with_the_lights_inside_it() {
    let s = Scene::from_str(SHADE, Path::new("t.ron")).unwrap();
    let split = s.shadow_accels.as_ref().unwrap();
    let shell = split.shell.expect("the cone is convex");
    assert_eq!(shell.object, 0);
    // The bulb inside, the lamp in front outside, the point light inside.
    let centres: Vec<Vec3> = split.inside.iter().map(|(c, _)| *c).collect();
    assert_eq!(
        centres,
        [Vec3::new(0.0, 0.95, 0.0), Vec3::new(0.0, 0.9, 0.3)]
    );
    assert!(split.inside(Vec3::new(0.03, 0.95, 0.0)));
    assert!(!split.inside(Vec3::new(0.7, 1.27, 1.4)));

    // Two shapes passing light: no shell.
    let two = SHADE.replace(
        "material: \"white\", transform: [RotateX(-90)]",
        "material: \"veil\", transform: [RotateX(-90)]",
    );
    let s2 = Scene::from_str(&two, Path::new("t.ron")).unwrap();
    assert!(s2.shadow_accels.as_ref().unwrap().shell.is_none());
}

/// Points on the side of [`SHADE`]'s cone, found by rays from its axis outwards, each with
/// a direction drawn uniformly on the sphere: `tries` tries from the seed `seed` (the rays
/// that leave through the cone's open ends give no point).
fn shade_points_and_directions(
    pass: &crate::geometry::Accel,
    seed: u32,
    tries: usize,
) -> Vec<(crate::geometry::SurfaceHit, Vec3)> {
    let mut next = crate::math::test_rng(seed);
    (0..tries)
        .filter_map(|_| {
            let phi = next() * std::f32::consts::TAU;
            let y = 0.8 + 0.34 * next();
            let out = Vec3::new(phi.cos(), 0.0, phi.sin());
            let h = pass.intersect(Vec3::new(0.0, y, 0.0), out, 10.0)?;
            let z = 2.0 * next() - 1.0;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let a = next() * std::f32::consts::TAU;
            Some((h, Vec3::new(r * a.cos(), r * a.sin(), z)))
        })
        .collect()
}

#[test]
fn a_ray_the_shell_says_misses_it_finds_no_hit_on_it() {
    let s = Scene::from_str(SHADE, Path::new("t.ron")).unwrap();
    let split = s.shadow_accels.as_ref().unwrap();
    let shell = split.shell.unwrap();
    let pass = &split.passing;
    let (mut skipped, mut kept) = (0, 0);
    for (h, d) in shade_points_and_directions(pass, 0x2545_f491, 4000) {
        let o = crate::math::offset_origin(h.p, h.ng, d);
        if shell.misses(h.object, h.p, h.ng, o, d) {
            skipped += 1;
            assert!(pass.intersect(o, d, f32::INFINITY).is_none(), "{o} {d}");
        } else {
            kept += 1;
        }
        // From another object, never.
        assert!(!shell.misses(1, h.p, h.ng, o, d));
    }
    assert!(skipped > 1000 && kept > 1000, "{skipped} {kept}");
}

/// A ray that the shell says enters it (leaving a face of it towards the rest) meets the
/// shell at most once more: its first hit is its closest, and past that hit it meets no
/// more of it.
#[test]
fn a_ray_that_enters_the_shell_meets_it_at_most_once() {
    let s = Scene::from_str(SHADE, Path::new("t.ron")).unwrap();
    let split = s.shadow_accels.as_ref().unwrap();
    let shell = split.shell.unwrap();
    let pass = &split.passing;
    let (mut entered, mut crossed) = (0, 0);
    for (h, d) in shade_points_and_directions(pass, 0x1234_5679, 4000) {
        // From another object, never.
        assert!(!shell.enters(1, h.ng, d));
        let o = crate::math::offset_origin(h.p, h.ng, d);
        if !shell.enters(h.object, h.ng, d) {
            assert!(shell.misses(h.object, h.p, h.ng, o, d) || h.ng.dot(d).abs() < 1e-3);
            continue;
        }
        entered += 1;
        let first = pass.first_hit_raw(o, d, f32::INFINITY);
        let closest = pass.intersect_raw(o, d, f32::INFINITY);
        assert_eq!(first.map(|f| f.1), closest.map(|c| c.1), "{o} {d}");
        if let Some(raw) = closest {
            crossed += 1;
            let e = pass.attributes(o, d, raw, false);
            let o2 = crate::math::offset_origin(e.p, e.ng, d);
            assert!(pass.intersect(o2, d, f32::INFINITY).is_none(), "{o} {d}");
        }
    }
    assert!(entered > 1000 && crossed > 500, "{entered} {crossed}");
}

/// A scene path naming a device that never ends is read up to the scene limit and refused,
/// naming the file and the limit (docs/robustness.md); an environment map or mesh the same
/// way (here, files over their size limits would take gigabytes to make, so an image with
/// an impossible header and a directory stand in).
#[test]
fn endless_or_oversized_inputs_are_refused_with_their_limit() {
    let e = match Scene::load(Path::new("/dev/zero")) {
        Ok(_) => panic!("/dev/zero loaded as a scene"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("/dev/zero") && e.contains("larger than the 16 MiB a scene may be"),
        "{e}"
    );
    let dir = tempfile::tempdir().unwrap();
    // A PNG header claiming 100000 × 100000 pixels: refused by the image limits before
    // decoding (10¹⁰ texels).
    let mut png = Vec::new();
    png.extend_from_slice(b"\x89PNG\r\n\x1a\n");
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&100_000u32.to_be_bytes());
    ihdr.extend_from_slice(&100_000u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    std::fs::write(dir.path().join("huge.png"), &png).unwrap();
    let e = crate::texture::RgbImage::load(&dir.path().join("huge.png")).unwrap_err();
    assert!(e.to_lowercase().contains("limit"), "{e}");
    std::fs::create_dir(dir.path().join("mesh.obj")).unwrap();
    let e = crate::geometry::obj::load_obj(&dir.path().join("mesh.obj")).unwrap_err();
    assert!(e.contains("directory"), "{e}");
}

/// The CRC-32 of PNG chunks (ISO 3309), for the test's hand-made header.
fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}
