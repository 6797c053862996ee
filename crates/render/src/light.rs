//! Lights. Units: point and spot `intensity` in W/sr; area and environment
//! `radiance` in W/(m²·sr) (per linear RGB channel, as in pbrt-v4 and Mitsuba 3
//! RGB modes).
//!
//! Rectangle lights are emissive triangle meshes sampled uniformly by area;
//! sphere lights are analytic spheres sampled uniformly in the cone of
//! directions they subtend (pbrt-v4), so the geometry that is sampled is
//! exactly the geometry that is intersected.
//! Environment maps live in [`crate::envmap`].

use crate::distrib::Distribution1D;
pub use crate::envmap::EnvMap;
use crate::geometry::Sphere;
use crate::math::{sample_uniform_sphere, sample_uniform_triangle, Frame, Rgb, UNIFORM_SPHERE_PDF};
use glam::Vec3;
use std::f32::consts::PI;

/// Incident light at a point, from a light sample.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the shading point to the light.
    pub wi: Vec3,
    /// Incident radiance (or, for delta lights, intensity / r²) before dividing by `pdf`.
    pub li: Rgb,
    /// Solid-angle pdf (1 for delta lights).
    pub pdf: f32,
    /// Distance to the sampled point (`INFINITY` for the environment).
    pub dist: f32,
    /// Sampled point on the light (for the shadow ray's far end).
    pub p: Vec3,
    /// Normal at the sampled point (zero for point lights and the environment).
    pub n: Vec3,
    pub delta: bool,
}

/// An emissive triangle mesh.
#[derive(Debug, Clone)]
pub struct AreaLight {
    pub tris: Vec<[Vec3; 3]>,
    pub cdf: Distribution1D,
    pub area: f32,
    pub radiance: Rgb,
    pub two_sided: bool,
}

impl AreaLight {
    pub fn new(tris: Vec<[Vec3; 3]>, radiance: Rgb, two_sided: bool) -> Self {
        let areas: Vec<f32> = tris
            .iter()
            .map(|[a, b, c]| 0.5 * (*b - *a).cross(*c - *a).length())
            .collect();
        let area = areas.iter().sum();
        AreaLight {
            cdf: Distribution1D::new(&areas),
            tris,
            area,
            radiance,
            two_sided,
        }
    }

    /// Emitted radiance leaving the surface with normal `n` (front) in direction `w`.
    #[inline]
    pub fn le(&self, n: Vec3, w: Vec3) -> Rgb {
        if self.two_sided || n.dot(w) > 0.0 {
            self.radiance
        } else {
            Rgb::ZERO
        }
    }

    /// Solid-angle pdf of having sampled the point `pl` (normal `nl`) from `p`.
    #[inline]
    pub fn pdf_solid_angle(&self, p: Vec3, pl: Vec3, nl: Vec3) -> f32 {
        let d = pl - p;
        let d2 = d.length_squared();
        let cos = nl.dot(d).abs() / d2.sqrt();
        if cos <= 0.0 {
            return 0.0;
        }
        d2 / (cos * self.area)
    }
}

/// An emitting analytic sphere (emits outwards).
#[derive(Debug, Clone)]
pub struct SphereLight {
    pub sphere: Sphere,
    pub radiance: Rgb,
}

impl SphereLight {
    /// Emitted radiance leaving the surface point with outward normal `n` in direction `w`.
    #[inline]
    pub fn le(&self, n: Vec3, w: Vec3) -> Rgb {
        if n.dot(w) > 0.0 {
            self.radiance
        } else {
            Rgb::ZERO
        }
    }

    /// Solid-angle pdf of [`SphereLight::sample`] producing the point `pl` (normal `nl`) from `p`.
    pub fn pdf_solid_angle(&self, p: Vec3, pl: Vec3, nl: Vec3) -> f32 {
        let s = &self.sphere;
        let dc2 = (s.center - p).length_squared();
        let r2 = s.radius * s.radius;
        if dc2 <= r2 * 1.0001 {
            // Inside (or on) the sphere: uniform area sampling.
            let d = pl - p;
            let cos = nl.dot(d).abs() / d.length();
            return if cos > 0.0 {
                d.length_squared() / (cos * s.area())
            } else {
                0.0
            };
        }
        let sin2_max = r2 / dc2;
        let one_minus_cos_max = if sin2_max < 0.000_685_23 {
            sin2_max / 2.0
        } else {
            1.0 - (1.0 - sin2_max).max(0.0).sqrt()
        };
        1.0 / (2.0 * PI * one_minus_cos_max)
    }

    /// pbrt-v4's `Sphere::Sample(ctx, u)`: a point of the visible cap, uniform in solid angle.
    pub fn sample(&self, p: Vec3, u: [f32; 2]) -> Option<(Vec3, Vec3, f32)> {
        let s = &self.sphere;
        let dc2 = (s.center - p).length_squared();
        let r2 = s.radius * s.radius;
        if dc2 <= r2 * 1.0001 {
            let n = sample_uniform_sphere(u);
            let pl = s.center + n * s.radius;
            return Some((pl, n, self.pdf_solid_angle(p, pl, n)));
        }
        let sin_max = (r2 / dc2).sqrt();
        let sin2_max = sin_max * sin_max;
        let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
        let mut one_minus_cos_max = 1.0 - cos_max;
        let mut cos_t = (cos_max - 1.0) * u[0] + 1.0;
        let mut sin2_t = 1.0 - cos_t * cos_t;
        if sin2_max < 0.000_685_23 {
            sin2_t = sin2_max * u[0];
            cos_t = (1.0 - sin2_t).sqrt();
            one_minus_cos_max = sin2_max / 2.0;
        }
        let cos_a = sin2_t / sin_max + cos_t * (1.0 - sin2_t / sin2_max).max(0.0).sqrt();
        let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
        let phi = u[1] * 2.0 * PI;
        let w = Vec3::new(sin_a * phi.cos(), sin_a * phi.sin(), cos_a);
        let frame = Frame::from_normal((s.center - p).normalize());
        let n = frame.to_world(-w);
        let pl = s.center + n * s.radius;
        Some((pl, n, 1.0 / (2.0 * PI * one_minus_cos_max)))
    }
}

/// The closed set of lights.
#[derive(Debug, Clone)]
pub enum Light {
    Point {
        p: Vec3,
        intensity: Rgb,
    },
    Spot {
        p: Vec3,
        dir: Vec3,
        intensity: Rgb,
        cos_total: f32,
        cos_start: f32,
    },
    Area(AreaLight),
    Sphere(SphereLight),
    Constant {
        radiance: Rgb,
    },
    EnvMap(Box<EnvMap>),
}

/// Hermite step from 0 at `a` to 1 at `b` (a hard step at `a` when they are equal): the spot
/// light's falloff.
pub(crate) fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    if a == b {
        return if x < a { 0.0 } else { 1.0 };
    }
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The mean of the RGB channels, the scalar lights are weighed by.
pub(crate) fn mean(c: Rgb) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

impl Light {
    /// The power the light emits, the mean of its RGB channels (W), for picking lights
    /// ([`crate::light_select`]); an environment's is what falls on a disc of the scene's
    /// bounding radius, `π r² ∫ L dω` (pbrt-v4's `Phi` of infinite lights).
    pub fn power(&self, scene_radius: f32) -> f32 {
        let disc = PI * scene_radius * scene_radius;
        match self {
            Light::Point { intensity, .. } => 4.0 * PI * mean(*intensity),
            // The cone up to the middle of the falloff (pbrt-v4's SpotLight::Phi).
            Light::Spot {
                intensity,
                cos_total,
                cos_start,
                ..
            } => 2.0 * PI * mean(*intensity) * (1.0 - 0.5 * (cos_start + cos_total)),
            Light::Area(a) => {
                let sides = if a.two_sided { 2.0 } else { 1.0 };
                PI * sides * a.area * mean(a.radiance)
            }
            Light::Sphere(sl) => {
                let r = sl.sphere.radius;
                PI * 4.0 * PI * r * r * mean(sl.radiance)
            }
            Light::Constant { radiance } => disc * 4.0 * PI * mean(*radiance),
            Light::EnvMap(m) => disc * m.integral(),
        }
    }

    pub fn is_environment(&self) -> bool {
        matches!(self, Light::Constant { .. } | Light::EnvMap(_))
    }

    /// Radiance arriving along a ray that escaped the scene in direction `w`.
    #[inline]
    pub fn env_le(&self, w: Vec3) -> Rgb {
        match self {
            Light::Constant { radiance } => *radiance,
            Light::EnvMap(m) => m.le(w),
            _ => Rgb::ZERO,
        }
    }

    /// Solid-angle pdf of sampling the escaped direction `w` (environments only).
    #[inline]
    pub fn env_pdf(&self, w: Vec3) -> f32 {
        match self {
            Light::Constant { .. } => UNIFORM_SPHERE_PDF,
            Light::EnvMap(m) => m.pdf(w),
            _ => 0.0,
        }
    }

    /// Whether [`Light::sample_li`] reads its `u` (all but the delta lights do): the
    /// integrator leaves its second number uncomputed for the others.
    #[inline]
    pub fn reads_u(&self) -> bool {
        !matches!(self, Light::Point { .. } | Light::Spot { .. })
    }

    /// Samples incident light at `p` with `u` in `[0, 1)²`: a point or direction. An area
    /// light picks its triangle with `u[0]` and samples the triangle with `u[0]` remapped
    /// within the triangle's share and `u[1]`.
    #[inline(always)]
    pub fn sample_li(&self, p: Vec3, u: [f32; 2]) -> Option<LightSample> {
        match self {
            Light::Point { p: lp, intensity } => {
                let d = *lp - p;
                let d2 = d.length_squared();
                let dist = d2.sqrt();
                Some(LightSample {
                    wi: d / dist,
                    li: *intensity / d2,
                    pdf: 1.0,
                    dist,
                    p: *lp,
                    n: Vec3::ZERO,
                    delta: true,
                })
            }
            Light::Spot {
                p: lp,
                dir,
                intensity,
                cos_total,
                cos_start,
            } => {
                let d = *lp - p;
                let d2 = d.length_squared();
                let dist = d2.sqrt();
                let wi = d / dist;
                let falloff = smoothstep(*cos_total, *cos_start, (-wi).dot(*dir));
                if falloff <= 0.0 {
                    return None;
                }
                Some(LightSample {
                    wi,
                    li: *intensity * falloff / d2,
                    pdf: 1.0,
                    dist,
                    p: *lp,
                    n: Vec3::ZERO,
                    delta: true,
                })
            }
            Light::Area(a) => {
                let (i, _, ur) = a.cdf.sample_discrete(u[0]);
                let [v0, v1, v2] = a.tris[i];
                let (b1, b2) = sample_uniform_triangle([ur, u[1]]);
                let pl = v0 * (1.0 - b1 - b2) + v1 * b1 + v2 * b2;
                let n = (v1 - v0).cross(v2 - v0).normalize_or_zero();
                let d = pl - p;
                let dist = d.length();
                if dist <= 0.0 {
                    return None;
                }
                let wi = d / dist;
                let li = a.le(n, -wi);
                let pdf = a.pdf_solid_angle(p, pl, n);
                (pdf > 0.0 && pdf.is_finite() && li != Rgb::ZERO).then_some(LightSample {
                    wi,
                    li,
                    pdf,
                    dist,
                    p: pl,
                    n,
                    delta: false,
                })
            }
            Light::Sphere(sl) => {
                let (pl, n, pdf) = sl.sample(p, u)?;
                let d = pl - p;
                let dist = d.length();
                if dist <= 0.0 {
                    return None;
                }
                let wi = d / dist;
                let li = sl.le(n, -wi);
                (pdf > 0.0 && pdf.is_finite() && li != Rgb::ZERO).then_some(LightSample {
                    wi,
                    li,
                    pdf,
                    dist,
                    p: pl,
                    n,
                    delta: false,
                })
            }
            Light::Constant { radiance } => {
                let wi = sample_uniform_sphere(u);
                Some(LightSample {
                    wi,
                    li: *radiance,
                    pdf: UNIFORM_SPHERE_PDF,
                    dist: f32::INFINITY,
                    p: Vec3::ZERO,
                    n: Vec3::ZERO,
                    delta: false,
                })
            }
            Light::EnvMap(m) => {
                let (wi, li, pdf) = m.sample(u)?;
                Some(LightSample {
                    wi,
                    li,
                    pdf,
                    dist: f32::INFINITY,
                    p: Vec3::ZERO,
                    n: Vec3::ZERO,
                    delta: false,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::RgbImage;
    use glam::Mat3;

    /// Cone sampling integrates the subtended solid angle and its pdf matches.
    #[test]
    fn sphere_light_cone_sampling() {
        let sphere = Sphere {
            center: Vec3::new(0.0, 2.0, 0.0),
            radius: 0.5,
            rot: Mat3::IDENTITY,
            flip: false,
        };
        let sl = SphereLight {
            sphere,
            radiance: Rgb::ONE,
        };
        let p = Vec3::ZERO;
        let n = 64;
        let mut e = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                let (pl, nl, pdf) = sl.sample(p, u).unwrap();
                assert!(((pl - sphere.center).length() - 0.5).abs() < 1e-5);
                assert!(nl.dot(p - pl) > -1e-4, "sampled point must face p");
                assert!((sl.pdf_solid_angle(p, pl, nl) - pdf).abs() < 1e-3 * pdf);
                let wi = (pl - p).normalize();
                e += (wi.y / pdf) as f64;
            }
        }
        // Irradiance from a sphere of radiance 1: π sin²α = π / 16.
        let e = e / (n * n) as f64;
        assert!((e - PI as f64 / 16.0).abs() < 1e-3, "{e}");
    }

    #[test]
    fn area_light_pdf() {
        let a = AreaLight::new(
            vec![
                [Vec3::ZERO, Vec3::X, Vec3::Y],
                [Vec3::X, Vec3::X + Vec3::Y, Vec3::Y],
            ],
            Rgb::ONE,
            false,
        );
        assert!((a.area - 1.0).abs() < 1e-6);
        let p = Vec3::new(0.5, 0.5, 2.0);
        let s = Light::Area(a.clone()).sample_li(p, [0.5, 0.5]).unwrap();
        assert!((s.pdf - a.pdf_solid_angle(p, s.p, s.n)).abs() < 1e-5);
        assert!(Light::Area(a)
            .sample_li(Vec3::new(0.5, 0.5, -2.0), [0.5, 0.5])
            .is_none());
    }

    #[test]
    fn chi_square_of_light_samplers() {
        use crate::chi2::{chi2_test, random_pair};
        let (w, h) = (16u32, 8u32);
        let data = (0..w * h)
            .map(|i| Rgb::splat(0.1 + ((i * 7) % 11) as f32))
            .collect();
        let rot = Mat3::from_rotation_y(0.4);
        let m = EnvMap::new(
            RgbImage {
                width: w,
                height: h,
                data,
            },
            1.0,
            rot,
        );
        chi2_test(
            "envmap",
            200_000,
            |i| m.sample(random_pair(i, 0)).map(|s| s.0),
            |d| m.pdf(d),
        );
        // On the equator of the chi-square grid: its cells are thin slivers at the poles,
        // where the quadrature of a cone edge would need far more points.
        let sphere = Sphere {
            center: Vec3::new(1.5, 0.2, 0.3),
            radius: 0.6,
            rot: Mat3::IDENTITY,
            flip: false,
        };
        let sl = SphereLight {
            sphere,
            radiance: Rgb::ONE,
        };
        let p = Vec3::ZERO;
        chi2_test(
            "sphere light",
            200_000,
            |i| sl.sample(p, random_pair(i, 0)).map(|(pl, _, _)| pl - p),
            |d| match sphere.intersect(p.into(), d.into(), 0.0, f32::INFINITY) {
                Some(t) => {
                    let pl = p + d * t;
                    sl.pdf_solid_angle(p, pl, (pl - sphere.center).normalize())
                }
                None => 0.0,
            },
        );
    }
}
