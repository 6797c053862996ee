//! What a pipeline needs to know about a scene's cloth materials before it renders: the mip
//! levels the camera's footprints ask for, the sides that rays reach, and a one-line report
//! per material.

use super::Scene;
use crate::cloth::{Cloth, ClothModel};
use crate::material::Material;
use crate::math::{offset_origin, sample_cosine_hemisphere, Frame};
use clothc_bsdf::ClothBsdf;
use glam::Vec3;
use std::collections::BTreeMap;

/// Camera rays per image axis that [`Scene::cloth_levels`] traces.
pub const LEVEL_PROBE_GRID: u32 = 64;

/// Paths per probe-grid pixel and their length for [`Scene::cloth_sides`].
pub const SIDE_PROBE_PATHS: u32 = 8;
pub const SIDE_PROBE_DEPTH: u32 = 8;

/// Which sides of one cloth material rays reach, and whether it lets light through.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SidesSeen {
    /// Probe rays that arrived at the front (`d · n_g < 0`) and at the back.
    pub front_hits: u32,
    pub back_hits: u32,
    /// [`Cloth::lets_light_through`]: then light crossing it reads both sides' visibility,
    /// so both are needed wherever either is hit.
    pub transmits: bool,
}

impl SidesSeen {
    /// `[front, back]`: the sides whose visibility the renderer reads.
    pub fn needed(&self) -> [bool; 2] {
        let any = self.front_hits + self.back_hits > 0;
        if self.transmits {
            [any, any]
        } else {
            [self.front_hits > 0, self.back_hits > 0]
        }
    }
}

/// SplitMix64: the probe's random numbers, a pure function of the path and the dimension.
fn hash_u01(key: u64) -> f32 {
    let mut z = key.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

impl Scene {
    /// For each cloth material the camera sees: the range of levels `(finest, coarsest)` the
    /// renderer's level choice ([`Cloth::level`]) would use at this film size.
    ///
    /// Measured by tracing a `64 × 64` grid of camera rays through pixel centres (primary hits
    /// only, crossing `Null` surfaces and the gaps of nothing else): at each cloth hit, the
    /// footprint `t · pixel_spread` gives the continuous level `l`; both `⌊l⌋` and `⌈l⌉` count
    /// (the renderer picks between them), clamped to the levels the maps have. Secondary
    /// bounces (which the renderer gives a wider footprint, so coarser levels) are not traced.
    /// Materials the grid never hits are absent.
    pub fn cloth_levels(&self, width: u32, height: u32) -> BTreeMap<String, (u32, u32)> {
        let mut out: BTreeMap<String, (u32, u32)> = BTreeMap::new();
        let Ok(cam) = self.camera_for(width.max(1), height.max(1)) else {
            return out;
        };
        let g = LEVEL_PROBE_GRID;
        for gy in 0..g {
            for gx in 0..g {
                let x = (gx as f32 + 0.5) / g as f32 * width as f32;
                let y = (gy as f32 + 0.5) / g as f32 * height as f32;
                let ray = cam.ray(x, y, [0.5, 0.5]);
                let (mut o, d) = (ray.o, ray.d);
                let mut travelled = 0.0f32;
                for _ in 0..64 {
                    let Some(h) = self.accel.intersect(o, d, f32::INFINITY) else {
                        break;
                    };
                    travelled += h.t;
                    let mi = self.objects[h.object as usize].material as usize;
                    match &self.materials[mi] {
                        Material::Null => {
                            o = offset_origin(h.p, h.ng, d);
                            continue;
                        }
                        Material::Cloth(c) => {
                            let l = c.level_f(travelled * cam.pixel_spread, h.dpdu.length());
                            let max = c.maps.levels.len() as u32 - 1;
                            let (lo, hi) =
                                ((l.floor() as u32).min(max), (l.ceil() as u32).min(max));
                            let e = out
                                .entry(self.material_names[mi].clone())
                                .or_insert((lo, hi));
                            *e = (e.0.min(lo), e.1.max(hi));
                        }
                        _ => {}
                    }
                    break;
                }
            }
        }
        out
    }

    /// For each cloth material a probe reaches: which of its sides rays arrive at, and whether
    /// it lets light through ([`SidesSeen`]).
    ///
    /// Measured by [`SIDE_PROBE_PATHS`] random paths from each pixel of a `64 × 64` grid,
    /// each up to [`SIDE_PROBE_DEPTH`] bounces: every surface scatters into the cosine
    /// hemisphere of the side the ray came from, and surfaces that let light through
    /// (`Null`, partly covered or transmitting diffuse surfaces, cloth that lets light
    /// through) pass the ray on to the other side half of the time (`Null` always). Lights
    /// and materials are not evaluated: this asks only what geometry paths can reach. Paths
    /// are a pure function of the scene, so the answer is the same on every run. A side that
    /// only rare paths reach may be missed; the renderer then shades it without shadowing and
    /// says so ([`crate::cloth::Shadowing::missing_side_hits`]).
    pub fn cloth_sides(&self, width: u32, height: u32) -> BTreeMap<String, SidesSeen> {
        let mut out: BTreeMap<String, SidesSeen> = BTreeMap::new();
        let Ok(cam) = self.camera_for(width.max(1), height.max(1)) else {
            return out;
        };
        let g = LEVEL_PROBE_GRID;
        for pix in 0..g * g {
            for path in 0..SIDE_PROBE_PATHS {
                let key = ((pix as u64) * SIDE_PROBE_PATHS as u64 + path as u64) << 16;
                let u = |dim: u64| hash_u01(key + dim);
                let x = ((pix % g) as f32 + u(0)) / g as f32 * width as f32;
                let y = ((pix / g) as f32 + u(1)) / g as f32 * height as f32;
                let ray = cam.ray(x, y, [u(2), u(3)]);
                let (mut o, mut d) = (ray.o, ray.d);
                let mut bounces = 0;
                for step in 0..(4 * SIDE_PROBE_DEPTH as u64) {
                    let Some(h) = self.accel.intersect(o, d, f32::INFINITY) else {
                        break;
                    };
                    let dim = 4 + 3 * step;
                    let front = d.dot(h.ng) < 0.0;
                    let mi = self.objects[h.object as usize].material as usize;
                    let can_cross = match &self.materials[mi] {
                        Material::Null => {
                            o = offset_origin(h.p, h.ng, d);
                            continue;
                        }
                        Material::Diffuse { coverage, .. } => *coverage < 1.0,
                        Material::DiffuseTransmitter { .. } => true,
                        Material::Cloth(c) => {
                            let e =
                                out.entry(self.material_names[mi].clone())
                                    .or_insert_with(|| SidesSeen {
                                        transmits: c.lets_light_through(),
                                        ..SidesSeen::default()
                                    });
                            if front {
                                e.front_hits += 1;
                            } else {
                                e.back_hits += 1;
                            }
                            e.transmits
                        }
                        Material::Baseline(_) => false,
                    };
                    let cross = can_cross && u(dim) < 0.5;
                    bounces += 1;
                    if bounces > SIDE_PROBE_DEPTH {
                        break;
                    }
                    // The side the ray arrived from, or the other one when it crosses.
                    let towards = if front { h.ng } else { -h.ng };
                    let n = if cross { -towards } else { towards };
                    let local = sample_cosine_hemisphere([u(dim + 1), u(dim + 2)]);
                    d = Frame::from_normal(n).to_world(local).normalize();
                    o = offset_origin(h.p, h.ng, d);
                }
            }
        }
        out
    }

    /// Cloth materials (in name order) whose rays hit a side the precompute left out, with
    /// how many times (after a render).
    pub fn cloth_missing_side_hits(&self) -> Vec<(String, u64)> {
        self.materials
            .iter()
            .enumerate()
            .filter_map(|(mi, m)| match m {
                Material::Cloth(c) if c.maps.missing_side_hits() > 0 => {
                    Some((self.material_names[mi].clone(), c.maps.missing_side_hits()))
                }
                _ => None,
            })
            .collect()
    }

    /// Bytes of cloth data the renderer holds (each shared map set and explicit tile once):
    /// texel records, visibility data, `F` tables, coarse levels, explicit geometry.
    pub fn cloth_bytes(&self) -> usize {
        let mut seen = Vec::new();
        let mut total = 0;
        for m in &self.materials {
            let Material::Cloth(c) = m else { continue };
            let ptr = std::sync::Arc::as_ptr(&c.maps) as usize;
            if !seen.contains(&ptr) {
                seen.push(ptr);
                let (a, b) = c.maps.bytes();
                total += a + b;
            }
            if let crate::cloth::ClothModel::Explicit { tile, .. } = &c.model {
                let ptr = std::sync::Arc::as_ptr(tile) as usize;
                if !seen.contains(&ptr) {
                    seen.push(ptr);
                    total += tile.memory_bytes();
                }
            }
        }
        total
    }

    /// One line per cloth material (in name order) for a pipeline's model report: name,
    /// bundle, resolution and levels, precompute levels loaded, shadowing on/off, and whether
    /// and how it transmits (diffuse or specular transmission albedos > 0, gaps, light
    /// straight through thin yarn at normal incidence), after the material's overrides.
    pub fn cloth_report(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for (mi, m) in self.materials.iter().enumerate() {
            match m {
                Material::Cloth(c) => lines.push(report_line(&self.material_names[mi], c)),
                Material::Baseline(b) => lines.push(format!(
                    "baseline {:?}: {}, repeat ({}, {}); reflection only, no straight-through light",
                    self.material_names[mi], b.origin, b.repeat.x, b.repeat.y
                )),
                _ => {}
            }
        }
        lines
    }
}

fn report_line(name: &str, c: &Cloth) -> String {
    let cm = &c.maps;
    let n = cm.resolution;
    let exact = cm.shadowing.as_ref().is_some_and(|s| s.exact.is_some());
    let shadow = match (&cm.precompute, c.shadowing, &c.model) {
        (_, _, ClothModel::Explicit { facet, .. }) => format!(
            "explicit reference (the height maps as geometry, {} frame)",
            if *facet { "local" } else { "macro" }
        ),
        (Some(p), true, _) => format!(
            "shadowing on ({}), {} visibility{}",
            p.display(),
            if exact { "exact" } else { "ASG" },
            if c.mip { "" } else { ", finest level only" }
        ),
        (None, _, _) => "shadowing off (no precompute)".to_owned(),
        (Some(p), false, _) => format!("shadowing off ({} unused)", p.display()),
    };
    let (mut ts, mut td, mut gaps, mut delta) = (false, false, 0usize, false);
    let texels = n as usize * n as usize;
    let mut k = 0;
    let stride = (texels / 4096).max(1);
    for front in [true, false] {
        for t in (0..texels).step_by(stride) {
            let st = glam::Vec2::new(
                ((t % n as usize) as f32 + 0.5) / n as f32,
                1.0 - ((t / n as usize) as f32 + 0.5) / n as f32,
            );
            k += 1;
            let p = c.params_at(st / c.repeat, front);
            match p {
                None => gaps += 1,
                Some(p) => {
                    ts |= p.k_ts.max_element() > 0.0;
                    td |= p.k_td.max_element() > 0.0;
                    if p.coverage < 1.0 {
                        gaps += 1;
                    }
                    let z = if front { Vec3::Z } else { -Vec3::Z };
                    delta |= ClothBsdf::new(&p).delta_transmittance(z) > 1e-3;
                }
            }
        }
    }
    let mut how = Vec::new();
    if td {
        how.push("diffuse (k_td > 0)".to_owned());
    }
    if ts {
        how.push("specular (k_ts > 0)".to_owned());
    }
    if gaps > 0 {
        how.push(format!(
            "gaps (open or partly covered: {:.0}% of sampled texels)",
            100.0 * gaps as f32 / k as f32
        ));
    }
    if delta {
        how.push("straight through thin yarn".to_owned());
    }
    let trans = if how.is_empty() {
        "opaque (no transmission)".to_owned()
    } else {
        format!("transmits: {}", how.join(", "))
    };
    format!(
        "cloth {name:?}: bundle {} ({:?}, {n}×{n}, tile {}×{} mm, repeat {}×{}), map levels 0–{} (coarse levels: prefiltered fiber lobes), {shadow}, {trans}",
        cm.bundle.display(),
        cm.name,
        cm.tile_mm[0],
        cm.tile_mm[1],
        c.repeat.x,
        c.repeat.y,
        cm.levels.len() - 1
    )
}
