//! Test-only chi-square harness for direction samplers (after Mitsuba 3's
//! `chi2.py`): the sphere is cut into equal-area cells (`cos θ` × `φ`), the
//! sampler fills a histogram, the pdf integrated over each cell gives the
//! expected counts, cells expecting fewer than 5 are pooled, and a sample in a
//! cell whose pdf is zero fails at once.

use crate::sampler::{Sampler, SOBOL_PAIRS};
use glam::Vec3;
use std::f32::consts::PI;

const NZ: usize = 16;
const NPHI: usize = 32;

fn cell(d: Vec3) -> usize {
    let z = ((d.z.clamp(-1.0, 1.0) + 1.0) * 0.5 * NZ as f32) as usize;
    let mut phi = d.y.atan2(d.x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let p = (phi / (2.0 * PI) * NPHI as f32) as usize;
    z.min(NZ - 1) * NPHI + p.min(NPHI - 1)
}

/// Independent (hashed, not low-discrepancy) uniform pairs for sample `i`.
pub fn random_pair(i: u32, k: u32) -> [f32; 2] {
    Sampler::new(i, 17, i, 5).pair_at(SOBOL_PAIRS + k)
}

/// Runs the test; `sample(i)` returns a direction (or `None` for a failed
/// sample, which must be accounted for by the pdf integrating to less than 1),
/// `pdf(d)` its solid-angle density. Panics with both histograms on failure.
pub fn chi2_test(
    name: &str,
    n: u32,
    sample: impl Fn(u32) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f32,
) {
    let cells = NZ * NPHI;
    let mut obs = vec![0f64; cells];
    for i in 0..n {
        if let Some(d) = sample(i) {
            obs[cell(d.normalize())] += 1.0;
        }
    }
    // Expected counts by 32×32 midpoint quadrature per cell (cell solid angle 4π / cells);
    // fine enough for piecewise-constant pdfs whose steps do not align with the cells.
    let sub = 32;
    let mut exp = vec![0f64; cells];
    for (c, e) in exp.iter_mut().enumerate() {
        let (iz, ip) = (c / NPHI, c % NPHI);
        let mut acc = 0.0f64;
        for a in 0..sub {
            for b in 0..sub {
                let z = -1.0 + 2.0 * (iz as f32 + (a as f32 + 0.5) / sub as f32) / NZ as f32;
                let phi = 2.0 * PI * (ip as f32 + (b as f32 + 0.5) / sub as f32) / NPHI as f32;
                let r = (1.0 - z * z).max(0.0).sqrt();
                acc += pdf(Vec3::new(r * phi.cos(), r * phi.sin(), z)) as f64;
            }
        }
        *e = acc / (sub * sub) as f64 * (4.0 * PI as f64 / cells as f64) * n as f64;
    }
    for c in 0..cells {
        assert!(
            !(exp[c] == 0.0 && obs[c] > 0.0),
            "{name}: {} samples in cell {c} where the pdf is zero",
            obs[c]
        );
    }
    let (mut chi2, mut dof, mut pool_o, mut pool_e) = (0.0f64, 0usize, 0.0f64, 0.0f64);
    for c in 0..cells {
        if exp[c] < 5.0 {
            pool_o += obs[c];
            pool_e += exp[c];
        } else {
            chi2 += (obs[c] - exp[c]).powi(2) / exp[c];
            dof += 1;
        }
    }
    if pool_e >= 5.0 {
        chi2 += (pool_o - pool_e).powi(2) / pool_e;
        dof += 1;
    }
    let dof = dof.saturating_sub(1).max(1) as f64;
    // About five standard deviations above the mean of the chi-square distribution.
    let limit = dof + 5.0 * (2.0 * dof).sqrt();
    assert!(
        chi2 < limit,
        "{name}: chi2 = {chi2:.1} > {limit:.1} (dof {dof})\nobserved {obs:?}\nexpected {exp:?}"
    );
}
