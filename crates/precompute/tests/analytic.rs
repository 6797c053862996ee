//! Cases with known answers: flat maps, a periodic V-groove and step edge (horizon in closed
//! form), periodicity, a dense compiled weave and one at the maximum ply twist (`A / cos θ`
//! band), spiky maps (finiteness) and determinism across thread counts.

mod common;

use clothc_precompute::{ag, horizon, precompute, Settings};
use common::*;

fn settings(azimuths: usize, exact: bool) -> Settings {
    Settings {
        azimuths,
        ag_theta: 16,
        ag_phi: 32,
        ag_texels: 256,
        exact,
        ..Settings::default()
    }
}

#[test]
fn flat_maps_see_everything() {
    let maps = flat(32, [1.0, 0.7], 0.05);
    let pre = precompute(&maps, &settings(16, true), &|_| {}).unwrap();
    for (_, p) in pre.sides() {
        assert!(p.visible.iter().all(|&v| (v - 1.0).abs() < 1e-6));
        for t in [&p.ag, p.ag_exact.as_ref().unwrap()] {
            for i in 0..t.n_theta {
                for j in 0..t.n_phi {
                    let (th, _) = t.angles(i, j);
                    let k = i * t.n_phi + j;
                    assert!((t.f[k] - 1.0).abs() < 1e-4, "F({i},{j}) = {}", t.f[k]);
                    assert!(
                        (t.a[k] - th.cos()).abs() < 1e-4,
                        "A({i},{j}) = {} vs cos θ {}",
                        t.a[k],
                        th.cos()
                    );
                }
            }
        }
        assert!(p.fit.max < 1e-6, "{:?}", p.fit);
    }
}

/// Elevation (degrees) of a horizon stored as a sine.
fn elev(s: f32) -> f64 {
    (s as f64).asin().to_degrees()
}

#[test]
fn v_groove_horizon_matches_the_formula() {
    // h(x) = k |x − W/2| on [0, W), periodic: valley at W/2, ridges at the tile edges.
    let (n, w, k) = (64usize, 1.0f32, 0.8f32);
    let maps = maps_from(n, [w, 0.5], &|x, _| k * (x - w / 2.0).abs(), &|x, _| {
        [k * (x - w / 2.0).signum(), 0.0]
    });
    let az = 16;
    let hf = horizon::HeightField {
        n,
        px: w / n as f32,
        py: 0.5 / n as f32,
        height: &maps.front.height,
    };
    let hz = horizon::horizons(hf, az, &|| {});
    let px = (w / n as f32) as f64;
    let mut worst = 0.0f64;
    for a in 0..az {
        let phi = horizon::azimuth(a, az);
        let c = phi.cos();
        for i in 0..n {
            let x = (i as f64 + 0.5) * px;
            let (w, k) = (w as f64, k as f64);
            // Left half looking towards +x sees the far ridge at x = W (sampled at its nearest
            // texel centre, half a texel lower); right half looking +x is on the rising wall.
            let at_ridge = (c > 0.0 && i == n - 1) || (c < 0.0 && i == 0);
            let want = if c.abs() < 1e-9 || at_ridge {
                0.0
            } else if (c > 0.0) == (x < w / 2.0) {
                let d = if c > 0.0 { x } else { w - x };
                let ridge = k * (w / 2.0 - px / 2.0);
                let here = k * (w / 2.0 - d);
                ((ridge - here) * c.abs() / (w - d - px / 2.0))
                    .atan()
                    .to_degrees()
            } else {
                (k * c.abs()).atan().to_degrees()
            };
            let reach = if (c > 0.0) == (x < w / 2.0) {
                (if c > 0.0 { w - x } else { x }) / c.abs()
            } else {
                0.0
            };
            if reach > w {
                continue; // beyond the stated window
            }
            // Lines stepping along y cross the ridge between texel centres, where the linear
            // interpolation is up to k·px/2 below it: that is the stated spatial resolution.
            let steps_along_y = (phi.sin() / 0.5).abs() > (c / w).abs();
            // Beyond the near field (NEAR steps), occluders are read off a line up to half a
            // texel aside.
            let near = (horizon::NEAR + 1) as f64 * (0.5 / n as f64) / phi.sin().abs();
            let tol = if steps_along_y {
                0.02 + (k * px / 2.0 / reach.max(near)).atan().to_degrees()
            } else {
                0.02
            };
            for j in [0, n / 3, n - 1] {
                let got = elev(hz.texel(j * n + i)[a]);
                worst = worst.max((got - want).abs());
                assert!(
                    (got - want).abs() < tol,
                    "az {a} texel {i}: {got:.3}° vs {want:.3}° (tolerance {tol:.3}°)"
                );
            }
        }
    }
    eprintln!("V-groove: worst horizon error {worst:.4}°");
}

#[test]
fn step_edge_horizon_matches_the_formula() {
    // A plateau of height H on x ∈ [0, W/2), floor 0 elsewhere, periodic; anisotropic texels.
    let (n, w, hh) = (64usize, 1.0f32, 0.3f32);
    let maps = maps_from(
        n,
        [w, 0.6],
        &|x, _| if x < w / 2.0 { hh } else { 0.0 },
        &|_, _| [0.0, 0.0],
    );
    let az = 32;
    let (px, py) = (w / n as f32, 0.6 / n as f32);
    let hz = horizon::horizons(
        horizon::HeightField {
            n,
            px,
            py,
            height: &maps.front.height,
        },
        az,
        &|| {},
    );
    for a in 0..az {
        let phi = horizon::azimuth(a, az);
        let (s, c) = phi.sin_cos();
        // Only azimuths whose lines step along x (the edge is sampled at texel centres there).
        if (c / px as f64).abs() < (s / py as f64).abs() {
            continue;
        }
        for i in 0..n {
            let x = (i as f64 + 0.5) * px as f64;
            let on_floor = x > w as f64 / 2.0;
            let want = if !on_floor {
                0.0
            } else {
                // Nearest plateau texel centre ahead: W + px/2 (towards +x), W/2 − px/2 (towards −x).
                let edge = if c > 0.0 {
                    w as f64 + px as f64 / 2.0
                } else {
                    w as f64 / 2.0 - px as f64 / 2.0
                };
                (hh as f64 * c.abs() / (edge - x).abs()).atan().to_degrees()
            };
            let got = elev(hz.texel((n / 2) * n + i)[a]);
            assert!(
                (got - want).abs() < 0.02,
                "az {a} texel {i}: {got:.3}° vs {want:.3}°"
            );
        }
    }
}

#[test]
fn half_tile_shift_shifts_v_and_keeps_ag() {
    let (_, maps) = compiled("twill-2-2.ron", 64);
    let n = 64usize;
    let s = settings(16, true);
    let a = precompute(&maps, &s, &|_| {}).unwrap();
    let b = precompute(&shifted(&maps, n / 2, n / 2), &s, &|_| {}).unwrap();
    for (pa, pb) in [(&a.front, &b.front), (&a.back, &b.back)] {
        let (pa, pb) = (pa.as_ref().unwrap(), pb.as_ref().unwrap());
        let mut same = 0;
        let mut diffs = Vec::new();
        for k in 0..n * n {
            let (i, j) = (k % n, k / n);
            let ks = ((j + n / 2) % n) * n + (i + n / 2) % n;
            diffs.push((pa.visible[k] - pb.visible[ks]).abs());
            if (pa.visible[k] - pb.visible[ks]).abs() < 1e-3 {
                same += 1;
            }
        }
        diffs.sort_by(f32::total_cmp);
        eprintln!(
            "shift: |Δvisible| median {} p90 {} p99 {} max {}",
            diffs[diffs.len() / 2],
            diffs[diffs.len() * 9 / 10],
            diffs[diffs.len() * 99 / 100],
            diffs[diffs.len() - 1]
        );
        let _ = same;
        // Lines are shared between texels, so a shift moves each texel's occluder profile by up
        // to half a texel across the sweep: V moves with the maps to that resolution.
        assert!(
            diffs[diffs.len() / 2] < 0.01 && diffs[diffs.len() * 99 / 100] < 0.05,
            "visibility did not follow the shift"
        );
        // Along the axes the lines are exact: the horizons follow the shift exactly.
        let (ha, hb) = (pa.horizons.as_ref().unwrap(), pb.horizons.as_ref().unwrap());
        for k in 0..n * n {
            let (i, j) = (k % n, k / n);
            let ks = ((j + n / 2) % n) * n + (i + n / 2) % n;
            for a in (0..16).step_by(4) {
                assert_eq!(ha.texel(k)[a], hb.texel(ks)[a], "texel {k} azimuth {a}");
            }
        }
        for (ta, tb) in [
            (&pa.ag, &pb.ag),
            (pa.ag_exact.as_ref().unwrap(), pb.ag_exact.as_ref().unwrap()),
        ] {
            let d =
                ta.f.iter()
                    .zip(&tb.f)
                    .chain(ta.a.iter().zip(&tb.a))
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0f32, f32::max);
            eprintln!("shift: max |ΔA_G| {d}");
            assert!(d < 3e-3, "A_G changed by {d}");
        }
    }
}

#[test]
fn dense_weave_projected_area_band_and_fit_error() {
    let (_, maps) = compiled("plain.ron", 64);
    let pre = precompute(&maps, &settings(32, true), &|_| {}).unwrap();
    assert_eq!(pre.sides().count(), 2);
    for (name, p) in pre.sides() {
        let th70 = 70f32.to_radians();
        let (lo, hi) = p.ag_exact.as_ref().unwrap().a_over_cos_range(th70);
        let (alo, ahi) = p.ag.a_over_cos_range(th70);
        eprintln!(
            "{name}: A/cosθ (θ ≤ 70°) exact {lo:.4}..{hi:.4}, ASG {alo:.4}..{ahi:.4}; fit L1 {:?}",
            p.fit
        );
        assert!(lo > 0.9 && hi < 1.1, "{name}: exact A/cos θ in {lo}..{hi}");
        assert!(
            alo > 0.8 && ahi < 1.2,
            "{name}: ASG A/cos θ in {alo}..{ahi}"
        );
        assert!(
            p.fit.mean < 0.07 && p.fit.max < 0.15,
            "{name}: fit error {:?}",
            p.fit
        );
    }
}

/// A ply twist at its maximum (the extremes suite's `twist-max`: 89.9°, 2 plies on 0.4 × 0.3 mm
/// yarns, crests 1.1 µm apart) keeps the projected-area identity as well as no twist does: the
/// compiled normals describe the surface the heights do (crates/pattern's `ply_groove`). Before
/// the ply bulge was capped at round, `A / cos θ` reached 7.7 here.
#[test]
fn extreme_ply_twist_keeps_the_projected_area_band() {
    let yarn = "(spacing: PerCm(20.0), width: 0.4, thickness: 0.3, plies: 2, ply_twist: 89.9, fiber_twist: 89.9)";
    let maps = compiled_text(
        &format!("Woven(weave: Plain, warp: {yarn}, weft: {yarn})"),
        64,
        4,
    );
    let pre = precompute(&maps, &settings(32, true), &|_| {}).unwrap();
    for (name, p) in pre.sides() {
        let th70 = 70f32.to_radians();
        let (lo, hi) = p.ag_exact.as_ref().unwrap().a_over_cos_range(th70);
        let (alo, ahi) = p.ag.a_over_cos_range(th70);
        eprintln!("{name}: A/cosθ (θ ≤ 70°) exact {lo:.4}..{hi:.4}, ASG {alo:.4}..{ahi:.4}");
        assert!(
            lo > 0.85 && hi < 1.15,
            "{name}: exact A/cos θ in {lo}..{hi}"
        );
        assert!(
            alo > 0.8 && ahi < 1.2,
            "{name}: ASG A/cos θ in {alo}..{ahi}"
        );
    }
}

#[test]
fn spiky_maps_and_grazing_directions_stay_finite() {
    let mut x = 99u32;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        x as f32 / u32::MAX as f32
    };
    let n = 32;
    let mut maps = flat(n, [0.3, 2.0], 0.0);
    for k in 0..n * n {
        let r = rnd();
        let h = if r > 0.97 {
            1e4
        } else if r < 0.02 {
            -1e4
        } else {
            r * 1e-6
        };
        maps.front.height[k] = h;
        maps.back.height[k] = -h;
        // Ply normals nearly in the macro plane, and exactly in it.
        let t: [f32; 3] = if r > 0.5 {
            [0.0, 1.0, 0.0]
        } else {
            [0.999_999_9, 0.0, 0.000_45]
        };
        let l = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
        maps.front.normal[k] = [t[0] / l, t[1] / l, t[2] / l];
        maps.back.normal[k] = [t[0] / l, t[1] / l, -t[2] / l];
    }
    let s = Settings {
        azimuths: 8,
        ag_theta: 64,
        ag_phi: 8,
        ag_texels: 64,
        exact: true,
        ..Settings::default()
    };
    let pre = precompute(&maps, &s, &|_| {}).unwrap();
    for (_, p) in pre.sides() {
        for a in &p.asg {
            for v in
                a.z.iter()
                    .chain(&a.x)
                    .chain([&a.lambda1, &a.lambda2, &a.amplitude])
            {
                assert!(v.is_finite(), "{a:?}");
            }
            // Grazing directions, on and just off the plane.
            for w in [
                [1.0, 0.0, 1e-7],
                [0.0, -1.0, -1e-7],
                [
                    std::f32::consts::FRAC_1_SQRT_2,
                    std::f32::consts::FRAC_1_SQRT_2,
                    0.0,
                ],
                [0.0, 0.0, 1.0],
            ] {
                assert!(a.eval(w, 1.0).is_finite() && a.eval(w, -1.0).is_finite());
            }
        }
        for t in [&p.ag, p.ag_exact.as_ref().unwrap()] {
            assert!(t.f.iter().chain(&t.a).all(|v| v.is_finite() && *v >= 0.0));
        }
        assert!(p.visible.iter().all(|v| v.is_finite()));
        assert!(p.fit.mean.is_finite() && p.fit.max.is_finite());
    }
    let _ = ag::NP_MIN;
}

#[test]
fn same_result_at_any_thread_count() {
    let (_, maps) = compiled("sheer-plain.ron", 32);
    let s = settings(8, true);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| precompute(&maps, &s, &|_| {}).unwrap())
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn sub_grid_a_g_is_close_to_the_full_integral() {
    // A_G over one texel per 2 × 2 cell (64² of 128²) against all texels, same maps and lobes:
    // the stratified sample's error is noise of about 0.5 / 64 per cell.
    let (_, maps) = compiled("twill-2-2.ron", 128);
    let full = precompute(
        &maps,
        &Settings {
            ag_texels: 128,
            ..settings(16, true)
        },
        &|_| {},
    )
    .unwrap();
    let sub = precompute(
        &maps,
        &Settings {
            ag_texels: 64,
            ..settings(16, true)
        },
        &|_| {},
    )
    .unwrap();
    let mut worst = 0.0f32;
    for (a, b) in [(&full.front, &sub.front), (&full.back, &sub.back)] {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        for (ta, tb) in [
            (&a.ag, &b.ag),
            (a.ag_exact.as_ref().unwrap(), b.ag_exact.as_ref().unwrap()),
        ] {
            for (x, y) in ta.f.iter().zip(&tb.f).chain(ta.a.iter().zip(&tb.a)) {
                worst = worst.max((x - y).abs());
            }
        }
    }
    eprintln!("sub-grid (stride 2) vs full A_G: max |Δ| {worst}");
    assert!(worst < 0.03, "{worst}");
}
