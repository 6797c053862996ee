//! Coarse levels keep the far field (`docs/model.md`, section 3): for every library fabric
//! family (a twill with two colours, a balanced twill, a sheer weave with gaps, a 3-ply knit)
//! and every level, the tile's reflectance and transmittance (the estimator summed over the
//! tile, straight-through light included) equal level 0's within 2 % in luminance and in
//! chromaticity, at a grid of viewing directions up to 75° on both sides; and a flat panel
//! rendered so that its pixels read level 0, about level 3 and the coarsest level has the same
//! mean radiance (within 2 % and within noise).

mod common;
use clothc_render::cloth::{far_field, Cloth, ClothMaps};
use clothc_render::math::{luminance, Rgb};
use common::bundles::*;
use common::*;
use glam::{Vec2, Vec3};
use std::sync::Arc;

/// The fabric compiled at `n²` and precomputed, as a cloth with one tile per UV unit.
fn fabric(pattern: &str, n: u32) -> (tempfile::TempDir, Cloth) {
    let dir = tempfile::tempdir().unwrap();
    let b = compile_at(pattern, dir.path(), n);
    let (_, maps) = clothc_bundle::read_map_bundle(&b).unwrap();
    let pre = clothc_precompute::precompute(&maps, &pre_settings(), &|_| {}).unwrap();
    let cm = ClothMaps::with_precompute(pattern, &maps, &pre).unwrap();
    let cloth = Cloth {
        maps: Arc::new(cm),
        repeat: Vec2::ONE,
        overrides: Default::default(),
        shadowing: true,
        mip: true,
        model: Default::default(),
    };
    (dir, cloth)
}

/// Viewing directions: normal incidence and θ = 30°, 60°, 75° at φ = 0°, 45°, 90°, on both
/// sides.
fn directions() -> Vec<Vec3> {
    let mut v = Vec::new();
    for side in [1.0f32, -1.0] {
        v.push(Vec3::new(0.0, 0.0, side));
        for th in [30f32, 60.0, 75.0] {
            for ph in [0f32, 45.0, 90.0] {
                let (t, p) = (th.to_radians(), ph.to_radians());
                v.push(Vec3::new(
                    t.sin() * p.cos(),
                    t.sin() * p.sin(),
                    side * t.cos(),
                ));
            }
        }
    }
    v
}

/// Chromaticity `(r, g) = (R, G) / (R + G + B)`.
fn chroma(c: Rgb) -> [f32; 2] {
    let s = (c.x + c.y + c.z).max(1e-12);
    [c.x / s, c.y / s]
}

/// Relative difference of `a` against the reference `b` in luminance and in each
/// chromaticity coordinate: the largest of the three.
fn difference(a: Rgb, b: Rgb) -> f32 {
    let l = (luminance(a) / luminance(b) - 1.0).abs();
    let (ca, cb) = (chroma(a), chroma(b));
    let c = (0..2)
        .map(|i| (ca[i] / cb[i] - 1.0).abs())
        .fold(0.0f32, f32::max);
    l.max(c)
}

/// Every level's `R` and `T` against level 0's, at every direction: within `tol`.
fn assert_far_field_kept(pattern: &str, n: u32) {
    let (_dir, cloth) = fabric(pattern, n);
    let levels = cloth.maps.levels.len();
    assert_eq!(levels as u32, clothc_bundle::Maps::max_level(n) + 1);
    let mut worst = (0.0f32, String::new());
    for wo in directions() {
        let a0 = far_field::albedos(&cloth, 0, wo, 16);
        assert!(
            luminance(a0.reflect) > 0.01 && luminance(a0.transmit()) > 0.01,
            "{pattern} {wo}: the tile reflects and transmits: {a0:?}"
        );
        for level in 1..levels {
            let a = far_field::albedos(&cloth, level, wo, 16);
            for (what, got, want) in [
                ("reflectance", a.reflect, a0.reflect),
                ("transmittance", a.transmit(), a0.transmit()),
            ] {
                let d = difference(got, want);
                assert!(d.is_finite(), "{pattern} {what} level {level} {wo}");
                if d > worst.0 {
                    worst = (
                        d,
                        format!("{what} at level {level}, wo {wo}: {got} vs {want}"),
                    );
                }
            }
        }
    }
    assert!(
        worst.0 < 0.02,
        "{pattern}: the far field moves by {:.2} % ({})",
        100.0 * worst.0,
        worst.1
    );
}

#[test]
fn denim_keeps_its_far_field_at_every_level() {
    assert_far_field_kept("denim.ron", 64);
}

#[test]
fn twill_keeps_its_far_field_at_every_level() {
    assert_far_field_kept("twill-2-2.ron", 64);
}

#[test]
fn sheer_weave_keeps_its_far_field_at_every_level() {
    assert_far_field_kept("sheer-plain.ron", 64);
}

#[test]
fn knit_keeps_its_far_field_at_every_level() {
    assert_far_field_kept("jersey-3ply.ron", 128);
}

/// The figures of `docs/model.md` section 3.3: per fabric and level, the largest difference
/// of `R` and `T` against level 0 over the direction grid. Run with
/// `cargo test --release -p clothc-render --test far_field -- --ignored --nocapture`;
/// `FF_PATTERNS=denim.ron:64,…` picks the fabrics and resolutions.
#[test]
#[ignore]
fn far_field_report() {
    let list = std::env::var("FF_PATTERNS").unwrap_or_else(|_| {
        "denim.ron:64,twill-2-2.ron:64,sheer-plain.ron:64,jersey-3ply.ron:128,\
         lampshade-linen.ron:64,satin-5-2.ron:64,cable-panel.ron:128"
            .into()
    });
    for item in list.split(',') {
        let (pattern, n) = item.split_once(':').expect("PATTERN:RESOLUTION");
        let (_dir, cloth) = fabric(pattern, n.parse().expect("resolution"));
        let levels = cloth.maps.levels.len();
        let mut worst = vec![0.0f32; levels];
        for wo in directions() {
            let a0 = far_field::albedos(&cloth, 0, wo, 16);
            for (level, w) in worst.iter_mut().enumerate().skip(1) {
                let a = far_field::albedos(&cloth, level, wo, 16);
                *w = w
                    .max(difference(a.reflect, a0.reflect))
                    .max(difference(a.transmit(), a0.transmit()));
            }
        }
        let cells: Vec<String> = worst
            .iter()
            .map(|w| format!("{:.2} %", 100.0 * w))
            .collect();
        println!("{pattern} {n}²: {}", cells.join(" | "));
    }
}

/// A flat panel seen head-on, filled by exactly `k × k` tiles, lit by a sky and a light at
/// 60°: `k` sets the texels per pixel (1: level 0, 8: level 3, 64: the coarsest of 64² maps).
fn panel(pattern: &str, k: f32) -> (Rgb, Rgb) {
    let dir = tempfile::tempdir().unwrap();
    let b = compile_at(pattern, dir.path(), 64);
    precompute_level(&b, 0);
    let name = pattern.trim_end_matches(".ron");
    // 10° fov from 5 units: the view is 2 · 5 · tan 5° = 0.8749 wide on the panel.
    let view = 2.0 * 5.0 * 5f32.to_radians().tan();
    let repeat = k / view * 4.0;
    let text = format!(
        r#"Scene(camera: (from: (0, 0, 5), to: (0, 0, 0), fov: 10, fov_axis: X),
            film: (width: 64, height: 64, spp: 24, variance: true),
            integrator: (max_depth: 2),
            materials: {{ "c": Cloth(bundle: "{name}.bundle", precompute: "{name}.pre",
                                     repeat: ({repeat}, {repeat})) }},
            shapes: [ (shape: Rectangle(width: 4, height: 4), material: "c") ],
            lights: [ Constant(radiance: (0.4, 0.4, 0.45)),
                      Point(position: (0, -86.6, 50), intensity: (8000, 8000, 7600)) ])"#
    );
    let s = common::meso::scene_at(dir.path(), &text);
    let out = run(&s, 2);
    assert_eq!(out.nonfinite, 0);
    image_mean(&out)
}

fn assert_panel_agrees(pattern: &str) {
    let (m0, v0) = panel(pattern, 1.0);
    for k in [8.0, 64.0] {
        let (m, v) = panel(pattern, k);
        let z = (m - m0) / (v + v0).map(f32::sqrt);
        let rel = (m / m0 - Rgb::ONE).abs().max_element();
        assert!(
            z.abs().max_element() < 4.0 && rel < 0.02,
            "{pattern}: {k}×{k} tiles in view: mean {m} vs {m0} (z = {z}, {:.2} %)",
            100.0 * rel
        );
    }
}

#[test]
fn denim_panel_looks_the_same_near_and_far() {
    assert_panel_agrees("denim.ron");
}

#[test]
fn sheer_panel_looks_the_same_near_and_far() {
    assert_panel_agrees("sheer-plain.ron");
}
