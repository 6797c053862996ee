//! Precompute data in scenes: hash, level and resolution checks, sibling levels and the
//! nearest-level fallback, the footprint's levels, and the pipeline API
//! (`Scene::load_with`, `cloth_levels`, `cloth_report`).

mod common;
use clothc_render::cloth::ClothMaps;
use clothc_render::scene::ClothSource;
use clothc_render::Scene;
use common::bundles::*;
use common::meso::*;
use common::*;
use glam::{Vec2, Vec3};
use std::collections::{BTreeMap, HashMap};

/// A precompute bundle made from another compiled bundle is a scene error naming both paths
/// and both hashes; one of the wrong level or resolution likewise.
#[test]
fn mismatched_precompute_is_a_scene_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plain = compile("plain.ron", d);
    let sheer = compile("sheer-plain.ron", d);
    precompute_level(&plain, 0);
    let l1 = precompute_level(&plain, 1);
    let (pm, _) = clothc_bundle::read_map_bundle(&plain).unwrap();
    let (sm, _) = clothc_bundle::read_map_bundle(&sheer).unwrap();
    assert_ne!(pm.hash, sm.hash);
    let sc = d.join("scene.ron").display().to_string();
    let e = load_err(
        d,
        r#"Cloth(bundle: "sheer-plain.bundle", precompute: "plain.pre")"#,
    );
    let want = format!(
        "{sc}: materials[\"c\"].precompute: cannot load {}: it was computed from a bundle with hash {}, but {} has hash {}: they do not belong together (rerun `clothc precompute {}`)",
        d.join("plain.pre").display(),
        pm.hash,
        sheer.display(),
        sm.hash,
        sheer.display()
    );
    assert_eq!(e, want);
    // A level-1 bundle named as level 0.
    let e = load_err(
        d,
        r#"Cloth(bundle: "plain.bundle", precompute: "plain.L1.pre")"#,
    );
    assert!(
        e.starts_with(&format!(
            "{sc}: materials[\"c\"].precompute: cannot load {}: it holds level 1",
            l1.display()
        )),
        "{e}"
    );
    // Same hash ("0"), different resolution.
    let f = params(Vec3::Z);
    let b = params(-Vec3::Z);
    let small = write_flat_n(d, "small", 4, &f, &b);
    precompute_level(&small, 0);
    write_flat_n(d, "big", 8, &f, &b);
    let e = load_err(d, r#"Cloth(bundle: "big.bundle", precompute: "small.pre")"#);
    assert!(
        e.contains("computed for 4×4 maps") && e.contains("8×8"),
        "{e}"
    );
    // Shadowing without data; no bundle at all.
    let e = load_err(d, r#"Cloth(bundle: "big.bundle", shadowing: true)"#);
    assert!(
        e.starts_with(&format!(
            "{sc}: materials[\"c\"].shadowing: shadowing needs precompute data for "
        )),
        "{e}"
    );
    let e = load_err(d, r#"Cloth(repeat: (2, 2))"#);
    assert!(
        e.starts_with(&format!(
            "{sc}: materials[\"c\"].bundle: no compiled bundle"
        )) && e.contains("pipeline"),
        "{e}"
    );
    let e = load_err(
        d,
        r#"Cloth(bundle: "big.bundle", precompute: "missing.pre")"#,
    );
    assert!(
        e.contains("materials[\"c\"].precompute: cannot load") && e.contains("missing.pre"),
        "{e}"
    );
}

/// Coarser levels: siblings `NAME.L<L>.pre` are found; a level without data uses the nearest
/// supplied one (the finer on a tie), and rendering a far-away cloth that needs it works.
#[test]
fn missing_levels_fall_back_to_the_nearest_supplied() {
    let dir = tempfile::tempdir().unwrap();
    let b = compile("plain.ron", dir.path());
    precompute_level(&b, 0);
    precompute_level(&b, 2);
    let s = scene_at(
        dir.path(),
        r#"Scene(camera: (from: (0, 0, 40), to: (0, 0, 0), fov: 20, fov_axis: X),
            film: (width: 8, height: 8, spp: 4),
            materials: { "c": Cloth(bundle: "plain.bundle", precompute: "plain.pre", repeat: (16, 16)) },
            shapes: [ (shape: Rectangle(width: 4, height: 4), material: "c") ],
            lights: [ Constant(radiance: (1, 1, 1)) ])"#,
    );
    let c = cloth_of(&s, 0);
    assert_eq!(
        c.maps.precompute.keys().copied().collect::<Vec<_>>(),
        vec![0, 2]
    );
    let res: Vec<u32> = c.maps.levels.iter().map(|l| l.resolution).collect();
    assert_eq!(res, vec![32, 16, 8, 4, 2, 1]);
    let used: Vec<u32> = c
        .maps
        .levels
        .iter()
        .map(|l| l.shadowing.as_ref().unwrap().pre_level)
        .collect();
    assert_eq!(used, vec![0, 0, 2, 2, 2, 2]);
    // Far away, every pixel covers many tiles: coarse levels, which render without panicking.
    let levels = s.cloth_levels(8, 8);
    let (lo, hi) = levels["c"];
    assert!(
        lo >= 3 && hi <= 5,
        "far cloth uses coarse levels: {lo}..{hi}"
    );
    let out = run(&s, 2);
    assert_eq!(out.nonfinite, 0);
    assert!(image_mean(&out).0.x > 0.05);
    // The level choice: between the two nearest levels, by the sampler number.
    let mut cx = ctx_at(Vec2::new(0.3, 0.3), Vec3::Z);
    cx.dpdu_len = 1.0;
    // One level-0 texel is 1 / (16 · 32) world units along u; 2.5 levels up.
    cx.footprint = 2f32.powf(2.5) / (16.0 * 32.0);
    let lf = c.level_f(cx.footprint, cx.dpdu_len);
    assert!((lf - 2.5).abs() < 1e-4, "{lf}");
    cx.u_level = 0.4;
    assert_eq!(c.level(&cx), 3);
    cx.u_level = 0.6;
    assert_eq!(c.level(&cx), 2);
    cx.footprint = 1e6;
    assert_eq!(c.level(&cx), 5, "clamped to the coarsest level");
}

/// With shadowing on, no level finer than the finest supplied precompute is used: the maps
/// and the visibility of a vertex always come from one level (shadow rays included).
#[test]
fn levels_finer_than_the_finest_precompute_are_not_used() {
    let dir = tempfile::tempdir().unwrap();
    let b = compile("plain.ron", dir.path());
    precompute_level(&b, 2);
    let text = |shadowing: bool| {
        format!(
            r#"Scene(camera: (from: (0, 0, 4), to: (0, 0, 0), fov: 20, fov_axis: X),
            film: (width: 8, height: 8, spp: 2),
            materials: {{ "c": Cloth(bundle: "plain.bundle", precompute: "plain.pre", shadowing: {shadowing}, repeat: (2, 2)) }},
            shapes: [ (shape: Rectangle(width: 4, height: 4), material: "c") ],
            lights: [ Constant(radiance: (1, 1, 1)) ])"#
        )
    };
    // Only L2 exists beside plain.bundle (no plain.pre): supply it as a pipeline would.
    let sources = std::collections::HashMap::from([(
        "c".to_string(),
        clothc_render::scene::ClothSource {
            bundle: b.clone(),
            precompute: std::collections::BTreeMap::from([(2, dir.path().join("plain.L2.pre"))]),
            shadowing: None,
            ..Default::default()
        },
    )]);
    for (shadowing, finest) in [(true, 2), (false, 0)] {
        let s = clothc_render::Scene::from_str_with(
            &text(shadowing),
            &dir.path().join("s.ron"),
            &sources,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let c = cloth_of(&s, 0);
        assert_eq!(c.maps.finest_shadowed, 2);
        let mut cx = ctx_at(Vec2::new(0.3, 0.3), Vec3::Z);
        cx.dpdu_len = 1.0;
        cx.footprint = 0.0; // a shadow ray, or a ray far finer than a texel
        assert_eq!(c.level(&cx), finest, "shadowing {shadowing}");
        cx.footprint = 1e6;
        assert_eq!(c.level(&cx), 5);
    }
}

/// Near cloth uses finer levels than far cloth (`Scene::cloth_levels`).
#[test]
fn cloth_levels_follow_the_footprint() {
    let dir = tempfile::tempdir().unwrap();
    compile("plain.ron", dir.path());
    let at = |z: f32, w: u32| {
        let s = scene_at(
            dir.path(),
            &format!(
                r#"Scene(camera: (from: (0, 0, {z}), to: (0, 0, 0), fov: 30, fov_axis: X),
            film: (width: 8, height: 8, spp: 1),
            materials: {{ "c": Cloth(bundle: "plain.bundle", repeat: (800, 800)), "d": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) }},
            shapes: [ (shape: Rectangle(width: 200, height: 200), material: "c") ])"#
            ),
        );
        s.cloth_levels(w, w)
    };
    // 25 cm tiles of 32 texels (7.8 mm each): a pixel is 1 mm wide 1 m away at 512 px, and
    // 17 cm wide 20 m away at 64 px (about 21 texels: level 4).
    let near = at(1.0, 512)["c"];
    let far = at(20.0, 64)["c"];
    assert_eq!(near.0, 0, "close up at 512 px: level 0 ({near:?})");
    assert!(
        far.0 > near.1,
        "far at 64 px is coarser: {far:?} vs {near:?}"
    );
    assert!(
        !at(1.0, 64).contains_key("d"),
        "only cloth materials are listed"
    );
}

/// `Scene::load_with`: a pipeline supplies the bundle and precompute of a material whose
/// scene entry has none; the report says what was loaded.
#[test]
fn pipeline_sources_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let b = compile("sheer-plain.ron", d);
    let pre = precompute_level(&b, 0);
    let scene = d.join("s.ron");
    std::fs::write(
        &scene,
        r#"Scene(camera: (from: (0, 0, 3), to: (0, 0, 0), fov: 40, fov_axis: X),
            film: (width: 4, height: 4, spp: 1),
            materials: { "shade": Cloth(repeat: (2, 2)), "floor": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)) },
            shapes: [ (shape: Rectangle(width: 2, height: 2), material: "shade") ])"#,
    )
    .unwrap();
    let e = Scene::load(&scene).err().expect("no bundle").to_string();
    assert!(
        e.contains("materials[\"shade\"].bundle") && e.contains("pipeline"),
        "{e}"
    );
    let mut sources = HashMap::new();
    sources.insert(
        "shade".to_owned(),
        ClothSource {
            bundle: b.clone(),
            precompute: BTreeMap::from([(0, pre.clone())]),
            shadowing: None,
            ..Default::default()
        },
    );
    let s = Scene::load_with(&scene, &sources).unwrap_or_else(|e| panic!("{e}"));
    let c = cloth_of(
        &s,
        s.material_names.iter().position(|n| n == "shade").unwrap(),
    );
    assert!(c.shadowing);
    assert_eq!(c.maps.bundle, b);
    let report = s.cloth_report();
    assert_eq!(report.len(), 1, "{report:?}");
    assert!(
        report[0].starts_with("cloth \"shade\": bundle ")
            && report[0].contains("shadowing on (precompute levels 0)")
            && report[0].contains("gaps"),
        "{}",
        report[0]
    );
    // shadowing: Some(false) overrides; no precompute + Some(true) is an error.
    sources.get_mut("shade").unwrap().shadowing = Some(false);
    let s = Scene::load_with(&scene, &sources).unwrap();
    assert!(s.cloth_report()[0].contains("shadowing off (precompute levels 0 unused)"));
    sources.get_mut("shade").unwrap().precompute.clear();
    sources.get_mut("shade").unwrap().shadowing = Some(true);
    let e = Scene::load_with(&scene, &sources)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("materials[\"shade\"].shadowing"), "{e}");
    // A source for a material that is not cloth.
    let mut bad = HashMap::new();
    bad.insert(
        "floor".to_owned(),
        ClothSource {
            bundle: b,
            ..Default::default()
        },
    );
    let e = Scene::load_with(&scene, &bad).err().unwrap().to_string();
    assert!(
        e.contains("materials[\"floor\"]") && e.contains("no Cloth material"),
        "{e}"
    );
}

/// `ClothMaps::with_precompute` rejects data of the wrong resolution for their level.
#[test]
fn with_precompute_checks_levels() {
    let f = params(Vec3::Z);
    let maps = flat_maps(8, &f, &params(-Vec3::Z));
    let pre = clothc_precompute::precompute(&maps, &pre_settings(), &|_| {}).unwrap();
    let ok = ClothMaps::with_precompute("t", &maps, &BTreeMap::from([(0, pre.clone())])).unwrap();
    assert_eq!(ok.levels.len(), 4);
    let e =
        ClothMaps::with_precompute("t", &maps, &BTreeMap::from([(1, pre.clone())])).unwrap_err();
    assert!(e.contains("level 1 holds 8×8 texels"), "{e}");
    let e = ClothMaps::with_precompute("t", &maps, &BTreeMap::from([(9, pre)])).unwrap_err();
    assert!(e.contains("out of range"), "{e}");
}
