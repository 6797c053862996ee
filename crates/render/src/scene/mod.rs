//! Scene files: what to render, in RON.
//!
//! # Conventions
//! - **World space is right-handed and y-up** (Mitsuba 3's default; pbrt-v4
//!   has no fixed up axis). Lengths are in scene units (metres, by habit).
//! - **Shapes** are built in a local frame whose axis is `+z` (as in pbrt-v4 and
//!   Mitsuba 3): a `Rectangle` lies in the `xy` plane facing `+z`, a `Cylinder`
//!   runs from `z = 0` to `z = height`. A floor is therefore a rectangle with
//!   `transform: [RotateX(-90)]`. The **front** side of a surface is the one its
//!   normal faces (outwards for closed shapes; the OBJ winding for meshes).
//!   Materials see which side a ray arrived from. Spheres (shapes and lights)
//!   are intersected analytically; the other shapes are tessellated (curved
//!   ones with `segments`, default 64, and analytic normals and tangents).
//! - **Transforms** are lists applied first to last to the object
//!   (`[Scale((2,2,2)), Translate((0,1,0))]` scales, then moves). Angles are in
//!   degrees. Instancing is by repetition: the same OBJ path is read once and
//!   placed as often as it is listed (geometry is flattened into one BVH).
//! - **Camera**: `fov` is the full angle in degrees along `fov_axis`, which
//!   must be given: `X` (image width, Mitsuba 3's default), `Y`, `Smaller`
//!   (pbrt-v4's convention) or `Larger`. `up` defaults to `(0, 1, 0)`. A
//!   `lens_radius > 0` gives a thin lens focused at `focus_distance`
//!   (default `|to − from|`).
//! - **Light units** (linear RGB, per channel): `Point`/`Spot` `intensity` in
//!   W/sr; `Rectangle`/`Sphere` area lights and `Constant`/`EnvMap`
//!   environments in radiance, W/(m²·sr). Area lights emit from their front
//!   side (`two_sided: true` for both) and are black diffuse surfaces otherwise.
//!   A `Spot`'s `cone_angle` is the half-angle where it reaches zero, with a
//!   smooth falloff over the last `cone_delta` degrees (pbrt-v4).
//! - **Environment maps** are equirectangular EXR files in Mitsuba 3's layout:
//!   the top row is `+y`, `u = 0` looks along `−z`, the centre column along
//!   `+z`; `u` increases towards `+x` at the quarter.
//! - **Integrator**: `max_depth` is the maximum number of scattering events
//!   (pbrt-v4's `maxdepth`; 0 shows only emitters, 1 is direct lighting;
//!   Mitsuba 3's `max_depth` counts one more). Russian roulette starts after
//!   `rr_depth` events. Next-event estimation picks one light uniformly (as
//!   Mitsuba 3 does by default). Crossing a pass-through surface (`Null`, or
//!   the uncovered part of a `coverage < 1` material) is not a scattering event.
//! - **Materials**: albedos are linear RGB in `[0, 1]` and `reflectance +
//!   transmittance ≤ 1`; `coverage` (default 1) is the fraction of the surface
//!   that scatters, the rest is a straight-through (delta) lobe. Image
//!   textures repeat, `v = 0` is the image's bottom row, PNGs are sRGB.
//! - **Film**: box reconstruction filter (see [`crate::film`]); `exposure`
//!   affects only the PNG preview; `variance: true` adds variance and sample
//!   count channels to the EXR.
//! - Materials are referenced by name; an unknown name, an unknown field, or a
//!   missing required field is an error with its location.
//!
//! # Syntax
//! ```ron
//! Scene(
//!     camera: (from: (0, 1, 4), to: (0, 0.5, 0), fov: 40, fov_axis: X),
//!     film: (width: 256, height: 256, spp: 64, exposure: 0, variance: true),
//!     integrator: (max_depth: 8, rr_depth: 3, seed: 0), // strategy: Mis (Bsdf, Light: tests)
//!     // also in `integrator`: light_selection: Contribution (default), Power or Uniform
//!     materials: {
//!         "white": Diffuse(albedo: Rgb(0.8, 0.8, 0.8)),
//!         "checker": Diffuse(albedo: Image(path: "checker.png", uv_scale: (8, 8))),
//!         "curtain": DiffuseTransmitter(reflectance: Rgb(0.3, 0.3, 0.3),
//!                                       transmittance: Rgb(0.5, 0.5, 0.5)),
//!         // coverage < 1: sheer, the rest passes straight through (default 1).
//!         "gauze": Diffuse(albedo: Rgb(0.9, 0.9, 0.9), coverage: 0.4),
//!         "invisible": Null,
//!         // A compiled bundle (`clothc compile`) and its precompute (`clothc precompute`,
//!         // optional: shadowing); see `crate::cloth` for all fields.
//!         "denim": Cloth(bundle: "../../out/denim.bundle", precompute: "../../out/denim.pre",
//!                        repeat: (8, 8)),
//!         // A published cloth model and preset (see `crate::baseline`).
//!         "jeans": Baseline(model: "irawan", preset: "cotton-denim", repeat: (40, 40)),
//!     },
//!     shapes: [
//!         (shape: Sphere(radius: 0.5), material: "white",
//!          transform: [Translate((0, 0.5, 0))]),
//!         (shape: Rectangle(width: 10, height: 10), material: "checker",
//!          transform: [RotateX(-90)]),
//!         (shape: Obj(path: "bunny.obj"), material: "white",
//!          transform: [Scale((2, 2, 2)), RotateY(30), Translate((1, 0, 0))]),
//!         // also: Disc(radius), Cylinder(radius, height), Cone(radius0, radius1, height),
//!         // Box(size: (x, y, z)); curved shapes take `segments` (default 64).
//!     ],
//!     lights: [
//!         Point(position: (2, 4, 2), intensity: (20, 20, 20)),
//!         Spot(from: (0, 3, 0), to: (0, 0, 0), intensity: (10, 10, 10), cone_angle: 30, cone_delta: 5),
//!         Rectangle(width: 1, height: 1, radiance: (5, 5, 5),
//!                   transform: [RotateX(90), Translate((0, 3, 0))]),
//!         Sphere(center: (-2, 2, 0), radius: 0.2, radiance: (50, 50, 50)),
//!         Constant(radiance: (0.1, 0.1, 0.1)),
//!         // or: EnvMap(path: "sky.exr", scale: 1.0, transform: [RotateY(90)]),
//!     ],
//! )
//! ```
//! Paths are relative to the scene file. RON comments (`//`) are allowed.

pub mod desc;

/// What a content key of a render must hold besides the scene text: every file the text names
/// (meshes, textures, environment maps), and the manifest (which holds the content hash) of
/// every bundle it names directly, each after its name as written. Files that cannot be read
/// add nothing (the scene load reports them).
pub fn named_inputs(scene_path: &Path, scene_text: &str) -> Vec<Vec<u8>> {
    use clothc_bundle::limits::{read_limited, MAX_IMAGE_FILE_BYTES};
    let dir = scene_path.parent().unwrap_or(Path::new("."));
    let mut parts = Vec::new();
    for lit in scene_text.split('"').skip(1).step_by(2) {
        let p = dir.join(lit);
        let file = if p.is_file() {
            p
        } else if p.join("manifest.ron").is_file() {
            p.join("manifest.ron")
        } else {
            continue;
        };
        if let Ok(b) = read_limited(&file, MAX_IMAGE_FILE_BYTES, "a file the scene names") {
            parts.push(lit.as_bytes().to_vec());
            parts.push(b);
        }
    }
    parts
}

mod build;
mod cloth_info;
mod cloth_load;
mod parts;

pub use cloth_info::SidesSeen;
pub use cloth_load::{ClothSource, ScenePreset};
pub use desc::LightSelection;

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::geometry::{Accel, RawHit};
use crate::light::Light;
use crate::material::Material;
use desc::{CameraDesc, SceneDesc};
use glam::Vec3;
use std::collections::HashMap;
use std::path::Path;

/// Film and integrator settings after parsing (and after any overrides).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub exposure: f32,
    pub variance: bool,
    pub max_depth: u32,
    pub rr_depth: u32,
    pub seed: u32,
    /// MIS (default) or one strategy alone (tests).
    pub strategy: desc::Strategy,
    /// How next-event estimation picks a light.
    pub light_selection: desc::LightSelection,
}

/// What a scene triangle belongs to.
#[derive(Clone, Copy, Debug)]
pub struct Object {
    pub material: u32,
    /// Index into [`Scene::lights`] when the object is an area light.
    pub light: Option<u32>,
}

/// A checked, renderable scene.
pub struct Scene {
    pub source: std::path::PathBuf,
    pub camera: CameraDesc,
    pub settings: Settings,
    pub accel: Accel,
    pub materials: Vec<Material>,
    /// The scene file's name of each material (same index; `""` for the emitters' black).
    pub material_names: Vec<String>,
    pub objects: Vec<Object>,
    pub lights: Vec<Light>,
    /// Index of the environment light in `lights`, if any.
    pub env: Option<usize>,
    /// The probability of next-event estimation picking each light.
    pub light_select: crate::light_select::LightSelect,
    /// Whether any material can pass light straight through (shadow rays then
    /// look for the surfaces they cross instead of stopping at the first one).
    pub has_pass_through: bool,
    /// With `has_pass_through`: the opaque and the light-passing surfaces in trees of their
    /// own, for shadow rays.
    pub shadow_accels: Option<ShadowAccels>,
}

/// The scene's surfaces split for shadow rays: any opaque hit on a segment blocks it (one
/// any-hit query), and only the surfaces that pass light need stepping through in order.
pub struct ShadowAccels {
    pub opaque: Accel,
    pub passing: Accel,
    /// The light-passing surfaces when they are one convex triangle shell (a lampshade):
    /// a ray that leaves one of its faces away from the rest of it cannot meet it again.
    pub shell: Option<Shell>,
    /// With `shell`: balls `(centre, radius)` around the sphere and point lights that lie
    /// inside every face plane of the shell. A segment from the shell to a point in one of
    /// them stays inside the shell's planes, so it cannot meet the shell again.
    pub inside: Vec<(Vec3, f32)>,
}

impl ShadowAccels {
    /// Whether `target` (a point on a light) lies in one of the [`ShadowAccels::inside`]
    /// balls.
    #[inline]
    pub fn inside(&self, target: Vec3) -> bool {
        self.inside
            .iter()
            .any(|&(c, r)| (target - c).length_squared() <= r * r)
    }
}

/// One object whose triangles all lie on one side of every one of its triangles' planes
/// (within `tol`): the side of a cone or cylinder, a box, a convex lampshade. `side` is that
/// side against the face normal: `-1` when the rest of the shell lies behind each face (its
/// normals point out), `+1` when in front.
#[derive(Clone, Copy, Debug)]
pub struct Shell {
    pub object: u32,
    pub side: f32,
    pub tol: f32,
}

impl Shell {
    /// The most triangle–vertex pairs [`Shell::find`] checks (a 2 000-triangle mesh).
    const MAX_PAIRS: usize = 4_000_000;

    /// `Some` when the mesh is a convex shell (see [`Shell`]); `None` otherwise, for an
    /// empty or degenerate mesh, and for a mesh too large to check.
    pub fn find(mesh: &crate::geometry::Mesh, object: u32) -> Option<Shell> {
        let (n_tri, n_v) = (mesh.indices.len(), mesh.positions.len());
        if n_tri == 0 || n_tri.saturating_mul(n_v) > Self::MAX_PAIRS {
            return None;
        }
        let scale = mesh
            .positions
            .iter()
            .fold(0.0f32, |m, p| m.max(p.abs().max_element()));
        let tol = 1e-5 * (1.0 + scale);
        let (mut above, mut below) = (false, false);
        for t in &mesh.indices {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            // The face normal as `Accel` computes it (same operations), so the sides agree.
            let n = glam::Vec3A::from(b - a).cross(glam::Vec3A::from(c - a));
            let len2 = n.length_squared();
            if len2.is_nan() || len2 <= 0.0 {
                return None;
            }
            let n = Vec3::from(n).normalize();
            for p in &mesh.positions {
                let s = (*p - a).dot(n);
                above |= s > tol;
                below |= s < -tol;
                if !s.is_finite() || (above && below) {
                    return None;
                }
            }
        }
        Some(Shell {
            object,
            side: if above { 1.0 } else { -1.0 },
            tol,
        })
    }

    /// Whether the ball `(c, r)` lies inside every face plane of the shell (`mesh`, the one
    /// [`Shell::find`] accepted), with a margin.
    pub fn holds(&self, mesh: &crate::geometry::Mesh, c: Vec3, r: f32) -> bool {
        mesh.indices.iter().all(|t| {
            let [a, b, q] = t.map(|i| mesh.positions[i as usize]);
            let n =
                Vec3::from(glam::Vec3A::from(b - a).cross(glam::Vec3A::from(q - a))).normalize();
            self.side * (c - a).dot(n) > r + 2.0 * self.tol
        })
    }

    /// Whether the segment from `o` along `d` can be proved to miss the shell: it starts
    /// off a face of the shell (the hit `p` of object `from`, geometric normal `ng`) on the
    /// side away from the rest of the shell, farther from the face's plane than the shell
    /// pokes out of it, and moves away from that plane.
    #[inline]
    pub fn misses(&self, from: u32, p: Vec3, ng: Vec3, o: Vec3, d: Vec3) -> bool {
        if from != self.object {
            return false;
        }
        let away = -self.side;
        // `p` lies on the face's plane to within a few ulps of its coordinates.
        let margin = self.tol + 1e-6 * (1.0 + p.abs().max_element());
        away * ng.dot(d) > 0.0 && away * ng.dot(o - p) > margin
    }

    /// Whether the segment from `o` along `d` meets the shell at most once: it starts off a
    /// face of the shell (as in [`Shell::misses`]) towards the rest of the shell, so it is
    /// inside every face plane and leaves that convex region, and with it the shell, at
    /// most once. Its first hit on the shell is then its only one.
    #[inline]
    pub fn enters(&self, from: u32, ng: Vec3, d: Vec3) -> bool {
        from == self.object && self.side * ng.dot(d) > 0.0
    }
}

impl Scene {
    /// The closest hit of the ray `o + t d`, `t > 0`, and the tree it was found in (its
    /// primitive index belongs to that tree). `from` is the object, hit point and geometric
    /// normal the origin `o` was offset from. When the light-passing surfaces are one
    /// convex shell ([`Shell`]) and the ray leaves it:
    /// - away from the rest of it ([`Shell::misses`]), only the opaque tree is searched;
    /// - towards the rest of it ([`Shell::enters`]), it meets the shell at most once more,
    ///   so the opaque tree gives the nearest opaque hit and the shell is searched for its
    ///   one crossing before that, from the far end ([`Accel::first_hit_from_far_end`]),
    ///   which skips the boxes of the shell's faces around the origin.
    ///
    /// The opaque tree holds every other triangle of the scene, built from the same
    /// vertices, so the hit is the one the whole scene's tree gives (a crossing found from
    /// the far end may differ in the last bits of its barycentrics).
    #[inline]
    pub fn closest_hit(
        &self,
        from: Option<(u32, Vec3, Vec3)>,
        o: Vec3,
        d: Vec3,
    ) -> Option<(RawHit, &Accel)> {
        if let (Some((obj, p, ng)), Some(split)) = (from, &self.shadow_accels) {
            if let Some(s) = &split.shell {
                if s.misses(obj, p, ng, o, d) {
                    return split
                        .opaque
                        .intersect_raw(o, d, f32::INFINITY)
                        .map(|h| (h, &split.opaque));
                }
                if s.enters(obj, ng, d) {
                    let opaque = split.opaque.intersect_raw(o, d, f32::INFINITY);
                    let t_opaque = opaque.map_or(f32::INFINITY, |h| h.1);
                    if let Some(h) = split.passing.first_hit_from_far_end(o, d, t_opaque) {
                        return Some((h, &split.passing));
                    }
                    return opaque.map(|h| (h, &split.opaque));
                }
            }
        }
        self.accel
            .intersect_raw(o, d, f32::INFINITY)
            .map(|h| (h, &self.accel))
    }

    /// Reads, parses, checks and builds a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        Self::load_with(path, &HashMap::new())
    }

    /// As [`Scene::load`], with the bundles of some cloth materials supplied by a pipeline:
    /// `sources[NAME]` replaces `materials["NAME"]`'s `bundle` and `precompute` (and, when
    /// its `shadowing` is `Some`, the `shadowing` setting). A name that is not a `Cloth`
    /// material of the scene is an error.
    pub fn load_with(path: &Path, sources: &HashMap<String, ClothSource>) -> Result<Scene> {
        let text = clothc_bundle::limits::read_text_limited(
            path,
            clothc_bundle::limits::MAX_TEXT_FILE_BYTES,
            "a scene",
        )
        .map_err(|e| Error::ReadScene {
            path: path.to_owned(),
            io: std::io::Error::other(e),
        })?;
        Self::from_str_with(&text, path, sources)
    }

    /// Parses scene text; `path` names it in errors and anchors relative paths.
    pub fn from_str(text: &str, path: &Path) -> Result<Scene> {
        Self::from_str_with(text, path, &HashMap::new())
    }

    /// [`Scene::from_str`] with pipeline-supplied cloth bundles (see [`Scene::load_with`]).
    pub fn from_str_with(
        text: &str,
        path: &Path,
        sources: &HashMap<String, ClothSource>,
    ) -> Result<Scene> {
        let desc = parse(text, path)?;
        build::build(&desc, path, sources)
    }

    /// Builds a scene from a parsed description; `path` names it in errors and anchors its
    /// relative paths (see [`Scene::load_with`] for `sources`).
    pub fn from_desc(
        desc: &SceneDesc,
        path: &Path,
        sources: &HashMap<String, ClothSource>,
    ) -> Result<Scene> {
        build::build(desc, path, sources)
    }

    /// The camera for an image of `width × height` (the scene's own size unless overridden).
    pub fn camera_for(&self, width: u32, height: u32) -> std::result::Result<Camera, String> {
        let c = &self.camera;
        let v = |t: (f32, f32, f32)| Vec3::new(t.0, t.1, t.2);
        Camera::new(
            v(c.from),
            v(c.to),
            v(c.up),
            c.fov,
            c.fov_axis,
            width,
            height,
            c.lens_radius,
            c.focus_distance,
        )
        .map_err(|e| e.to_string())
    }
}

/// Parses RON scene text into the schema, mapping errors to `file:line:col`.
pub fn parse(text: &str, path: &Path) -> Result<SceneDesc> {
    ron::Options::default()
        .from_str::<SceneDesc>(text)
        .map_err(|e| Error::Syntax {
            file: path.to_owned(),
            line: e.span.start.line,
            col: e.span.start.col,
            msg: e.code.to_string(),
        })
}

#[cfg(test)]
mod tests;
