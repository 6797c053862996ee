//! Checks a parsed [`SceneDesc`] and lowers it to a renderable [`Scene`]:
//! names resolved, ranges checked, shapes tessellated and transformed, files
//! loaded, the BVH built. Errors name the field path.

use super::desc::*;
use super::{Object, Scene, Settings};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::geometry::{obj::load_obj, shapes, Accel, Mesh};
use crate::light::{AreaLight, EnvMap, Light};
use crate::material::Material;
use crate::math::Rgb;
use crate::texture::{RgbImage, Texture};
use glam::{Mat3, Mat4, Vec2, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

struct Ctx<'a> {
    file: &'a Path,
    dir: PathBuf,
}

impl Ctx<'_> {
    fn invalid(&self, field: impl Into<String>, msg: impl Into<String>) -> Error {
        Error::Invalid { file: self.file.to_owned(), field: field.into(), msg: msg.into() }
    }

    fn asset(&self, field: impl Into<String>, path: &Path, msg: impl Into<String>) -> Error {
        Error::Asset {
            file: self.file.to_owned(),
            field: field.into(),
            path: path.to_owned(),
            msg: msg.into(),
        }
    }

    fn resolve(&self, p: &str) -> PathBuf {
        self.dir.join(p)
    }

    fn finite(&self, field: &str, v: &[f32]) -> Result<()> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(self.invalid(field, "values must be finite"))
        }
    }

    fn positive(&self, field: &str, v: f32) -> Result<f32> {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(self.invalid(field, format!("expected a finite number > 0, got {v}")))
        }
    }

    fn non_negative_rgb(&self, field: &str, c: V3) -> Result<Rgb> {
        let v = Rgb::new(c.0, c.1, c.2);
        if !v.is_finite() || v.min_element() < 0.0 {
            return Err(self.invalid(field, format!("expected finite values >= 0, got {v}")));
        }
        Ok(v)
    }

    fn segments(&self, field: &str, s: u32, min: u32) -> Result<u32> {
        if (min..=65536).contains(&s) {
            Ok(s)
        } else {
            Err(self.invalid(field, format!("expected {min}..=65536 segments, got {s}")))
        }
    }
}

fn v3(c: V3) -> Vec3 {
    Vec3::new(c.0, c.1, c.2)
}

/// Composes a transform list (first op applied first).
fn transform(ctx: &Ctx, field: &str, ops: &[TransformOp]) -> Result<Mat4> {
    let mut m = Mat4::IDENTITY;
    for (i, op) in ops.iter().enumerate() {
        let f = format!("{field}[{i}]");
        let step = match op {
            TransformOp::Translate(t) => Mat4::from_translation(v3(*t)),
            TransformOp::Scale(s) => {
                let s = v3(*s);
                if s.x * s.y * s.z == 0.0 {
                    return Err(ctx.invalid(f, "scale must not be zero along any axis"));
                }
                Mat4::from_scale(s)
            }
            TransformOp::RotateX(a) => Mat4::from_rotation_x(a.to_radians()),
            TransformOp::RotateY(a) => Mat4::from_rotation_y(a.to_radians()),
            TransformOp::RotateZ(a) => Mat4::from_rotation_z(a.to_radians()),
            TransformOp::Rotate { axis, angle } => {
                let a = v3(*axis);
                if a.length() < 1e-12 {
                    return Err(ctx.invalid(f, "rotation axis must not be zero"));
                }
                Mat4::from_axis_angle(a.normalize(), angle.to_radians())
            }
            TransformOp::LookAt { from, to, up } => {
                let (from, to, up) = (v3(*from), v3(*to), v3(*up));
                let z = (to - from).normalize_or_zero();
                let x = up.cross(z).normalize_or_zero();
                if z == Vec3::ZERO || x == Vec3::ZERO {
                    return Err(ctx.invalid(f, "look-at needs from != to and up not parallel to to - from"));
                }
                let y = z.cross(x);
                Mat4::from_cols(x.extend(0.0), y.extend(0.0), z.extend(0.0), from.extend(1.0))
            }
            TransformOp::Matrix(v) => {
                if v.len() != 16 {
                    return Err(ctx.invalid(f, format!("expected 16 numbers, got {}", v.len())));
                }
                let mut a = [0.0f32; 16];
                a.copy_from_slice(v);
                Mat4::from_cols_array(&a).transpose()
            }
        };
        m = step * m;
    }
    let det = m.determinant();
    if !det.is_finite() || det.abs() < 1e-20 || !m.is_finite() {
        return Err(ctx.invalid(field, "the transform is singular or not finite"));
    }
    Ok(m)
}

fn texture(
    ctx: &Ctx,
    field: &str,
    t: &TextureDesc,
    images: &mut HashMap<PathBuf, Arc<RgbImage>>,
) -> Result<Texture> {
    match t {
        TextureDesc::Rgb(r, g, b) => Ok(Texture::Constant(ctx.non_negative_rgb(field, (*r, *g, *b))?)),
        TextureDesc::Image { path, scale, uv_scale } => {
            let scale = ctx.non_negative_rgb(&format!("{field}.scale"), *scale)?;
            ctx.finite(&format!("{field}.uv_scale"), &[uv_scale.0, uv_scale.1])?;
            let p = ctx.resolve(path);
            let image = match images.get(&p) {
                Some(i) => i.clone(),
                None => {
                    let i = Arc::new(
                        RgbImage::load(&p).map_err(|m| ctx.asset(format!("{field}.path"), &p, m))?,
                    );
                    images.insert(p.clone(), i.clone());
                    i
                }
            };
            Ok(Texture::Image { image, scale, uv_scale: Vec2::new(uv_scale.0, uv_scale.1) })
        }
    }
}

fn check_albedo(ctx: &Ctx, field: &str, total: Rgb) -> Result<()> {
    if total.max_element() > 1.0 + 1e-6 {
        return Err(ctx.invalid(
            field,
            format!("reflected + transmitted albedo must not exceed 1 (energy), got {total}"),
        ));
    }
    Ok(())
}

fn material(
    ctx: &Ctx,
    name: &str,
    m: &MaterialDesc,
    images: &mut HashMap<PathBuf, Arc<RgbImage>>,
) -> Result<Material> {
    let field = format!("materials[{name:?}]");
    Ok(match m {
        MaterialDesc::Diffuse { albedo } => {
            let albedo = texture(ctx, &format!("{field}.albedo"), albedo, images)?;
            check_albedo(ctx, &format!("{field}.albedo"), albedo.max_value())?;
            Material::Diffuse { albedo }
        }
        MaterialDesc::DiffuseTransmitter { reflectance, transmittance } => {
            let r = texture(ctx, &format!("{field}.reflectance"), reflectance, images)?;
            let t = texture(ctx, &format!("{field}.transmittance"), transmittance, images)?;
            check_albedo(ctx, &field, r.max_value() + t.max_value())?;
            Material::DiffuseTransmitter { reflectance: r, transmittance: t }
        }
        MaterialDesc::Null => Material::Null,
    })
}

fn shape_mesh(
    ctx: &Ctx,
    field: &str,
    s: &ShapeKind,
    objs: &mut HashMap<PathBuf, Mesh>,
) -> Result<Mesh> {
    let f = |n: &str| format!("{field}.{n}");
    Ok(match s {
        ShapeKind::Rectangle { width, height } => {
            shapes::rectangle(ctx.positive(&f("width"), *width)?, ctx.positive(&f("height"), *height)?)
        }
        ShapeKind::Disc { radius, segments } => {
            shapes::disc(ctx.positive(&f("radius"), *radius)?, ctx.segments(&f("segments"), *segments, 3)?)
        }
        ShapeKind::Sphere { radius, segments } => shapes::sphere(
            ctx.positive(&f("radius"), *radius)?,
            ctx.segments(&f("segments"), *segments, 4)?,
        ),
        ShapeKind::Cylinder { radius, height, segments } => shapes::cylinder(
            ctx.positive(&f("radius"), *radius)?,
            ctx.positive(&f("height"), *height)?,
            ctx.segments(&f("segments"), *segments, 3)?,
        ),
        ShapeKind::Cone { radius0, radius1, height, segments } => {
            if !(*radius0 >= 0.0 && *radius1 >= 0.0 && radius0.max(*radius1) > 0.0) {
                return Err(ctx.invalid(field, "cone radii must be >= 0 and not both 0"));
            }
            shapes::cone(
                *radius0,
                *radius1,
                ctx.positive(&f("height"), *height)?,
                ctx.segments(&f("segments"), *segments, 3)?,
            )
        }
        ShapeKind::Box { size } => {
            let s = v3(*size);
            for (i, n) in ["size.0", "size.1", "size.2"].iter().enumerate() {
                ctx.positive(&f(n), s[i])?;
            }
            shapes::cuboid(s)
        }
        ShapeKind::Obj { path } => {
            let p = ctx.resolve(path);
            if let Some(m) = objs.get(&p) {
                return Ok(m.clone());
            }
            let m = load_obj(&p).map_err(|m| ctx.asset(f("path"), &p, m))?;
            objs.insert(p, m.clone());
            m
        }
    })
}

fn triangles(m: &Mesh) -> Vec<[Vec3; 3]> {
    m.indices.iter().map(|t| t.map(|i| m.positions[i as usize])).collect()
}

pub(super) fn build(desc: &SceneDesc, file: &Path) -> Result<Scene> {
    let ctx = Ctx { file, dir: file.parent().map(Path::to_owned).unwrap_or_default() };
    let fl = &desc.film;
    if fl.width == 0 || fl.height == 0 || fl.width > 32768 || fl.height > 32768 {
        return Err(ctx.invalid("film", format!("width and height must be 1..=32768, got {}x{}", fl.width, fl.height)));
    }
    if fl.spp == 0 {
        return Err(ctx.invalid("film.spp", "must be >= 1"));
    }
    ctx.finite("film.exposure", &[fl.exposure])?;
    let c = &desc.camera;
    ctx.finite("camera", &[c.lens_radius, c.fov])?;
    Camera::new(v3(c.from), v3(c.to), v3(c.up), c.fov, c.fov_axis, fl.width, fl.height, c.lens_radius, c.focus_distance)
        .map_err(|e| ctx.invalid("camera", e.to_string()))?;
    let integ = &desc.integrator;
    if integ.max_depth > 1024 {
        return Err(ctx.invalid("integrator.max_depth", "must be <= 1024"));
    }

    let mut images = HashMap::new();
    let mut materials = Vec::new();
    let mut index = HashMap::new();
    for (name, m) in &desc.materials {
        index.insert(name.as_str(), materials.len() as u32);
        materials.push(material(&ctx, name, m, &mut images)?);
    }
    let mut objs = HashMap::new();
    let mut objects = Vec::new();
    let mut meshes = Vec::new();
    for (i, s) in desc.shapes.iter().enumerate() {
        let field = format!("shapes[{i}]");
        let mat = *index.get(s.material.as_str()).ok_or_else(|| {
            let known: Vec<&str> = desc.materials.keys().map(|k| k.as_str()).collect();
            ctx.invalid(
                format!("{field}.material"),
                format!("unknown material {:?}; defined materials: [{}]", s.material, known.join(", ")),
            )
        })?;
        let mut mesh = shape_mesh(&ctx, &format!("{field}.shape"), &s.shape, &mut objs)?;
        mesh.complete();
        mesh.transform(&transform(&ctx, &format!("{field}.transform"), &s.transform)?);
        if s.flip_normals {
            mesh.flip();
        }
        objects.push(Object { material: mat, light: None });
        meshes.push(mesh);
    }

    // Emitter shapes are black diffuse surfaces (they absorb what reaches them).
    let black = materials.len() as u32;
    materials.push(Material::Diffuse { albedo: Texture::Constant(Rgb::ZERO) });
    let mut lights = Vec::new();
    let mut env = None;
    for (i, l) in desc.lights.iter().enumerate() {
        let field = format!("lights[{i}]");
        let f = |n: &str| format!("{field}.{n}");
        let light = match l {
            LightDesc::Point { position, intensity } => {
                ctx.finite(&f("position"), &[position.0, position.1, position.2])?;
                Light::Point { p: v3(*position), intensity: ctx.non_negative_rgb(&f("intensity"), *intensity)? }
            }
            LightDesc::Spot { from, to, intensity, cone_angle, cone_delta } => {
                let dir = (v3(*to) - v3(*from)).normalize_or_zero();
                if dir == Vec3::ZERO || !dir.is_finite() {
                    return Err(ctx.invalid(&field, "`from` and `to` must differ"));
                }
                if !(*cone_angle > 0.0 && *cone_angle <= 180.0) {
                    return Err(ctx.invalid(f("cone_angle"), format!("expected (0, 180] degrees, got {cone_angle}")));
                }
                if !(*cone_delta >= 0.0 && cone_delta <= cone_angle) {
                    return Err(ctx.invalid(f("cone_delta"), format!("expected 0..=cone_angle degrees, got {cone_delta}")));
                }
                Light::Spot {
                    p: v3(*from),
                    dir,
                    intensity: ctx.non_negative_rgb(&f("intensity"), *intensity)?,
                    cos_total: cone_angle.to_radians().cos(),
                    cos_start: (cone_angle - cone_delta).to_radians().cos(),
                }
            }
            LightDesc::Rectangle { width, height, radiance, transform: t, two_sided } => {
                let radiance = ctx.non_negative_rgb(&f("radiance"), *radiance)?;
                let (w, h) = (ctx.positive(&f("width"), *width)?, ctx.positive(&f("height"), *height)?);
                let mut mesh = shapes::rectangle(w, h);
                mesh.complete();
                mesh.transform(&transform(&ctx, &f("transform"), t)?);
                area_light(&ctx, &field, mesh, radiance, *two_sided, black, &mut lights, &mut objects, &mut meshes)?;
                continue;
            }
            LightDesc::Sphere { center, radius, radiance, segments } => {
                let radiance = ctx.non_negative_rgb(&f("radiance"), *radiance)?;
                ctx.finite(&f("center"), &[center.0, center.1, center.2])?;
                let mut mesh = shapes::sphere(ctx.positive(&f("radius"), *radius)?, ctx.segments(&f("segments"), *segments, 4)?);
                mesh.complete();
                mesh.transform(&Mat4::from_translation(v3(*center)));
                area_light(&ctx, &field, mesh, radiance, false, black, &mut lights, &mut objects, &mut meshes)?;
                continue;
            }
            LightDesc::Constant { radiance } => {
                Light::Constant { radiance: ctx.non_negative_rgb(&f("radiance"), *radiance)? }
            }
            LightDesc::EnvMap { path, scale, transform: t } => {
                if !(*scale >= 0.0 && scale.is_finite()) {
                    return Err(ctx.invalid(f("scale"), format!("expected a finite number >= 0, got {scale}")));
                }
                let p = ctx.resolve(path);
                let img = RgbImage::load(&p).map_err(|m| ctx.asset(f("path"), &p, m))?;
                if img.data.iter().any(|c| !c.is_finite() || c.min_element() < 0.0) {
                    return Err(ctx.asset(f("path"), &p, "texels must be finite and >= 0"));
                }
                let m = transform(&ctx, &f("transform"), t)?;
                let rot = Mat3::from_mat4(m);
                Light::EnvMap(Box::new(EnvMap::new(img, *scale, rot)))
            }
        };
        if light.is_environment() {
            if env.is_some() {
                return Err(ctx.invalid(&field, "only one environment (Constant or EnvMap) is allowed"));
            }
            env = Some(lights.len());
        }
        lights.push(light);
    }

    let tagged: Vec<(&Mesh, u32)> = meshes.iter().enumerate().map(|(i, m)| (m, i as u32)).collect();
    let accel = Accel::build(&tagged);
    let has_pass_through = materials.iter().any(|m| m.has_pass_through());
    Ok(Scene {
        source: file.to_owned(),
        camera: desc.camera.clone(),
        settings: Settings {
            width: fl.width,
            height: fl.height,
            spp: fl.spp,
            exposure: fl.exposure,
            variance: fl.variance,
            max_depth: integ.max_depth,
            rr_depth: integ.rr_depth,
            seed: integ.seed,
        },
        accel,
        materials,
        objects,
        lights,
        env,
        has_pass_through,
    })
}

#[allow(clippy::too_many_arguments)]
fn area_light(
    ctx: &Ctx,
    field: &str,
    mesh: Mesh,
    radiance: Rgb,
    two_sided: bool,
    material: u32,
    lights: &mut Vec<Light>,
    objects: &mut Vec<Object>,
    meshes: &mut Vec<Mesh>,
) -> Result<()> {
    let a = AreaLight::new(triangles(&mesh), radiance, two_sided);
    if !(a.area > 0.0 && a.area.is_finite()) {
        return Err(ctx.invalid(field, "the light has zero (or non-finite) area"));
    }
    objects.push(Object { material, light: Some(lights.len() as u32) });
    lights.push(Light::Area(a));
    meshes.push(mesh);
    Ok(())
}
