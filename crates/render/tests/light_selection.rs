//! Picking lights by contribution or power (`crate::light_select`): unbiased, less noisy.
//!
//! - A scene with every kind of light (a bright small sphere, a dim rectangle, a point, a
//!   spot and a constant environment) renders the same within noise whether next-event
//!   estimation picks lights by contribution, by power or uniformly, and with MIS, BSDF
//!   sampling only and light sampling only (the MIS weights use the same per-light
//!   probability as the sampling, at the same vertex).
//! - On a bright bulb beside a dim environment (the lamp figures' lights), selection by
//!   power and by contribution carry less variance at equal samples than uniform selection.

mod common;

use clothc_render::math::Rgb;
use common::{image_mean, run, scene, trace};
use glam::Vec3;

fn many_lights(strategy: &str, selection: &str, spp: u32) -> String {
    format!(
        r#"Scene(
    camera: (from: (0, 1.2, 3.2), to: (0, 0.3, 0), fov: 35, fov_axis: X),
    film: (width: 8, height: 6, spp: {spp}, variance: true),
    integrator: (max_depth: 3, strategy: {strategy}, light_selection: {selection}),
    materials: {{
        "floor": Diffuse(albedo: Rgb(0.6, 0.5, 0.4)),
        "ball": Diffuse(albedo: Rgb(0.3, 0.6, 0.8)),
    }},
    shapes: [
        (shape: Rectangle(width: 6, height: 6), material: "floor", transform: [RotateX(-90)]),
        (shape: Sphere(radius: 0.4), material: "ball", transform: [Translate((0, 0.4, 0))]),
    ],
    lights: [
        Sphere(center: (0.9, 1.1, 0.4), radius: 0.35, radiance: (4, 3.6, 3)),
        Rectangle(width: 1, height: 1, radiance: (0.5, 0.6, 0.7),
                  transform: [RotateX(90), Translate((-0.8, 1.6, 0))]),
        Point(position: (-1, 0.8, 1.2), intensity: (0.4, 0.4, 0.4)),
        Spot(from: (0, 2, 1), to: (0, 0, 0), intensity: (2, 2, 2), cone_angle: 25),
        Constant(radiance: (0.2, 0.2, 0.24)),
    ],
)"#
    )
}

/// Along rays to four floor points (around the ball, under each light), the mean radiance
/// of 200,000 paths agrees within 4 standard errors between power and uniform selection and
/// between MIS, light sampling only and BSDF sampling only: a per-light probability that
/// differed between sampling and the MIS weight would show here.
#[test]
fn power_selection_agrees_with_uniform_and_across_strategies() {
    let combos = [
        ("Mis", "Contribution"),
        ("Light", "Contribution"),
        ("Bsdf", "Contribution"),
        ("Mis", "Power"),
        ("Mis", "Uniform"),
        ("Light", "Power"),
        ("Light", "Uniform"),
        ("Bsdf", "Power"),
    ];
    let scenes: Vec<_> = combos
        .iter()
        .map(|(st, sel)| scene(&many_lights(st, sel, 1)))
        .collect();
    let o = Vec3::new(0.0, 1.2, 3.2);
    for target in [
        Vec3::new(0.5, 0.0, 0.3),
        Vec3::new(-0.6, 0.0, 0.1),
        Vec3::new(0.0, 0.0, 0.9),
        Vec3::new(1.2, 0.0, -0.4),
    ] {
        let runs: Vec<(Rgb, Rgb)> = scenes
            .iter()
            .map(|s| trace(s, o, target - o, 200_000))
            .collect();
        let (m0, v0) = runs[0];
        assert!(m0.min_element() > 0.01, "{target}: lit: {m0}");
        for (k, (m, v)) in runs.iter().enumerate().skip(1) {
            let z = (*m - m0) / (*v + v0).map(f32::sqrt);
            assert!(
                z.abs().max_element() < 4.0,
                "{target}: {:?} gives {m}, {:?} {m0}: z = {z}",
                combos[k],
                combos[0]
            );
        }
    }
}

/// A bulb of 25 W beside an environment of about 1 W: uniform selection spends half the
/// light samples on the environment. Power selection must at least halve the variance of
/// the image at equal samples (it gives the bulb about 0.9 of them).
#[test]
fn power_selection_is_less_noisy_with_a_bright_bulb_and_a_dim_environment() {
    let text = |selection: &str| {
        format!(
            r#"Scene(
    camera: (from: (0, 1.0, 2.5), to: (0, 0.2, 0), fov: 40, fov_axis: X),
    film: (width: 16, height: 12, spp: 64, variance: true),
    integrator: (max_depth: 2, light_selection: {selection}),
    materials: {{ "floor": Diffuse(albedo: Rgb(0.6, 0.6, 0.6)) }},
    shapes: [ (shape: Rectangle(width: 4, height: 4), material: "floor", transform: [RotateX(-90)]) ],
    lights: [
        Sphere(center: (0, 0.5, 0), radius: 0.006, radiance: (18000, 16200, 12600)),
        Constant(radiance: (0.01, 0.01, 0.012)),
    ],
)"#
        )
    };
    let uniform = run(&scene(&text("Uniform")), 2);
    let (mu, vu) = image_mean(&uniform);
    for sel in ["Power", "Contribution"] {
        let (mp, vp) = image_mean(&run(&scene(&text(sel)), 2));
        let z = (mp - mu) / (vp + vu).map(f32::sqrt);
        assert!(
            z.abs().max_element() < 4.0,
            "{sel}: means {mp} vs {mu}, z = {z}"
        );
        for c in 0..3 {
            assert!(
                vp[c] * 2.0 < vu[c],
                "{sel}, channel {c}: variance {} against uniform {}",
                vp[c],
                vu[c]
            );
        }
    }
}
