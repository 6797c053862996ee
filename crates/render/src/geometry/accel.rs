//! The ray-tracing acceleration structure: one obvhs BVH2 (PLOC build,
//! reinsertion-optimised, leaves collapsed by SAH) over every world-space
//! primitive of the scene: triangles and analytic spheres.
//!
//! BVH2 rather than obvhs' 8-wide CWBVH because it measured faster here:
//! `benches/render.rs` on a 65k-triangle sphere-on-plane, one thread, gave
//! BVH2 9.3–11.6 vs CWBVH 7.5–8.5 M primary rays/s and 5.9–6.4 vs 4.7–5.7 M
//! diffuse-bounce rays/s (see `docs/benchmarks.md`). Instancing is done by
//! flattening: each shape is transformed into world space before the build.
//!
//! obvhs builds the tree; the walk over it is written out here (the same node and child
//! order as obvhs' own, so the same hits) so that the triangle and sphere tests inline into
//! it. Hits come in two steps, [`Accel::intersect_raw`] then [`Accel::attributes`], so the
//! integrator can skip the UVs where the material never reads them.

use super::mesh::Mesh;
use super::sheet::Sheet;
use super::sphere::Sphere;
use crate::math::default_eps;
use glam::{Vec2, Vec3, Vec3A};
use obvhs::{
    aabb::Aabb,
    bvh2::{builder::build_bvh2, node::Bvh2Node, Bvh2},
    ray::Ray,
    BvhBuildParams,
};
use std::time::Duration;

#[derive(Clone, Copy)]
enum Prim {
    Tri(Tri),
    /// Index into `Accel::spheres`.
    Sphere(u32),
    /// Index into `Accel::sheets` (explicit cloth, [`super::sheet`]).
    Sheet(u32),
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
        // No test of `det` itself: where it is 0, ±∞ or NaN, `b1` or `b2` comes out ±∞ or
        // NaN and fails its range test, or `t` comes out 0 or NaN and fails `t > tmin`
        // (`tmin` >= 0), so such rays miss as they would with an explicit test.
        let inv = 1.0 / det;
        let tvec = ray.origin - self.v0;
        let b1 = tvec.dot(pvec) * inv;
        let qvec = tvec.cross(self.e1);
        let b2 = ray.direction.dot(qvec) * inv;
        let t = self.e2.dot(qvec) * inv;
        // All tests at once (`&`, not `&&`): which of a mesh's neighbouring triangles a ray
        // hits is a coin flip, so early exits would be mispredicted branches. The same
        // comparisons as `0 <= b1 <= 1`, then `!(b2 < 0 || b1 + b2 > 1)`, then
        // `tmin < t < tmax`, so the same rays hit (NaNs included).
        let hit = (0.0..=1.0).contains(&b1)
            & !(b2 < 0.0 || b1 + b2 > 1.0)
            & (t > ray.tmin)
            & (t < ray.tmax);
        hit.then_some((t, b1, b2))
    }
}

/// obvhs picks slab sides by `d < 0` but inverts `-0.0` to `-1/ε`: a `-0.0`
/// component then misses every box. Adding `+0.0` turns `-0.0` into `+0.0`.
#[inline(always)]
fn make_ray(o: Vec3, d: Vec3, tmax: f32) -> Ray {
    let direction = Vec3A::from(d) + Vec3A::ZERO;
    // obvhs' `safe_inverse` per lane (`1/x`, or `±1/ε` where `|x| <= ε`), with one
    // vector division: the same values.
    let tiny = direction.abs().cmple(Vec3A::splat(f32::EPSILON));
    let inv_direction = if tiny.any() {
        Vec3A::select(
            tiny,
            Vec3A::new(
                direction.x.signum(),
                direction.y.signum(),
                direction.z.signum(),
            ) / f32::EPSILON,
            Vec3A::ONE / direction,
        )
    } else {
        Vec3A::ONE / direction
    };
    Ray {
        origin: o.into(),
        direction,
        inv_direction,
        tmin: 0.0,
        tmax,
    }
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
    /// Where light that crosses the surface leaves it: `p`, except on explicit cloth
    /// (the other side's surface, [`super::sheet`]).
    pub through: Vec3,
    /// How far a ray leaving the hit is moved off it ([`crate::math::offset_origin_by`]).
    pub eps: f32,
    /// The shape's own front normal: `ns`, except on explicit cloth (the macro surface's).
    pub base_n: Vec3,
}

/// A flat triangle's shading: its three vertices share one normal and one tangent, so
/// the interpolated values are constants (up to the rounding of interpolation).
#[derive(Clone, Copy)]
struct Flat {
    /// Unit shading normal, on the side of the face normal.
    ns: Vec3,
    dpdu: Vec3,
}

/// A hit as the ray queries return it, before its attributes: `(prim, t, b1, b2)`, the
/// primitive index in its tree, the distance along the ray and two barycentrics.
pub type RawHit = (u32, f32, f32, f32);

/// A static BVH over triangles with per-vertex attributes.
pub struct Accel {
    bvh: Option<Bvh2>,
    /// Depth of the tree (the most stack entries a traversal can need).
    depth: usize,
    prims: Vec<Prim>,
    spheres: Vec<Sphere>,
    sheets: Vec<Sheet>,
    /// Vertex indices of triangle primitives (unused for spheres).
    verts: Vec<[u32; 3]>,
    /// Unit geometric normal of each triangle primitive (unused for spheres).
    face_normals: Vec<Vec3>,
    /// The constant shading of each flat triangle (most of a plane's or a box's), which
    /// saves the interpolation and a normalisation per hit.
    flat: Vec<Option<Flat>>,
    objects: Vec<u32>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    tangents: Vec<Vec3>,
}

impl Accel {
    /// Builds the BVH over the meshes and spheres; the `u32` tags every primitive
    /// with its scene object.
    pub fn build(meshes: &[(&Mesh, u32)], spheres: &[(Sphere, u32)]) -> Accel {
        Self::build_with(meshes, spheres, &[])
    }

    /// As [`Accel::build`], with explicit cloth sheets too.
    pub fn build_with(
        meshes: &[(&Mesh, u32)],
        spheres: &[(Sphere, u32)],
        sheets: &[(Sheet, u32)],
    ) -> Accel {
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
        for (k, (s, obj)) in sheets.iter().enumerate() {
            prims_in.push(Prim::Sheet(k as u32));
            aabbs.push(s.aabb());
            objects_in.push(*obj);
        }
        let params = BvhBuildParams::medium_build();
        let bvh = (!aabbs.is_empty()).then(|| {
            let mut bvh = build_bvh2(&aabbs, params, &mut Duration::default());
            collapse_small(
                &mut bvh,
                params.max_prims_per_leaf,
                params.collapse_traversal_cost,
            );
            bvh
        });
        let order: Vec<usize> = match &bvh {
            Some(b) => b.primitive_indices.iter().map(|&i| i as usize).collect(),
            None => Vec::new(),
        };
        let depth = bvh
            .as_ref()
            .filter(|b| !b.nodes.is_empty())
            .map_or(0, |b| tree_depth(&b.nodes, 0));
        let prims: Vec<Prim> = order.iter().map(|&i| prims_in[i]).collect();
        let face_normals = prims
            .iter()
            .map(|p| match p {
                Prim::Tri(tri) => Vec3::from(tri.e1.cross(tri.e2)).normalize_or(Vec3::Z),
                Prim::Sphere(_) | Prim::Sheet(_) => Vec3::Z,
            })
            .collect();
        let verts: Vec<[u32; 3]> = order
            .iter()
            .map(|&i| if i < n_tris { all.indices[i] } else { [0; 3] })
            .collect();
        let flat = prims
            .iter()
            .zip(&verts)
            .zip(&face_normals)
            .map(|((p, v), &ng): ((&Prim, &[u32; 3]), &Vec3)| {
                if !matches!(p, Prim::Tri(_)) {
                    return None;
                }
                let [n0, n1, n2] = v.map(|i| all.normals[i as usize]);
                let [t0, t1, t2] = v.map(|i| all.tangents[i as usize]);
                let same = n0 == n1 && n1 == n2 && t0 == t1 && t1 == t2;
                same.then(|| {
                    let ns = n0.normalize_or(ng);
                    let ns = if ns.dot(ng) < 0.0 { -ns } else { ns };
                    Flat { ns, dpdu: t0 }
                })
            })
            .collect();
        Accel {
            bvh,
            depth,
            face_normals,
            flat,
            prims,
            spheres: spheres.iter().map(|(s, _)| *s).collect(),
            sheets: sheets.iter().map(|(s, _)| s.clone()).collect(),
            verts,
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
            Prim::Sheet(k) => self.sheets[*k as usize]
                .intersect(r.origin.into(), r.direction.into(), r.tmin, r.tmax)
                .map(|(t, id)| (t, f32::from_bits(id), 0.0)),
        }
    }

    /// Closest hit along `o + t d` for `0 < t < tmax`; returns `(prim, t, b1, b2)`.
    #[inline(always)]
    pub fn intersect_raw(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<RawHit> {
        self.walk(o, d, tmax, Closest(None)).0
    }

    /// Some hit on the segment `o + t d`, `0 < t < tmax`: the first one the walk meets, which
    /// is not always the closest. For a segment known to meet the tree's surfaces at most
    /// once (a ray that has entered a convex shell, [`crate::scene::Shell::enters`]) it is
    /// the closest, found without searching the rest of the tree for a nearer one.
    #[inline(always)]
    pub fn first_hit_raw(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<RawHit> {
        self.walk(o, d, tmax, FirstHit(None)).0
    }

    /// As [`Accel::first_hit_raw`], searched from the segment's far end: the walk starts
    /// where the segment leaves the tree's box (or at `o + tmax d`, if sooner) and runs back
    /// towards `o`. For a segment that starts on a surface of the tree, among the boxes of
    /// its neighbours, and meets it once farther on (a shadow ray that has entered a
    /// tessellated lampshade, [`crate::scene::Shell::enters`]), the nearest boxes to the
    /// start are then the last to be visited, and the walk stops before them. The hit's
    /// `t` is measured from `o` along `d`, as for the other queries.
    #[inline(always)]
    pub fn first_hit_from_far_end(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<RawHit> {
        let root = self.bvh.as_ref()?.nodes.first()?.aabb();
        let ray = make_ray(o, d, tmax);
        let (t1, t2) = (
            (root.min - ray.origin) * ray.inv_direction,
            (root.max - ray.origin) * ray.inv_direction,
        );
        let (t_in, t_out) = (t1.min(t2).max_element(), t1.max(t2).min_element());
        let t_end = t_out.min(tmax);
        if t_end.is_nan() || t_end <= t_in.max(0.0) {
            return None;
        }
        let (prim, t, b1, b2) = self.first_hit_raw(o + d * t_end, -d, t_end)?;
        Some((prim, t_end - t, b1, b2))
    }

    /// Walks the tree along `o + t d`, `0 < t < tmax`, with `leaf` testing the primitives of
    /// the leaves it reaches; returns `leaf` with what it found (nothing for an empty tree).
    #[inline(always)]
    fn walk<L: LeafTest>(&self, o: Vec3, d: Vec3, tmax: f32, mut leaf: L) -> L {
        if let Some(bvh) = self.bvh.as_ref() {
            let mut ray = make_ray(o, d, tmax);
            self.traverse(bvh, &mut ray, &mut leaf);
        }
        leaf
    }

    /// The BVH2 walk of obvhs' `Bvh2::ray_traverse_dynamic` (same node order, same
    /// front-to-back child order, so the same primitives are tested in the same order and
    /// every hit is bit-for-bit the same), written out here so that the primitive tests
    /// inline into it and the stack is a small array sized by the tree's real depth
    /// instead of a zeroed 96-entry one. `leaf` tests the primitives against the ray (a
    /// trait with always-inlined methods rather than a closure, which the compiler may leave
    /// as a call).
    #[inline(always)]
    fn traverse<L: LeafTest>(&self, bvh: &Bvh2, ray: &mut Ray, leaf: &mut L) {
        let nodes = &bvh.nodes[..];
        let Some(root) = nodes.first() else {
            return;
        };
        if root.aabb().intersect_ray(ray) >= ray.tmax {
            return;
        }
        let mut visit = |node: &Bvh2Node, ray: &mut Ray| -> bool {
            let first = node.first_index as usize;
            for id in first..first + node.prim_count as usize {
                if !leaf.test(self, ray, id) {
                    return false;
                }
            }
            true
        };
        if root.is_leaf() {
            visit(root, ray);
            return;
        }
        let mut small = [0u32; SMALL_STACK];
        let mut big = Vec::new();
        let stack: &mut [u32] = if self.depth < SMALL_STACK {
            &mut small
        } else {
            big.resize(self.depth + 1, 0);
            &mut big
        };
        let mut sp = 0usize;
        let mut current = root.first_index as usize;
        loop {
            let mut left = &nodes[current];
            let mut right = &nodes[current + 1];
            let mut left_t = left.aabb().intersect_ray(ray);
            let mut right_t = right.aabb().intersect_ray(ray);
            if left_t > right_t {
                std::mem::swap(&mut left_t, &mut right_t);
                std::mem::swap(&mut left, &mut right);
            }
            let hit_left = left_t < ray.tmax;
            let go_left = if hit_left && left.is_leaf() {
                if !visit(left, ray) {
                    return;
                }
                false
            } else {
                hit_left
            };
            let hit_right = right_t < ray.tmax;
            let go_right = if hit_right && right.is_leaf() {
                if !visit(right, ray) {
                    return;
                }
                false
            } else {
                hit_right
            };
            current = match (go_left, go_right) {
                (true, true) => {
                    stack[sp] = right.first_index;
                    sp += 1;
                    left.first_index as usize
                }
                (true, false) => left.first_index as usize,
                (false, true) => right.first_index as usize,
                (false, false) => {
                    if sp == 0 {
                        return;
                    }
                    sp -= 1;
                    stack[sp] as usize
                }
            };
        }
    }

    /// Closest hit with interpolated attributes.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<SurfaceHit> {
        let raw = self.intersect_raw(o, d, tmax)?;
        Some(self.attributes(o, d, raw, true))
    }

    /// The scene object of primitive `prim` (as [`Accel::intersect_raw`] returns it).
    #[inline]
    pub fn object_of(&self, prim: u32) -> u32 {
        self.objects[prim as usize]
    }

    /// The attributes of a hit `(prim, t, b1, b2)` from [`Accel::intersect_raw`] of the
    /// ray `o + t d`. With `uv == false` the UV coordinates are left at zero (they cost an
    /// `atan2` and an `acos` on spheres); everything else is the same.
    #[inline(always)]
    pub fn attributes(&self, o: Vec3, d: Vec3, raw: RawHit, uv: bool) -> SurfaceHit {
        let (prim, t, b1, b2) = raw;
        let object = self.objects[prim as usize];
        let tri = match &self.prims[prim as usize] {
            Prim::Tri(tri) => tri,
            Prim::Sphere(k) => {
                let s = &self.spheres[*k as usize];
                let (p, ng, uv, dpdu) = if uv {
                    s.attributes(o, d, t)
                } else {
                    s.attributes_no_uv(o, d, t)
                };
                return SurfaceHit {
                    t,
                    p,
                    ng,
                    ns: ng,
                    uv,
                    dpdu,
                    object,
                    prim,
                    through: p,
                    eps: default_eps(p),
                    base_n: ng,
                };
            }
            Prim::Sheet(k) => {
                let h = self.sheets[*k as usize].attributes(o, d, t, b1.to_bits());
                return SurfaceHit {
                    t,
                    p: h.p,
                    ng: h.ng,
                    ns: h.ns,
                    uv: h.uv,
                    dpdu: h.dpdu,
                    object,
                    prim,
                    through: h.through,
                    eps: h.eps,
                    base_n: h.base_n,
                };
            }
        };
        let [i0, i1, i2] = self.verts[prim as usize].map(|i| i as usize);
        let b0 = 1.0 - b1 - b2;
        let p = Vec3::from(tri.v0 + tri.e1 * b1 + tri.e2 * b2);
        let ng = self.face_normals[prim as usize];
        let flat = self.flat[prim as usize];
        let (ns, dpdu) = match flat {
            Some(f) => (f.ns, f.dpdu),
            None => {
                let ns = (self.normals[i0] * b0 + self.normals[i1] * b1 + self.normals[i2] * b2)
                    .normalize_or(ng);
                let dpdu = self.tangents[i0] * b0 + self.tangents[i1] * b1 + self.tangents[i2] * b2;
                (if ns.dot(ng) < 0.0 { -ns } else { ns }, dpdu)
            }
        };
        let uv = if uv {
            self.uvs[i0] * b0 + self.uvs[i1] * b1 + self.uvs[i2] * b2
        } else {
            Vec2::ZERO
        };
        SurfaceHit {
            t,
            p,
            ng,
            ns,
            uv,
            dpdu,
            object,
            prim,
            through: p,
            eps: default_eps(p),
            base_n: ns,
        }
    }

    /// True when anything lies on the segment `o + t d`, `0 < t < tmax`.
    #[inline(always)]
    pub fn occluded(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        self.walk(o, d, tmax, AnyHit(false)).0
    }
}

/// What [`Accel::traverse`] does with each primitive of a leaf it reaches.
trait LeafTest {
    /// Tests primitive `id` against `ray` (may shrink `ray.tmax`); `false` stops the walk.
    fn test(&mut self, accel: &Accel, ray: &mut Ray, id: usize) -> bool;
}

/// The closest hit so far, `(prim, t, b1, b2)`.
struct Closest(Option<RawHit>);

impl LeafTest for Closest {
    #[inline(always)]
    fn test(&mut self, accel: &Accel, ray: &mut Ray, id: usize) -> bool {
        if let Some((t, b1, b2)) = accel.hit_prim(id, ray) {
            if t < ray.tmax {
                self.0 = Some((id as u32, t, b1, b2));
                ray.tmax = t;
            }
        }
        true
    }
}

/// The first hit the walk meets, `(prim, t, b1, b2)`; stops there.
struct FirstHit(Option<RawHit>);

impl LeafTest for FirstHit {
    #[inline(always)]
    fn test(&mut self, accel: &Accel, ray: &mut Ray, id: usize) -> bool {
        match accel.hit_prim(id, ray) {
            Some((t, b1, b2)) if t < ray.tmax => {
                self.0 = Some((id as u32, t, b1, b2));
                false
            }
            _ => true,
        }
    }
}

/// Whether anything was hit; stops at the first hit.
struct AnyHit(bool);

impl LeafTest for AnyHit {
    #[inline(always)]
    fn test(&mut self, accel: &Accel, ray: &mut Ray, id: usize) -> bool {
        self.0 = accel.hit_prim(id, ray).is_some_and(|h| h.0 < ray.tmax);
        !self.0
    }
}

/// obvhs' SAH leaf collapse (`bvh2::leaf_collapser::collapse`) for the small trees it
/// leaves alone (at most `2 · max_prims + 1` nodes): bottom up, two sibling leaves merge
/// into their parent when `area(parent) · (n − traversal_cost)` is at most the children's
/// `Σ area · n` (half areas, `n` primitives), as obvhs does for bigger trees. A scene of a
/// few large primitives (a sphere on a plane) then becomes one leaf instead of five nodes.
fn collapse_small(bvh: &mut Bvh2, max_prims: u32, traversal_cost: f32) {
    let old = &bvh.nodes;
    if old.is_empty() || old.len() > 2 * max_prims as usize + 1 {
        return;
    }
    /// Primitives under node `i` if it is or becomes a leaf, else 0 (recursive: the tree
    /// is tiny).
    fn leaf_prims(n: &[Bvh2Node], i: usize, max: u32, cost: f32, out: &mut [u32]) -> u32 {
        if n[i].is_leaf() {
            out[i] = n[i].prim_count;
            return out[i];
        }
        let c = n[i].first_index as usize;
        let (l, r) = (
            leaf_prims(n, c, max, cost, out),
            leaf_prims(n, c + 1, max, cost, out),
        );
        if l > 0 && r > 0 && l + r <= max {
            let collapsed = n[i].aabb().half_area() * ((l + r) as f32 - cost);
            let split = n[c].aabb().half_area() * l as f32 + n[c + 1].aabb().half_area() * r as f32;
            if collapsed <= split {
                out[i] = l + r;
            }
        }
        out[i]
    }
    let mut leaf = vec![0u32; old.len()];
    leaf_prims(old, 0, max_prims, traversal_cost, &mut leaf);
    let mut nodes = vec![old[0]];
    let mut prims = Vec::with_capacity(bvh.primitive_indices.len());
    // (old node, new node); children stay adjacent and each leaf's primitives contiguous,
    // in the old left-to-right order.
    let mut todo = vec![(0usize, 0usize)];
    while let Some((o, k)) = todo.pop() {
        if leaf[o] > 0 {
            nodes[k].first_index = prims.len() as u32;
            nodes[k].prim_count = leaf[o];
            let mut sub = vec![o];
            while let Some(j) = sub.pop() {
                let n = &old[j];
                if n.is_leaf() {
                    let first = n.first_index as usize;
                    prims.extend_from_slice(
                        &bvh.primitive_indices[first..first + n.prim_count as usize],
                    );
                } else {
                    sub.push(n.first_index as usize + 1);
                    sub.push(n.first_index as usize);
                }
            }
        } else {
            let c = old[o].first_index as usize;
            let first = nodes.len();
            nodes.extend([old[c], old[c + 1]]);
            nodes[k].first_index = first as u32;
            todo.push((c + 1, first + 1));
            todo.push((c, first));
        }
    }
    bvh.nodes = nodes;
    bvh.primitive_indices = prims;
    // Stale after the rewrite, and unused by this module's walk.
    bvh.parents.clear();
    bvh.primitives_to_nodes.clear();
}

/// Stack entries that live in a fixed array; deeper trees use a heap stack.
const SMALL_STACK: usize = 64;

/// The depth of the subtree at `i` (a leaf is 1).
fn tree_depth(nodes: &[Bvh2Node], i: usize) -> usize {
    let mut todo = vec![(i, 1usize)];
    let mut depth = 0;
    while let Some((k, d)) = todo.pop() {
        depth = depth.max(d);
        let n = &nodes[k];
        if !n.is_leaf() {
            todo.push((n.first_index as usize, d + 1));
            todo.push((n.first_index as usize + 1, d + 1));
        }
    }
    depth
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

    /// `first_hit_raw` finds a hit exactly when `occluded` does, on the segment, and is
    /// the closest hit when the segment meets the surfaces once.
    #[test]
    fn first_hit_is_a_hit_on_the_segment() {
        let s = shapes::sphere(1.0, 32);
        let mut r = shapes::rectangle(10.0, 10.0);
        r.transform(&Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0)));
        let acc = Accel::build(&[(&s, 0), (&r, 1)], &[]);
        let mut next = crate::math::test_rng(0x9e37_79b9);
        let (mut hits, mut once) = (0, 0);
        for _ in 0..2000 {
            let o = Vec3::new(6.0 * next() - 3.0, 6.0 * next() - 3.0, 6.0 * next() - 3.0);
            let d = (Vec3::new(next(), next(), next()) * 2.0 - 1.0).normalize_or(Vec3::Z);
            let tmax = 8.0 * next();
            let first = acc.first_hit_raw(o, d, tmax);
            assert_eq!(first.is_some(), acc.occluded(o, d, tmax), "{o} {d} {tmax}");
            let Some((prim, t, _, _)) = first else {
                continue;
            };
            hits += 1;
            assert!(t > 0.0 && t < tmax);
            let closest = acc.intersect_raw(o, d, tmax).unwrap();
            assert!(closest.1 <= t);
            // From inside the sphere, above the plane, going up: one crossing.
            if o.length() < 0.95 && d.z > 0.0 {
                once += 1;
                assert_eq!((prim, t), (closest.0, closest.1));
            }
        }
        assert!(hits > 200 && once > 10, "{hits} {once}");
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

    /// The two-step hit (raw, then attributes without UVs) agrees with `intersect` in
    /// everything but the UVs, on triangles and analytic spheres.
    #[test]
    fn attributes_without_uv_agree() {
        let mut r = shapes::rectangle(10.0, 10.0);
        r.transform(&Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0)));
        let sph = Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
            rot: glam::Mat3::from_rotation_y(0.4),
            flip: false,
        };
        let acc = Accel::build(&[(&r, 1)], &[(sph, 7)]);
        for (x, y) in [(0.2, 0.3), (3.0, -1.0), (0.9, 0.1)] {
            let (o, d) = (
                Vec3::new(x, y, 5.0),
                Vec3::new(0.01, -0.02, -1.0).normalize(),
            );
            let full = acc.intersect(o, d, f32::INFINITY).unwrap();
            let raw = acc.intersect_raw(o, d, f32::INFINITY).unwrap();
            let h = acc.attributes(o, d, raw, false);
            assert_eq!(acc.object_of(raw.0), full.object);
            assert_eq!(
                (h.t, h.p, h.ng, h.ns, h.dpdu, h.object, h.prim),
                (
                    full.t,
                    full.p,
                    full.ng,
                    full.ns,
                    full.dpdu,
                    full.object,
                    full.prim
                )
            );
            assert_eq!(h.uv, Vec2::ZERO);
        }
    }

    /// A sphere on a two-triangle plane is one leaf (SAH), with the same hits as the tree.
    #[test]
    fn small_trees_collapse() {
        let mut r = shapes::rectangle(20.0, 20.0);
        r.transform(&Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2));
        let sph = Sphere {
            center: Vec3::new(0.0, 0.5, 0.0),
            radius: 0.5,
            rot: glam::Mat3::IDENTITY,
            flip: false,
        };
        let acc = Accel::build(&[(&r, 1)], &[(sph, 7)]);
        let nodes = &acc.bvh.as_ref().unwrap().nodes;
        assert_eq!((nodes.len(), nodes[0].prim_count), (1, 3), "{nodes:?}");
        let h = acc
            .intersect(Vec3::new(0.0, 3.0, 0.1), -Vec3::Y, f32::INFINITY)
            .unwrap();
        assert_eq!(h.object, 7);
        assert!((h.t - 2.01).abs() < 1e-2, "{}", h.t);
        let h = acc
            .intersect(Vec3::new(3.0, 3.0, 0.1), -Vec3::Y, f32::INFINITY)
            .unwrap();
        assert_eq!(h.object, 1);
        assert!((h.t - 3.0).abs() < 1e-5, "{}", h.t);
    }

    #[test]
    fn heap_stack_gives_the_same_hits() {
        // A long row of tiny triangles, traversed with the fixed and with the heap stack.
        let mut m = Mesh::default();
        for k in 0..4000 {
            let x = k as f32 * 0.01;
            let base = m.positions.len() as u32;
            m.positions.extend([
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x + 0.005, 0.0, 0.0),
                Vec3::new(x, 0.005, 0.0),
            ]);
            m.indices.push([base, base + 1, base + 2]);
        }
        m.complete();
        let mut acc = Accel::build(&[(&m, 0)], &[]);
        assert!(acc.depth > 2 && acc.depth < SMALL_STACK);
        for heap in [false, true] {
            if heap {
                acc.depth = SMALL_STACK + 10;
            }
            let h = acc
                .intersect(Vec3::new(20.001, 0.001, 1.0), -Vec3::Z, f32::INFINITY)
                .unwrap();
            assert!(
                (h.t - 1.0).abs() < 1e-6
                    && h.prim
                        == acc
                            .intersect_raw(Vec3::new(20.001, 0.001, 1.0), -Vec3::Z, 9.0)
                            .unwrap()
                            .0
            );
            let slanted = Vec3::new(1.0, 0.0, -0.05).normalize();
            let far = acc.intersect(Vec3::new(0.001, 0.001, 1.0), slanted, f32::INFINITY);
            assert!(far.is_some_and(|h| (h.p.x - 20.0).abs() < 0.01), "{far:?}");
            assert!(acc.occluded(Vec3::new(39.991, 0.001, 1.0), -Vec3::Z, 2.0));
            assert!(!acc.occluded(Vec3::new(20.008, 0.004, 1.0), -Vec3::Z, 2.0));
        }
    }

    #[test]
    fn empty_scene_misses() {
        let acc = Accel::build(&[], &[]);
        assert!(acc.intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY).is_none());
        assert!(!acc.occluded(Vec3::ZERO, Vec3::Z, 1.0));
    }
}
