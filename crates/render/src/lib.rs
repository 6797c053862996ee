//! `clothc-render`: the renderer stage of clothc — a deterministic CPU path
//! tracer.
//!
//! ```no_run
//! use clothc_render::{render, RenderOptions, Scene};
//! let scene = Scene::load("pipelines/scenes/sphere-on-plane.ron".as_ref())?;
//! let out = render(&scene, &RenderOptions { threads: 4, ..Default::default() })?;
//! out.film.write_exr("out/sphere.exr".as_ref(), true)?;
//! out.film.write_png("out/sphere.png".as_ref(), out.settings.exposure)?;
//! # Ok::<(), clothc_render::Error>(())
//! ```
//!
//! - [`scene`]: the RON scene format, its units and conventions (start here).
//! - [`geometry`]: meshes, procedural shapes, OBJ, the obvhs BVH.
//! - [`camera`], [`sampler`], [`film`]: image formation.
//! - [`material`], [`light`], [`integrator`]: light transport; [`cloth`]: the cloth material;
//!   [`baseline`]: the published cloth models it is compared with.
//! - [`render()`]: the tiled, multi-threaded, deterministic driver; [`piece`]: a render split
//!   into pieces (sample ranges, windows) and their exact merge; [`exact`]: the sums that make
//!   it exact.

pub mod baseline;
pub mod camera;
#[cfg(test)]
mod chi2;
pub mod cloth;
pub mod distrib;
pub mod envmap;
pub mod error;
pub mod exact;
pub mod film;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod light_select;
pub mod material;
pub mod math;
pub mod piece;
pub mod render;
pub mod sampler;
pub mod scene;
pub mod texture;

pub use error::{Error, Result};
pub use film::Film;
pub use render::{render, RenderOptions, RenderOutput};
pub use scene::Scene;
