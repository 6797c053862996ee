//! The scene file schema (what the RON text deserialises into). See the
//! [module docs](super) for the syntax and conventions.

use serde::Deserialize;
use std::collections::BTreeMap;

/// `(x, y, z)`.
pub type V3 = (f32, f32, f32);

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(rename = "Scene")]
pub struct SceneDesc {
    pub camera: CameraDesc,
    pub film: FilmDesc,
    #[serde(default)]
    pub integrator: IntegratorDesc,
    #[serde(default, deserialize_with = "unique_names")]
    pub materials: BTreeMap<String, MaterialDesc>,
    #[serde(default)]
    pub shapes: Vec<ShapeDesc>,
    #[serde(default)]
    pub lights: Vec<LightDesc>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum FovAxis {
    /// `fov` spans the image width (Mitsuba 3's default).
    X,
    /// `fov` spans the image height.
    Y,
    /// `fov` spans the shorter image side (pbrt-v4's convention).
    Smaller,
    /// `fov` spans the longer image side.
    Larger,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub from: V3,
    pub to: V3,
    #[serde(default = "default_up")]
    pub up: V3,
    /// Full field of view in degrees along `fov_axis`.
    pub fov: f32,
    pub fov_axis: FovAxis,
    /// Thin-lens aperture radius in scene units; 0 = pinhole.
    #[serde(default)]
    pub lens_radius: f32,
    /// Distance of the plane in focus; defaults to `|to - from|`.
    #[serde(default)]
    pub focus_distance: Option<f32>,
}

/// A map that rejects a name defined twice (a plain map would keep the last silently).
fn unique_names<'de, D>(d: D) -> Result<BTreeMap<String, MaterialDesc>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    struct V;
    impl<'de> serde::de::Visitor<'de> for V {
        type Value = BTreeMap<String, MaterialDesc>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a map of material names to materials")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut m: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some((k, v)) = m.next_entry::<String, MaterialDesc>()? {
                if out.contains_key(&k) {
                    return Err(serde::de::Error::custom(format!(
                        "material {k:?} is defined twice"
                    )));
                }
                out.insert(k, v);
            }
            Ok(out)
        }
    }
    d.deserialize_map(V)
}

fn default_up() -> V3 {
    (0.0, 1.0, 0.0)
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilmDesc {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// PNG preview exposure in stops (the EXR is never scaled).
    #[serde(default)]
    pub exposure: f32,
    /// Write per-pixel variance of the mean and sample count layers into the EXR.
    #[serde(default)]
    pub variance: bool,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorDesc {
    /// Maximum number of scattering events (pbrt's `maxdepth`; Mitsuba's `max_depth` is one more).
    #[serde(default = "default_max_depth")]
    pub max_depth: u32,
    /// Russian roulette starts after this many scattering events.
    #[serde(default = "default_rr_depth")]
    pub rr_depth: u32,
    #[serde(default)]
    pub seed: u32,
    /// How light is found; anything but the default `Mis` is for tests.
    #[serde(default)]
    pub strategy: Strategy,
    /// How next-event estimation picks a light: `Contribution` (default), `Power`, `Uniform`.
    #[serde(default)]
    pub light_selection: LightSelection,
}

/// How next-event estimation picks one of the scene's lights ([`crate::light_select`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum LightSelection {
    /// By each light's estimated irradiance at the shading point (up to 8 lights; `Power`
    /// beyond), with a tenth of the probability spread uniformly.
    #[default]
    Contribution,
    /// By emitted power, the same at every point, with a tenth spread uniformly.
    Power,
    /// Each light equally often (the choice before issue 18; for comparisons).
    Uniform,
}

/// Which sampling strategies reach lights that have a density (area lights, environments).
/// Delta lights always use light sampling; the variants exist so tests can check that
/// both strategies alone and MIS agree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Strategy {
    /// Next-event estimation and BSDF sampling, combined by the power heuristic.
    #[default]
    Mis,
    /// BSDF sampling only (no NEE towards area lights or environments).
    Bsdf,
    /// Light sampling only (emission found by BSDF sampling after a scattering is dropped).
    Light,
}

fn default_max_depth() -> u32 {
    8
}
fn default_rr_depth() -> u32 {
    3
}

impl Default for IntegratorDesc {
    fn default() -> Self {
        IntegratorDesc {
            max_depth: default_max_depth(),
            rr_depth: default_rr_depth(),
            seed: 0,
            strategy: Strategy::Mis,
            light_selection: LightSelection::Contribution,
        }
    }
}

/// An RGB value or an image looked up by the surface UV.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum TextureDesc {
    /// Linear RGB.
    Rgb(f32, f32, f32),
    /// PNG (decoded from sRGB) or EXR (linear), repeated; `scale` multiplies it.
    Image {
        path: String,
        #[serde(default = "one3")]
        scale: V3,
        #[serde(default = "one2")]
        uv_scale: (f32, f32),
    },
}

fn one_f32() -> f32 {
    1.0
}
fn one3() -> V3 {
    (1.0, 1.0, 1.0)
}
fn one2() -> (f32, f32) {
    (1.0, 1.0)
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum MaterialDesc {
    /// Lambertian reflector, on both sides of the surface. `coverage` < 1 makes it
    /// sheer: that fraction scatters, the rest passes straight through (a delta lobe).
    Diffuse {
        albedo: TextureDesc,
        #[serde(default = "one_f32")]
        coverage: f32,
    },
    /// Thin two-sided sheet: Lambertian reflection on the side it is lit from
    /// and Lambertian transmission to the other side; `coverage` as for `Diffuse`.
    DiffuseTransmitter {
        reflectance: TextureDesc,
        transmittance: TextureDesc,
        #[serde(default = "one_f32")]
        coverage: f32,
    },
    /// Invisible pass-through (delta transmission of 1); useful for emitter-only shapes.
    Null,
    /// A compiled map bundle rendered with the meso-scale cloth BSDF; see [`crate::cloth`].
    Cloth {
        /// The `NAME.bundle` directory, relative to the scene file. Optional here because a
        /// pipeline may supply it ([`super::ClothSource`]); one of the two must.
        #[serde(default, deserialize_with = "some")]
        bundle: Option<String>,
        /// The `NAME.pre` directory (`clothc precompute`), relative to the scene file; every
        /// mip level reads it.
        #[serde(default, deserialize_with = "some")]
        precompute: Option<String>,
        /// Shadowing and masking from the precompute (default: on when one is given).
        #[serde(default, deserialize_with = "some")]
        shadowing: Option<bool>,
        /// Tile repeats per UV unit `(u, v)` (default `(1, 1)`).
        #[serde(default, deserialize_with = "some")]
        repeat: Option<(f32, f32)>,
        /// Or: millimetres one UV unit spans `(u, v)`; repeats = `scale_mm / tile_mm`.
        #[serde(default, deserialize_with = "some")]
        scale_mm: Option<(f32, f32)>,
        #[serde(default)]
        overrides: ClothOverridesDesc,
        /// `Meso` (default): the meso-scale BSDF on the shape. `Explicit`: the explicit
        /// reference, the maps' height fields as geometry (`crate::cloth::explicit`).
        #[serde(default, deserialize_with = "some")]
        model: Option<ClothModelDesc>,
        /// With `model: Explicit`: the frame the micro BSDF is evaluated in, `Local` (the
        /// facet's, default) or `Macro` (the shape's, as the meso model uses it).
        #[serde(default, deserialize_with = "some")]
        frame: Option<ExplicitFrameDesc>,
        /// With shadowing: `Asg` (default, the precompute's lobes) or `Exact` (its exact
        /// horizons and exact `F`, from `clothc precompute --exact`).
        #[serde(default, deserialize_with = "some")]
        visibility: Option<VisibilityDesc>,
        /// `All` (default): the level the ray footprint selects (`docs/model.md` 2.5);
        /// `Finest`: level 0 everywhere.
        #[serde(default, deserialize_with = "some")]
        levels: Option<LevelsDesc>,
    },
    /// A published cloth model with one of its presets; see [`crate::baseline`].
    Baseline {
        /// `"irawan"`, `"sadeghi"` or `"jin"`.
        model: String,
        /// One of the model's published presets.
        preset: String,
        /// Tile repeats per UV unit `(u, v)` (default `(1, 1)`).
        #[serde(default, deserialize_with = "some")]
        repeat: Option<(f32, f32)>,
        /// Or: millimetres one UV unit spans `(u, v)`; repeats = `scale_mm / tile_mm`.
        #[serde(default, deserialize_with = "some")]
        scale_mm: Option<(f32, f32)>,
        /// The size of one weave repeat in mm, needed with `scale_mm` (presets have none).
        #[serde(default, deserialize_with = "some")]
        tile_mm: Option<(f32, f32)>,
    },
}

/// How a `Cloth` material is rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum ClothModelDesc {
    Meso,
    Explicit,
}

/// Which mip levels a `Cloth` material uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum LevelsDesc {
    All,
    Finest,
}

/// The visibility the meso model reads from the precompute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum VisibilityDesc {
    Asg,
    Exact,
}

/// The frame of the explicit reference's micro BSDF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum ExplicitFrameDesc {
    Local,
    Macro,
}

/// Appearance values that replace the bundle's on every yarn texel (each optional).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClothOverridesDesc {
    #[serde(default, deserialize_with = "some")]
    pub k_rs: Option<V3>,
    #[serde(default, deserialize_with = "some")]
    pub k_rd: Option<V3>,
    #[serde(default, deserialize_with = "some")]
    pub k_ts: Option<V3>,
    #[serde(default, deserialize_with = "some")]
    pub k_td: Option<V3>,
    #[serde(default, deserialize_with = "some")]
    pub sigma: Option<f32>,
    #[serde(default, deserialize_with = "some")]
    pub thickness: Option<f32>,
    #[serde(default, deserialize_with = "some")]
    pub w: Option<f32>,
}

impl ClothOverridesDesc {
    /// Whether these overrides replace every yarn texel's value of the map quantity `q`
    /// (`k_rs`, `k_rd`, `k_ts`, `k_td`, or `params`: only with all of `sigma`, `thickness`
    /// and `w`), so that the bundle's own is never read.
    pub fn replaces(&self, q: &str) -> bool {
        match q {
            "k_rs" => self.k_rs.is_some(),
            "k_rd" => self.k_rd.is_some(),
            "k_ts" => self.k_ts.is_some(),
            "k_td" => self.k_td.is_some(),
            "params" => self.sigma.is_some() && self.thickness.is_some() && self.w.is_some(),
            _ => false,
        }
    }
}

/// An optional field written without `Some(…)`: present means `Some`.
fn some<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    T::deserialize(d).map(Some)
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeDesc {
    pub shape: ShapeKind,
    pub material: String,
    #[serde(default)]
    pub transform: Vec<TransformOp>,
    /// Swap the front and back side (reverses winding).
    #[serde(default)]
    pub flip_normals: bool,
}

fn default_segments() -> u32 {
    64
}

/// Procedural shapes in their local frame (axis `+z`, centred on the origin).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ShapeKind {
    /// `width × height` in the `xy` plane, front side `+z`; uv (0,0) at (−w/2, −h/2).
    Rectangle { width: f32, height: f32 },
    /// Disc in the `xy` plane, front `+z`.
    Disc {
        radius: f32,
        #[serde(default = "default_segments")]
        segments: u32,
    },
    /// Sphere centred on the origin, front side outwards; poles on `±z`. Intersected
    /// analytically unless the transform scales it non-uniformly (then `segments` tessellates it).
    Sphere {
        radius: f32,
        #[serde(default = "default_segments")]
        segments: u32,
    },
    /// Open cylinder around `+z` from `z = 0` to `z = height`, front outwards.
    Cylinder {
        radius: f32,
        height: f32,
        #[serde(default = "default_segments")]
        segments: u32,
    },
    /// Open cone frustum (a lampshade): `radius0` at `z = 0`, `radius1` at `z = height`.
    Cone {
        radius0: f32,
        radius1: f32,
        height: f32,
        #[serde(default = "default_segments")]
        segments: u32,
    },
    /// Axis-aligned box of the given size centred on the origin, front outwards.
    Box { size: V3 },
    /// A Wavefront OBJ file (all its objects), path relative to the scene file.
    Obj { path: String },
}

/// One step of a transform; a list of them is applied first to last.
#[derive(Debug, Clone, Deserialize)]
pub enum TransformOp {
    Translate(V3),
    Scale(V3),
    /// Degrees, right-handed about the axis.
    RotateX(f32),
    RotateY(f32),
    RotateZ(f32),
    Rotate {
        axis: V3,
        angle: f32,
    },
    /// Places the local origin at `from` with local `+z` pointing at `to` and `+y` towards `up`.
    LookAt {
        from: V3,
        to: V3,
        up: V3,
    },
    /// 16 numbers, row-major, applied to column vectors.
    Matrix(Vec<f32>),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LightDesc {
    /// Isotropic point light; `intensity` in W/sr (per RGB channel).
    Point { position: V3, intensity: V3 },
    /// Spot light at `from` aimed at `to`; `cone_angle` is the half-angle (degrees) where it
    /// reaches zero, smoothly falling off over the last `cone_delta` degrees (pbrt-v4).
    Spot {
        from: V3,
        to: V3,
        intensity: V3,
        #[serde(default = "default_cone")]
        cone_angle: f32,
        #[serde(default = "default_cone_delta")]
        cone_delta: f32,
    },
    /// Emitting rectangle (`width × height` in local `xy`, emits towards local `+z`), radiance in W/(m²·sr).
    Rectangle {
        width: f32,
        height: f32,
        radiance: V3,
        #[serde(default)]
        transform: Vec<TransformOp>,
        #[serde(default)]
        two_sided: bool,
    },
    /// Emitting analytic sphere (emits outwards), radiance in W/(m²·sr).
    Sphere {
        center: V3,
        radius: f32,
        radiance: V3,
    },
    /// Constant environment radiance from every direction.
    Constant { radiance: V3 },
    /// Equirectangular (lat-long) EXR environment map, radiance = texel × `scale`.
    EnvMap {
        path: String,
        #[serde(default = "one_f")]
        scale: f32,
        #[serde(default)]
        transform: Vec<TransformOp>,
    },
}

fn default_cone() -> f32 {
    30.0
}
fn default_cone_delta() -> f32 {
    5.0
}
fn one_f() -> f32 {
    1.0
}
