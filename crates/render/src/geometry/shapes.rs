//! Procedural shapes tessellated into meshes in their local frame (axis `+z`).
//! Curved shapes carry analytic normals and tangents (`dp/du`), so the shading
//! is smooth even at modest segment counts.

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
            Vec3::X,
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
            Vec3::new(c, s, 0.0),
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
        (n * radius, n, Vec3::new(-sp, cp, 0.0))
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
            Vec3::new(-sp, cp, 0.0),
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
                    ua,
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
        for p in &b.positions {
            assert!(p.x.abs() <= 0.5 + 1e-6 && p.y.abs() <= 1.0 + 1e-6 && p.z.abs() <= 1.5 + 1e-6);
        }
    }
}
