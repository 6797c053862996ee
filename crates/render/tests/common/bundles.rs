//! Test bundles built in the test: library patterns compiled at small resolutions, flat maps,
//! and their precompute bundles (never read from `out/`).

use clothc_bsdf::ClothParams;
use clothc_bundle::{
    map_parts, write_map_bundle, AppearanceRecord, Manifest, Maps, SideMaps, SourceFile, Stage,
    YarnRecord, FORMAT_VERSION,
};
use clothc_pattern::RasterSettings;
use std::path::{Path, PathBuf};

/// Compiles a library pattern at 32×32 texels into `dir/NAME.bundle`.
pub fn compile(pattern: &str, dir: &Path) -> PathBuf {
    compile_at(pattern, dir, 32)
}

/// Compiles a library pattern at `n × n` texels into `dir/NAME.bundle`.
pub fn compile_at(pattern: &str, dir: &Path, n: u32) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../patterns")
        .join(pattern);
    let loaded = clothc_pattern::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let fabric = loaded.lower().unwrap_or_else(|e| panic!("{e}"));
    let settings = RasterSettings {
        resolution: n,
        supersampling: 4,
    };
    let maps = clothc_pattern::rasterise(&fabric, settings, &|_| {});
    let manifest = Manifest {
        format_version: FORMAT_VERSION,
        stage: Stage::Compile,
        tool_version: "test".into(),
        hash: loaded.hash(settings),
        name: fabric.name.clone(),
        source: loaded.source.clone(),
        draft: loaded.draft.as_ref().map(|d| d.0.clone()),
        resolution: n,
        supersampling: 4,
        tile_mm: maps.tile_mm,
        interlacement: fabric.interlacement_rows.clone(),
        yarns: clothc_pattern::yarn_records(&fabric),
        parts: map_parts(),
        warnings: Vec::new(),
    };
    let stem = pattern.trim_end_matches(".ron");
    let dest = dir.join(format!("{stem}.bundle"));
    write_map_bundle(&dest, &manifest, &maps).unwrap();
    dest
}

pub fn fill(s: &mut SideMaps, p: &ClothParams) {
    for k in 0..s.len() {
        s.tangent[k] = p.tangent.to_array();
        s.normal[k] = p.normal.to_array();
        s.id[k] = 1;
        s.coverage[k] = p.coverage;
        s.k_rs[k] = p.k_rs.to_array();
        s.k_rd[k] = p.k_rd.to_array();
        s.k_ts[k] = p.k_ts.to_array();
        s.k_td[k] = p.k_td.to_array();
        s.params[k] = [p.sigma, p.thickness, p.w];
    }
}

/// Perfectly flat maps, every texel the same: `front` on the front, `back` on the back.
pub fn flat_maps(n: u32, front: &ClothParams, back: &ClothParams) -> Maps {
    let mut m = Maps {
        resolution: n,
        tile_mm: [2.0, 3.0],
        front: SideMaps::new((n * n) as usize),
        back: SideMaps::new((n * n) as usize),
    };
    fill(&mut m.front, front);
    fill(&mut m.back, back);
    m
}

/// Writes flat maps as a bundle `dir/flat.bundle` (one yarn).
pub fn write_flat(dir: &Path, name: &str, front: &ClothParams, back: &ClothParams) -> PathBuf {
    write_flat_n(dir, name, 4, front, back)
}

/// Flat maps of `n × n` texels as a bundle `dir/NAME.bundle` (hash "0").
pub fn write_flat_n(
    dir: &Path,
    name: &str,
    n: u32,
    front: &ClothParams,
    back: &ClothParams,
) -> PathBuf {
    write_maps(dir, name, &flat_maps(n, front, back), front)
}

/// Writes `maps` as a bundle `dir/NAME.bundle` (hash "0", one yarn of `front`'s appearance).
pub fn write_maps(dir: &Path, name: &str, maps: &Maps, front: &ClothParams) -> PathBuf {
    let n = maps.resolution;
    let a = AppearanceRecord {
        k_rs: front.k_rs.to_array(),
        k_rd: front.k_rd.to_array(),
        k_ts: front.k_ts.to_array(),
        k_td: front.k_td.to_array(),
        sigma: front.sigma,
        thickness: front.thickness,
        w: front.w,
    };
    let manifest = Manifest {
        format_version: FORMAT_VERSION,
        stage: Stage::Compile,
        tool_version: "test".into(),
        hash: "0".into(),
        name: "flat".into(),
        source: SourceFile {
            name: "flat".into(),
            text: String::new(),
        },
        draft: None,
        resolution: n,
        supersampling: 1,
        tile_mm: maps.tile_mm,
        interlacement: vec![],
        yarns: vec![YarnRecord {
            id: 1,
            kind: "warp".into(),
            thread: 0,
            name: "flat".into(),
            width_mm: 1.0,
            thickness_mm: 0.5,
            plies: 1,
            ply_twist_deg: 0.0,
            effective_ply_twist_deg: 0.0,
            ply_direction: "S".into(),
            fiber_twist_deg: 0.0,
            fiber_direction: "Z".into(),
            appearance: a,
        }],
        parts: map_parts(),
        warnings: Vec::new(),
    };
    let dest = dir.join(format!("{name}.bundle"));
    write_map_bundle(&dest, &manifest, maps).unwrap();
    dest
}

/// Small, fast precompute settings.
pub fn pre_settings() -> clothc_precompute::Settings {
    clothc_precompute::Settings {
        azimuths: 16,
        ag_theta: 16,
        ag_phi: 32,
        ag_texels: 64,
        exact: false,
        sides: clothc_precompute::Sides::Both,
    }
}

/// Precomputes the bundle `bundle` into `dest` and returns `dest`.
pub fn precompute_to(bundle: &Path, dest: &Path) -> PathBuf {
    let (input, maps) = clothc_bundle::read_map_bundle(bundle).unwrap();
    let pre = clothc_precompute::precompute(&maps, &pre_settings(), &|_| {}).unwrap();
    let m = clothc_precompute::bundle::manifest_for(&input, &pre);
    clothc_precompute::bundle::write_precompute(dest, &m, &pre).unwrap();
    dest.to_owned()
}

/// As [`precompute_to`], with the exact horizons and exact `F` (`clothc precompute --exact`).
pub fn precompute_exact_to(bundle: &Path, dest: &Path) -> PathBuf {
    let (input, maps) = clothc_bundle::read_map_bundle(bundle).unwrap();
    let settings = clothc_precompute::Settings {
        exact: true,
        ..pre_settings()
    };
    let pre = clothc_precompute::precompute(&maps, &settings, &|_| {}).unwrap();
    let m = clothc_precompute::bundle::manifest_for(&input, &pre);
    clothc_precompute::bundle::write_precompute(dest, &m, &pre).unwrap();
    dest.to_owned()
}

/// `dir/NAME.pre` beside `dir/NAME.bundle` (`level` must be 0: the only precompute there is).
pub fn precompute_level(bundle: &Path, level: u32) -> PathBuf {
    assert_eq!(level, 0, "coarse levels have no precompute of their own");
    let name = bundle.file_name().unwrap().to_string_lossy().to_string();
    let stem = name.trim_end_matches(".bundle");
    precompute_to(bundle, &bundle.with_file_name(format!("{stem}.pre")))
}

/// A precompute whose manifest says `level` (as an older `clothc precompute --level` wrote):
/// `dir/NAME.L<level>.pre`, for the loader's refusal of it.
pub fn precompute_as_level(bundle: &Path, level: u32) -> PathBuf {
    let (input, maps) = clothc_bundle::read_map_bundle(bundle).unwrap();
    // Its data: the maps point-sampled at the level's resolution (what is in it is never read).
    let step = 1usize << level;
    let n = maps.resolution as usize / step;
    let pick = |s: &SideMaps| {
        let mut o = SideMaps::new(n * n);
        for j in 0..n {
            for i in 0..n {
                let (k, q) = (j * n + i, j * step * maps.resolution as usize + i * step);
                o.height[k] = s.height[q];
                o.normal[k] = s.normal[q];
            }
        }
        o
    };
    let small = Maps {
        resolution: n as u32,
        tile_mm: maps.tile_mm,
        front: pick(&maps.front),
        back: pick(&maps.back),
    };
    let pre = clothc_precompute::precompute(&small, &pre_settings(), &|_| {}).unwrap();
    let mut m = clothc_precompute::bundle::manifest_for(&input, &pre);
    m.level = level;
    let name = bundle.file_name().unwrap().to_string_lossy().to_string();
    let stem = name.trim_end_matches(".bundle");
    let dest = bundle.with_file_name(format!("{stem}.L{level}.pre"));
    clothc_precompute::bundle::write_precompute(&dest, &m, &pre).unwrap();
    dest
}

/// Compiles a library pattern at 32 × 32 texels into `dir/NAME.bundle` and precomputes it
/// beside it (`NAME.pre`, which every level reads).
pub fn compile_with_every_level(pattern: &str, dir: &Path) -> PathBuf {
    let b = compile(pattern, dir);
    precompute_level(&b, 0);
    b
}
