//! Which light next-event estimation samples: by power, with a floor.
//!
//! A scene's lights are picked with probability
//!
//! ```text
//! p_i = (1 - UNIFORM_SHARE) · Φ_i / ΣΦ  +  UNIFORM_SHARE / n
//! ```
//!
//! where `Φ_i` is the light's emitted power ([`Light::power`], the mean of its RGB channels)
//! and `n` the number of lights. Power alone is pbrt-v4's `PowerLightSampler`: a dim
//! environment beside a bright bulb no longer gets half the samples. The uniform share
//! bounds what power gets wrong — a powerful light that is shut out of the view (a sun
//! behind a closed wall) — to at most `1 / UNIFORM_SHARE` times the variance of picking
//! uniformly. `Uniform` (`light_selection: Uniform` in a scene's `integrator`) is the old
//! choice, kept for comparisons.
//!
//! A light's probability is one number, `cdf[i+1] - cdf[i]`, used both when it is sampled
//! and when BSDF sampling hits it (the MIS weight), so the two always agree.

use crate::light::Light;
use crate::scene::LightSelection;

/// The share of the selection probability spread uniformly over the lights.
pub const UNIFORM_SHARE: f32 = 0.1;

/// A discrete distribution over a scene's lights.
#[derive(Debug, Clone)]
pub struct LightSelect {
    /// `cdf[0] = 0`, `cdf[n] = 1`, non-decreasing.
    cdf: Vec<f32>,
}

impl LightSelect {
    /// The selection for `lights` in a scene whose bounding sphere has radius
    /// `scene_radius` (the environment's power is what falls on a disc of that radius).
    pub fn new(lights: &[Light], scene_radius: f32, how: LightSelection) -> Self {
        let n = lights.len();
        let powers: Vec<f64> = lights
            .iter()
            .map(|l| {
                let p = l.power(scene_radius) as f64;
                if p.is_finite() {
                    p.max(0.0)
                } else {
                    0.0
                }
            })
            .collect();
        let total: f64 = powers.iter().sum();
        let share = match how {
            LightSelection::Power if total > 0.0 && total.is_finite() => UNIFORM_SHARE as f64,
            _ => 1.0,
        };
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f32);
        let mut acc = 0.0f64;
        for p in &powers {
            let by_power = if share < 1.0 { p / total } else { 0.0 };
            acc += (1.0 - share) * by_power + share / n as f64;
            cdf.push(acc as f32);
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        // Rounding may not leave the sums monotone by a hair: make them.
        for i in 1..cdf.len() {
            cdf[i] = cdf[i].max(cdf[i - 1]).min(1.0);
        }
        LightSelect { cdf }
    }

    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The probability of picking light `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.cdf[i + 1] - self.cdf[i]
    }

    /// Picks a light with `u` in `[0, 1)`: `(index, its probability)`. Never a light of
    /// probability 0 (its cell is empty). `None` when there are no lights.
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32)> {
        let n = self.len();
        if n == 0 {
            return None;
        }
        // The last i with cdf[i] <= u; cells of zero width are skipped by `<=`.
        let i = self.cdf[1..n].partition_point(|&c| c <= u).min(n - 1);
        Some((i, self.pmf(i)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;
    use glam::Vec3;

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
        let total: f32 = (0..3).map(|i| s.pmf(i)).sum();
        assert!((total - 1.0).abs() < 1e-6);
        let floor = UNIFORM_SHARE / 3.0;
        assert!(
            (s.pmf(0) - (0.9 * 0.9 + floor)).abs() < 1e-6,
            "{}",
            s.pmf(0)
        );
        assert!(
            (s.pmf(1) - (0.9 * 0.1 + floor)).abs() < 1e-6,
            "{}",
            s.pmf(1)
        );
        assert!((s.pmf(2) - floor).abs() < 1e-6, "{}", s.pmf(2));
        let u = LightSelect::new(&lights, 1.0, LightSelection::Uniform);
        for i in 0..3 {
            assert!((u.pmf(i) - 1.0 / 3.0).abs() < 1e-6);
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
            let (i, p) = s.sample(u).unwrap();
            assert_eq!(p, s.pmf(i));
            hits[i] += 1;
        }
        for (i, h) in hits.iter().enumerate() {
            let want = s.pmf(i) * n as f32;
            assert!(
                (*h as f32 - want).abs() <= 2.0,
                "light {i}: {h} against {want}"
            );
        }
        assert_eq!(s.sample(0.0).unwrap().0, 0);
        assert_eq!(s.sample(1.0 - f32::EPSILON).unwrap().0, 3);
    }

    #[test]
    fn dark_infinite_and_missing_lights_fall_back_to_uniform() {
        let dark = [point(0.0), point(0.0)];
        let s = LightSelect::new(&dark, 1.0, LightSelection::Power);
        assert_eq!(s.pmf(0), 0.5);
        assert_eq!(s.pmf(1), 0.5);
        let inf = [point(f32::INFINITY), point(1.0)];
        let s = LightSelect::new(&inf, 1.0, LightSelection::Power);
        assert!(s.pmf(0) > 0.0 && s.pmf(1) > 0.0 && s.pmf(0).is_finite());
        let none = LightSelect::new(&[], 1.0, LightSelection::Power);
        assert!(none.is_empty());
        assert!(none.sample(0.5).is_none());
    }
}
