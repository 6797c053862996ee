//! Helpers shared by the integration tests: hand-built and compiled maps.
#![allow(dead_code)]

use std::path::Path;

use clothc_bundle::{Maps, SideMaps};

/// Maps of `n × n` texels over `tile` mm whose front height is `h(x, y)` (mm) with normal
/// from its gradient `g(x, y)`; the back is the front mirrored through the mid-plane.
pub fn maps_from(
    n: usize,
    tile: [f32; 2],
    h: &dyn Fn(f32, f32) -> f32,
    g: &dyn Fn(f32, f32) -> [f32; 2],
) -> Maps {
    let mut front = SideMaps::new(n * n);
    let mut back = SideMaps::new(n * n);
    for j in 0..n {
        for i in 0..n {
            let x = (i as f32 + 0.5) / n as f32 * tile[0];
            let y = (1.0 - (j as f32 + 0.5) / n as f32) * tile[1];
            let k = j * n + i;
            let z = h(x, y);
            let [gx, gy] = g(x, y);
            let l = (gx * gx + gy * gy + 1.0).sqrt();
            let nrm = [-gx / l, -gy / l, 1.0 / l];
            front.height[k] = z;
            front.normal[k] = nrm;
            front.id[k] = 1;
            front.coverage[k] = 1.0;
            back.height[k] = -z;
            back.normal[k] = [nrm[0], nrm[1], -nrm[2]];
            back.id[k] = 1;
            back.coverage[k] = 1.0;
        }
    }
    Maps {
        resolution: n as u32,
        tile_mm: tile,
        front,
        back,
    }
}

pub fn flat(n: usize, tile: [f32; 2], z: f32) -> Maps {
    maps_from(n, tile, &|_, _| z, &|_, _| [0.0, 0.0])
}

fn workspace() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// A pattern of `patterns/` compiled at `n` texels (1 sample per texel).
pub fn compiled(pattern: &str, n: u32) -> (clothc_bundle::Manifest, Maps) {
    let path = workspace().join("patterns").join(pattern);
    let loaded = clothc_pattern::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let fabric = loaded.lower().unwrap_or_else(|e| panic!("{e}"));
    let settings = clothc_pattern::RasterSettings {
        resolution: n,
        supersampling: 1,
    };
    let maps = clothc_pattern::rasterise(&fabric, settings, &|_| {});
    let manifest = clothc_bundle::Manifest {
        format_version: clothc_bundle::FORMAT_VERSION,
        stage: clothc_bundle::Stage::Compile,
        tool_version: "test".into(),
        hash: loaded.hash(settings),
        name: fabric.name.clone(),
        source: loaded.source.clone(),
        draft: None,
        resolution: n,
        supersampling: 1,
        tile_mm: maps.tile_mm,
        interlacement: fabric.interlacement_rows.clone(),
        yarns: clothc_pattern::yarn_records(&fabric),
        parts: clothc_bundle::map_parts(),
        warnings: Vec::new(),
    };
    (manifest, maps)
}

/// Circularly shifts every map by `(di, dj)` texels.
pub fn shifted(m: &Maps, di: usize, dj: usize) -> Maps {
    let n = m.resolution as usize;
    let src = |k: usize| {
        let (i, j) = (k % n, k / n);
        ((j + n - dj) % n) * n + (i + n - di) % n
    };
    let sh = |s: &SideMaps| {
        let mut o = s.clone();
        for k in 0..n * n {
            let f = src(k);
            o.height[k] = s.height[f];
            o.normal[k] = s.normal[f];
            o.tangent[k] = s.tangent[f];
            o.id[k] = s.id[f];
            o.coverage[k] = s.coverage[f];
        }
        o
    };
    Maps {
        resolution: m.resolution,
        tile_mm: m.tile_mm,
        front: sh(&m.front),
        back: sh(&m.back),
    }
}

/// A pattern given as text compiled at `n` texels with `supersampling` samples per texel.
pub fn compiled_text(text: &str, n: u32, supersampling: u32) -> Maps {
    let loaded = clothc_pattern::load_str(text, "test.ron", Path::new("."))
        .unwrap_or_else(|e| panic!("{e}"));
    let fabric = loaded.lower().unwrap_or_else(|e| panic!("{e}"));
    let settings = clothc_pattern::RasterSettings {
        resolution: n,
        supersampling,
    };
    clothc_pattern::rasterise(&fabric, settings, &|_| {})
}
