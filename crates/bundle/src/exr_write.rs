//! A fast, deterministic writer of multi-part scan-line OpenEXR files, for the stages' bundles.
//!
//! The files are ordinary OpenEXR 2 multi-part files: every part is scan lines in increasing
//! order, ZIP-compressed in blocks of 16 lines (`ZIP_COMPRESSION`), with 32-bit float or
//! unsigned-integer channels in alphabetical order. Any OpenEXR reader reads them. What differs
//! from the `exr` crate's own writer is only how the blocks are made:
//!
//! - **Deflate level 1** (miniz's greedy fast path) instead of level 4. On the maps' float
//!   parts (normals, tangents, heights, which are noise to a compressor) it is about 5× faster
//!   and the files are within 1 % of the size; on the albedo and id parts, which compress
//!   1:20 or better, the files grow by a few hundred kB. Decompression does not depend on the
//!   level.
//! - **No copies of the data**: a channel is a strided view of the caller's array (an
//!   `[f32; 3]` map gives three channels), read straight into the block.
//! - **Parallel blocks in a fixed order**: batches of blocks are compressed on all threads and
//!   written in file order, so the bytes do not depend on the thread count, and the memory in
//!   flight is one batch.
//!
//! A block is stored uncompressed when deflate would not make it smaller, as the OpenEXR
//! library does (readers tell the two apart by the size).

use std::borrow::Cow;
use std::io::BufWriter;
use std::path::Path;

use exr::block::chunk::{Chunk, CompressedBlock, CompressedScanLineBlock};
use exr::block::writer::ChunksWriter;
use exr::meta::attribute::{ChannelDescription, LineOrder, SampleType};
use exr::meta::header::{Header, ImageAttributes};
use exr::meta::{BlockDescription, Headers};
use exr::prelude::{Compression, IntegerBounds, Text, Vec2};
use rayon::prelude::*;

use crate::BundleError;

/// Scan lines per ZIP block (OpenEXR's `ZIP_COMPRESSION`).
const LINES_PER_BLOCK: usize = 16;
/// Blocks compressed at once: enough to keep every thread busy, few enough to bound the memory
/// in flight (ZIP blocks of 16 lines of 4096 texels and 3 channels: 50 MB raw, and twice that
/// while they are reordered and deflated).
const BATCH: usize = 64;

/// The samples of one channel: element `offset + k · stride` of `data` is texel `k`.
#[derive(Debug, Clone)]
pub enum Samples<'a> {
    F32 {
        data: Cow<'a, [f32]>,
        stride: usize,
        offset: usize,
    },
    U32 {
        data: Cow<'a, [u32]>,
        stride: usize,
        offset: usize,
    },
}

impl<'a> Samples<'a> {
    /// A planar float array.
    pub fn f32(data: &'a [f32]) -> Self {
        Samples::F32 {
            data: Cow::Borrowed(data),
            stride: 1,
            offset: 0,
        }
    }

    /// An owned planar float array.
    pub fn f32_owned(data: Vec<f32>) -> Self {
        Samples::F32 {
            data: Cow::Owned(data),
            stride: 1,
            offset: 0,
        }
    }

    /// Component `c` of an array of vectors.
    pub fn f32_component<const N: usize>(data: &'a [[f32; N]], c: usize) -> Self {
        assert!(c < N, "component {c} of a {N}-vector");
        Samples::F32 {
            data: Cow::Borrowed(data.as_flattened()),
            stride: N,
            offset: c,
        }
    }

    /// A planar unsigned-integer array.
    pub fn u32(data: &'a [u32]) -> Self {
        Samples::U32 {
            data: Cow::Borrowed(data),
            stride: 1,
            offset: 0,
        }
    }

    fn len(&self) -> usize {
        match self {
            Samples::F32 {
                data,
                stride,
                offset,
            } => whole_texels(data.len(), *stride, *offset),
            Samples::U32 {
                data,
                stride,
                offset,
            } => whole_texels(data.len(), *stride, *offset),
        }
    }

    fn sample_type(&self) -> SampleType {
        match self {
            Samples::F32 { .. } => SampleType::F32,
            Samples::U32 { .. } => SampleType::U32,
        }
    }

    /// Appends texels `start..start + count` as little-endian bytes.
    fn append_le(&self, start: usize, count: usize, out: &mut Vec<u8>) {
        fn strided<T: Copy>(
            data: &[T],
            stride: usize,
            offset: usize,
            start: usize,
            count: usize,
            out: &mut Vec<u8>,
            le: impl Fn(T) -> [u8; 4],
        ) {
            let rows = &data[start * stride..(start + count) * stride];
            let at = out.len();
            out.resize(at + 4 * count, 0);
            // Exact-size chunks on both sides keep the loop free of bounds checks and of
            // `Vec` growth (an iterator of bytes was a seventh of a large compile's write).
            for (o, t) in out[at..].chunks_exact_mut(4).zip(rows.chunks_exact(stride)) {
                o.copy_from_slice(&le(t[offset]));
            }
        }
        match self {
            Samples::F32 {
                data,
                stride,
                offset,
            } => strided(data, *stride, *offset, start, count, out, f32::to_le_bytes),
            Samples::U32 {
                data,
                stride,
                offset,
            } => strided(data, *stride, *offset, start, count, out, u32::to_le_bytes),
        }
    }
}

/// Texels of `stride` elements whose element `offset` exists, in `len` elements.
fn whole_texels(len: usize, stride: usize, offset: usize) -> usize {
    if stride == 0 || offset >= stride {
        0
    } else {
        len / stride
    }
}

/// How a part's blocks are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Packing {
    /// ZIP in blocks of 16 lines, deflate level 1.
    Zip,
    /// Uncompressed, one line a block: for data deflate barely shrinks (float noise), where
    /// it would cost 5× the time for 20 %.
    Raw,
}

impl Packing {
    fn lines_per_block(self) -> usize {
        match self {
            Packing::Zip => LINES_PER_BLOCK,
            Packing::Raw => 1,
        }
    }
}

/// One part of the file: `width × height` texels in row-major order, from the top row.
#[derive(Debug, Clone)]
pub struct Part<'a> {
    pub name: String,
    pub width: usize,
    pub height: usize,
    pub packing: Packing,
    /// Channels by name; written in alphabetical order, as OpenEXR requires.
    pub channels: Vec<(String, Samples<'a>)>,
}

/// Writes `parts` as one multi-part EXR at `path` whose display window is `display` texels.
/// (Atomicity is the caller's: bundles are written to a temporary folder and renamed.)
pub fn write_parts(
    path: &Path,
    display: (usize, usize),
    parts: &[Part<'_>],
) -> Result<(), BundleError> {
    let err = |m: String| BundleError::io(path, m);
    let mut sorted: Vec<Vec<&(String, Samples)>> = Vec::with_capacity(parts.len());
    let mut headers: Headers = Headers::new();
    let shared = ImageAttributes::new(IntegerBounds::from_dimensions(Vec2(display.0, display.1)));
    for part in parts {
        let mut chans: Vec<&(String, Samples)> = part.channels.iter().collect();
        chans.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
        for (name, s) in &chans {
            if s.len() < part.width * part.height {
                return Err(err(format!(
                    "part {}: channel {name} has {} samples for {}×{} texels",
                    part.name,
                    s.len(),
                    part.width,
                    part.height
                )));
            }
        }
        let descriptions = chans
            .iter()
            .map(|(name, s)| {
                let text = Text::new_or_none(name)
                    .ok_or_else(|| err(format!("channel name {name:?} is not valid in EXR")))?;
                Ok(ChannelDescription::named(text, s.sample_type()))
            })
            .collect::<Result<_, BundleError>>()?;
        let name = Text::new_or_none(&part.name)
            .ok_or_else(|| err(format!("part name {:?} is not valid in EXR", part.name)))?;
        headers.push(
            Header::new(name, Vec2(part.width, part.height), descriptions)
                .with_shared_attributes(shared.clone())
                .with_encoding(
                    match part.packing {
                        Packing::Zip => Compression::ZIP16,
                        Packing::Raw => Compression::Uncompressed,
                    },
                    BlockDescription::ScanLines,
                    LineOrder::Increasing,
                ),
        );
        sorted.push(chans);
    }
    // Every block of every part, in file order: (part, block index).
    let jobs: Vec<(usize, usize)> = parts
        .iter()
        .enumerate()
        .flat_map(|(p, part)| {
            (0..part.height.div_ceil(part.packing.lines_per_block())).map(move |b| (p, b))
        })
        .collect();
    let file = std::fs::File::create(path).map_err(|e| err(format!("cannot create: {e}")))?;
    let write = BufWriter::with_capacity(1 << 20, file);
    exr::block::write(write, headers, true, |_meta, writer| {
        for batch in jobs.chunks(BATCH) {
            let chunks: Vec<(usize, Chunk)> = batch
                .par_iter()
                .map(|&(p, b)| (b, block(&parts[p], &sorted[p], p, b)))
                .collect();
            for (b, chunk) in chunks {
                writer.write_chunk(b, chunk)?;
            }
        }
        Ok(())
    })
    .map_err(|e| err(format!("cannot write the EXR: {e}")))
}

/// Block `b` of part `p`, compressed.
fn block(part: &Part, chans: &[&(String, Samples)], p: usize, b: usize) -> Chunk {
    let lines = part.packing.lines_per_block();
    let y0 = b * lines;
    let y1 = (y0 + lines).min(part.height);
    let w = part.width;
    let mut raw = Vec::with_capacity((y1 - y0) * w * 4 * chans.len());
    for y in y0..y1 {
        for (_, s) in chans {
            s.append_le(y * w, w, &mut raw);
        }
    }
    let packed = match part.packing {
        Packing::Zip => zip_compress(&raw),
        Packing::Raw => Vec::new(),
    };
    Chunk {
        layer_index: p,
        compressed_block: CompressedBlock::ScanLine(CompressedScanLineBlock {
            y_coordinate: y0 as i32,
            compressed_pixels_le: if !packed.is_empty() && packed.len() < raw.len() {
                packed
            } else {
                raw
            },
        }),
    }
}

/// OpenEXR's ZIP encoding of a block's little-endian bytes: the bytes split into the even- and
/// the odd-indexed halves, each byte replaced by its difference to the previous one (+128), then
/// zlib.
fn zip_compress(raw: &[u8]) -> Vec<u8> {
    let n = raw.len();
    let mut t = vec![0u8; n];
    let (even, odd) = t.split_at_mut(n.div_ceil(2));
    let pairs = raw.chunks_exact(2);
    if let [last] = pairs.remainder() {
        even[n / 2] = *last;
    }
    for ((pair, e), o) in pairs.zip(even.iter_mut()).zip(odd.iter_mut()) {
        *e = pair[0];
        *o = pair[1];
    }
    // Out of place, so that the differences vectorise (in place, each waits for the last).
    let mut d = Vec::with_capacity(n);
    d.extend(t.first().copied());
    d.extend(
        t.windows(2)
            .map(|w| w[1].wrapping_sub(w[0]).wrapping_add(128)),
    );
    let t = d;
    miniz_oxide::deflate::compress_to_vec_zlib(&t, 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use exr::prelude::{read, FlatSamples, ReadChannels, ReadLayers};

    /// The files read back, through the `exr` crate, to exactly what was written: raw floats,
    /// zipped integers, component views, heights that are not a multiple of 16, several parts.
    #[test]
    fn round_trips_through_the_exr_reader() {
        let dir = std::env::temp_dir().join(format!("clothc-exr-write-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.exr");
        let (w, h): (usize, usize) = (37, 21);
        let mut state = 12345u32;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            f32::from_bits(0x3f80_0000 | (state >> 9)) - 1.0
        };
        let vec3: Vec<[f32; 3]> = (0..w * h).map(|_| [noise(), 0.5, -2.0]).collect();
        let ids: Vec<u32> = (0..(w * h) as u32).map(|k| k / 7).collect();
        let small: Vec<f32> = (0..15).map(|k| k as f32 * 0.25).collect();
        let parts = [
            Part {
                name: "a.normal".into(),
                width: w,
                height: h,
                packing: Packing::Raw,
                channels: vec![
                    ("Z".into(), Samples::f32_component(&vec3, 2)),
                    ("X".into(), Samples::f32_component(&vec3, 0)),
                    ("Y".into(), Samples::f32_component(&vec3, 1)),
                ],
            },
            Part {
                name: "a.id".into(),
                width: w,
                height: h,
                packing: Packing::Zip,
                channels: vec![("Y".into(), Samples::u32(&ids))],
            },
            Part {
                name: "table".into(),
                width: 5,
                height: 3,
                packing: Packing::Zip,
                channels: vec![("A".into(), Samples::f32(&small))],
            },
        ];
        write_parts(&path, (w, h), &parts).unwrap();
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .from_file(&path)
            .unwrap();
        let layer = |name: &str| {
            image
                .layer_data
                .iter()
                .find(|l| {
                    l.attributes.layer_name.as_ref().map(|t| t.to_string()) == Some(name.into())
                })
                .unwrap()
        };
        let n = layer("a.normal");
        assert_eq!(n.size, Vec2(w, h));
        let names: Vec<String> = n
            .channel_data
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        assert_eq!(names, ["X", "Y", "Z"]);
        for (c, ch) in n.channel_data.list.iter().enumerate() {
            let FlatSamples::F32(v) = &ch.sample_data else {
                panic!("f32 channel")
            };
            let want: Vec<f32> = vec3.iter().map(|p| p[c]).collect();
            assert_eq!(v, &want[..]);
        }
        let FlatSamples::U32(v) = &layer("a.id").channel_data.list[0].sample_data else {
            panic!("u32 channel")
        };
        assert_eq!(v, &ids[..]);
        let t = layer("table");
        assert_eq!(t.size, Vec2(5, 3));
        let FlatSamples::F32(v) = &t.channel_data.list[0].sample_data else {
            panic!("f32 channel")
        };
        assert_eq!(v, &small[..]);
        std::fs::remove_dir_all(&dir).ok();
    }

    /// The bytes do not depend on the thread count.
    #[test]
    fn bytes_do_not_depend_on_threads() {
        let dir = std::env::temp_dir().join(format!("clothc-exr-threads-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (w, h) = (64, 200);
        let data: Vec<f32> = (0..w * h)
            .map(|k| ((k * 7919) % 1000) as f32 / 999.0)
            .collect();
        let parts = [Part {
            name: "p".into(),
            width: w,
            height: h,
            packing: Packing::Zip,
            channels: vec![("Y".into(), Samples::f32(&data))],
        }];
        let mut files = Vec::new();
        for threads in [1, 3] {
            let path = dir.join(format!("t{threads}.exr"));
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| write_parts(&path, (w, h), &parts))
                .unwrap();
            files.push(std::fs::read(&path).unwrap());
        }
        assert_eq!(files[0], files[1]);
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A channel shorter than its part is refused, naming both.
    #[test]
    fn short_channels_are_refused() {
        let data = vec![0.0f32; 10];
        let parts = [Part {
            name: "p".into(),
            width: 4,
            height: 4,
            packing: Packing::Zip,
            channels: vec![("Y".into(), Samples::f32(&data))],
        }];
        let e = write_parts(Path::new("/nonexistent/x.exr"), (4, 4), &parts).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("channel Y has 10 samples for 4×4"), "{m}");
    }
}
