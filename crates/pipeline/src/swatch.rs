//! `clothc render BUNDLE`: a compiled bundle as it is, in a built-in swatch scene or in a
//! scene file's cloth material, with the precompute it needs taken from (or put into) the
//! stage cache.
//!
//! The built-in scene (written to `out/cache/scenes/swatch-<lighting>.ron`, so it can be
//! read and copied) drapes the fabric over a bolster (a cylinder lying on a grey floor,
//! material `cloth`) and stands a panel of it behind (material `cloth-panel`), both at the
//! tile's physical size. Lighting:
//! - `front`: a key light above, to the left and in front, and a dim sky: the highlight.
//! - `back`: a light behind the panel facing the camera, and the dim sky: transmission.
//! - `both`: all three.

use crate::spec::{ClothModel, FabricSpec, PipelineSpec, PrecomputeSpec, RenderSpec};
use crate::{run_spec, Error, RunOptions, RunSummary};
use clothc_render::scene::desc::MaterialDesc;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Which lights the built-in scene has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Lighting {
    Front,
    Back,
    #[default]
    Both,
}

impl Lighting {
    pub fn parse(s: &str) -> Option<Lighting> {
        match s {
            "front" => Some(Lighting::Front),
            "back" => Some(Lighting::Back),
            "both" => Some(Lighting::Both),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Lighting::Front => "front",
            Lighting::Back => "back",
            Lighting::Both => "both",
        }
    }
}

/// The built-in swatch scene's text.
pub fn swatch_scene(lighting: Lighting) -> String {
    let key = "        // Key light: above, to the left, in front.\n        Rectangle(width: 0.15, height: 0.15, radiance: (40, 38, 35),\n                  transform: [RotateX(90), Translate((-0.25, 0.45, 0.3))]),\n";
    let back = "        // Back light behind the panel, facing it and the camera.\n        Rectangle(width: 0.1, height: 0.1, radiance: (30, 30, 32),\n                  transform: [Translate((0.02, 0.09, -0.3))]),\n";
    let lights = match lighting {
        Lighting::Front => key.to_string(),
        Lighting::Back => back.to_string(),
        Lighting::Both => format!("{key}{back}"),
    };
    format!(
        r#"// clothc's built-in swatch scene ({lighting} lighting), written by `clothc render BUNDLE`.
// The cloth materials leave out `bundle`: the bundle being rendered is supplied.
Scene(
    camera: (from: (0.05, 0.28, 0.55), to: (0, 0.06, -0.04), fov: 36, fov_axis: X),
    film: (width: 512, height: 384, spp: 64, exposure: 0, variance: true),
    integrator: (max_depth: 8, rr_depth: 3, seed: 0),
    materials: {{
        // One UV unit of the bolster spans its circumference (2π · 50 mm) and its length.
        "cloth": Cloth(scale_mm: (314.16, 240)),
        // The panel is 200 mm × 150 mm; its UVs span it once.
        "cloth-panel": Cloth(scale_mm: (200, 150)),
        "floor": Diffuse(albedo: Rgb(0.45, 0.45, 0.45)),
    }},
    shapes: [
        (shape: Cylinder(radius: 0.05, height: 0.24, segments: 128), material: "cloth",
         transform: [Translate((0, 0, -0.12)), RotateY(90), Translate((0, 0.05, 0.0))]),
        (shape: Rectangle(width: 0.2, height: 0.15), material: "cloth-panel",
         transform: [Translate((0, 0.075, -0.12))]),
        (shape: Rectangle(width: 4, height: 4), material: "floor", transform: [RotateX(-90)]),
    ],
    lights: [
{lights}        Constant(radiance: (0.15, 0.17, 0.2)),
    ],
)
"#,
        lighting = lighting.name()
    )
}

/// How to render a bundle.
#[derive(Clone, Debug, Default)]
pub struct SwatchOptions {
    /// Lighting of the built-in scene (`None` = both; an error with `scene`).
    pub lighting: Option<Lighting>,
    /// A scene file to put the bundle into instead of the built-in scene.
    pub scene: Option<PathBuf>,
    /// The scene's cloth material to put it in (default: the scene's only one).
    pub material: Option<String>,
    /// Output directory (default `out/<bundle name>-swatch-<lighting>` or
    /// `out/<bundle name>-<scene name>`).
    pub output: Option<PathBuf>,
    /// The cache root (default `out/cache`).
    pub cache: Option<PathBuf>,
    pub precompute: PrecomputeSpec,
    pub render: RenderSpec,
    /// Turn visibility and A_G off (`V ≡ 1`, `A_G ≡ 1`).
    pub no_shadowing: bool,
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Renders `bundle` as [`SwatchOptions`] says.
pub fn render_bundle(
    bundle: &Path,
    o: &SwatchOptions,
    run: &RunOptions,
) -> Result<RunSummary, Error> {
    let manifest =
        clothc_bundle::read_manifest(bundle).map_err(|e| Error::Bundle(crate::chain(&e)))?;
    let cache = absolute(o.cache.as_deref().unwrap_or(Path::new("out/cache")));
    let stem = bundle
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| manifest.name.clone());
    let fabric = FabricSpec {
        pattern: None,
        bundle: Some(absolute(bundle).display().to_string()),
        resolution: None,
        supersampling: None,
        shadowing: o.no_shadowing.then_some(false),
    };
    let (scene, materials, default_out) = match &o.scene {
        Some(scene) => {
            if o.lighting.is_some() {
                return Err(Error::Other(
                    "--lighting chooses the lights of the built-in swatch scene; a --scene file has its own lights".into(),
                ));
            }
            let text = crate::run::read_text(scene, "a scene").map_err(|e| Error::Input {
                file: scene.display().to_string(),
                field: String::new(),
                msg: format!("cannot read the scene: {e}"),
            })?;
            let desc = clothc_render::scene::parse(&text, scene)
                .map_err(|e| Error::Render(crate::chain(&e)))?;
            let cloth: Vec<String> = desc
                .materials
                .iter()
                .filter(|(_, m)| matches!(m, MaterialDesc::Cloth { .. }))
                .map(|(n, _)| n.clone())
                .collect();
            let material = match (&o.material, cloth.as_slice()) {
                (Some(m), _) if cloth.contains(m) => m.clone(),
                (Some(m), _) => {
                    return Err(Error::Input {
                        file: scene.display().to_string(),
                        field: format!("materials[\"{m}\"]"),
                        msg: format!(
                            "no Cloth material named `{m}` (the scene's cloth materials: {})",
                            list(&cloth)
                        ),
                    })
                }
                (None, [one]) => one.clone(),
                (None, []) => {
                    return Err(Error::Input {
                        file: scene.display().to_string(),
                        field: "materials".into(),
                        msg: "the scene has no Cloth material to put the bundle in".into(),
                    })
                }
                (None, many) => {
                    return Err(Error::Other(format!(
                        "{} has several cloth materials ({}); say which with --material",
                        scene.display(),
                        list(many)
                    )))
                }
            };
            let sname = scene
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            (absolute(scene), vec![material], format!("{stem}-{sname}"))
        }
        None => {
            let lighting = o.lighting.unwrap_or_default();
            let dir = cache.join("scenes");
            let path = dir.join(format!("swatch-{}.ron", lighting.name()));
            let text = swatch_scene(lighting);
            if crate::run::read_text(&path, "a scene").ok().as_deref() != Some(text.as_str()) {
                std::fs::create_dir_all(&dir)
                    .and_then(|_| std::fs::write(&path, &text))
                    .map_err(|e| Error::Output {
                        path: path.display().to_string(),
                        msg: e.to_string(),
                    })?;
            }
            (
                path,
                vec!["cloth".to_string(), "cloth-panel".to_string()],
                format!("{stem}-swatch-{}", lighting.name()),
            )
        }
    };
    let output = absolute(
        &o.output
            .clone()
            .unwrap_or_else(|| Path::new("out").join(default_out)),
    );
    let spec = PipelineSpec {
        scene: scene.display().to_string(),
        fabrics: materials
            .iter()
            .map(|m| (m.clone(), fabric.clone()))
            .collect::<BTreeMap<_, _>>(),
        precompute: Some(o.precompute),
        render: o.render,
        output: Some(output.display().to_string()),
        cache: Some(cache.display().to_string()),
        models: vec![ClothModel::Clothc],
        quality: None,
    };
    let name = output
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    run_spec(
        &spec,
        &cache.join("scenes").join(format!("{name}.pipeline.ron")),
        run,
    )
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    names
        .iter()
        .map(|s| format!("`{s}`"))
        .collect::<Vec<_>>()
        .join(", ")
}
