//! Geometry: triangle meshes, procedural shapes, analytic spheres, OBJ files, and the BVH.

pub mod accel;
pub mod mesh;
pub mod obj;
pub mod shapes;
pub mod sheet;
pub mod sphere;

pub use accel::{Accel, RawHit, SurfaceHit};
pub use mesh::Mesh;
pub use sphere::Sphere;
