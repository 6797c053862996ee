//! Triangle meshes with per-vertex normals, UVs and tangents.

use glam::{Mat4, Vec2, Vec3};

/// An indexed triangle mesh. `normals`, `uvs` and `tangents` have one entry per
/// position; the front side of a triangle is the one its counter-clockwise
/// winding (right-hand rule) faces.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    /// `dp/du`, not necessarily orthogonal to the normal.
    pub tangents: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
}

impl Mesh {
    /// Total surface area.
    pub fn area(&self) -> f32 {
        self.indices.iter().map(|t| self.triangle_area(t)).sum()
    }

    pub fn triangle_area(&self, t: &[u32; 3]) -> f32 {
        let [a, b, c] = t.map(|i| self.positions[i as usize]);
        0.5 * (b - a).cross(c - a).length()
    }

    /// Fills missing normals (area-weighted face normals), UVs (zero) and
    /// tangents (from UV derivatives, or any vector orthogonal to the normal).
    pub fn complete(&mut self) {
        let n = self.positions.len();
        if self.normals.len() != n {
            self.normals = vec![Vec3::ZERO; n];
            for t in &self.indices {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                let fnrm = (b - a).cross(c - a);
                for &i in t {
                    self.normals[i as usize] += fnrm;
                }
            }
        }
        for nr in &mut self.normals {
            *nr = nr.normalize_or(Vec3::Z);
        }
        if self.uvs.len() != n {
            self.uvs = vec![Vec2::ZERO; n];
        }
        if self.tangents.len() != n {
            self.tangents = vec![Vec3::ZERO; n];
            // The mean of the adjacent triangles' dp/du (its length matters: it is the
            // world size of one UV unit, which the cloth's level choice reads).
            let mut count = vec![0u32; n];
            for t in &self.indices {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                let [ua, ub, uc] = t.map(|i| self.uvs[i as usize]);
                let (d1, d2) = (ub - ua, uc - ua);
                let det = d1.x * d2.y - d1.y * d2.x;
                if det.abs() > 1e-12 {
                    let dpdu = ((b - a) * d2.y - (c - a) * d1.y) / det;
                    for &i in t {
                        self.tangents[i as usize] += dpdu;
                        count[i as usize] += 1;
                    }
                }
            }
            for (tg, &k) in self.tangents.iter_mut().zip(&count) {
                if k > 1 {
                    *tg /= k as f32;
                }
            }
            for (tg, nr) in self.tangents.iter_mut().zip(&self.normals) {
                if tg.length_squared() < 1e-20 {
                    *tg = nr.any_orthonormal_vector();
                }
            }
        }
    }

    /// Applies an affine transform (normals by the inverse transpose).
    /// A transform with negative determinant flips the winding so the front
    /// side stays where the normals point.
    pub fn transform(&mut self, m: &Mat4) {
        let nm = m.inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for nr in &mut self.normals {
            *nr = nm.transform_vector3(*nr).normalize_or(Vec3::Z);
        }
        for tg in &mut self.tangents {
            *tg = m.transform_vector3(*tg);
        }
        if m.determinant() < 0.0 {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
    }

    /// Reverses the winding and the normals: front and back swap.
    pub fn flip(&mut self) {
        for t in &mut self.indices {
            t.swap(1, 2);
        }
        for nr in &mut self.normals {
            *nr = -*nr;
        }
    }

    /// Appends `other`'s triangles.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
        self.tangents.extend_from_slice(&other.tangents);
        self.indices
            .extend(other.indices.iter().map(|t| t.map(|i| i + base)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Derived tangents are `dp/du` with its length: the mean over the adjacent triangles.
    #[test]
    fn derived_tangents_are_dp_du() {
        // A 3 × 1 quad of two triangles over the unit UV square: dp/du = 3 x everywhere.
        let mut m = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X * 3.0, Vec3::new(3.0, 1.0, 0.0), Vec3::Y],
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            indices: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        };
        m.complete();
        for t in &m.tangents {
            assert!((*t - Vec3::X * 3.0).length() < 1e-5, "{t}");
        }
    }

    #[test]
    fn complete_and_mirror_keep_front_side() {
        let mut m = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::Y],
            indices: vec![[0, 1, 2]],
            ..Default::default()
        };
        m.complete();
        assert!((m.normals[0] - Vec3::Z).length() < 1e-6);
        assert!((m.tangents[0] - Vec3::X).length() < 1e-6);
        m.transform(&Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0)));
        let [a, b, c] = m.indices[0].map(|i| m.positions[i as usize]);
        let face = (b - a).cross(c - a).normalize();
        assert!(face.dot(m.normals[0]) > 0.99);
        assert!((m.area() - 0.5).abs() < 1e-6);
    }
}
