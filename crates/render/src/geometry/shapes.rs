//! Procedural shapes tessellated into meshes in their local frame (axis `+z`).
//! Curved shapes carry analytic normals and tangents, so the shading is smooth even at
//! modest segment counts. A vertex tangent is `dp/du` itself, with its length (world units
//! per UV unit): the cloth material picks its mip level from it (`Cloth::level_f`), so a
//! unit vector would misjudge the texel size by the shape's size. Where `dp/du` vanishes (a
//! sphere's poles, a cone's apex) it keeps its direction at a length of `1e-4` of the size.

use super::mesh::Mesh;
use glam::{Vec2, Vec3};
use std::f32::consts::{PI, TAU};

/// Builds a `(nu+1) × (nv+1)` vertex grid; `f(u, v)` gives position, normal and `dp/du`.
/// Triangles face the side of `dp/du × dp/dv`.
fn grid(nu: u32, nv: u32, f: impl Fn(f32, f32) -> (Vec3, Vec3, Vec3)) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=nv {
        for i in 0..=nu {
            let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
            let (p, n, t) = f(u, v);
            m.positions.push(p);
            m.normals.push(n);
            m.tangents.push(t);
            m.uvs.push(Vec2::new(u, v));
        }
    }
    let w = nu + 1;
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (
                j * w + i,
                j * w + i + 1,
                (j + 1) * w + i + 1,
                (j + 1) * w + i,
            );
            m.indices.push([a, b, c]);
            m.indices.push([a, c, d]);
        }
    }
    drop_degenerate(&mut m);
    m
}

fn drop_degenerate(m: &mut Mesh) {
    let pos = &m.positions;
    m.indices.retain(|t| {
        let [a, b, c] = t.map(|i| pos[i as usize]);
        (b - a).cross(c - a).length_squared() > 1e-20
    });
}

pub fn rectangle(width: f32, height: f32) -> Mesh {
    grid(1, 1, |u, v| {
        (
            Vec3::new((u - 0.5) * width, (v - 0.5) * height, 0.0),
            Vec3::Z,
            Vec3::X * width,
        )
    })
}

pub fn disc(radius: f32, segments: u32) -> Mesh {
    let seg = segments.max(3);
    // u = radius fraction, v = angle fraction (Mitsuba's disc uv).
    grid(1, seg, |u, v| {
        let phi = v * TAU;
        let (s, c) = phi.sin_cos();
        (
            Vec3::new(u * radius * c, u * radius * s, 0.0),
            Vec3::Z,
            Vec3::new(c, s, 0.0) * radius,
        )
    })
}

pub fn sphere(radius: f32, segments: u32) -> Mesh {
    let seg = segments.max(4);
    grid(seg, (seg / 2).max(2), |u, v| {
        let phi = u * TAU;
        let theta = PI * (1.0 - v);
        let (sp, cp) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let n = Vec3::new(st * cp, st * sp, ct);
        let len = TAU * radius * st.max(1e-4);
        (n * radius, n, Vec3::new(-sp, cp, 0.0) * len)
    })
}

pub fn cone(radius0: f32, radius1: f32, height: f32, segments: u32) -> Mesh {
    let seg = segments.max(3);
    grid(seg, 1, |u, v| {
        let phi = u * TAU;
        let (sp, cp) = phi.sin_cos();
        let r = radius0 + (radius1 - radius0) * v;
        // Outward normal of the frustum's side: radial component `height`, axial `r0 - r1`.
        let n = Vec3::new(height * cp, height * sp, radius0 - radius1).normalize_or(Vec3::X);
        (
            Vec3::new(r * cp, r * sp, v * height),
            n,
            Vec3::new(-sp, cp, 0.0) * (TAU * r.max(1e-4 * radius0.max(radius1))),
        )
    })
}

pub fn cylinder(radius: f32, height: f32, segments: u32) -> Mesh {
    cone(radius, radius, height, segments)
}

pub fn cuboid(size: Vec3) -> Mesh {
    let mut out = Mesh::default();
    let h = size * 0.5;
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            let mut ua = Vec3::ZERO;
            ua[(axis + 1) % 3] = 1.0;
            let va = n.cross(ua);
            let (su, sv) = (
                (ua * size).abs().max_element(),
                (va * size).abs().max_element(),
            );
            let face = grid(1, 1, |u, v| {
                (
                    n * h[axis] + ua * (u - 0.5) * su + va * (v - 0.5) * sv,
                    n,
                    ua * su,
                )
            });
            out.append(&face);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn faces_agree_with_normals(m: &Mesh) {
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let face = (b - a).cross(c - a).normalize();
            let n =
                (m.normals[t[0] as usize] + m.normals[t[1] as usize] + m.normals[t[2] as usize])
                    .normalize();
            assert!(face.dot(n) > 0.5, "face {face} normal {n}");
        }
    }

    /// Along every triangle edge of constant `v`, the chord `Δp / Δu` matches the mean of
    /// the two vertices' tangents in length and direction (up to the chord's sag).
    fn tangents_are_dp_du(m: &Mesh) {
        let mut edges = 0;
        for t in &m.indices {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (a, b) = (a as usize, b as usize);
                let (ua, ub) = (m.uvs[a], m.uvs[b]);
                if ua.y != ub.y || ua.x == ub.x {
                    continue;
                }
                edges += 1;
                let chord = (m.positions[b] - m.positions[a]) / (ub.x - ua.x);
                let mean = (m.tangents[a] + m.tangents[b]) * 0.5;
                let tol = 1e-3 * chord.length().max(mean.length()) + 1e-5;
                assert!(
                    (mean - chord).length() < tol,
                    "tangent {mean} vs dp/du {chord}"
                );
            }
        }
        assert!(edges > 0);
    }

    #[test]
    fn areas_and_orientation() {
        let r = rectangle(2.0, 3.0);
        assert!((r.area() - 6.0).abs() < 1e-5);
        faces_agree_with_normals(&r);
        let d = disc(1.0, 256);
        assert!((d.area() - PI).abs() < 1e-3);
        faces_agree_with_normals(&d);
        let s = sphere(1.0, 256);
        assert!((s.area() - 4.0 * PI).abs() < 2e-3 * 4.0 * PI);
        faces_agree_with_normals(&s);
        let c = cylinder(1.0, 2.0, 256);
        assert!((c.area() - 4.0 * PI).abs() < 1e-2);
        faces_agree_with_normals(&c);
        let k = cone(1.0, 0.5, 1.0, 256);
        let slant = (1.0f32 + 0.25).sqrt();
        assert!((k.area() - PI * 1.5 * slant).abs() < 1e-2);
        faces_agree_with_normals(&k);
        let b = cuboid(Vec3::new(1.0, 2.0, 3.0));
        assert!((b.area() - 2.0 * (2.0 + 3.0 + 6.0)).abs() < 1e-4);
        faces_agree_with_normals(&b);
        for m in [&r, &d, &s, &c, &k, &b] {
            tangents_are_dp_du(m);
        }
        for p in &b.positions {
            assert!(p.x.abs() <= 0.5 + 1e-6 && p.y.abs() <= 1.0 + 1e-6 && p.z.abs() <= 1.5 + 1e-6);
        }
    }
}
