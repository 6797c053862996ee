//! The ray-tracing acceleration structure: one obvhs BVH2 (PLOC build,
//! reinsertion-optimised, leaves collapsed by SAH) over every world-space
//! primitive of the scene: triangles and analytic spheres.
//!
//! BVH2 rather than obvhs' 8-wide CWBVH because it measured faster here:
//! `benches/render.rs` on a 65k-triangle sphere-on-plane, one thread, gave
//! BVH2 9.3–11.6 vs CWBVH 7.5–8.5 M primary rays/s and 5.9–6.4 vs 4.7–5.7 M
//! diffuse-bounce rays/s (see `docs/benchmarks.md`). Instancing is done by
//! flattening: each shape is transformed into world space before the build.

use super::mesh::Mesh;
use super::sphere::Sphere;
use glam::{Vec2, Vec3, Vec3A};
use obvhs::{
    aabb::Aabb,
    bvh2::{builder::build_bvh2, Bvh2},
    ray::{Ray, RayHit},
    BvhBuildParams,
};
use std::time::Duration;

#[derive(Clone, Copy)]
enum Prim {
    Tri(Tri),
    /// Index into `Accel::spheres`.
    Sphere(u32),
}

#[derive(Clone, Copy)]
struct Tri {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

impl Tri {
    /// Möller–Trumbore; returns `(t, b1, b2)` when `tmin < t < tmax`.
    #[inline(always)]
    fn intersect(&self, ray: &Ray) -> Option<(f32, f32, f32)> {
        let pvec = ray.direction.cross(self.e2);
        let det = self.e1.dot(pvec);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let tvec = ray.origin - self.v0;
        let b1 = tvec.dot(pvec) * inv;
        if !(0.0..=1.0).contains(&b1) {
            return None;
        }
        let qvec = tvec.cross(self.e1);
        let b2 = ray.direction.dot(qvec) * inv;
        if b2 < 0.0 || b1 + b2 > 1.0 {
            return None;
        }
        let t = self.e2.dot(qvec) * inv;
        (t > ray.tmin && t < ray.tmax).then_some((t, b1, b2))
    }
}

/// obvhs picks slab sides by `d < 0` but inverts `-0.0` to `-1/ε`: a `-0.0`
/// component then misses every box. Adding `+0.0` turns `-0.0` into `+0.0`.
#[inline(always)]
fn make_ray(o: Vec3, d: Vec3, tmax: f32) -> Ray {
    Ray::new(o.into(), Vec3A::from(d) + Vec3A::ZERO, 0.0, tmax)
}

/// A ray–surface intersection with interpolated attributes.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub t: f32,
    pub p: Vec3,
    /// Unit geometric normal, facing the triangle's front side.
    pub ng: Vec3,
    /// Unit interpolated shading normal, on the same side as `ng`.
    pub ns: Vec3,
    pub uv: Vec2,
    /// Interpolated `dp/du` (not normalised).
    pub dpdu: Vec3,
    /// Index of the scene object (shape or emitter) the triangle belongs to.
    pub object: u32,
    /// Primitive index (BVH order).
    pub prim: u32,
}

/// A static BVH over triangles with per-vertex attributes.
pub struct Accel {
    bvh: Option<Bvh2>,
    prims: Vec<Prim>,
    spheres: Vec<Sphere>,
    /// Vertex indices of triangle primitives (unused for spheres).
    verts: Vec<[u32; 3]>,
    objects: Vec<u32>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    tangents: Vec<Vec3>,
}

impl Accel {
    /// Builds the BVH over the meshes and spheres; the `u32` tags every primitive
    /// with its scene object.
    pub fn build(meshes: &[(&Mesh, u32)], spheres: &[(Sphere, u32)]) -> Accel {
        let mut all = Mesh::default();
        let mut objects_in = Vec::new();
        for (m, obj) in meshes {
            all.append(m);
            objects_in.extend(std::iter::repeat_n(*obj, m.indices.len()));
        }
        let n_tris = all.indices.len();
        let mut prims_in: Vec<Prim> = all
            .indices
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| Vec3A::from(all.positions[i as usize]));
                Prim::Tri(Tri {
                    v0: a,
                    e1: b - a,
                    e2: c - a,
                })
            })
            .collect();
        let mut aabbs: Vec<Aabb> = all
            .indices
            .iter()
            .map(|t| Aabb::from_points(&t.map(|i| Vec3A::from(all.positions[i as usize]))))
            .collect();
        for (k, (s, obj)) in spheres.iter().enumerate() {
            prims_in.push(Prim::Sphere(k as u32));
            aabbs.push(s.aabb());
            objects_in.push(*obj);
        }
        let bvh = (!aabbs.is_empty()).then(|| {
            build_bvh2(
                &aabbs,
                BvhBuildParams::medium_build(),
                &mut Duration::default(),
            )
        });
        let order: Vec<usize> = match &bvh {
            Some(b) => b.primitive_indices.iter().map(|&i| i as usize).collect(),
            None => Vec::new(),
        };
        Accel {
            bvh,
            prims: order.iter().map(|&i| prims_in[i]).collect(),
            spheres: spheres.iter().map(|(s, _)| *s).collect(),
            verts: order
                .iter()
                .map(|&i| if i < n_tris { all.indices[i] } else { [0; 3] })
                .collect(),
            objects: order.iter().map(|&i| objects_in[i]).collect(),
            normals: all.normals,
            uvs: all.uvs,
            tangents: all.tangents,
        }
    }

    /// Number of primitives (triangles and spheres).
    pub fn primitive_count(&self) -> usize {
        self.prims.len()
    }

    #[inline(always)]
    fn hit_prim(&self, id: usize, r: &Ray) -> Option<(f32, f32, f32)> {
        match &self.prims[id] {
            Prim::Tri(t) => t.intersect(r),
            Prim::Sphere(k) => self.spheres[*k as usize]
                .intersect(r.origin, r.direction, r.tmin, r.tmax)
                .map(|t| (t, 0.0, 0.0)),
        }
    }

    /// Closest hit along `o + t d` for `0 < t < tmax`; returns `(prim, t, b1, b2)`.
    #[inline]
    pub fn intersect_raw(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<(u32, f32, f32, f32)> {
        let bvh = self.bvh.as_ref()?;
        let ray = make_ray(o, d, tmax);
        let mut hit = RayHit::none();
        let mut bary = (0.0, 0.0);
        if bvh.ray_traverse(ray, &mut hit, |r, id| match self.hit_prim(id, r) {
            Some((t, b1, b2)) => {
                bary = (b1, b2);
                t
            }
            None => f32::INFINITY,
        }) {
            Some((hit.primitive_id, hit.t, bary.0, bary.1))
        } else {
            None
        }
    }

    /// Closest hit with interpolated attributes.
    pub fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<SurfaceHit> {
        let (prim, t, b1, b2) = self.intersect_raw(o, d, tmax)?;
        let object = self.objects[prim as usize];
        let tri = match &self.prims[prim as usize] {
            Prim::Tri(tri) => tri,
            Prim::Sphere(k) => {
                let (p, ng, uv, dpdu) = self.spheres[*k as usize].attributes(o, d, t);
                return Some(SurfaceHit {
                    t,
                    p,
                    ng,
                    ns: ng,
                    uv,
                    dpdu,
                    object,
                    prim,
                });
            }
        };
        let [i0, i1, i2] = self.verts[prim as usize].map(|i| i as usize);
        let b0 = 1.0 - b1 - b2;
        let p = Vec3::from(tri.v0 + tri.e1 * b1 + tri.e2 * b2);
        let ng = Vec3::from(tri.e1.cross(tri.e2)).normalize_or(Vec3::Z);
        let mut ns = (self.normals[i0] * b0 + self.normals[i1] * b1 + self.normals[i2] * b2)
            .normalize_or(ng);
        if ns.dot(ng) < 0.0 {
            ns = -ns;
        }
        let uv = self.uvs[i0] * b0 + self.uvs[i1] * b1 + self.uvs[i2] * b2;
        let dpdu = self.tangents[i0] * b0 + self.tangents[i1] * b1 + self.tangents[i2] * b2;
        Some(SurfaceHit {
            t,
            p,
            ng,
            ns,
            uv,
            dpdu,
            object,
            prim,
        })
    }

    /// True when anything lies on the segment `o + t d`, `0 < t < tmax`.
    #[inline]
    pub fn occluded(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let ray = make_ray(o, d, tmax);
        !bvh.ray_traverse_miss(ray, |r, id| {
            self.hit_prim(id, r).map_or(f32::INFINITY, |h| h.0)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shapes;
    use glam::Mat4;

    #[test]
    fn hits_sphere_and_plane() {
        let s = shapes::sphere(1.0, 64);
        let mut r = shapes::rectangle(10.0, 10.0);
        r.transform(&Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0)));
        let acc = Accel::build(&[(&s, 0), (&r, 1)], &[]);
        let h = acc
            .intersect(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z, f32::INFINITY)
            .unwrap();
        assert_eq!(h.object, 0);
        assert!((h.t - 4.0).abs() < 1e-2, "{}", h.t);
        assert!(h.ng.z > 0.99 && h.ns.z > 0.99);
        let h = acc
            .intersect(Vec3::new(3.0, 0.0, 5.0), -Vec3::Z, f32::INFINITY)
            .unwrap();
        assert_eq!(h.object, 1);
        assert!((h.t - 7.0).abs() < 1e-4);
        assert!((h.uv - Vec2::new(0.8, 0.5)).length() < 1e-4, "{}", h.uv);
        assert!(acc.occluded(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z, 10.0));
        assert!(!acc.occluded(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z, 3.9));
        assert!(acc
            .intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::Z, f32::INFINITY)
            .is_none());
    }

    #[test]
    fn analytic_sphere_and_mesh_together() {
        let mut r = shapes::rectangle(10.0, 10.0);
        r.transform(&Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0)));
        let sph = Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
            rot: glam::Mat3::IDENTITY,
            flip: false,
        };
        let acc = Accel::build(&[(&r, 1)], &[(sph, 7)]);
        let h = acc
            .intersect(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z, f32::INFINITY)
            .unwrap();
        assert_eq!(h.object, 7);
        assert!((h.t - 4.0).abs() < 1e-5 && h.ng.z > 0.9999);
        let h = acc
            .intersect(Vec3::new(3.0, 0.0, 5.0), -Vec3::Z, f32::INFINITY)
            .unwrap();
        assert_eq!(h.object, 1);
        assert!(acc.occluded(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z, 4.5));
        assert!(!acc.occluded(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z, 3.9));
    }

    #[test]
    fn empty_scene_misses() {
        let acc = Accel::build(&[], &[]);
        assert!(acc.intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY).is_none());
        assert!(!acc.occluded(Vec3::ZERO, Vec3::Z, 1.0));
    }
}
