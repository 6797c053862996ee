//! Lowering helpers for [`super::build`]: the error context, transforms,
//! textures, materials and procedural shapes, each checked with its field path.

use super::cloth_load::{cloth_material, ClothCache, ClothDesc, ClothSource};
use super::desc::*;
use crate::baseline::BaselineMaterial;
use crate::error::{Error, Result};
use crate::geometry::{obj::load_obj, shapes, Mesh};
use crate::material::Material;
use crate::math::Rgb;
use crate::texture::{RgbImage, Texture};
use clothc_baselines::{Baseline, Model};
use glam::{Mat4, Vec2, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub(super) struct Ctx<'a> {
    pub(super) file: &'a Path,
    pub(super) dir: PathBuf,
}

impl Ctx<'_> {
    pub(super) fn invalid(&self, field: impl Into<String>, msg: impl Into<String>) -> Error {
        Error::Invalid {
            file: self.file.to_owned(),
            field: field.into(),
            msg: msg.into(),
        }
    }

    pub(super) fn asset(
        &self,
        field: impl Into<String>,
        path: &Path,
        msg: impl Into<String>,
    ) -> Error {
        Error::Asset {
            file: self.file.to_owned(),
            field: field.into(),
            path: path.to_owned(),
            msg: msg.into(),
        }
    }

    pub(super) fn resolve(&self, p: &str) -> PathBuf {
        self.dir.join(p)
    }

    pub(super) fn finite(&self, field: &str, v: &[f32]) -> Result<()> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(self.invalid(field, "values must be finite"))
        }
    }

    pub(super) fn positive(&self, field: &str, v: f32) -> Result<f32> {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(self.invalid(field, format!("expected a finite number > 0, got {v}")))
        }
    }

    pub(super) fn non_negative_rgb(&self, field: &str, c: V3) -> Result<Rgb> {
        let v = Rgb::new(c.0, c.1, c.2);
        if !v.is_finite() || v.min_element() < 0.0 {
            return Err(self.invalid(field, format!("expected finite values >= 0, got {v}")));
        }
        Ok(v)
    }

    pub(super) fn segments(&self, field: &str, s: u32, min: u32) -> Result<u32> {
        if (min..=65536).contains(&s) {
            Ok(s)
        } else {
            Err(self.invalid(field, format!("expected {min}..=65536 segments, got {s}")))
        }
    }
}

pub(super) fn v3(c: V3) -> Vec3 {
    Vec3::new(c.0, c.1, c.2)
}

/// Composes a transform list (first op applied first).
pub(super) fn transform(ctx: &Ctx, field: &str, ops: &[TransformOp]) -> Result<Mat4> {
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
                    return Err(ctx.invalid(
                        f,
                        "look-at needs from != to and up not parallel to to - from",
                    ));
                }
                let y = z.cross(x);
                Mat4::from_cols(
                    x.extend(0.0),
                    y.extend(0.0),
                    z.extend(0.0),
                    from.extend(1.0),
                )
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

pub(super) fn texture(
    ctx: &Ctx,
    field: &str,
    t: &TextureDesc,
    images: &mut HashMap<PathBuf, Arc<RgbImage>>,
) -> Result<Texture> {
    match t {
        TextureDesc::Rgb(r, g, b) => Ok(Texture::Constant(
            ctx.non_negative_rgb(field, (*r, *g, *b))?,
        )),
        TextureDesc::Image {
            path,
            scale,
            uv_scale,
        } => {
            let scale = ctx.non_negative_rgb(&format!("{field}.scale"), *scale)?;
            ctx.finite(&format!("{field}.uv_scale"), &[uv_scale.0, uv_scale.1])?;
            let p = ctx.resolve(path);
            let image = match images.get(&p) {
                Some(i) => i.clone(),
                None => {
                    let i = Arc::new(
                        RgbImage::load(&p)
                            .map_err(|m| ctx.asset(format!("{field}.path"), &p, m))?,
                    );
                    images.insert(p.clone(), i.clone());
                    i
                }
            };
            Ok(Texture::Image {
                image,
                scale,
                uv_scale: Vec2::new(uv_scale.0, uv_scale.1),
            })
        }
    }
}

pub(super) fn check_albedo(ctx: &Ctx, field: &str, total: Rgb) -> Result<()> {
    if total.max_element() > 1.0 + 1e-6 {
        return Err(ctx.invalid(
            field,
            format!("reflected + transmitted albedo must not exceed 1 (energy), got {total}"),
        ));
    }
    Ok(())
}

pub(super) fn check_coverage(ctx: &Ctx, field: &str, c: f32) -> Result<f32> {
    if (0.0..=1.0).contains(&c) {
        Ok(c)
    } else {
        Err(ctx.invalid(
            format!("{field}.coverage"),
            format!("expected 0..=1, got {c}"),
        ))
    }
}

pub(super) fn material(
    ctx: &Ctx,
    name: &str,
    m: &MaterialDesc,
    images: &mut HashMap<PathBuf, Arc<RgbImage>>,
    sources: &HashMap<String, ClothSource>,
    cloth: &mut ClothCache,
) -> Result<Material> {
    let field = format!("materials[{name:?}]");
    Ok(match m {
        MaterialDesc::Diffuse { albedo, coverage } => {
            let albedo = texture(ctx, &format!("{field}.albedo"), albedo, images)?;
            check_albedo(ctx, &format!("{field}.albedo"), albedo.max_value())?;
            let coverage = check_coverage(ctx, &field, *coverage)?;
            Material::Diffuse { albedo, coverage }
        }
        MaterialDesc::DiffuseTransmitter {
            reflectance,
            transmittance,
            coverage,
        } => {
            let coverage = check_coverage(ctx, &field, *coverage)?;
            let r = texture(ctx, &format!("{field}.reflectance"), reflectance, images)?;
            let t = texture(
                ctx,
                &format!("{field}.transmittance"),
                transmittance,
                images,
            )?;
            check_albedo(ctx, &field, r.max_value() + t.max_value())?;
            Material::DiffuseTransmitter {
                reflectance: r,
                transmittance: t,
                coverage,
            }
        }
        MaterialDesc::Null => Material::Null,
        MaterialDesc::Cloth {
            repeat,
            scale_mm,
            overrides,
            ..
        } if sources.get(name).is_some_and(|s| s.baseline.is_some()) => {
            let (model, tile_mm) = sources[name].baseline.clone().expect("checked");
            let repeat = match (repeat, scale_mm) {
                // `repeat` counts tiles of the compiled bundle, which may hold several of the
                // baseline's weave tiles: keep the physical scale the same.
                (Some(r), None) => {
                    let bundle = &sources[name].bundle;
                    let m = clothc_bundle::read_manifest(bundle).map_err(|e| {
                        ctx.invalid(
                            format!("{field}.repeat"),
                            format!(
                                "the tile size of the compiled bundle {} is needed to map the baseline: {e}",
                                bundle.display()
                            ),
                        )
                    })?;
                    tile_repeat(ctx, &field, Some(*r), None, None)? * Vec2::from(m.tile_mm)
                        / Vec2::from(tile_mm)
                }
                _ => tile_repeat(ctx, &field, *repeat, *scale_mm, Some(tile_mm.into()))?,
            };
            let mut origin = format!(
                "{} (supplied by the pipeline, tile {:.3} × {:.3} mm)",
                model.model().name(),
                tile_mm[0],
                tile_mm[1]
            );
            if overrides_given(overrides) {
                origin.push_str("; the material's `overrides` do not apply to it");
            }
            Material::Baseline(BaselineMaterial {
                model,
                repeat,
                origin,
            })
        }
        MaterialDesc::Baseline {
            model,
            preset,
            repeat,
            scale_mm,
            tile_mm,
        } => {
            let m = Model::parse(model).ok_or_else(|| {
                ctx.invalid(
                    format!("{field}.model"),
                    format!("unknown model {model:?}; expected one of: irawan, sadeghi, jin"),
                )
            })?;
            let b = Baseline::preset(m, preset)
                .map_err(|e| ctx.invalid(format!("{field}.preset"), e.to_string()))?;
            if repeat.is_some() && scale_mm.is_some() {
                return Err(ctx.invalid(&field, "give either `repeat` or `scale_mm`, not both"));
            }
            if tile_mm.is_some() && scale_mm.is_none() {
                return Err(ctx.invalid(
                    format!("{field}.tile_mm"),
                    "`tile_mm` is only used with `scale_mm`",
                ));
            }
            let tile =
                match (scale_mm, tile_mm) {
                    (Some(_), None) => return Err(ctx.invalid(
                        format!("{field}.scale_mm"),
                        "a preset has no physical size: with `scale_mm` give `tile_mm: (u, v)`, \
                         the size of one weave repeat in mm (or use `repeat`)",
                    )),
                    (_, Some(t)) => Some(Vec2::new(
                        ctx.positive(&format!("{field}.tile_mm.0"), t.0)?,
                        ctx.positive(&format!("{field}.tile_mm.1"), t.1)?,
                    )),
                    (None, None) => None,
                };
            Material::Baseline(BaselineMaterial {
                model: Arc::new(b),
                repeat: tile_repeat(ctx, &field, *repeat, *scale_mm, tile)?,
                origin: format!("{} preset {preset}", m.name()),
            })
        }
        MaterialDesc::Cloth {
            bundle,
            precompute,
            shadowing,
            repeat,
            scale_mm,
            overrides,
            model,
            frame,
            visibility,
            levels,
        } => Material::Cloth(cloth_material(
            ctx,
            name,
            &ClothDesc {
                bundle,
                precompute,
                shadowing: *shadowing,
                repeat,
                scale_mm,
                overrides,
                model: *model,
                frame: *frame,
                visibility: *visibility,
                levels: *levels,
            },
            sources.get(name),
            cloth,
        )?),
    })
}

/// The tile repeat from `repeat` or `scale_mm / tile_mm` (at most one of the two; default 1).
pub(super) fn tile_repeat(
    ctx: &Ctx,
    field: &str,
    repeat: Option<(f32, f32)>,
    scale_mm: Option<(f32, f32)>,
    tile_mm: Option<Vec2>,
) -> Result<Vec2> {
    let pair = |f: &str, v: (f32, f32)| -> Result<Vec2> {
        let f = format!("{field}.{f}");
        Ok(Vec2::new(
            ctx.positive(&format!("{f}.0"), v.0)?,
            ctx.positive(&format!("{f}.1"), v.1)?,
        ))
    };
    let r = match (repeat, scale_mm) {
        (Some(_), Some(_)) => {
            return Err(ctx.invalid(field, "give either `repeat` or `scale_mm`, not both"))
        }
        (Some(r), None) => pair("repeat", r)?,
        (None, Some(s)) => {
            let tile = tile_mm.ok_or_else(|| {
                ctx.invalid(format!("{field}.scale_mm"), "the tile has no size in mm")
            })?;
            pair("scale_mm", s)? / tile
        }
        (None, None) => Vec2::ONE,
    };
    if !r.is_finite() || r.min_element() <= 0.0 {
        return Err(ctx.invalid(field, "the tile repeat is not finite and > 0"));
    }
    Ok(r)
}

fn overrides_given(o: &ClothOverridesDesc) -> bool {
    o.k_rs.is_some()
        || o.k_rd.is_some()
        || o.k_ts.is_some()
        || o.k_td.is_some()
        || o.sigma.is_some()
        || o.thickness.is_some()
        || o.w.is_some()
}

pub(super) fn shape_mesh(
    ctx: &Ctx,
    field: &str,
    s: &ShapeKind,
    objs: &mut HashMap<PathBuf, Mesh>,
) -> Result<Mesh> {
    let f = |n: &str| format!("{field}.{n}");
    Ok(match s {
        ShapeKind::Rectangle { width, height } => shapes::rectangle(
            ctx.positive(&f("width"), *width)?,
            ctx.positive(&f("height"), *height)?,
        ),
        ShapeKind::Disc { radius, segments } => shapes::disc(
            ctx.positive(&f("radius"), *radius)?,
            ctx.segments(&f("segments"), *segments, 3)?,
        ),
        ShapeKind::Sphere { radius, segments } => shapes::sphere(
            ctx.positive(&f("radius"), *radius)?,
            ctx.segments(&f("segments"), *segments, 4)?,
        ),
        ShapeKind::Cylinder {
            radius,
            height,
            segments,
        } => shapes::cylinder(
            ctx.positive(&f("radius"), *radius)?,
            ctx.positive(&f("height"), *height)?,
            ctx.segments(&f("segments"), *segments, 3)?,
        ),
        ShapeKind::Cone {
            radius0,
            radius1,
            height,
            segments,
        } => {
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

pub(super) fn triangles(m: &Mesh) -> Vec<[Vec3; 3]> {
    m.indices
        .iter()
        .map(|t| t.map(|i| m.positions[i as usize]))
        .collect()
}
