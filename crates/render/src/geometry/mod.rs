//! Geometry: triangle meshes, procedural shapes, OBJ files, and the BVH.

pub mod accel;
pub mod mesh;
pub mod obj;
pub mod shapes;

pub use accel::{Accel, SurfaceHit};
pub use mesh::Mesh;
