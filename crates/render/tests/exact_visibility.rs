//! `visibility: Exact`: the meso model reading the precompute's exact horizons and exact `F`
//! instead of the ASG lobes (`clothc precompute --exact`), so that the ASG's own error can be
//! told apart from the estimator's (issue 15).

mod common;
use clothc_render::cloth::{visibility, Vis};
use clothc_render::material::{Bsdf, Material};
use common::bundles::{compile, precompute_exact_to, precompute_to, write_flat_n};
use common::meso::{cloth_of, ctx_at, load_err, panel_scene, params, scene_at};
use common::run;
use glam::{Vec2, Vec3};

fn panel(mat: &str) -> String {
    panel_scene(mat, 12, 16)
}

/// Flat maps see the whole sky: exact `V ≡ 1` and `F ≡ 1`, so the render is the micro BSDF's,
/// byte for byte.
#[test]
fn flat_maps_with_exact_visibility_render_as_without_shadowing() {
    let dir = tempfile::tempdir().unwrap();
    let b = write_flat_n(dir.path(), "flat", 8, &params(Vec3::Z), &params(-Vec3::Z));
    precompute_exact_to(&b, &dir.path().join("flat.pre"));
    let exact = scene_at(
        dir.path(),
        &panel(
            r#"Cloth(bundle: "flat.bundle", precompute: "flat.pre", visibility: Exact, repeat: (9, 9))"#,
        ),
    );
    assert!(cloth_of(&exact, 0).shadowing);
    let off = scene_at(
        dir.path(),
        &panel(r#"Cloth(bundle: "flat.bundle", shadowing: false, repeat: (9, 9))"#),
    );
    let bytes = |s| run(s, 2).film.exr_bytes(true).unwrap();
    assert_eq!(bytes(&exact), bytes(&off));
}

/// On a woven tile, exact visibility is binary, reads the horizons (not the lobes), and the
/// viewed point's weight `m = V / F` averages to 1 over the tile, as it must for `F` to be the
/// visible fraction of the same `V`.
#[test]
fn exact_visibility_is_binary_and_its_weight_averages_to_one() {
    let dir = tempfile::tempdir().unwrap();
    let b = compile("plain.ron", dir.path());
    precompute_exact_to(&b, &dir.path().join("plain.pre"));
    let s = scene_at(
        dir.path(),
        &panel(r#"Cloth(bundle: "plain.bundle", precompute: "plain.pre", visibility: Exact)"#),
    );
    let c = cloth_of(&s, 0);
    let n = c.maps.resolution;
    for wo in [
        Vec3::new(0.2, 0.1, 0.97),
        Vec3::new(0.6, -0.3, 0.5),
        Vec3::new(-0.3, 0.8, 0.35),
        Vec3::new(0.1, 0.4, -0.6),
    ] {
        let wo = wo.normalize();
        let (mut sum, mut seen) = (0.0f64, 0usize);
        for k in 0..n * n {
            let uv = Vec2::new(
                ((k % n) as f32 + 0.5) / n as f32,
                1.0 - ((k / n) as f32 + 0.5) / n as f32,
            );
            let cx = ctx_at(uv, wo);
            sum += c.view_weight(&cx) as f64;
            if let Some(Bsdf::Cloth(b)) = s.materials[0].bsdf(&cx) {
                assert!(matches!(b.vis, Some(Vis::Exact(_))), "horizons are read");
                for wi in [wo, -wo, Vec3::new(0.5, 0.5, 0.2).normalize()] {
                    let v = visibility(&b.vis, wi);
                    assert!(v == 0.0 || v == 1.0, "{v}");
                }
                seen += 1;
            }
        }
        assert!(seen > 0);
        let mean = sum / (n * n) as f64;
        // F is bilinear between its cells' centres: about 1 % off there (docs/model.md 2.6).
        assert!((mean - 1.0).abs() < 0.03, "wo {wo}: mean m = {mean}");
    }
    assert!(matches!(&s.materials[0], Material::Cloth(_)));
}

#[test]
fn exact_visibility_needs_exact_horizons() {
    let dir = tempfile::tempdir().unwrap();
    let b = compile("plain.ron", dir.path());
    precompute_to(&b, &dir.path().join("plain.pre"));
    let e = load_err(
        dir.path(),
        r#"Cloth(bundle: "plain.bundle", precompute: "plain.pre", visibility: Exact)"#,
    );
    assert!(
        e.contains(r#"materials["c"].visibility"#) && e.contains("--exact"),
        "{e}"
    );
    let e = load_err(
        dir.path(),
        r#"Cloth(bundle: "plain.bundle", shadowing: false, visibility: Exact)"#,
    );
    assert!(e.contains(r#"materials["c"].visibility"#), "{e}");
}
