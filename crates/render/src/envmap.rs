//! Equirectangular (lat-long) environment maps with luminance × sin θ
//! importance sampling. The mapping is Mitsuba 3's in a y-up world, written
//! out in [`EnvMap::dir_to_uv`]: image row 0 is the zenith (`+y`), the left
//! edge (`u = 0`) looks along `−z`, the centre column along `+z`, `u = 1/4`
//! along `+x`. Texels are looked up nearest, matching the piecewise-constant
//! sampling density exactly.

use crate::distrib::Distribution2D;
use crate::math::{luminance, Rgb};
use crate::texture::RgbImage;
use glam::{Mat3, Vec3};
use std::f32::consts::PI;

/// An equirectangular environment map with luminance × sin θ importance sampling.
#[derive(Debug, Clone)]
pub struct EnvMap {
    pub image: RgbImage,
    pub scale: f32,
    /// World → map rotation (inverse of the scene transform).
    pub to_local: Mat3,
    pub to_world: Mat3,
    pub distrib: Distribution2D,
}

impl EnvMap {
    pub fn new(image: RgbImage, scale: f32, to_world: Mat3) -> Self {
        let (w, h) = (image.width as usize, image.height as usize);
        let mut f = vec![0.0f32; w * h];
        for y in 0..h {
            let sin_t = (PI * (y as f32 + 0.5) / h as f32).sin();
            for x in 0..w {
                f[y * w + x] = luminance(image.data[y * w + x]).max(0.0) * sin_t;
            }
        }
        EnvMap {
            distrib: Distribution2D::new(&f, w, h),
            image,
            scale,
            to_local: to_world.inverse(),
            to_world,
        }
    }

    /// Mitsuba 3's lat-long mapping (y-up): `θ = acos(d.y)`, `φ = atan2(d.x, -d.z)`,
    /// `u = φ / 2π` (wrapped into `[0,1)`), `v = θ / π` (0 at the top row).
    pub fn dir_to_uv(d: Vec3) -> [f32; 2] {
        let u = d.x.atan2(-d.z) / (2.0 * PI);
        let u = if u < 0.0 { u + 1.0 } else { u };
        [u.min(1.0 - f32::EPSILON), d.y.clamp(-1.0, 1.0).acos() / PI]
    }

    pub fn uv_to_dir(uv: [f32; 2]) -> Vec3 {
        let (st, ct) = (uv[1] * PI).sin_cos();
        let (sp, cp) = (uv[0] * 2.0 * PI).sin_cos();
        Vec3::new(sp * st, ct, -cp * st)
    }

    fn lookup(&self, uv: [f32; 2]) -> Rgb {
        let x = ((uv[0] * self.image.width as f32) as i64).min(self.image.width as i64 - 1);
        let y = ((uv[1] * self.image.height as f32) as i64).min(self.image.height as i64 - 1);
        self.image.texel(x, y) * self.scale
    }

    /// `∫ L dω` over the sphere of the mean of the RGB channels: each texel's radiance
    /// times the solid angle of its cell, `(2π/w)(π/h) sin θ`.
    pub fn integral(&self) -> f32 {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let cell = 2.0 * std::f64::consts::PI * std::f64::consts::PI / (w * h).max(1) as f64;
        let mut sum = 0.0f64;
        for y in 0..h {
            let sin_t = (std::f64::consts::PI * (y as f64 + 0.5) / h as f64).sin();
            let row: f64 = self.image.data[y * w..(y + 1) * w]
                .iter()
                .map(|c| ((c.x + c.y + c.z) as f64 / 3.0).max(0.0))
                .sum();
            sum += row * sin_t;
        }
        (sum * cell * self.scale as f64) as f32
    }

    pub fn le(&self, w: Vec3) -> Rgb {
        self.lookup(Self::dir_to_uv(self.to_local * w))
    }

    pub fn pdf(&self, w: Vec3) -> f32 {
        let uv = Self::dir_to_uv(self.to_local * w);
        let st = (uv[1] * PI).sin();
        if st <= 0.0 {
            return 0.0;
        }
        self.distrib.pdf(uv) / (2.0 * PI * PI * st)
    }

    pub fn sample(&self, u: [f32; 2]) -> Option<(Vec3, Rgb, f32)> {
        let (uv, p) = self.distrib.sample(u);
        let st = (uv[1] * PI).sin();
        if p <= 0.0 || st <= 0.0 {
            return None;
        }
        let d = self.to_world * Self::uv_to_dir(uv);
        Some((d, self.lookup(uv), p / (2.0 * PI * PI * st)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{sample_uniform_sphere, UNIFORM_SPHERE_PDF};

    #[test]
    fn latlong_round_trip_and_orientation() {
        for uv in [[0.1, 0.2], [0.6, 0.5], [0.9, 0.8]] {
            let d = EnvMap::uv_to_dir(uv);
            let b = EnvMap::dir_to_uv(d);
            assert!((uv[0] - b[0]).abs() < 1e-5 && (uv[1] - b[1]).abs() < 1e-5);
        }
        assert!(EnvMap::uv_to_dir([0.3, 0.0]).y > 0.999);
        assert!((EnvMap::uv_to_dir([0.0, 0.5]) - -Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn envmap_sampling_pdf_consistent_and_normalised() {
        let (w, h) = (8u32, 4u32);
        let data = (0..w * h)
            .map(|i| Rgb::splat(1.0 + (i % 5) as f32))
            .collect();
        let m = EnvMap::new(
            RgbImage {
                width: w,
                height: h,
                data,
            },
            1.0,
            Mat3::IDENTITY,
        );
        // ∫ pdf dω = 1 via uniform sphere quadrature.
        let n = 200;
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                let d = sample_uniform_sphere([
                    (i as f32 + 0.5) / n as f32,
                    (j as f32 + 0.5) / n as f32,
                ]);
                s += m.pdf(d) / UNIFORM_SPHERE_PDF;
            }
        }
        assert!(
            (s / (n * n) as f32 - 1.0).abs() < 0.01,
            "{}",
            s / (n * n) as f32
        );
        for k in 0..50 {
            let (d, _, p) = m
                .sample([
                    (k as f32 + 0.3) / 50.0,
                    ((k * 17) % 50) as f32 / 50.0 + 0.01,
                ])
                .unwrap();
            assert!((m.pdf(d) - p).abs() < 1e-3 * p, "{} {}", m.pdf(d), p);
        }
    }
}
