//! `maps.exr` ↔ [`Maps`]: one EXR part per side and quantity, named `side.quantity`.
//!
//! Float quantities are stored as 32-bit float channels, `id` and `ply` as 32-bit unsigned
//! integer channels, in increasing line order, written by [`crate::exr_write`], so the same maps
//! always give the same bytes. `tangent`, `normal` and `height` are stored uncompressed: they
//! are float noise to deflate, which saved 20 % of their size at 5× the time of everything else
//! in the file. The others (ids, coverage, albedos, params: constant along a yarn) are ZIP in
//! blocks of 16 lines and shrink 20–400×. Any OpenEXR reader reads either.

use std::path::Path;

use exr::prelude::*;
use std::result::Result;

use crate::exr_write::{write_parts, Packing, Part, Samples};
use crate::limits::ExrLimits;
use crate::maps::{Maps, SideMaps, QUANTITIES, SIDES};
use crate::BundleError;

const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// Writes both sides' maps as a multi-part EXR.
pub fn write_maps(path: &Path, maps: &Maps) -> Result<(), BundleError> {
    write_map_parts(path, maps, &|_| true)
}

/// [`write_maps`], only the parts (`side.quantity`) for which `keep` is true.
pub fn write_map_parts(
    path: &Path,
    maps: &Maps,
    keep: &dyn Fn(&str) -> bool,
) -> Result<(), BundleError> {
    fn v3(v: &[[f32; 3]]) -> Vec<Samples<'_>> {
        (0..3).map(|c| Samples::f32_component(v, c)).collect()
    }
    let n = maps.resolution as usize;
    let mut parts = Vec::new();
    for side in SIDES {
        let s = maps.side(side).expect("side");
        for (q, names) in QUANTITIES {
            let name = format!("{side}.{q}");
            if !keep(&name) {
                continue;
            }
            let data: Vec<Samples> = match *q {
                "tangent" => v3(&s.tangent),
                "normal" => v3(&s.normal),
                "height" => vec![Samples::f32(&s.height)],
                "id" => vec![Samples::u32(&s.id)],
                "ply" => vec![Samples::u32(&s.ply)],
                "coverage" => vec![Samples::f32(&s.coverage)],
                "k_rs" => v3(&s.k_rs),
                "k_rd" => v3(&s.k_rd),
                "k_ts" => v3(&s.k_ts),
                "k_td" => v3(&s.k_td),
                "params" => v3(&s.params),
                _ => unreachable!("QUANTITIES is exhaustive"),
            };
            let packing = match *q {
                "tangent" | "normal" | "height" => Packing::Raw,
                _ => Packing::Zip,
            };
            parts.push(Part {
                name,
                width: n,
                height: n,
                packing,
                channels: names.iter().map(|c| c.to_string()).zip(data).collect(),
            });
        }
    }
    write_parts(path, (n, n), &parts)
}

/// Reads the parts `write_maps` writes, of `resolution × resolution` texels each.
pub fn read_maps(path: &Path, resolution: u32, tile_mm: [f32; 2]) -> Result<Maps, BundleError> {
    read_map_parts(path, resolution, tile_mm, &|_| true)
}

/// [`read_maps`], only the parts (`side.quantity`) for which `present` is true; the others
/// keep the values of [`SideMaps::new`] (all gap), and the manifest says they are absent.
pub fn read_map_parts(
    path: &Path,
    resolution: u32,
    tile_mm: [f32; 2],
    present: &dyn Fn(&str) -> bool,
) -> Result<Maps, BundleError> {
    crate::limits::check_resolution(resolution).map_err(|e| BundleError::invalid(path, e))?;
    let n = resolution as usize;
    let limits = ExrLimits {
        parts: SIDES.len() * QUANTITIES.len(),
        width: n,
        height: n,
        channels: QUANTITIES.iter().map(|(_, c)| c.len()).max().unwrap_or(1),
    };
    // The decoded file and the maps built from it, both at once at the peak.
    let channels: usize = QUANTITIES.iter().map(|(_, c)| c.len()).sum();
    let need = 2 * (SIDES.len() * channels * 4 * n * n) as u64;
    crate::limits::check_memory(need, &format!("reading {n}×{n} maps"))
        .map_err(|e| BundleError::invalid(path, e))?;
    let image = read_exr(path, &limits)?;
    let mut maps = Maps {
        resolution,
        tile_mm,
        front: SideMaps::new(n * n),
        back: SideMaps::new(n * n),
    };
    for side in SIDES {
        let s = maps.side_mut(side).expect("side");
        for (q, names) in QUANTITIES {
            let part = format!("{side}.{q}");
            if !present(&part) {
                continue;
            }
            let chans = part_channels(path, &image, &part, names, n)?;
            let v3 = |c: &[Vec<f32>]| -> Vec<[f32; 3]> {
                (0..n * n).map(|k| [c[0][k], c[1][k], c[2][k]]).collect()
            };
            match *q {
                "tangent" => s.tangent = v3(&chans),
                "normal" => s.normal = v3(&chans),
                "height" => s.height = chans[0].clone(),
                "id" => s.id = as_u32(path, &image, &part)?,
                "ply" => s.ply = as_u32(path, &image, &part)?,
                "coverage" => s.coverage = chans[0].clone(),
                "k_rs" => s.k_rs = v3(&chans),
                "k_rd" => s.k_rd = v3(&chans),
                "k_ts" => s.k_ts = v3(&chans),
                "k_td" => s.k_td = v3(&chans),
                "params" => s.params = v3(&chans),
                _ => unreachable!("QUANTITIES is exhaustive"),
            }
        }
    }
    Ok(maps)
}

/// A whole multi-part EXR, with a clear error for foreign, truncated or corrupt files, and for
/// one that declares more than `limits` allows: the file's size is bounded by what such
/// parts can take, and the headers are checked before any pixel is decoded
/// ([`crate::limits::check_exr_headers`]).
pub fn read_exr(path: &Path, limits: &ExrLimits) -> Result<FlatImage, BundleError> {
    // Uncompressed, each part's pixels; every scan line block has a 16-byte header and offset
    // (at most one block per line); deflate adds well under 1 %; and the headers themselves.
    let raw = (limits.parts * limits.width * limits.height * limits.channels * 4) as u64;
    let max = raw + raw / 64 + (limits.parts * limits.height * 16) as u64 + (1 << 20);
    let head = crate::limits::read_limited(path, max, "an OpenEXR file of this bundle")
        .map_err(|e| BundleError::io(path, format!("cannot read: {e}")))?;
    if head.len() < 4 || head[..4] != EXR_MAGIC {
        return Err(BundleError::invalid(
            path,
            "not an OpenEXR file (wrong magic number): the bundle holds a foreign file",
        ));
    }
    crate::limits::check_exr_headers(&head, limits).map_err(|e| BundleError::invalid(path, e))?;
    read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(head))
        .map_err(|e| {
            BundleError::invalid(
                path,
                format!("the OpenEXR file is truncated or corrupt: {e}"),
            )
        })
}

/// The planar f32 channels of a named part, in the order `names` gives them.
pub fn part_channels(
    path: &Path,
    image: &FlatImage,
    part: &str,
    names: &[&str],
    n: usize,
) -> Result<Vec<Vec<f32>>, BundleError> {
    let layer = find_part(path, image, part)?;
    if layer.size != Vec2(n, n) {
        return Err(BundleError::invalid(
            path,
            format!(
                "part {part} is {}×{} texels, but the manifest says {n}×{n}",
                layer.size.0, layer.size.1
            ),
        ));
    }
    names
        .iter()
        .map(|name| {
            layer
                .channel_data
                .list
                .iter()
                .find(|c| c.name.eq(name))
                .map(|c| c.sample_data.values_as_f32().collect())
                .ok_or_else(|| {
                    BundleError::invalid(path, format!("part {part} has no channel {name}"))
                })
        })
        .collect()
}

/// The part of a multi-part EXR with this name, or an error naming the file and part.
pub fn find_part<'a>(
    path: &Path,
    image: &'a FlatImage,
    part: &str,
) -> Result<&'a Layer<AnyChannels<FlatSamples>>, BundleError> {
    image
        .layer_data
        .iter()
        .find(|l| {
            l.attributes
                .layer_name
                .as_ref()
                .map(|t| t.to_string())
                .as_deref()
                == Some(part)
        })
        .ok_or_else(|| BundleError::invalid(path, format!("part {part} is missing")))
}

fn as_u32(path: &Path, image: &FlatImage, part: &str) -> Result<Vec<u32>, BundleError> {
    let layer = find_part(path, image, part)?;
    match &layer.channel_data.list[0].sample_data {
        FlatSamples::U32(v) => Ok(v.clone()),
        _ => Err(BundleError::invalid(
            path,
            format!("part {part} must hold 32-bit unsigned integers"),
        )),
    }
}
