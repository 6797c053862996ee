//! Unidirectional path tracing with next-event estimation and multiple
//! importance sampling (power heuristic), Russian roulette and a maximum depth.
//!
//! - At each scattering vertex one light is chosen (by its estimated contribution there,
//!   with a uniform floor: [`crate::light_select`]; `integrator.light_selection` can pick
//!   by power or uniformly instead) and sampled (NEE);
//!   a BSDF sample continues the path. Where the continued path hits an area
//!   light or escapes to the environment, the emission is weighted against the
//!   light-sampling pdf of that direction, so both strategies count once.
//!   Delta lights (point, spot) and delta BSDF lobes take weight 1.
//! - Surfaces that pass light straight through (a [`Material::Null`], the gaps
//!   and the unscattered slab light of a `Cloth`) are crossed without counting a
//!   bounce: the camera path picks "pass" with the probability
//!   [`Material::pass_split`] gives (the pass-through weight itself, or for cloth
//!   `tau · V(x, −wo)` with the meso weight applied on top), and shadow rays
//!   multiply the pass-through weights of everything they cross. MIS keeps using
//!   the last real scattering vertex, whose direction the crossing does not change.
//! - At a cloth hit one extra sampler dimension picks the mip level (only there, so
//!   scenes without cloth keep their sample streams).
//! - Thin two-sided surfaces: the shading frame's `+z` is the front normal and
//!   both hemispheres are live, so transmission to the other side is an
//!   ordinary (non-delta) lobe.
//! - For tests, `integrator.strategy` (a [`Strategy`]) can switch MIS off and use only
//!   BSDF sampling or only light sampling for lights that have a density (area lights,
//!   environments); delta lights are always reached by NEE and delta lobes by sampling.
//!
//! [`Material::Null`]: crate::material::Material::Null
//! [`Material::pass_split`]: crate::material::Material::pass_split

use crate::camera::CameraRay;
use crate::geometry::accel::SurfaceHit;
use crate::light::Light;
use crate::light_select::Pick;
use crate::material::{Bsdf, Material, ShadingContext};
use crate::math::{offset_origin_by, power_heuristic, Frame, Rgb};
use crate::sampler::Sampler;
use crate::scene::desc::Strategy;
use crate::scene::Scene;
use crate::texture::Texture;
use glam::Vec3;

/// The local shading frame at a hit seen from `wo_w`: around the shading normal, `+x` along
/// `dp/du`, falling back to the geometric normal when the shading normal disagrees with the
/// side `wo_w` is on (so `wo.z > 0` exactly when the ray arrived from the front).
#[inline(always)]
fn shading_frame(h: &SurfaceHit, wo_w: Vec3) -> Frame {
    let frame = Frame::from_normal_tangent(h.ns, h.dpdu);
    if (frame.n.dot(wo_w) > 0.0) != (h.ng.dot(wo_w) > 0.0) {
        Frame::from_normal_tangent(h.ng, h.dpdu)
    } else {
        frame
    }
}

/// The macro surface's frame at a hit: the shading frame's own, except on explicit cloth,
/// whose facets tilt against the shape they lie on ([`ShadingContext::base`]).
#[inline(always)]
fn base_frame(h: &SurfaceHit, frame: Frame) -> Frame {
    if h.base_n == h.ns {
        frame
    } else {
        Frame::from_normal_tangent(h.base_n, h.dpdu)
    }
}

/// Where a ray leaving the hit towards `wi` starts (seen from `wo`): the hit itself, or for
/// light that crosses the surface, [`SurfaceHit::through`] (explicit cloth's other side).
#[inline(always)]
fn leave_point(h: &SurfaceHit, wo: Vec3, wi: Vec3) -> Vec3 {
    if (h.ng.dot(wi) > 0.0) == (h.ng.dot(wo) > 0.0) {
        h.p
    } else {
        h.through
    }
}

/// Whether a material may read the hit's UV coordinates; `false` only for the cases known
/// not to (a constant diffuse albedo, a null surface), which lets the hit skip computing them
/// (an `atan2` and an `acos` on an analytic sphere).
#[inline]
fn reads_uv(mat: &Material) -> bool {
    !matches!(
        mat,
        Material::Diffuse {
            albedo: Texture::Constant(_),
            ..
        } | Material::Null
    )
}

/// How many pass-through surfaces one ray segment may cross before it is dropped.
const MAX_CROSSINGS: u32 = 256;
/// Spread (radians) assumed for the ray footprint after a diffuse bounce.
const DIFFUSE_SPREAD: f32 = 0.1;

/// Ray counts, for rays/s figures.
#[derive(Clone, Copy, Debug, Default)]
pub struct RayStats {
    pub closest: u64,
    pub shadow: u64,
}

impl RayStats {
    pub fn add(&mut self, o: &RayStats) {
        self.closest += o.closest;
        self.shadow += o.shadow;
    }
}

/// Transmittance from `p` (geometric normal `ng`) towards `target` (a point on a
/// light) or, with `None`, along `wi` to infinity. Towards a point, the ray is
/// re-aimed from its offset origin so that it ends on the target itself even at
/// grazing angles (pbrt-v4's `SpawnRayTo`), and stops just short of it. `from` is the scene
/// object `p` lies on (a ray that leaves a convex light-passing shell skips the search for it,
/// [`crate::scene::Shell`]).
///
/// The ray carries the footprint a BSDF-sampled ray leaving `p` would carry (`footprint` at
/// `p`, growing by `spread` per unit length), so a cloth it crosses is read at the level a
/// path vertex there would use and both strategies of the light integral see the same cloth;
/// the choice between the two nearest levels is made by [`level_choice`] of the crossing.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn shadow(
    scene: &Scene,
    (p, ng, eps): (Vec3, Vec3, f32),
    from: u32,
    wi: Vec3,
    target: Option<Vec3>,
    (footprint, spread): (f32, f32),
    st: &mut RayStats,
) -> Rgb {
    const SHADOW_EPS: f32 = 1e-4;
    let mut o = offset_origin_by(p, ng, wi, eps);
    let seg = |o: Vec3| match target {
        Some(t) => {
            let v = t - o;
            let len = v.length();
            (v / len, len * (1.0 - SHADOW_EPS))
        }
        None => (wi, f32::INFINITY),
    };
    if !scene.has_pass_through {
        st.shadow += 1;
        let (d, tmax) = seg(o);
        let blocked = tmax > 0.0 && scene.accel.occluded(o, d, tmax);
        return if blocked { Rgb::ZERO } else { Rgb::ONE };
    }
    // Any opaque surface on the segment blocks it: one any-hit query over those alone; then
    // step, in order, only through the surfaces that pass light.
    let (accel, opaque_checked, shell) = match &scene.shadow_accels {
        Some(split) => {
            st.shadow += 1;
            let (d, tmax) = seg(o);
            if tmax.is_nan() || tmax <= 0.0 {
                return Rgb::ONE;
            }
            if split.opaque.occluded(o, d, tmax) {
                return Rgb::ZERO;
            }
            // A light inside the shell's planes: once on the shell, the ray stays inside.
            let inside = target.is_some_and(|t| split.inside(t));
            (&split.passing, true, split.shell.map(|s| (s, inside)))
        }
        None => (&scene.accel, false, None),
    };
    let mut tr = Rgb::ONE;
    let mut last = (from, p, ng);
    for _ in 0..MAX_CROSSINGS {
        let (d, tmax) = seg(o);
        if tmax.is_nan() || tmax <= 0.0 {
            return tr;
        }
        if shell.is_some_and(|(s, inside)| {
            (inside && last.0 == s.object) || s.misses(last.0, last.1, last.2, o, d)
        }) {
            return tr;
        }
        // A segment that meets the shell at most once (it has entered the shell, or it ends
        // at a light inside it) needs no search for the nearest crossing: the first is the
        // only one.
        let enters = shell.is_some_and(|(s, _)| s.enters(last.0, last.2, d));
        let once = enters || shell.is_some_and(|(_, inside)| inside);
        st.shadow += 1;
        let hit = if enters {
            accel.first_hit_from_far_end(o, d, tmax)
        } else if once {
            accel.first_hit_raw(o, d, tmax)
        } else {
            accel.intersect_raw(o, d, tmax)
        };
        let Some(raw) = hit else {
            return tr;
        };
        let obj = accel.object_of(raw.0);
        let mat = &scene.materials[scene.objects[obj as usize].material as usize];
        if !opaque_checked && !mat.has_pass_through() {
            return Rgb::ZERO;
        }
        let h = accel.attributes(o, d, raw, true);
        let frame = shading_frame(&h, -d);
        let ctx = ShadingContext {
            p: h.p,
            uv: h.uv,
            front: d.dot(h.ng) < 0.0,
            footprint: footprint + spread * (h.p - p).length(),
            dpdu_len: h.dpdu.length(),
            u_level: level_choice(h.p),
            wo: -d,
            frame,
            base: base_frame(&h, frame),
        };
        tr *= mat.pass_through(&ctx, -d);
        if tr == Rgb::ZERO {
            return tr;
        }
        last = (obj, h.p, h.ng);
        o = offset_origin_by(h.through, h.ng, d, h.eps);
    }
    Rgb::ZERO
}

/// A number in `[0, 1)` from the bits of a point, for the level choice of a shadow ray's
/// crossing (which has no sampler dimension of its own: the number of crossings varies).
/// A pure function of the point, so renders stay deterministic; for the random points of a
/// render it is spread evenly, so the coarser level is taken with the probability a path
/// vertex would take it.
#[inline]
fn level_choice(p: Vec3) -> f32 {
    let h = p.x.to_bits() ^ p.y.to_bits().rotate_left(11) ^ p.z.to_bits().rotate_left(22);
    crate::math::u01(crate::math::mix32(h))
}

/// The weight of emission found by BSDF sampling after a non-delta bounce.
fn hit_weight(strategy: Strategy, bsdf_pdf: f32, light_pdf: f32) -> f32 {
    match strategy {
        Strategy::Mis => power_heuristic(bsdf_pdf, light_pdf),
        Strategy::Bsdf => 1.0,
        // A light without a density (none here: only point/spot, never hit) would be lost.
        Strategy::Light => 0.0,
    }
}

/// Radiance along a camera ray. Always inlined, with the hot code under it (intersection,
/// hit attributes, frames, BSDF and light sampling, the sampler), into the render loop
/// (`render::render_tile`): one function the compiler schedules as a whole, with no calls
/// or spills of arguments between them (about 20 % faster on the benchmark scene).
#[inline(always)]
pub fn radiance(
    scene: &Scene,
    ray: CameraRay,
    pixel_spread: f32,
    s: &mut Sampler,
    st: &mut RayStats,
) -> Rgb {
    let cfg = &scene.settings;
    let select = &scene.light_select;
    // The light selection at the last scattering vertex, for the MIS weight of the
    // emission its BSDF sample finds.
    let mut pick = Pick::GLOBAL;
    let (mut o, mut d) = (ray.o, ray.d);
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    let mut depth = 0u32;
    let mut specular = true;
    let mut prev_pdf = 0.0f32;
    let mut prev_p = o;
    let mut crossings = 0u32;
    let (mut footprint, mut spread) = (0.0f32, pixel_spread);
    // The object, point and geometric normal the ray's origin was offset from.
    let mut from: Option<(u32, Vec3, Vec3)> = None;

    loop {
        st.closest += 1;
        let Some((raw, accel)) = scene.closest_hit(from, o, d) else {
            if let Some(ei) = scene.env {
                let env = &scene.lights[ei];
                let le = env.env_le(d);
                let w = if specular {
                    1.0
                } else {
                    hit_weight(
                        cfg.strategy,
                        prev_pdf,
                        env.env_pdf(d) * select.pmf(&pick, ei),
                    )
                };
                l += beta * le * w;
            }
            break;
        };
        let obj = scene.objects[accel.object_of(raw.0) as usize];
        let mat = &scene.materials[obj.material as usize];
        let h = accel.attributes(o, d, raw, reads_uv(mat));
        footprint += h.t * spread;
        if let Some(li) = obj.light {
            let (le, pdf) = match &scene.lights[li as usize] {
                Light::Area(a) => (a.le(h.ng, -d), a.pdf_solid_angle(prev_p, h.p, h.ng)),
                Light::Sphere(sl) => (sl.le(h.ng, -d), sl.pdf_solid_angle(prev_p, h.p, h.ng)),
                _ => (Rgb::ZERO, 0.0),
            };
            if le != Rgb::ZERO {
                let w = if specular {
                    1.0
                } else {
                    hit_weight(cfg.strategy, prev_pdf, pdf * select.pmf(&pick, li as usize))
                };
                l += beta * le * w;
            }
        }
        let wo_w = -d;
        let frame = shading_frame(&h, wo_w);
        // Only cloth draws the mip-level number, so other scenes keep their sample streams.
        let u_level = if mat.is_cloth() { s.next_1d() } else { 0.0 };
        let ctx = ShadingContext {
            p: h.p,
            uv: h.uv,
            front: d.dot(h.ng) < 0.0,
            footprint,
            dpdu_len: h.dpdu.length(),
            u_level,
            wo: wo_w,
            frame,
            base: base_frame(&h, frame),
        };
        let (bsdf, tr, p_pass) = mat.shade(&ctx);
        if mat.has_pass_through() {
            if p_pass > 0.0 && (p_pass >= 1.0 || s.next_1d() < p_pass) {
                beta *= tr / p_pass;
                crossings += 1;
                if crossings > MAX_CROSSINGS || beta == Rgb::ZERO {
                    break;
                }
                o = offset_origin_by(h.through, h.ng, d, h.eps);
                from = Some((h.object, h.p, h.ng));
                continue;
            }
            beta /= 1.0 - p_pass;
        }
        let Some(bsdf) = bsdf.as_ref() else { break };
        if depth >= cfg.max_depth {
            break;
        }
        depth += 1;
        crossings = 0;

        let wo = frame.to_local(wo_w);

        // Next-event estimation.
        if !select.is_empty() {
            pick = select.at(h.p);
            // One pair picks the light and samples it: the pick's number, remapped within
            // the light's share, is the sample's first coordinate, so the samples of each
            // light keep the pair's stratification. Delta lights read nothing more.
            let (ul0, ul1) = s.next_2d_deferred();
            let (idx, sel_pdf, ur) = select.sample(&pick, ul0).unwrap_or((0, 1.0, ul0));
            let light = &scene.lights[idx];
            let u = if light.reads_u() {
                [ur, ul1.get()]
            } else {
                [0.0; 2]
            };
            let sampled = light.sample_li(h.p, u);
            if let Some(ls) = sampled.filter(|ls| ls.delta || cfg.strategy != Strategy::Bsdf) {
                let wi = frame.to_local(ls.wi);
                let same_geo = (h.ng.dot(ls.wi) > 0.0) == (h.ng.dot(wo_w) > 0.0);
                let same_sh = wi.z * wo.z > 0.0;
                if same_geo == same_sh {
                    // Cloth evaluates f and pdf in one go (they share most of their work);
                    // the others only compute the pdf when it is needed.
                    let (f, cloth_pdf) = match bsdf {
                        Bsdf::Cloth(c) => {
                            let (f, pdf) = c.f_pdf(wo, wi);
                            (f, Some(pdf))
                        }
                        _ => (bsdf.f(wo, wi), None),
                    };
                    let f = f * wi.z.abs();
                    if f != Rgb::ZERO && ls.pdf > 0.0 {
                        let target = ls.dist.is_finite().then_some(ls.p);
                        // The footprint a non-delta BSDF sample from here would carry.
                        let fp = (footprint, spread.max(DIFFUSE_SPREAD));
                        let start = (leave_point(&h, wo_w, ls.wi), h.ng, h.eps);
                        let tr = shadow(scene, start, h.object, ls.wi, target, fp, st);
                        if tr != Rgb::ZERO {
                            let lp = ls.pdf * sel_pdf;
                            let w = if ls.delta || cfg.strategy == Strategy::Light {
                                1.0
                            } else {
                                power_heuristic(lp, cloth_pdf.unwrap_or_else(|| bsdf.pdf(wo, wi)))
                            };
                            l += beta * f * ls.li * tr * (w / lp);
                        }
                    }
                }
            }
        }

        // Continue the path.
        // A one-lobe BSDF never reads its lobe number: skip computing it.
        let uc = if bsdf.reads_uc() {
            s.next_1d()
        } else {
            s.skip_2d();
            0.0
        };
        let u = s.next_2d();
        let Some(bs) = bsdf.sample(wo, uc, u) else {
            break;
        };
        let wi_w = frame.to_world(bs.wi);
        let same_geo = (h.ng.dot(wi_w) > 0.0) == (h.ng.dot(wo_w) > 0.0);
        if same_geo != (bs.wi.z * wo.z > 0.0) {
            break;
        }
        beta *= bs.f * (bs.wi.z.abs() / bs.pdf);
        specular = bs.delta;
        prev_pdf = bs.pdf;
        prev_p = h.p;
        if !bs.delta {
            spread = spread.max(DIFFUSE_SPREAD);
        }
        o = offset_origin_by(leave_point(&h, wo_w, wi_w), h.ng, wi_w, h.eps);
        from = Some((h.object, h.p, h.ng));
        d = wi_w;

        if depth >= cfg.rr_depth {
            let m = beta.max_element();
            if m < 1.0 {
                let q = (1.0 - m).max(0.0);
                if s.next_1d() < q {
                    break;
                }
                beta /= 1.0 - q;
            }
        }
        if beta == Rgb::ZERO {
            break;
        }
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Shadow rays choose their cloth level by `level_choice` of the crossing: over the
    /// crossings of a render (points on a surface, near one another) it must be spread evenly
    /// over `[0, 1)`, or the coarser level would be taken too often or too rarely.
    #[test]
    fn level_choice_is_even_over_nearby_points() {
        let mut bins = [0u32; 16];
        let n = 256;
        for i in 0..n {
            for j in 0..n {
                // A 1 cm patch of a plane at an angle, sampled on a fine grid.
                let p = Vec3::new(0.3 + i as f32 * 4e-5, 0.8, -0.2 + j as f32 * 4e-5)
                    + Vec3::new(0.0, 1e-5, 0.0) * (i + j) as f32;
                let u = level_choice(p);
                assert!((0.0..1.0).contains(&u), "{u}");
                bins[(u * 16.0) as usize] += 1;
            }
        }
        let expect = (n * n / 16) as f32;
        for (k, &b) in bins.iter().enumerate() {
            // 4096 expected per bin; 5 standard deviations is about 320.
            assert!(
                (b as f32 - expect).abs() < 320.0,
                "bin {k}: {b} of {expect}"
            );
        }
        assert_eq!(
            level_choice(Vec3::new(0.1, 0.2, 0.3)),
            level_choice(Vec3::new(0.1, 0.2, 0.3))
        );
    }
}
