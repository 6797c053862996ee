//! Render pieces: a part of a render (a range of sample indices, a window of the image, or
//! both) written on its own, and the exact merge of pieces into the image one process makes.
//!
//! Every sample is a pure function of `(pixel, sample index, dimension, seed)`
//! ([`crate::sampler`]) and a pixel's sums are exact integers over blocks of 8 sample indices
//! ([`crate::exact`]), so the pieces of a render, made on any machines in any order, add up to
//! the very sums of the single-process render, and the merged image has its bytes. A piece's
//! sample range therefore starts and ends on a multiple of 8 (or ends at the spp).
//!
//! A piece file is an OpenEXR image with one part whose data window is the piece's window
//! inside the full image (the display window), all channels 32-bit unsigned, ZIP:
//!
//! | channels | holds |
//! | --- | --- |
//! | `n` | the finite samples the pixel took |
//! | `sum.R.0` … `sum.R.5` (and `G`, `B`) | the sum of the samples, six 32-bit words of [`Exact`], least significant first |
//! | `sq.R.0` … `sq.R.5` (and `G`, `B`) | the sum of their squares, the same way |
//!
//! and a text attribute `clothc.piece` holding the [`PieceHeader`] in RON:
//!
//! ```text
//! (format: 1, tool: "clothc 0.1.0", key: "3f9c…", width: 512, height: 512, spp: 128,
//!  exposure: 0.0, variance: false, samples: (0, 64), window: (x: 0, y: 0, w: 512, h: 512),
//!  nonfinite: 0, closest: 912345, shadow: 801234, seconds: 12.5)
//! ```
//!
//! `key` is the content hash of everything the render reads (the scene, the files it names,
//! the bundles' manifests, the settings); the merge refuses pieces whose keys, settings or tool
//! differ, and pieces that overlap or leave a gap.

use crate::exact::{Exact, BLOCK};
use crate::film::{Film, PixelAcc};
use clothc_bundle::limits::{
    check_exr_headers, check_memory, read_limited, ExrLimits, MAX_IMAGE_FILE_BYTES, MAX_IMAGE_SIDE,
};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The piece format's version (the header's `format`).
pub const PIECE_FORMAT: u32 = 1;
/// The header attribute's name.
pub const HEADER_ATTRIBUTE: &str = "clothc.piece";
/// The tool that writes pieces (the header's `tool`): pieces of different versions never mix.
pub const TOOL: &str = concat!("clothc ", env!("CARGO_PKG_VERSION"));
/// Channels of a piece file: `n`, then 6 words × 3 colours × (sum, squares).
pub const PIECE_CHANNELS: usize = 1 + 2 * 3 * 6;

/// A window of the image: `w × h` pixels from `(x, y)` (top-left origin).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Window {
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

impl Window {
    pub fn full(width: u32, height: u32) -> Window {
        Window {
            x: 0,
            y: 0,
            w: width,
            h: height,
        }
    }

    /// Parses `X,Y,W,H`.
    pub fn parse(s: &str) -> Result<Window, String> {
        let v: Vec<&str> = s.split(',').map(str::trim).collect();
        let bad = || format!("`{s}`: expected X,Y,W,H (four whole numbers, e.g. 0,0,256,128)");
        if v.len() != 4 {
            return Err(bad());
        }
        let n: Vec<u32> = v
            .iter()
            .map(|t| t.parse::<u32>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        Ok(Window {
            x: n[0],
            y: n[1],
            w: n[2],
            h: n[3],
        })
    }

    /// Checks that the window is non-empty and inside a `width × height` image.
    pub fn check(&self, width: u32, height: u32) -> Result<(), String> {
        if self.w == 0 || self.h == 0 {
            return Err(format!("the window {self} is empty"));
        }
        if self.x as u64 + self.w as u64 > width as u64
            || self.y as u64 + self.h as u64 > height as u64
        {
            return Err(format!(
                "the window {self} reaches outside the {width}×{height} image"
            ));
        }
        Ok(())
    }

    pub fn intersects(&self, o: &Window) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }

    pub fn pixels(&self) -> usize {
        self.w as usize * self.h as usize
    }
}

impl std::fmt::Display for Window {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{},{},{},{}", self.x, self.y, self.w, self.h)
    }
}

/// Parses a sample range `A..B` (indices `A` up to, not including, `B`).
pub fn parse_samples(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("`{s}`: expected A..B, two whole numbers with A < B (e.g. 0..64)");
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let (a, b) = (
        a.trim().parse::<u32>().map_err(|_| bad())?,
        b.trim().parse::<u32>().map_err(|_| bad())?,
    );
    if a >= b {
        return Err(bad());
    }
    Ok((a, b))
}

/// What a piece is a piece of, and what it took.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PieceHeader {
    pub format: u32,
    pub tool: String,
    /// Content hash of the render's inputs and settings.
    pub key: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub exposure: f32,
    pub variance: bool,
    /// Sample indices `A..B` of every pixel of the window.
    pub samples: (u32, u32),
    pub window: Window,
    /// Non-finite samples dropped.
    pub nonfinite: u64,
    /// Rays traced: camera and bounce rays, shadow rays.
    pub closest: u64,
    pub shadow: u64,
    /// Wall-clock seconds of the render.
    pub seconds: f64,
}

impl PieceHeader {
    /// What must agree between pieces of one render.
    fn render_identity(&self) -> (u32, &str, &str, u32, u32, u32, u32, bool) {
        (
            self.format,
            &self.tool,
            &self.key,
            self.width,
            self.height,
            self.spp,
            self.exposure.to_bits(),
            self.variance,
        )
    }
}

/// A piece: its header and the accumulations of its window's pixels (row-major).
#[derive(Clone, Debug)]
pub struct Piece {
    pub header: PieceHeader,
    pub pixels: Vec<PixelAcc>,
}

fn channel_names() -> Vec<String> {
    let mut v = vec!["n".to_string()];
    for what in ["sum", "sq"] {
        for c in ["R", "G", "B"] {
            for k in 0..6 {
                v.push(format!("{what}.{c}.{k}"));
            }
        }
    }
    v
}

impl Piece {
    /// The piece as OpenEXR bytes (see the module docs).
    pub fn exr_bytes(&self) -> Result<Vec<u8>, String> {
        use exr::prelude::*;
        let h = &self.header;
        let names = channel_names();
        let mut cols: Vec<Vec<u32>> = vec![Vec::with_capacity(self.pixels.len()); names.len()];
        for p in &self.pixels {
            cols[0].push(p.n);
            for c in 0..3 {
                for (k, w) in p.sum[c].words().into_iter().enumerate() {
                    cols[1 + c * 6 + k].push(w);
                }
                for (k, w) in p.sum_sq[c].words().into_iter().enumerate() {
                    cols[1 + 18 + c * 6 + k].push(w);
                }
            }
        }
        let list: Vec<AnyChannel<FlatSamples>> = names
            .iter()
            .zip(cols)
            .map(|(n, c)| AnyChannel::new(n.as_str(), FlatSamples::U32(c)))
            .collect();
        let text = ron::to_string(h).map_err(|e| e.to_string())?;
        let mut attrs = LayerAttributes::named("clothc piece");
        attrs.layer_position = Vec2(h.window.x as i32, h.window.y as i32);
        attrs.other.insert(
            Text::new_or_panic(HEADER_ATTRIBUTE),
            AttributeValue::Text(
                Text::new_or_none(&text).ok_or("the piece header is not Latin-1 text")?,
            ),
        );
        let layer = Layer::new(
            (h.window.w as usize, h.window.h as usize),
            attrs,
            Encoding::SMALL_LOSSLESS,
            AnyChannels::sort(list.into()),
        );
        let image = Image::new(
            ImageAttributes::new(IntegerBounds::new(
                (0, 0),
                (h.width as usize, h.height as usize),
            )),
            layer,
        );
        let mut buf = std::io::Cursor::new(Vec::new());
        image
            .write()
            .to_buffered(&mut buf)
            .map_err(|e| e.to_string())?;
        Ok(buf.into_inner())
    }

    /// Writes the piece atomically (a temporary file, then a rename): a piece killed while
    /// being written leaves no file a merge would read.
    pub fn write(&self, path: &Path) -> crate::Result<()> {
        let bytes = self.exr_bytes().map_err(|msg| crate::Error::Output {
            path: path.to_owned(),
            msg,
        })?;
        crate::film::write_atomic(path, &bytes)
    }

    /// Reads and checks a piece file (sizes against its header before reading pixels); the
    /// message names the file.
    pub fn read(path: &Path) -> Result<Piece, String> {
        Piece::read_unnamed(path).map_err(|e| format!("{}: {e}", path.display()))
    }

    fn read_unnamed(path: &Path) -> Result<Piece, String> {
        use exr::prelude::*;
        let bytes = read_limited(path, MAX_IMAGE_FILE_BYTES, "a render piece")?;
        let limits = ExrLimits {
            parts: 1,
            width: MAX_IMAGE_SIDE as usize,
            height: MAX_IMAGE_SIDE as usize,
            channels: PIECE_CHANNELS,
        };
        let decoded = check_exr_headers(&bytes, &limits)
            .map_err(|e| format!("not a clothc render piece: {e}"))?;
        check_memory(3 * decoded, "reading a render piece")?;
        let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(&bytes), false)
            .map_err(|e| format!("not a clothc render piece: {e}"))?;
        let hdr = &meta.headers[0];
        let text = match hdr.own_attributes.other.get(&Text::from(HEADER_ATTRIBUTE)) {
            Some(AttributeValue::Text(t)) => t.to_string(),
            _ => {
                return Err(format!(
                    "not a clothc render piece: it has no `{HEADER_ATTRIBUTE}` header attribute (an image, not a piece? `clothc render --samples/--tile` writes pieces)"
                ))
            }
        };
        let header: PieceHeader = ron::from_str(&text)
            .map_err(|e| format!("the piece header `{HEADER_ATTRIBUTE}` is malformed: {e}"))?;
        if header.format != PIECE_FORMAT {
            return Err(format!(
                "piece format {} (this clothc reads format {PIECE_FORMAT})",
                header.format
            ));
        }
        let w = &header.window;
        w.check(header.width, header.height)
            .map_err(|e| format!("the piece header is inconsistent: {e}"))?;
        let (a, b) = header.samples;
        let off_block = !a.is_multiple_of(BLOCK) || (!b.is_multiple_of(BLOCK) && b != header.spp);
        if header.spp == 0 || a >= b || b > header.spp || off_block {
            return Err(format!(
                "the piece header is inconsistent: samples {a}..{b} of {} spp (a piece starts and ends on a multiple of {BLOCK}, or ends at the spp)",
                header.spp
            ));
        }
        let pos = hdr.own_attributes.layer_position;
        if (hdr.layer_size.0, hdr.layer_size.1) != (w.w as usize, w.h as usize)
            || (pos.0, pos.1) != (w.x as i32, w.y as i32)
        {
            return Err(format!(
                "the EXR data window ({}×{} at {},{}) is not the header's window {w}",
                hdr.layer_size.0, hdr.layer_size.1, pos.0, pos.1
            ));
        }
        let img = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(bytes))
            .map_err(|e| format!("the piece's pixels cannot be read (truncated?): {e}"))?;
        let n_px = w.pixels();
        let list = &img.layer_data.channel_data.list;
        let col = |name: &str| -> std::result::Result<&Vec<u32>, String> {
            let c = list
                .iter()
                .find(|c| c.name.to_string() == name)
                .ok_or_else(|| format!("the piece has no channel `{name}`"))?;
            match &c.sample_data {
                FlatSamples::U32(v) if v.len() == n_px => Ok(v),
                FlatSamples::U32(v) => Err(format!(
                    "channel `{name}` has {} samples, the window {n_px}",
                    v.len()
                )),
                _ => Err(format!("channel `{name}` is not 32-bit unsigned")),
            }
        };
        let names = channel_names();
        let cols: Vec<&Vec<u32>> = names
            .iter()
            .map(|n| col(n))
            .collect::<std::result::Result<_, _>>()?;
        let per = header.samples.1 - header.samples.0;
        let mut pixels = Vec::with_capacity(n_px);
        for (i, &n) in cols[0].iter().enumerate() {
            let word = |base: usize| -> [u32; 6] { std::array::from_fn(|k| cols[base + k][i]) };
            let p = PixelAcc {
                n,
                sum: std::array::from_fn(|c| Exact::from_words(word(1 + c * 6))),
                sum_sq: std::array::from_fn(|c| Exact::from_words(word(19 + c * 6))),
            };
            if p.n > per {
                return Err(format!(
                    "pixel {} of the window has {} samples, more than the piece's {per}",
                    i, p.n
                ));
            }
            pixels.push(p);
        }
        Ok(Piece { header, pixels })
    }
}

/// The image merged from pieces, with what they took together.
#[derive(Clone, Debug)]
pub struct Merged {
    pub film: Film,
    pub header: PieceHeader,
    /// Each piece's seconds, in the order given.
    pub seconds: Vec<f64>,
}

/// Merges pieces (named for messages) into the full image: they must be of one render (same
/// key, settings and tool) and cover every pixel's samples `0..spp` exactly once.
pub fn merge(pieces: &[(String, Piece)]) -> Result<Merged, String> {
    let Some((first_name, first)) = pieces.first() else {
        return Err("no pieces to merge".into());
    };
    let h0 = &first.header;
    for (name, p) in &pieces[1..] {
        let h = &p.header;
        if h.render_identity() != h0.render_identity() {
            let what = if h.tool != h0.tool {
                format!("written by {} and {}", h0.tool, h.tool)
            } else if h.key != h0.key {
                "of different scenes or inputs (their content keys differ)".to_string()
            } else {
                format!(
                    "of different settings ({}×{} at {} spp vs {}×{} at {} spp, or exposure/variance)",
                    h0.width, h0.height, h0.spp, h.width, h.height, h.spp
                )
            };
            return Err(format!(
                "{first_name} and {name} are not pieces of the same render: {what}"
            ));
        }
    }
    // No overlap: two pieces sharing pixels must have disjoint sample ranges.
    for (i, (na, a)) in pieces.iter().enumerate() {
        for (nb, b) in &pieces[i + 1..] {
            let (ra, rb) = (a.header.samples, b.header.samples);
            if a.header.window.intersects(&b.header.window) && ra.0 < rb.1 && rb.0 < ra.1 {
                return Err(format!(
                    "{na} and {nb} overlap: both hold samples {}..{} of pixels in {} ∩ {}",
                    ra.0.max(rb.0),
                    ra.1.min(rb.1),
                    a.header.window,
                    b.header.window
                ));
            }
        }
    }
    let (w, h) = (h0.width, h0.height);
    check_memory(
        w as u64 * h as u64 * (std::mem::size_of::<PixelAcc>() as u64 + 4),
        "merging the pieces",
    )?;
    let mut film = Film::new(w, h);
    let mut covered = vec![0u32; w as usize * h as usize];
    let mut header = h0.clone();
    header.samples = (0, h0.spp);
    header.window = Window::full(w, h);
    (
        header.nonfinite,
        header.closest,
        header.shadow,
        header.seconds,
    ) = (0, 0, 0, 0.0);
    let mut seconds = Vec::new();
    for (_, p) in pieces {
        let pw = p.header.window;
        let per = p.header.samples.1 - p.header.samples.0;
        for y in 0..pw.h {
            for x in 0..pw.w {
                let i = ((pw.y + y) * w + pw.x + x) as usize;
                film.pixels[i].merge(&p.pixels[(y * pw.w + x) as usize]);
                covered[i] += per;
            }
        }
        header.nonfinite += p.header.nonfinite;
        header.closest += p.header.closest;
        header.shadow += p.header.shadow;
        header.seconds += p.header.seconds;
        seconds.push(p.header.seconds);
    }
    // No gap: with no overlap, every pixel must have got all spp sample indices.
    if let Some(i) = covered.iter().position(|&c| c != h0.spp) {
        let (x, y) = (i as u32 % w, i as u32 / w);
        let mut have: Vec<(u32, u32)> = pieces
            .iter()
            .filter(|(_, p)| {
                let pw = p.header.window;
                x >= pw.x && x < pw.x + pw.w && y >= pw.y && y < pw.y + pw.h
            })
            .map(|(_, p)| p.header.samples)
            .collect();
        have.sort();
        let mut missing = Vec::new();
        let mut at = 0;
        for (a, b) in &have {
            if *a > at {
                missing.push(format!("{at}..{a}"));
            }
            at = at.max(*b);
        }
        if at < h0.spp {
            missing.push(format!("{at}..{}", h0.spp));
        }
        return Err(format!(
            "the pieces leave a gap: pixel ({x}, {y}) has no piece for samples {} of 0..{}",
            missing.join(", "),
            h0.spp
        ));
    }
    Ok(Merged {
        film,
        header,
        seconds,
    })
}
