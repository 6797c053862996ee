//! Where the figure claims look ([`super`]): the scene's geometry seen through its camera,
//! so that regions come from the scene (what each pixel's primary ray hits, where a light
//! or a surface direction projects), never from hand-picked pixels.

use clothc_render::camera::Camera;
use clothc_render::geometry::SurfaceHit;
use clothc_render::light::Light;
use clothc_render::scene::desc::{MaterialDesc, SceneDesc, TextureDesc};
use clothc_render::Scene;
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;

/// A scene's geometry and camera at one image size.
pub struct View {
    pub scene: Scene,
    pub camera: Camera,
    pub width: usize,
    pub height: usize,
    /// The scene as parsed (materials' `scale_mm` / `repeat`).
    pub desc: SceneDesc,
}

impl View {
    /// Loads the scene file's shapes, lights and camera; cloth materials are replaced by a
    /// grey diffuse one (the geometry is what matters here, and no bundle is needed).
    pub fn load(path: &Path, width: usize, height: usize) -> Result<View, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let desc = clothc_render::scene::parse(&text, path).map_err(|e| e.to_string())?;
        let mut geom = desc.clone();
        for m in geom.materials.values_mut() {
            if matches!(
                m,
                MaterialDesc::Cloth { .. } | MaterialDesc::Baseline { .. }
            ) {
                *m = MaterialDesc::Diffuse {
                    albedo: TextureDesc::Rgb(0.5, 0.5, 0.5),
                    coverage: 1.0,
                };
            }
        }
        let scene = Scene::from_desc(&geom, path, &HashMap::new()).map_err(|e| format!("{e:#}"))?;
        let camera = scene.camera_for(width as u32, height as u32)?;
        Ok(View {
            scene,
            camera,
            width,
            height,
            desc,
        })
    }

    /// What the primary ray through raster position `(x, y)` hits, with its material's name.
    pub fn hit(&self, x: f64, y: f64) -> Option<(SurfaceHit, &str)> {
        let r = self.camera.ray(x as f32, y as f32, [0.5, 0.5]);
        let h = self.scene.accel.intersect(r.o, r.d, f32::INFINITY)?;
        let m = self.scene.objects.get(h.object as usize)?.material as usize;
        Some((h, self.scene.material_names.get(m)?.as_str()))
    }

    /// The pixels whose centre sees a surface of material `name` first.
    pub fn mask(&self, name: &str) -> Vec<bool> {
        self.mask_where(name, |_| true)
    }

    /// The pixels whose centre sees a surface of material `name` first, at a hit where
    /// `keep` holds.
    pub fn mask_where(&self, name: &str, keep: impl Fn(&SurfaceHit) -> bool) -> Vec<bool> {
        (0..self.width * self.height)
            .map(|i| {
                let (x, y) = ((i % self.width) as f64 + 0.5, (i / self.width) as f64 + 0.5);
                self.hit(x, y).is_some_and(|(h, m)| m == name && keep(&h))
            })
            .collect()
    }

    /// Raster position of a world point.
    pub fn project(&self, p: Vec3) -> Option<(f64, f64)> {
        self.camera
            .project(p)
            .map(|v: Vec2| (v.x as f64, v.y as f64))
    }

    /// The image direction (radians, raster `y` down) of the world direction `d` at `p`.
    pub fn image_angle(&self, p: Vec3, d: Vec3) -> Option<f64> {
        let eps = 1e-3 * (p - self.camera.origin).length();
        let a = self.project(p)?;
        let b = self.project(p + d.normalize() * eps)?;
        Some((b.1 - a.1).atan2(b.0 - a.0))
    }

    /// The scene's first light that is not an environment: its centre and, for a sphere,
    /// its radius.
    pub fn first_light(&self) -> Option<(Vec3, f32)> {
        self.scene.lights.iter().find_map(|l| match l {
            Light::Sphere(s) => Some((s.sphere.center, s.sphere.radius)),
            Light::Area(a) if !a.tris.is_empty() => {
                let sum: Vec3 = a.tris.iter().map(|t| t[0] + t[1] + t[2]).sum();
                Some((sum / (3 * a.tris.len()) as f32, 0.0))
            }
            Light::Point { p, .. } | Light::Spot { p, .. } => Some((*p, 0.0)),
            _ => None,
        })
    }

    /// How many millimetres one UV unit of material `name` spans, `(u, v)`, if its scene
    /// entry gives `scale_mm`; else `None` (then `repeat` holds and the tile size decides).
    pub fn repeat_of(&self, name: &str, tile_mm: [f32; 2]) -> Option<Vec2> {
        match self.desc.materials.get(name)? {
            MaterialDesc::Cloth {
                repeat, scale_mm, ..
            } => match (repeat, scale_mm) {
                (Some(r), _) => Some(Vec2::new(r.0, r.1)),
                (None, Some(s)) => Some(Vec2::new(s.0 / tile_mm[0], s.1 / tile_mm[1])),
                (None, None) => Some(Vec2::ONE),
            },
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"Scene(
        camera: (from: (0, 0, 2), to: (0, 0, 0), fov: 40, fov_axis: Smaller),
        film: (width: 64, height: 64, spp: 1),
        materials: {
            "panel": Cloth(scale_mm: (500, 250)),
            "back": Diffuse(albedo: Rgb(0.5, 0.5, 0.5)),
        },
        shapes: [
            (shape: Rectangle(width: 0.5, height: 0.5), material: "panel"),
            (shape: Rectangle(width: 8, height: 8), material: "back", transform: [Translate((0, 0, -1))]),
        ],
        lights: [
            Constant(radiance: (0.1, 0.1, 0.1)),
            Sphere(center: (0.2, 0.1, -0.5), radius: 0.01, radiance: (10, 10, 10)),
        ],
    )"#;

    #[test]
    fn masks_projections_and_lights_come_from_the_scene() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.ron");
        std::fs::write(&path, SCENE).unwrap();
        let v = View::load(&path, 64, 64).unwrap();
        // The panel (cloth, loaded without a bundle) fills the middle of the image.
        let panel = v.mask("panel");
        let n = panel.iter().filter(|&&m| m).count();
        assert!(panel[32 * 64 + 32] && !panel[0], "{n}");
        // 0.5 m at 2 m with a 40° field: about 0.5 / (2 · 2 tan 20°) of 64 px a side.
        let side = 0.5 / (4.0 * 20f64.to_radians().tan()) * 64.0;
        assert!(
            (n as f64 - side * side).abs() < 4.0 * side,
            "{n} vs {}",
            side * side
        );
        assert_eq!(v.mask("back").iter().filter(|&&m| m).count(), 64 * 64 - n);
        let (c, r) = v.first_light().unwrap();
        assert_eq!((c, r), (Vec3::new(0.2, 0.1, -0.5), 0.01));
        let (x, y) = v.project(c).unwrap();
        assert!(
            x > 32.0 && y < 32.0,
            "right of and above the middle: {x}, {y}"
        );
        let a = v.image_angle(Vec3::ZERO, Vec3::X).unwrap();
        assert!(a.abs() < 1e-3, "+x runs along the image rows: {a}");
        assert_eq!(
            v.repeat_of("panel", [5.0, 2.5]),
            Some(Vec2::new(100.0, 100.0))
        );
        assert_eq!(v.repeat_of("back", [5.0, 2.5]), None);
    }
}
