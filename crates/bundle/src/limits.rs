//! The size limits of clothc's readers, checked before anything is allocated from what a file
//! says (docs/robustness.md has the table of every reader and its bound).
//!
//! Two kinds of bound:
//! - **file bytes**: a reader reads at most its limit plus one byte ([`read_limited`]), so a
//!   path to a device (`/dev/zero`), a FIFO or a huge file costs at most that much memory
//!   and time, and says which limit it passed;
//! - **sizes inside a file**: an OpenEXR header's data window and channel count are checked
//!   against what the reader expects (the manifest's resolution for bundles, [`ExrLimits`])
//!   before its pixels are decoded ([`check_exr_headers`]), so a corrupt `dataWindow` is an
//!   error, not a 64 GB allocation.
//!
//! ```
//! use clothc_bundle::limits::{read_limited, MAX_TEXT_FILE_BYTES};
//! let dir = tempfile::tempdir()?;
//! let p = dir.path().join("scene.ron");
//! std::fs::write(&p, "Scene()")?;
//! assert_eq!(read_limited(&p, MAX_TEXT_FILE_BYTES, "a scene")?, b"Scene()");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io::Read;
use std::path::Path;

/// The largest scene, pipeline or manifest file (RON or JSON), in bytes.
pub const MAX_TEXT_FILE_BYTES: u64 = 16 << 20;
/// The largest OBJ mesh file, in bytes.
pub const MAX_MESH_FILE_BYTES: u64 = 1 << 30;
/// The largest image read as a texture or environment map, in bytes of file.
pub const MAX_IMAGE_FILE_BYTES: u64 = 1 << 30;
/// The largest image side, in texels, of a texture, an environment map or a render read back.
pub const MAX_IMAGE_SIDE: u32 = 32768;
/// The most bytes an image may decode to (RGB, 32-bit float: 12 bytes a texel).
pub const MAX_IMAGE_DECODED_BYTES: u64 = 4 << 30;

/// The largest map resolution (texels per tile side) of a bundle; the pattern compiler's own
/// limit.
pub const MAX_MAP_RESOLUTION: u32 = 16384;

/// This machine's available memory in bytes (Linux: `MemAvailable` in /proc/meminfo; `None`
/// elsewhere).
pub fn available_memory() -> Option<u64> {
    std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    })
}

/// Refuses work that needs `need` bytes when the machine has less available; `what` says what
/// needs it ("reading 8192² maps"). No check where the available memory is unknown.
pub fn check_memory(need: u64, what: &str) -> Result<(), String> {
    match available_memory() {
        Some(avail) if need > avail => {
            let gb = |b: u64| b as f64 / (1u64 << 30) as f64;
            Err(format!(
                "{what} needs about {:.1} GiB of memory, but {:.1} GiB are available",
                gb(need),
                gb(avail)
            ))
        }
        _ => Ok(()),
    }
}

/// Checks a resolution read from a manifest: 1 to [`MAX_MAP_RESOLUTION`].
pub fn check_resolution(resolution: u32) -> Result<(), String> {
    if (1..=MAX_MAP_RESOLUTION).contains(&resolution) {
        Ok(())
    } else {
        Err(format!(
            "resolution {resolution} is out of range: it must be in [1, {MAX_MAP_RESOLUTION}]"
        ))
    }
}

/// Reads `path` whole, refusing it above `max` bytes. `what` names the file in the message
/// ("a scene"). The message says why, and the caller adds the path.
pub fn read_limited(path: &Path, max: u64, what: &str) -> Result<Vec<u8>, String> {
    let file = std::fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".to_string(),
        _ => e.to_string(),
    })?;
    if file.metadata().is_ok_and(|m| m.is_dir()) {
        return Err("it is a directory, not a file".into());
    }
    let mut bytes = Vec::new();
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > max {
        return Err(format!(
            "it is larger than the {} {what} may be",
            human_bytes(max)
        ));
    }
    Ok(bytes)
}

/// [`read_limited`] as UTF-8 text.
pub fn read_text_limited(path: &Path, max: u64, what: &str) -> Result<String, String> {
    String::from_utf8(read_limited(path, max, what)?).map_err(|e| {
        format!(
            "it is not UTF-8 text (byte {})",
            e.utf8_error().valid_up_to()
        )
    })
}

/// `b` bytes in words: "16 MiB", "2 GiB".
pub fn human_bytes(b: u64) -> String {
    if b >= 1 << 30 && b.is_multiple_of(1 << 30) {
        format!("{} GiB", b >> 30)
    } else if b >= 1 << 20 && b.is_multiple_of(1 << 20) {
        format!("{} MiB", b >> 20)
    } else {
        format!("{b} bytes")
    }
}

/// What an OpenEXR file may declare, checked on its headers before its pixels are read.
#[derive(Clone, Copy, Debug)]
pub struct ExrLimits {
    /// The most parts (layers).
    pub parts: usize,
    /// The largest width and height of any part.
    pub width: usize,
    pub height: usize,
    /// The most channels of any part.
    pub channels: usize,
}

impl ExrLimits {
    /// What an image read as a texture, an environment map or a render read back may declare:
    /// 16 parts, [`MAX_IMAGE_SIDE`] a side, 64 channels.
    pub fn image() -> ExrLimits {
        ExrLimits {
            parts: 16,
            width: MAX_IMAGE_SIDE as usize,
            height: MAX_IMAGE_SIDE as usize,
            channels: 64,
        }
    }
}

/// Checks every header of the OpenEXR file in `bytes` against `limits`, reading only the
/// headers; returns the bytes its pixels decode to (32-bit samples). The message names the
/// part and what it declares.
pub fn check_exr_headers(bytes: &[u8], limits: &ExrLimits) -> Result<u64, String> {
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .map_err(|e| format!("the OpenEXR header is truncated or corrupt: {e}"))?;
    if meta.headers.len() > limits.parts {
        return Err(format!(
            "the OpenEXR file declares {} parts, more than the {} expected",
            meta.headers.len(),
            limits.parts
        ));
    }
    let mut decoded = 0u64;
    for (k, h) in meta.headers.iter().enumerate() {
        let name = h
            .own_attributes
            .layer_name
            .as_ref()
            .map_or_else(|| format!("part {k}"), |n| format!("part {n}"));
        if h.deep {
            return Err(format!("{name} holds deep data, which no clothc file has"));
        }
        let (w, hh) = (h.layer_size.0, h.layer_size.1);
        if w > limits.width || hh > limits.height {
            return Err(format!(
                "{name} declares {w}×{hh} pixels (its dataWindow), more than the {}×{} expected: the header is corrupt or the file is not the one expected",
                limits.width, limits.height
            ));
        }
        if h.channels.list.len() > limits.channels {
            return Err(format!(
                "{name} declares {} channels, more than the {} expected",
                h.channels.list.len(),
                limits.channels
            ));
        }
        // A tile far larger than the image (a fuzzed header had 16 M × 64) makes the decoder
        // work through a block of that size. Tiles up to 1024 a side are always fine (a small
        // image is often written with 64 × 64 tiles); beyond that, no larger than the image.
        if let exr::meta::BlockDescription::Tiles(t) = &h.blocks {
            let (tw, th) = (t.tile_size.0, t.tile_size.1);
            let fits = |tile: usize, side: usize| tile <= side.max(1).next_power_of_two().max(1024);
            if !fits(tw, w) || !fits(th, hh) {
                return Err(format!(
                    "{name} declares {tw}×{th} pixel tiles, larger than its {w}×{hh} pixels"
                ));
            }
        }
        decoded += (w * hh * h.channels.list.len() * 4) as u64;
    }
    Ok(decoded)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_over_its_limit_is_refused_after_reading_at_most_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.ron");
        std::fs::write(&p, vec![b'x'; 1025]).unwrap();
        let e = read_limited(&p, 1024, "a scene").unwrap_err();
        assert_eq!(e, "it is larger than the 1024 bytes a scene may be");
        assert_eq!(read_limited(&p, 1025, "a scene").unwrap().len(), 1025);
        // A device that never ends.
        let e = read_limited(Path::new("/dev/zero"), 16 << 20, "a scene").unwrap_err();
        assert!(e.contains("16 MiB a scene"), "{e}");
        assert_eq!(
            read_limited(&dir.path().join("none"), 10, "x").unwrap_err(),
            "no such file"
        );
        assert!(read_limited(dir.path(), 10, "x")
            .unwrap_err()
            .contains("directory"));
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert!(read_text_limited(&p, 10, "x")
            .unwrap_err()
            .contains("UTF-8"));
    }

    #[test]
    fn human_bytes_names_whole_units() {
        assert_eq!(human_bytes(16 << 20), "16 MiB");
        assert_eq!(human_bytes(2 << 30), "2 GiB");
        assert_eq!(human_bytes(1000), "1000 bytes");
    }
}
