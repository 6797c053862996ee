//! The meso-scale estimator at one path vertex (reading A of `MODEL-NOTES.md`; derivation in
//! `docs/model.md`, section 2):
//!
//! ```text
//! f_eff(wo, wi) ≈ f(x; wo, wi) · V(x, wi) · V(x, wo) / F(wo)
//! ```
//!
//! with `x` the texel under the hit. [`ClothSurface`] holds the micro BSDF of that texel, the
//! weight `m = V(x, wo) / F(wo)` of the viewed point and the texel's two visibility lobes; it
//! is what [`crate::material::Bsdf::Cloth`] carries.

use crate::math::Rgb;
use clothc_bsdf::{ClothBsdf, View};
use clothc_precompute::Asg;
use glam::{Vec2, Vec3};

/// A texel's visibility data: its `[front, back]` ASG lobes, or (`visibility: Exact`) its
/// `[front, back]` exact horizons (one sine of elevation per azimuth).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Vis<'a> {
    Asg([Asg; 2]),
    Exact([&'a [f32]; 2]),
}

/// The cloth BSDF at one vertex: micro BSDF, viewed-point weight and visibility.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClothSurface<'a> {
    /// `f(x; wo, wi)` of the texel (all four lobes, coverage-weighted; its delta lobe is the
    /// material's pass-through).
    pub micro: ClothBsdf,
    /// `m = V(x, wo) / F(wo)`, `wo` the viewing direction of this vertex (1 without shadowing).
    pub weight: f32,
    /// The texel's visibility; `None`: `V ≡ 1`.
    pub vis: Option<Vis<'a>>,
    /// The micro BSDF's `wo`-only terms at the viewing direction, and `P_δ` (its delta
    /// choice probability there), so a vertex computes them once for the pass-through, NEE's
    /// `f` and pdf, and the sample.
    view: View,
    p_delta: f32,
}

/// `V(x, w)` from the lobes of the side `w` leaves through (`w.z > 0`: front, `< 0`: back):
/// the same side as the viewer for reflection, the other side for transmission.
#[inline]
pub fn visibility(vis: &Option<Vis>, w: Vec3) -> f32 {
    match vis {
        None => 1.0,
        Some(Vis::Asg(l)) => {
            if w.z > 0.0 {
                asg_eval(&l[0], w)
            } else if w.z < 0.0 {
                asg_eval(&l[1], w)
            } else {
                0.0
            }
        }
        Some(Vis::Exact(h)) => {
            let (side, s) = if w.z >= 0.0 { (0, 1.0) } else { (1, -1.0) };
            clothc_precompute::asg::exact_visibility(h[side], w.to_array(), s)
        }
    }
}

/// `Asg::eval(w, side)` for a `w` already on the lobe's side, written out (the same
/// operations in the same order, so the same bits; `asg_matches_the_precompute_crate` checks
/// it) so that it inlines into the path tracer.
#[inline(always)]
fn asg_eval(a: &Asg, w: Vec3) -> f32 {
    let dot = |u: [f32; 3]| w.x * u[0] + w.y * u[1] + w.z * u[2];
    let (z, x) = (a.z, a.x);
    let y = [
        z[1] * x[2] - z[2] * x[1],
        z[2] * x[0] - z[0] * x[2],
        z[0] * x[1] - z[1] * x[0],
    ];
    let (c, ux, uy) = (dot(z), dot(x), dot(y));
    let v = a.amplitude
        * c.max(0.0)
        * clothc_precompute::asg::exp_neg(-(a.lambda1 * ux * ux + a.lambda2 * uy * uy));
    v.min(1.0)
}

impl<'a> ClothSurface<'a> {
    /// The BSDF of a vertex seen from `wo` (local frame): micro BSDF, the viewed point's weight
    /// `m` and the texel's lobes (`None`: `V ≡ 1`).
    pub fn new(micro: ClothBsdf, weight: f32, vis: Option<Vis<'a>>, wo: Vec3) -> ClothSurface<'a> {
        let view = micro.view(wo);
        ClothSurface {
            micro,
            weight,
            vis,
            view,
            p_delta: micro.delta_probability_view(&view),
        }
    }

    /// The view and `P_δ` at `wo`: the stored ones for the vertex's own `wo`.
    #[inline]
    fn at(&self, wo: Vec3) -> (View, f32) {
        if wo == self.view.wo() {
            (self.view, self.p_delta)
        } else {
            let v = self.micro.view(wo);
            (v, self.micro.delta_probability_view(&v))
        }
    }

    /// `f_eff(wo, wi)` without the cosine.
    pub fn f(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if self.weight == 0.0 {
            return Rgb::ZERO;
        }
        let v = visibility(&self.vis, wi);
        if v == 0.0 {
            return Rgb::ZERO;
        }
        self.micro.eval(wo, wi) * (self.weight * v)
    }

    /// [`ClothSurface::f`] and [`ClothSurface::pdf`] together, sharing the micro BSDF's work
    /// (`ClothBsdf::eval_pdf`); the pdf is 0 where `f` is black without evaluating it.
    pub fn f_pdf(&self, wo: Vec3, wi: Vec3) -> (Rgb, f32) {
        if self.weight == 0.0 {
            return (Rgb::ZERO, 0.0);
        }
        let v = visibility(&self.vis, wi);
        if v == 0.0 {
            return (Rgb::ZERO, 0.0);
        }
        let (view, pd) = self.at(wo);
        let (f, pdf) = self.micro.eval_pdf_view(&view, wi);
        let keep = 1.0 - pd;
        let pdf = if keep <= 0.0 { 0.0 } else { pdf / keep };
        (f * (self.weight * v), pdf)
    }

    /// The density [`ClothSurface::sample`] draws `wi` with: the micro BSDF's non-delta
    /// mixture conditioned on not passing straight through (the visibility factors are
    /// weights, not part of the density).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let (view, pd) = self.at(wo);
        let keep = 1.0 - pd;
        if keep <= 0.0 {
            return 0.0;
        }
        self.micro.eval_pdf_view(&view, wi).1 / keep
    }

    /// Samples the micro BSDF's non-delta lobes: `(wi, f_eff(wo, wi), pdf)`.
    pub fn sample(&self, wo: Vec3, uc: f32, u: [f32; 2]) -> Option<(Vec3, Rgb, f32)> {
        let (view, pd) = self.at(wo);
        let (wi, f, pdf) = sample_non_delta_view(&self.micro, &view, pd, uc, u)?;
        let w = self.weight * visibility(&self.vis, wi);
        Some((wi, f * w, pdf))
    }

    /// The straight-through part for a ray travelling along `−wo`: `(weight, probability)`.
    /// The light leaves through the other side at the same texel, so it needs that side's
    /// visibility of `−wo`: `p = tau(wo) V(x, −wo)`, `weight = m p`. A camera path passes
    /// with probability `p` (at most 1) and multiplies by `weight / p = m`.
    pub fn pass(&self, wo: Vec3) -> (f32, f32) {
        let tau = if wo == self.view.wo() {
            self.micro.delta_transmittance_view(&self.view)
        } else {
            self.micro.delta_transmittance(wo)
        };
        let p = tau * visibility(&self.vis, -wo);
        (self.weight * p, p.clamp(0.0, 1.0))
    }
}

/// The probability with which `ClothBsdf::sample` picks its delta lobe at `wo`.
pub fn delta_probability(b: &ClothBsdf, wo: Vec3) -> f32 {
    // The delta lobe comes first in the lobe interval: uc = 0 picks it whenever it can be.
    b.delta_probability_view(&b.view(wo))
}

/// The largest f32 below 1.
const ONE_MINUS_EPS: f32 = 1.0 - f32::EPSILON / 2.0;

/// `pdf` of the non-delta lobes conditioned on not passing straight through.
pub fn conditional_pdf(b: &ClothBsdf, wo: Vec3, wi: Vec3) -> f32 {
    conditional_pdf_with(b, delta_probability(b, wo), wo, wi)
}

fn conditional_pdf_with(b: &ClothBsdf, pd: f32, wo: Vec3, wi: Vec3) -> f32 {
    let keep = 1.0 - pd;
    if keep <= 0.0 {
        return 0.0;
    }
    b.pdf(wo, wi) / keep
}

/// Samples the non-delta lobes: `(wi, f, pdf)` with `pdf` the conditional density.
pub fn sample_non_delta(b: &ClothBsdf, wo: Vec3, uc: f32, u: [f32; 2]) -> Option<(Vec3, Rgb, f32)> {
    sample_non_delta_with(b, delta_probability(b, wo), wo, uc, u)
}

fn sample_non_delta_with(
    b: &ClothBsdf,
    pd: f32,
    wo: Vec3,
    uc: f32,
    u: [f32; 2],
) -> Option<(Vec3, Rgb, f32)> {
    sample_non_delta_view(b, &b.view(wo), pd, uc, u)
}

fn sample_non_delta_view(
    b: &ClothBsdf,
    view: &View,
    pd: f32,
    uc: f32,
    u: [f32; 2],
) -> Option<(Vec3, Rgb, f32)> {
    let keep = 1.0 - pd;
    if keep <= 0.0 {
        return None;
    }
    let uc = (pd + uc * keep).min(ONE_MINUS_EPS);
    let s = b.sample_view(view, uc, Vec2::from(u))?;
    if s.is_delta() {
        return None;
    }
    let pdf = s.pdf / keep;
    (pdf > 0.0 && pdf.is_finite()).then_some((s.wi, s.f, pdf))
}

/// The shadowing part of a vertex: the viewed point's weight and the texel's lobes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Meso<'a> {
    pub(crate) weight: f32,
    pub(crate) vis: Option<Vis<'a>>,
}

impl Meso<'_> {
    /// The straight-through weight `m · tau · V(x, −wo)` of light crossing the texel along
    /// `−wo`, with `tau` its unscattered share (1 in a gap).
    #[inline]
    pub(crate) fn straight_through(&self, tau: f32, wo: Vec3) -> f32 {
        self.weight * tau * visibility(&self.vis, -wo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `material::Bsdf` carries a `ClothSurface` by value through the path loop: keep it
    /// small. 272 bytes since coarse texels carry their filtered fiber normals (their frame
    /// and eigenvalues, 48 bytes and a tag in the micro BSDF, and one ratio in its view); 280
    /// since the visibility may be exact horizons (a slice beside the lobes: the tag and
    /// pointer alignment of [`Vis`] add 8 bytes).
    #[test]
    fn surface_stays_small() {
        assert!(std::mem::size_of::<ClothSurface>() <= 280);
    }

    #[test]
    fn asg_matches_the_precompute_crate() {
        let lobes = [
            Asg {
                z: [0.1, -0.2, 0.974_679_4],
                x: [0.995, 0.0, -0.102_1],
                lambda1: 3.0,
                lambda2: 0.7,
                amplitude: 1.2,
            },
            Asg {
                z: [0.0, 0.3, -0.953_939_2],
                x: [0.0, 0.953_939_2, 0.3],
                lambda1: 40.0,
                lambda2: 2.5,
                amplitude: 0.9,
            },
        ];
        let vis = Some(Vis::Asg(lobes));
        for i in 0..64 {
            for j in 0..32 {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / 64.0;
                let r = (1.0 - z * z).sqrt();
                let phi = (j as f32 + 0.25) * std::f32::consts::TAU / 32.0;
                let w = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                let want = if z > 0.0 {
                    lobes[0].eval(w.to_array(), 1.0)
                } else {
                    lobes[1].eval(w.to_array(), -1.0)
                };
                assert_eq!(visibility(&vis, w).to_bits(), want.to_bits(), "{w}");
            }
        }
    }
}
