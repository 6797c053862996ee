//! Which light next-event estimation samples: by each light's estimated contribution at
//! the shading point (default), by power, or uniformly (`light_selection` in a scene's
//! `integrator`: `Contribution`, `Power`, `Uniform`).
//!
//! A light is picked with probability
//!
//! ```text
//! p_i = (1 - UNIFORM_SHARE) · w_i / Σw  +  UNIFORM_SHARE / n
//! ```
//!
//! with `n` lights and weights `w_i`:
//!
//! - `Power`: the light's emitted power `Φ_i` ([`Light::power`], the mean of its RGB
//!   channels), the same at every point: pbrt-v4's `PowerLightSampler`. A dim environment
//!   beside a bright bulb no longer gets half the samples; but an environment's power is what
//!   falls on the whole scene (`π r² ∫L dω`), so a large floor makes it outweigh a point light
//!   that lights the part the camera sees.
//! - `Contribution`: an estimate of the irradiance the light gives at the shading point,
//!   unoccluded and facing it: `I / d²` for a point (spot: times its falloff there),
//!   `L π (r / d)²` for a sphere (`L π` inside it), `L A / d²` for a rectangle or mesh
//!   (capped at `L · 2π`, `d` to its centroid), `½ ∫L dω` for an environment (what a
//!   two-sided surface receives from the whole sphere). `O(n)` a vertex: used up to
//!   [`LOCAL_MAX`] lights, `Power` beyond.
//!
//! The uniform share bounds what the weights get wrong — a light that is shut out of the view
//! (a sun behind a closed wall, a bulb behind the shade's opaque top) — to at most
//! `1 / UNIFORM_SHARE` times the variance of picking uniformly.
//!
//! A light's probability is one number, `cdf[i+1] - cdf[i]`, used both when it is sampled and
//! when BSDF sampling from the same vertex hits it (the MIS weight; the integrator keeps the
//! vertex's [`Pick`]), so the two always agree.

use crate::light::{mean, smoothstep, Light};
use crate::scene::LightSelection;
use glam::Vec3;
use std::f32::consts::PI;

/// The most lights [`LightSelection::Contribution`] weighs at every vertex.
pub const LOCAL_MAX: usize = 8;

/// The share of the selection probability spread uniformly over the lights.
pub const UNIFORM_SHARE: f32 = 0.1;

/// What a light's contribution estimate needs.
#[derive(Debug, Clone, Copy)]
enum Reach {
    Point {
        p: Vec3,
        w: f32,
    },
    Spot {
        p: Vec3,
        dir: Vec3,
        cos_total: f32,
        cos_start: f32,
        w: f32,
    },
    Ball {
        c: Vec3,
        r2: f32,
        w: f32,
    },
    Patch {
        c: Vec3,
        area: f32,
        w: f32,
    },
    Everywhere {
        e: f32,
    },
}

impl Reach {
    fn of(l: &Light) -> Reach {
        match l {
            Light::Point { p, intensity } => Reach::Point {
                p: *p,
                w: mean(*intensity),
            },
            Light::Spot {
                p,
                dir,
                intensity,
                cos_total,
                cos_start,
            } => Reach::Spot {
                p: *p,
                dir: *dir,
                cos_total: *cos_total,
                cos_start: *cos_start,
                w: mean(*intensity),
            },
            Light::Sphere(sl) => Reach::Ball {
                c: sl.sphere.center,
                r2: sl.sphere.radius * sl.sphere.radius,
                w: mean(sl.radiance),
            },
            Light::Area(a) => {
                let (mut c, mut total) = (Vec3::ZERO, 0.0f32);
                for [v0, v1, v2] in &a.tris {
                    let t = 0.5 * (*v1 - *v0).cross(*v2 - *v0).length();
                    c += (*v0 + *v1 + *v2) * (t / 3.0);
                    total += t;
                }
                let c = if total > 0.0 {
                    c / total
                } else {
                    a.tris.first().map_or(Vec3::ZERO, |t| t[0])
                };
                let sides = if a.two_sided { 2.0 } else { 1.0 };
                Reach::Patch {
                    c,
                    area: a.area * sides,
                    w: mean(a.radiance),
                }
            }
            Light::Constant { .. } | Light::EnvMap(_) => Reach::Everywhere {
                e: 0.5 * l.power(1.0) / PI,
            },
        }
    }

    /// The estimated irradiance at `x`.
    #[inline]
    fn at(&self, x: Vec3) -> f32 {
        match *self {
            Reach::Point { p, w } => w / (p - x).length_squared().max(1e-12),
            Reach::Spot {
                p,
                dir,
                cos_total,
                cos_start,
                w,
            } => {
                let d = x - p;
                let d2 = d.length_squared().max(1e-12);
                let c = d.dot(dir) / d2.sqrt();
                // The spot's own falloff at the direction towards x.
                w * smoothstep(cos_total, cos_start, c) / d2
            }
            Reach::Ball { c, r2, w } => {
                w * PI * (r2 / (c - x).length_squared().max(1e-12)).min(1.0)
            }
            Reach::Patch { c, area, w } => {
                w * (area / (c - x).length_squared().max(1e-12)).min(2.0 * PI)
            }
            Reach::Everywhere { e } => e,
        }
    }
}

/// Fills `cdf[0..=n]` from the weights `w[0..n]` with the uniform share (all uniform when
/// `uniform` or when the weights sum to nothing usable).
#[inline]
fn fill_cdf(w: &[f32], cdf: &mut [f32], uniform: bool) {
    let n = w.len();
    let total: f32 = w.iter().sum();
    let share = if !uniform && total > 0.0 && total.is_finite() {
        UNIFORM_SHARE
    } else {
        1.0
    };
    let (k, floor) = (
        (1.0 - share) / if share < 1.0 { total } else { 1.0 },
        share / n as f32,
    );
    cdf[0] = 0.0;
    let mut acc = 0.0f32;
    for i in 0..n {
        let by = if share < 1.0 { w[i] * k } else { 0.0 };
        acc += by + floor;
        // Rounding may not leave the sums monotone by a hair: make them.
        cdf[i + 1] = acc.max(cdf[i]).min(1.0);
    }
    cdf[n] = 1.0;
}

/// The last `i < n` with `cdf[i] <= u`; cells of zero width are never chosen.
#[inline]
fn find(cdf: &[f32], u: f32) -> usize {
    let n = cdf.len() - 1;
    cdf[1..n].partition_point(|&c| c <= u).min(n - 1)
}

fn usable(x: f32) -> f32 {
    if x.is_finite() {
        x.max(0.0)
    } else {
        0.0
    }
}

/// How a scene's lights are picked.
#[derive(Debug, Clone)]
pub struct LightSelect {
    /// By power or uniformly: `cdf[0] = 0`, `cdf[n] = 1`, non-decreasing.
    cdf: Vec<f32>,
    /// With `Contribution` and at most [`LOCAL_MAX`] lights: what each one's estimate needs.
    reach: Vec<Reach>,
}

/// The selection at one vertex: its own distribution, or the scene's.
#[derive(Debug, Clone, Copy)]
pub struct Pick {
    cdf: [f32; LOCAL_MAX + 1],
    /// Whether `cdf` holds this vertex's distribution (else the scene's applies).
    local: bool,
}

impl Pick {
    /// The scene's distribution (power or uniform), the same everywhere.
    pub const GLOBAL: Pick = Pick {
        cdf: [0.0; LOCAL_MAX + 1],
        local: false,
    };
}

impl LightSelect {
    /// The selection for `lights` in a scene whose bounding sphere has radius
    /// `scene_radius` (the environment's power is what falls on a disc of that radius).
    pub fn new(lights: &[Light], scene_radius: f32, how: LightSelection) -> Self {
        let n = lights.len();
        let powers: Vec<f32> = lights
            .iter()
            .map(|l| usable(l.power(scene_radius)))
            .collect();
        let mut cdf = vec![0.0f32; n + 1];
        if n > 0 {
            fill_cdf(&powers, &mut cdf, how == LightSelection::Uniform);
        }
        let reach = if how == LightSelection::Contribution && n <= LOCAL_MAX {
            lights.iter().map(Reach::of).collect()
        } else {
            Vec::new()
        };
        LightSelect { cdf, reach }
    }

    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The distribution at the point `x`.
    #[inline]
    pub fn at(&self, x: Vec3) -> Pick {
        let n = self.reach.len();
        if n == 0 {
            return Pick::GLOBAL;
        }
        let mut w = [0.0f32; LOCAL_MAX];
        for (wi, r) in w.iter_mut().zip(&self.reach) {
            *wi = usable(r.at(x));
        }
        let mut pick = Pick {
            cdf: [0.0; LOCAL_MAX + 1],
            local: true,
        };
        fill_cdf(&w[..n], &mut pick.cdf[..=n], false);
        pick
    }

    /// The probability that `pick` picks light `i`.
    #[inline]
    pub fn pmf(&self, pick: &Pick, i: usize) -> f32 {
        let cdf: &[f32] = if pick.local { &pick.cdf } else { &self.cdf };
        cdf[i + 1] - cdf[i]
    }

    /// Picks a light with `u` in `[0, 1)`: `(index, its probability, u remapped)`, where the
    /// last is `u`'s position within the light's own interval of the distribution, again
    /// uniform in `[0, 1)`, so one number both picks the light and samples it (the lights
    /// picked among a sample set then inherit its stratification). Never a light of
    /// probability 0. `None` when there are no lights.
    #[inline]
    pub fn sample(&self, pick: &Pick, u: f32) -> Option<(usize, f32, f32)> {
        let n = self.len();
        if n == 0 {
            return None;
        }
        let cdf: &[f32] = if pick.local {
            &pick.cdf[..=n]
        } else {
            &self.cdf
        };
        let i = find(cdf, u);
        let p = cdf[i + 1] - cdf[i];
        Some((i, p, crate::distrib::remap(u, cdf[i], p)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;

    const G: Pick = Pick::GLOBAL;

    fn point(w: f32) -> Light {
        Light::Point {
            p: Vec3::ZERO,
            intensity: Rgb::splat(w),
        }
    }

    #[test]
    fn the_probabilities_follow_power_with_a_uniform_floor() {
        let lights = [point(9.0), point(1.0), point(0.0)];
        let s = LightSelect::new(&lights, 1.0, LightSelection::Power);
        let total: f32 = (0..3).map(|i| s.pmf(&G, i)).sum();
        assert!((total - 1.0).abs() < 1e-6);
        let floor = UNIFORM_SHARE / 3.0;
        assert!(
            (s.pmf(&G, 0) - (0.9 * 0.9 + floor)).abs() < 1e-6,
            "{}",
            s.pmf(&G, 0)
        );
        assert!(
            (s.pmf(&G, 1) - (0.9 * 0.1 + floor)).abs() < 1e-6,
            "{}",
            s.pmf(&G, 1)
        );
        assert!((s.pmf(&G, 2) - floor).abs() < 1e-6, "{}", s.pmf(&G, 2));
        let u = LightSelect::new(&lights, 1.0, LightSelection::Uniform);
        for i in 0..3 {
            assert!((u.pmf(&G, i) - 1.0 / 3.0).abs() < 1e-6);
        }
    }

    #[test]
    fn sampling_picks_each_light_with_its_probability() {
        let lights = [point(5.0), point(0.0), point(2.0), point(1.0)];
        let s = LightSelect::new(&lights, 1.0, LightSelection::Power);
        let n = 100_000;
        let mut hits = [0u32; 4];
        for k in 0..n {
            let u = (k as f32 + 0.5) / n as f32;
            let (i, p, _) = s.sample(&G, u).unwrap();
            assert_eq!(p, s.pmf(&G, i));
            hits[i] += 1;
        }
        for (i, h) in hits.iter().enumerate() {
            let want = s.pmf(&G, i) * n as f32;
            assert!(
                (*h as f32 - want).abs() <= 2.0,
                "light {i}: {h} against {want}"
            );
        }
        assert_eq!(s.sample(&G, 0.0).unwrap().0, 0);
        assert_eq!(s.sample(&G, 1.0 - f32::EPSILON).unwrap().0, 3);
    }

    /// The remapped number is uniform within each light: evenly spaced `u` give each light
    /// evenly spaced numbers over `[0, 1)` (so a stratified set stays stratified per light).
    #[test]
    fn the_remapped_number_is_uniform_within_each_light() {
        let lights = [point(5.0), point(0.0), point(2.0), point(1.0)];
        for how in [LightSelection::Power, LightSelection::Uniform] {
            let s = LightSelect::new(&lights, 1.0, how);
            let n = 20_000;
            let mut rest: [Vec<f32>; 4] = Default::default();
            for k in 0..n {
                let (i, _, r) = s.sample(&G, (k as f32 + 0.5) / n as f32).unwrap();
                assert!((0.0..1.0).contains(&r), "{r}");
                rest[i].push(r);
            }
            for (i, r) in rest.iter_mut().enumerate() {
                r.sort_by(f32::total_cmp);
                let m = r.len() as f32;
                // Kolmogorov distance to uniform: the j-th of m evenly spread values is near
                // (j + 0.5) / m, up to the cdf's f32 rounding.
                let ks = r
                    .iter()
                    .enumerate()
                    .map(|(j, &x)| (x - (j as f32 + 0.5) / m).abs())
                    .fold(0.0f32, f32::max);
                assert!(ks < 2.0 / m + 1e-4, "{how:?} light {i}: KS {ks} over {m}");
            }
        }
        // A light of probability 0 is never picked, so its remapped number never matters;
        // the ends of [0, 1) stay inside it.
        let s = LightSelect::new(&lights, 1.0, LightSelection::Power);
        for u in [0.0, 1.0 - f32::EPSILON] {
            let (_, _, r) = s.sample(&G, u).unwrap();
            assert!((0.0..1.0).contains(&r), "{u}: {r}");
        }
    }

    #[test]
    fn dark_infinite_and_missing_lights_fall_back_to_uniform() {
        let dark = [point(0.0), point(0.0)];
        let s = LightSelect::new(&dark, 1.0, LightSelection::Power);
        assert_eq!(s.pmf(&G, 0), 0.5);
        assert_eq!(s.pmf(&G, 1), 0.5);
        let inf = [point(f32::INFINITY), point(1.0)];
        let s = LightSelect::new(&inf, 1.0, LightSelection::Power);
        assert!(s.pmf(&G, 0) > 0.0 && s.pmf(&G, 1) > 0.0 && s.pmf(&G, 0).is_finite());
        let none = LightSelect::new(&[], 1.0, LightSelection::Power);
        assert!(none.is_empty());
        assert!(none.sample(&G, 0.5).is_none());
    }

    #[test]
    fn contribution_follows_the_estimated_irradiance_at_the_point() {
        let at = |x: f32, w: f32| Light::Point {
            p: Vec3::new(x, 0.0, 0.0),
            intensity: Rgb::splat(w),
        };
        // Equal bulbs at x = 0 and x = 10: near the first, it takes nearly all.
        let lights = [
            at(0.0, 1.0),
            at(10.0, 1.0),
            Light::Constant {
                radiance: Rgb::splat(0.001),
            },
        ];
        let s = LightSelect::new(&lights, 100.0, LightSelection::Contribution);
        let near = s.at(Vec3::new(1.0, 0.0, 0.0));
        let w = [1.0, 1.0 / 81.0, 0.5 * 4.0 * std::f32::consts::PI * 0.001];
        let total: f32 = w.iter().sum();
        for (i, wi) in w.iter().enumerate() {
            let want = 0.9 * wi / total + UNIFORM_SHARE / 3.0;
            assert!(
                (s.pmf(&near, i) - want).abs() < 1e-6,
                "light {i}: {} against {want}",
                s.pmf(&near, i)
            );
        }
        // Half-way the bulbs tie; the sampled index carries its own probability.
        let mid = s.at(Vec3::new(5.0, 0.0, 0.0));
        assert!((s.pmf(&mid, 0) - s.pmf(&mid, 1)).abs() < 1e-6);
        for k in 0..100 {
            let (i, p, _) = s.sample(&mid, (k as f32 + 0.5) / 100.0).unwrap();
            assert_eq!(p, s.pmf(&mid, i));
        }
        // By power the environment of a large scene outweighs both bulbs everywhere.
        let by_power = LightSelect::new(&lights, 100.0, LightSelection::Power);
        assert!(by_power.pmf(&G, 2) > 0.8, "{}", by_power.pmf(&G, 2));
    }

    #[test]
    fn contribution_estimates_stay_finite_at_and_inside_lights() {
        let lights = [
            Light::Point {
                p: Vec3::ZERO,
                intensity: Rgb::splat(1.0),
            },
            Light::Sphere(crate::light::SphereLight {
                sphere: crate::geometry::Sphere::from_transform(0.5, &glam::Mat4::IDENTITY)
                    .unwrap(),
                radiance: Rgb::splat(3.0),
            }),
            Light::Spot {
                p: Vec3::ZERO,
                dir: Vec3::Z,
                intensity: Rgb::splat(1.0),
                cos_total: 0.9,
                cos_start: 0.9,
            },
        ];
        let s = LightSelect::new(&lights, 1.0, LightSelection::Contribution);
        for x in [Vec3::ZERO, Vec3::splat(0.1), Vec3::new(0.0, 0.0, 1e30)] {
            let pick = s.at(x);
            let total: f32 = (0..3).map(|i| s.pmf(&pick, i)).sum();
            assert!((total - 1.0).abs() < 1e-5, "{x}: {total}");
            for i in 0..3 {
                assert!(
                    s.pmf(&pick, i) >= UNIFORM_SHARE / 3.0 - 1e-6,
                    "{x}: light {i}"
                );
            }
        }
    }

    #[test]
    fn more_lights_than_the_local_limit_fall_back_to_power() {
        let lights: Vec<Light> = (0..LOCAL_MAX + 1).map(|i| point(1.0 + i as f32)).collect();
        let s = LightSelect::new(&lights, 1.0, LightSelection::Contribution);
        let pick = s.at(Vec3::ONE);
        let p = LightSelect::new(&lights, 1.0, LightSelection::Power);
        for i in 0..lights.len() {
            assert_eq!(s.pmf(&pick, i), p.pmf(&G, i));
        }
    }
}
