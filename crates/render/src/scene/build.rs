//! Checks a parsed [`SceneDesc`] and lowers it to a renderable [`Scene`]:
//! names resolved, ranges checked, shapes tessellated and transformed, files
//! loaded, the BVH built. Errors name the field path.

use super::cloth_load::{ClothCache, ClothSource};
use super::desc::*;
use super::parts::{material, shape_mesh, transform, triangles, v3, Ctx};
use super::{Object, Scene, Settings, ShadowAccels};
use crate::camera::Camera;
use crate::cloth::{Cloth, ClothModel};
use crate::error::Result;
use crate::geometry::sheet::{Sheet, SheetShading, SheetTile};
use crate::geometry::{shapes, Accel, Mesh, Sphere};
use crate::light::{AreaLight, EnvMap, Light, SphereLight};
use crate::light_select::LightSelect;
use crate::material::Material;
use crate::math::Rgb;
use crate::texture::{RgbImage, Texture};
use glam::{Mat3, Mat4, Vec3};
use std::collections::HashMap;
use std::path::Path;

pub(super) fn build(
    desc: &SceneDesc,
    file: &Path,
    sources: &HashMap<String, ClothSource>,
) -> Result<Scene> {
    let ctx = Ctx {
        file,
        dir: file.parent().map(Path::to_owned).unwrap_or_default(),
    };
    let fl = &desc.film;
    if fl.width == 0 || fl.height == 0 || fl.width > 32768 || fl.height > 32768 {
        return Err(ctx.invalid(
            "film",
            format!(
                "width and height must be 1..=32768, got {}x{}",
                fl.width, fl.height
            ),
        ));
    }
    if fl.spp == 0 || fl.spp > crate::exact::MAX_SPP {
        return Err(ctx.invalid(
            "film.spp",
            format!("must be 1..={}, got {}", crate::exact::MAX_SPP, fl.spp),
        ));
    }
    ctx.finite("film.exposure", &[fl.exposure])?;
    let c = &desc.camera;
    ctx.finite("camera", &[c.lens_radius, c.fov])?;
    Camera::new(
        v3(c.from),
        v3(c.to),
        v3(c.up),
        c.fov,
        c.fov_axis,
        fl.width,
        fl.height,
        c.lens_radius,
        c.focus_distance,
    )
    .map_err(|e| ctx.invalid("camera", e.to_string()))?;
    let integ = &desc.integrator;
    if integ.max_depth > 1024 {
        return Err(ctx.invalid("integrator.max_depth", "must be <= 1024"));
    }

    let mut images = HashMap::new();
    for name in sources.keys() {
        if !matches!(desc.materials.get(name), Some(MaterialDesc::Cloth { .. })) {
            return Err(ctx.invalid(
                format!("materials[{name:?}]"),
                "a pipeline supplies cloth bundles for this material, but the scene has no \
                 Cloth material of that name",
            ));
        }
    }
    let mut cloth = ClothCache::default();
    let mut materials = Vec::new();
    let mut material_names = Vec::new();
    let mut index = HashMap::new();
    for (name, m) in &desc.materials {
        index.insert(name.as_str(), materials.len() as u32);
        materials.push(material(&ctx, name, m, &mut images, sources, &mut cloth)?);
        material_names.push(name.clone());
    }
    let mut objs = HashMap::new();
    let mut objects = Vec::new();
    let mut meshes: Vec<(Mesh, u32)> = Vec::new();
    let mut spheres: Vec<(Sphere, u32)> = Vec::new();
    let mut sheets: Vec<(Sheet, u32)> = Vec::new();
    for (i, s) in desc.shapes.iter().enumerate() {
        let field = format!("shapes[{i}]");
        let mat = *index.get(s.material.as_str()).ok_or_else(|| {
            let known: Vec<&str> = desc.materials.keys().map(|k| k.as_str()).collect();
            ctx.invalid(
                format!("{field}.material"),
                format!(
                    "unknown material {:?}; defined materials: [{}]",
                    s.material,
                    known.join(", ")
                ),
            )
        })?;
        let m = transform(&ctx, &format!("{field}.transform"), &s.transform)?;
        if let Material::Cloth(c) = &materials[mat as usize] {
            if let ClothModel::Explicit { tile, facet } = &c.model {
                let sheet = explicit_sheet(&ctx, &field, s, &m, c, tile, *facet)?;
                sheets.push((sheet, objects.len() as u32));
                objects.push(Object {
                    material: mat,
                    light: None,
                });
                continue;
            }
        }
        if let ShapeKind::Sphere { radius, .. } = s.shape {
            let r = ctx.positive(&format!("{field}.shape.radius"), radius)?;
            if let Some(mut sph) = Sphere::from_transform(r, &m) {
                sph.flip = s.flip_normals;
                spheres.push((sph, objects.len() as u32));
                objects.push(Object {
                    material: mat,
                    light: None,
                });
                continue;
            }
        }
        let mut mesh = shape_mesh(&ctx, &format!("{field}.shape"), &s.shape, &mut objs)?;
        mesh.complete();
        mesh.transform(&m);
        if s.flip_normals {
            mesh.flip();
        }
        meshes.push((mesh, objects.len() as u32));
        objects.push(Object {
            material: mat,
            light: None,
        });
    }

    // Emitter shapes are black diffuse surfaces (they absorb what reaches them).
    let black = materials.len() as u32;
    materials.push(Material::Diffuse {
        albedo: Texture::Constant(Rgb::ZERO),
        coverage: 1.0,
    });
    material_names.push(String::new());
    let mut lights = Vec::new();
    let mut env = None;
    for (i, l) in desc.lights.iter().enumerate() {
        let field = format!("lights[{i}]");
        let f = |n: &str| format!("{field}.{n}");
        let light = match l {
            LightDesc::Point {
                position,
                intensity,
            } => {
                ctx.finite(&f("position"), &[position.0, position.1, position.2])?;
                Light::Point {
                    p: v3(*position),
                    intensity: ctx.non_negative_rgb(&f("intensity"), *intensity)?,
                }
            }
            LightDesc::Spot {
                from,
                to,
                intensity,
                cone_angle,
                cone_delta,
            } => {
                let dir = (v3(*to) - v3(*from)).normalize_or_zero();
                if dir == Vec3::ZERO || !dir.is_finite() {
                    return Err(ctx.invalid(&field, "`from` and `to` must differ"));
                }
                if !(*cone_angle > 0.0 && *cone_angle <= 180.0) {
                    return Err(ctx.invalid(
                        f("cone_angle"),
                        format!("expected (0, 180] degrees, got {cone_angle}"),
                    ));
                }
                if !(*cone_delta >= 0.0 && cone_delta <= cone_angle) {
                    return Err(ctx.invalid(
                        f("cone_delta"),
                        format!("expected 0..=cone_angle degrees, got {cone_delta}"),
                    ));
                }
                Light::Spot {
                    p: v3(*from),
                    dir,
                    intensity: ctx.non_negative_rgb(&f("intensity"), *intensity)?,
                    cos_total: cone_angle.to_radians().cos(),
                    cos_start: (cone_angle - cone_delta).to_radians().cos(),
                }
            }
            LightDesc::Rectangle {
                width,
                height,
                radiance,
                transform: t,
                two_sided,
            } => {
                let radiance = ctx.non_negative_rgb(&f("radiance"), *radiance)?;
                let (w, h) = (
                    ctx.positive(&f("width"), *width)?,
                    ctx.positive(&f("height"), *height)?,
                );
                let mut mesh = shapes::rectangle(w, h);
                mesh.complete();
                mesh.transform(&transform(&ctx, &f("transform"), t)?);
                area_light(
                    &ctx,
                    &field,
                    mesh,
                    radiance,
                    *two_sided,
                    black,
                    &mut lights,
                    &mut objects,
                    &mut meshes,
                )?;
                continue;
            }
            LightDesc::Sphere {
                center,
                radius,
                radiance,
            } => {
                let radiance = ctx.non_negative_rgb(&f("radiance"), *radiance)?;
                ctx.finite(&f("center"), &[center.0, center.1, center.2])?;
                let r = ctx.positive(&f("radius"), *radius)?;
                let sphere = Sphere::from_transform(r, &Mat4::from_translation(v3(*center)))
                    .ok_or_else(|| ctx.invalid(&field, "not a sphere"))?;
                spheres.push((sphere, objects.len() as u32));
                objects.push(Object {
                    material: black,
                    light: Some(lights.len() as u32),
                });
                lights.push(Light::Sphere(SphereLight { sphere, radiance }));
                continue;
            }
            LightDesc::Constant { radiance } => Light::Constant {
                radiance: ctx.non_negative_rgb(&f("radiance"), *radiance)?,
            },
            LightDesc::EnvMap {
                path,
                scale,
                transform: t,
            } => {
                if !(*scale >= 0.0 && scale.is_finite()) {
                    return Err(ctx.invalid(
                        f("scale"),
                        format!("expected a finite number >= 0, got {scale}"),
                    ));
                }
                let p = ctx.resolve(path);
                let img = RgbImage::load(&p).map_err(|m| ctx.asset(f("path"), &p, m))?;
                if img
                    .data
                    .iter()
                    .any(|c| !c.is_finite() || c.min_element() < 0.0)
                {
                    return Err(ctx.asset(f("path"), &p, "texels must be finite and >= 0"));
                }
                let m = transform(&ctx, &f("transform"), t)?;
                let rot = Mat3::from_mat4(m);
                let ortho = (rot.transpose() * rot - Mat3::IDENTITY)
                    .to_cols_array()
                    .iter()
                    .all(|v| v.abs() < 1e-4);
                if !ortho || rot.determinant() < 0.0 {
                    return Err(ctx.invalid(
                        f("transform"),
                        "an environment map transform must be a rotation",
                    ));
                }
                Light::EnvMap(Box::new(EnvMap::new(img, *scale, rot)))
            }
        };
        if light.is_environment() {
            if env.is_some() {
                return Err(ctx.invalid(
                    &field,
                    "only one environment (Constant or EnvMap) is allowed",
                ));
            }
            env = Some(lights.len());
        }
        lights.push(light);
    }

    let tagged: Vec<(&Mesh, u32)> = meshes.iter().map(|(m, o)| (m, *o)).collect();
    let accel = Accel::build_with(&tagged, &spheres, &sheets);
    let has_pass_through = materials.iter().any(|m| m.has_pass_through());
    // Shadow rays test the opaque surfaces with one any-hit query and step only through the
    // surfaces that pass light: two more trees over the two halves of the scene.
    let split = has_pass_through.then(|| {
        let passes = |o: u32| materials[objects[o as usize].material as usize].has_pass_through();
        let pick = |want: bool| {
            let m: Vec<(&Mesh, u32)> = tagged
                .iter()
                .copied()
                .filter(|(_, o)| passes(*o) == want)
                .collect();
            let s: Vec<(Sphere, u32)> = spheres
                .iter()
                .copied()
                .filter(|(_, o)| passes(*o) == want)
                .collect();
            let sh: Vec<(Sheet, u32)> = sheets
                .iter()
                .filter(|(_, o)| passes(*o) == want)
                .cloned()
                .collect();
            Accel::build_with(&m, &s, &sh)
        };
        // The passing side is one convex triangle mesh: shadow rays that leave it can stop.
        let mut passing_meshes = tagged.iter().filter(|(_, o)| passes(*o));
        let shell = match (passing_meshes.next(), passing_meshes.next()) {
            (Some((m, o)), None)
                if !spheres.iter().any(|(_, o)| passes(*o)) && sheets.is_empty() =>
            {
                super::Shell::find(m, *o)
            }
            _ => None,
        };
        let mut inside = Vec::new();
        if let (Some(sh), Some((m, _))) = (shell, tagged.iter().find(|(_, o)| passes(*o))) {
            for l in &lights {
                let (c, r) = match l {
                    Light::Sphere(sl) => (sl.sphere.center, sl.sphere.radius),
                    Light::Point { p, .. } => (*p, 0.0),
                    _ => continue,
                };
                // Room for the rounding of a point sampled on the sphere.
                let r = r + 1e-4 * (1.0 + c.abs().max_element());
                if sh.holds(m, c, r) {
                    inside.push((c, r));
                }
            }
        }
        ShadowAccels {
            opaque: pick(false),
            passing: pick(true),
            shell,
            inside,
        }
    });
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
            strategy: integ.strategy,
            light_selection: integ.light_selection,
        },
        light_select: LightSelect::new(
            &lights,
            scene_radius(&meshes, &spheres, &sheets),
            integ.light_selection,
        ),
        accel,
        materials,
        material_names,
        objects,
        lights,
        env,
        has_pass_through,
        shadow_accels: split,
    })
}

/// The radius of the sphere around the scene's box (0 for an empty scene): the disc an
/// environment's power falls on.
fn scene_radius(meshes: &[(Mesh, u32)], spheres: &[(Sphere, u32)], sheets: &[(Sheet, u32)]) -> f32 {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    let mut grow = |a: Vec3, b: Vec3| {
        lo = lo.min(a);
        hi = hi.max(b);
    };
    for (m, _) in meshes {
        for p in &m.positions {
            grow(*p, *p);
        }
    }
    for (s, _) in spheres {
        let b = s.aabb();
        grow(b.min.into(), b.max.into());
    }
    for (s, _) in sheets {
        let b = s.aabb();
        grow(b.min.into(), b.max.into());
    }
    let r = 0.5 * (hi - lo).length();
    if r.is_finite() {
        r
    } else {
        0.0
    }
}

/// The explicit geometry of a shape with an explicit cloth material: its rectangle, the
/// tile repeating as the material maps it, heights at the fabric's physical scale (world
/// units per mm along `u`).
fn explicit_sheet(
    ctx: &Ctx,
    field: &str,
    s: &ShapeDesc,
    m: &Mat4,
    c: &Cloth,
    tile: &std::sync::Arc<SheetTile>,
    facet: bool,
) -> Result<Sheet> {
    let ShapeKind::Rectangle { width, height } = s.shape else {
        return Err(ctx.invalid(
            format!("{field}.shape"),
            format!(
                "material {:?} is explicit cloth (`model: Explicit`), which is traced on a flat \
                 Rectangle only",
                s.material
            ),
        ));
    };
    if s.flip_normals {
        return Err(ctx.invalid(
            format!("{field}.flip_normals"),
            "explicit cloth cannot be mirrored: turn the Rectangle over with a rotation instead",
        ));
    }
    let w = ctx.positive(&format!("{field}.shape.width"), width)?;
    let h = ctx.positive(&format!("{field}.shape.height"), height)?;
    let corner = m.transform_point3(Vec3::new(-0.5 * w, -0.5 * h, 0.0));
    let du = m.transform_vector3(Vec3::X * w);
    let dv = m.transform_vector3(Vec3::Y * h);
    let mm = du.length() / (c.repeat.x * c.maps.tile_mm[0]);
    let shading = if facet {
        SheetShading::Facet
    } else {
        SheetShading::Macro
    };
    Sheet::new(tile.clone(), corner, du, dv, c.repeat, mm, shading).ok_or_else(|| {
        ctx.invalid(
            format!("{field}.transform"),
            "the transform flattens the rectangle (or the tile scale is not finite)",
        )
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
    meshes: &mut Vec<(Mesh, u32)>,
) -> Result<()> {
    let a = AreaLight::new(triangles(&mesh), radiance, two_sided);
    if !(a.area > 0.0 && a.area.is_finite()) {
        return Err(ctx.invalid(field, "the light has zero (or non-finite) area"));
    }
    meshes.push((mesh, objects.len() as u32));
    objects.push(Object {
        material,
        light: Some(lights.len() as u32),
    });
    lights.push(Light::Area(a));
    Ok(())
}
