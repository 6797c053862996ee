//! The film: per-pixel accumulation with a **box filter** (each sample is
//! jittered uniformly inside its pixel and counts only there, weight 1), so a
//! pixel value is the plain mean of its samples and its variance-of-the-mean is
//! exact to report.
//!
//! Outputs:
//! - linear HDR EXR (`R`, `G`, `B`, 32-bit float, zip), optionally with
//!   `variance.R/G/B` (variance of the pixel mean) and `spp` (samples that
//!   counted) channels;
//! - an sRGB 8-bit PNG preview, scaled by `2^exposure` then clamped.
//!
//! Non-finite samples (NaN, ±∞) are counted and dropped; they never reach a
//! pixel. Files are written atomically: a temporary file in the target's
//! directory, renamed over the target.

use crate::error::{Error, Result};
use crate::exact::{Exact, SAMPLE_MAX};
use crate::math::Rgb;
use std::io::Write;
use std::path::Path;

/// Per-pixel sums of the samples and of their squares, exact and order-independent
/// ([`crate::exact`]): the same samples give the same sums however a render is split into
/// pieces and in whatever order those are merged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelAcc {
    pub sum: [Exact; 3],
    pub sum_sq: [Exact; 3],
    pub n: u32,
}

/// A pixel's `f64` sums over the current block of [`crate::exact::BLOCK`] sample indices,
/// added exactly into its [`PixelAcc`] when the block ends.
#[derive(Clone, Copy, Debug, Default)]
pub struct BlockAcc {
    pub sum: [f64; 3],
    pub sum_sq: [f64; 3],
    pub n: u32,
}

impl BlockAcc {
    /// Adds a finite sample (each channel clamped to `±SAMPLE_MAX`).
    #[inline]
    pub fn add(&mut self, c: Rgb) {
        for (i, v) in c.to_array().into_iter().enumerate() {
            let v = v.clamp(-SAMPLE_MAX, SAMPLE_MAX) as f64;
            self.sum[i] += v;
            self.sum_sq[i] += v * v;
        }
        self.n += 1;
    }
}

impl PixelAcc {
    /// Adds a finite sample as a block of its own.
    pub fn add(&mut self, c: Rgb) {
        let mut b = BlockAcc::default();
        b.add(c);
        self.add_block(&b);
    }

    /// Adds a block's sums exactly.
    #[inline]
    pub fn add_block(&mut self, b: &BlockAcc) {
        if b.n == 0 {
            return;
        }
        for i in 0..3 {
            self.sum[i].add(Exact::from_f64(b.sum[i]));
            self.sum_sq[i].add(Exact::from_f64(b.sum_sq[i]));
        }
        self.n += b.n;
    }

    /// Adds another accumulation of the same pixel (other samples of it).
    pub fn merge(&mut self, o: &PixelAcc) {
        for i in 0..3 {
            self.sum[i].add(o.sum[i]);
            self.sum_sq[i].add(o.sum_sq[i]);
        }
        self.n += o.n;
    }

    pub fn mean(&self) -> Rgb {
        if self.n == 0 {
            return Rgb::ZERO;
        }
        let n = self.n as f64;
        let m = |i: usize| (self.sum[i].to_f64() / n) as f32;
        Rgb::new(m(0), m(1), m(2))
    }

    /// Variance of the mean (sample variance / n); 0 with fewer than 2 samples.
    pub fn variance_of_mean(&self) -> Rgb {
        if self.n < 2 {
            return Rgb::ZERO;
        }
        let n = self.n as f64;
        let v = |i: usize| {
            let m = self.sum[i].to_f64() / n;
            (((self.sum_sq[i].to_f64() - n * m * m) / (n - 1.0)).max(0.0) / n) as f32
        };
        Rgb::new(v(0), v(1), v(2))
    }
}

/// A finished image.
#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<PixelAcc>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Self {
        Film {
            width,
            height,
            pixels: vec![PixelAcc::default(); (width * height) as usize],
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> &PixelAcc {
        &self.pixels[(y * self.width + x) as usize]
    }

    pub fn mean_image(&self) -> Vec<Rgb> {
        self.pixels.iter().map(|p| p.mean()).collect()
    }

    /// EXR bytes (see module docs for the channels).
    pub fn exr_bytes(&self, with_variance: bool) -> Result<Vec<u8>, String> {
        use exr::prelude::*;
        let (w, h) = (self.width as usize, self.height as usize);
        let mean = self.mean_image();
        let chan = |name: &str, f: &dyn Fn(usize) -> f32| {
            AnyChannel::new(name, FlatSamples::F32((0..w * h).map(f).collect()))
        };
        let mut list = vec![
            chan("R", &|i| mean[i].x),
            chan("G", &|i| mean[i].y),
            chan("B", &|i| mean[i].z),
        ];
        if with_variance {
            let var: Vec<Rgb> = self.pixels.iter().map(|p| p.variance_of_mean()).collect();
            list.push(chan("variance.R", &|i| var[i].x));
            list.push(chan("variance.G", &|i| var[i].y));
            list.push(chan("variance.B", &|i| var[i].z));
            list.push(chan("spp", &|i| self.pixels[i].n as f32));
        }
        let layer = Layer::new(
            (w, h),
            LayerAttributes::named("clothc"),
            Encoding::SMALL_LOSSLESS,
            AnyChannels::sort(list.into()),
        );
        let mut buf = std::io::Cursor::new(Vec::new());
        Image::from_layer(layer)
            .write()
            .to_buffered(&mut buf)
            .map_err(|e| e.to_string())?;
        Ok(buf.into_inner())
    }

    /// 8-bit sRGB pixels after `2^exposure` scaling.
    pub fn srgb8(&self, exposure: f32) -> Vec<u8> {
        let k = exposure.exp2();
        let enc = |c: f32| srgb8(c * k);
        self.mean_image()
            .iter()
            .flat_map(|c| [enc(c.x), enc(c.y), enc(c.z)])
            .collect()
    }

    pub fn png_bytes(&self, exposure: f32) -> Result<Vec<u8>, String> {
        use image::ImageEncoder;
        let mut buf = Vec::new();
        image::codecs::png::PngEncoder::new(&mut buf)
            .write_image(
                &self.srgb8(exposure),
                self.width,
                self.height,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| e.to_string())?;
        Ok(buf)
    }

    pub fn write_exr(&self, path: &Path, with_variance: bool) -> Result<()> {
        let bytes = self.exr_bytes(with_variance).map_err(|msg| Error::Output {
            path: path.to_owned(),
            msg,
        })?;
        write_atomic(path, &bytes)
    }

    pub fn write_png(&self, path: &Path, exposure: f32) -> Result<()> {
        let bytes = self.png_bytes(exposure).map_err(|msg| Error::Output {
            path: path.to_owned(),
            msg,
        })?;
        write_atomic(path, &bytes)
    }
}

/// Writes `bytes` to a temporary file next to `path`, then renames it over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let err = |msg: String| Error::Output {
        path: path.to_owned(),
        msg,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
    remove_dead_temporaries(dir);
    let prefix = format!(".clothc-{}-", std::process::id());
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(".tmp");
    // tempfile's default 0600 is right for secrets, not for images.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let mut tmp = b.tempfile_in(dir).map_err(|e| err(e.to_string()))?;
    tmp.write_all(bytes).map_err(|e| err(e.to_string()))?;
    tmp.as_file().sync_all().map_err(|e| err(e.to_string()))?;
    tmp.persist(path).map_err(|e| err(e.error.to_string()))?;
    Ok(())
}

/// Removes `.clothc-PID-*.tmp` files that writers killed mid-write left in `dir` (Linux: their
/// process is gone; elsewhere nothing is removed). Nothing ever reads them; this keeps them
/// from piling up.
fn remove_dead_temporaries(dir: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(rest) = name.strip_prefix(".clothc-") else {
            continue;
        };
        if !name.ends_with(".tmp") {
            continue;
        }
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// A linear value as an 8-bit sRGB code (clamped to `[0, 1]` first).
pub fn srgb8(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Reads an EXR written by [`Film::exr_bytes`]: `(width, height, mean, variance)`;
/// variance is `None` without the variance channels.
#[allow(clippy::type_complexity)]
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<Rgb>, Option<Vec<Rgb>>), String> {
    use clothc_bundle::limits::{
        check_exr_headers, check_memory, read_limited, ExrLimits, MAX_IMAGE_FILE_BYTES,
    };
    use exr::prelude::*;
    let bytes = read_limited(path, MAX_IMAGE_FILE_BYTES, "an image")?;
    let decoded = check_exr_headers(&bytes, &ExrLimits::image())?;
    check_memory(2 * decoded, "reading the image")?;
    let img = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| e.to_string())?;
    let layer = &img.layer_data;
    let (w, h) = (layer.size.0, layer.size.1);
    let get = |name: &str| -> Option<Vec<f32>> {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .map(|c| c.sample_data.values_as_f32().collect())
    };
    let rgb = |p: &str| -> Option<Vec<Rgb>> {
        let (r, g, b) = (
            get(&format!("{p}R"))?,
            get(&format!("{p}G"))?,
            get(&format!("{p}B"))?,
        );
        Some((0..w * h).map(|i| Rgb::new(r[i], g[i], b[i])).collect())
    };
    let mean = rgb("").ok_or("no R, G, B channels")?;
    Ok((w as u32, h as u32, mean, rgb("variance.")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accumulates_mean_and_variance() {
        let mut p = PixelAcc::default();
        for v in [1.0, 2.0, 3.0, 4.0] {
            p.add(Rgb::splat(v));
        }
        assert_eq!(p.mean(), Rgb::splat(2.5));
        // sample variance 5/3, of the mean 5/12.
        assert!((p.variance_of_mean().x - 5.0 / 12.0).abs() < 1e-6);
    }

    #[test]
    fn exr_round_trip_and_png() {
        let dir = tempfile::tempdir().unwrap();
        let mut f = Film::new(3, 2);
        f.pixels[1].add(Rgb::new(1.0, 2.0, 3.0));
        f.pixels[1].add(Rgb::new(3.0, 2.0, 1.0));
        let p = dir.path().join("sub/a.exr");
        f.write_exr(&p, true).unwrap();
        let (w, h, mean, var) = read_exr(&p).unwrap();
        assert_eq!((w, h), (3, 2));
        assert_eq!(mean[1], Rgb::new(2.0, 2.0, 2.0));
        assert!((var.unwrap()[1].x - 1.0).abs() < 1e-6);
        f.write_png(&dir.path().join("a.png"), 0.0).unwrap();
        let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("sub"))
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .ends_with(".tmp")
            })
            .collect();
        assert!(leftovers.is_empty());
    }

    #[test]
    fn a_write_removes_the_temporaries_of_dead_writers_only() {
        let dir = tempfile::tempdir().unwrap();
        // No process has pid 4194305 (above Linux's pid_max limit 2^22).
        let dead = dir.path().join(".clothc-4194305-abc.tmp");
        let alive = dir
            .path()
            .join(format!(".clothc-{}-xyz.tmp", std::process::id()));
        let other = dir.path().join(".clothc-notapid.tmp");
        for p in [&dead, &alive, &other] {
            std::fs::write(p, b"x").unwrap();
        }
        write_atomic(&dir.path().join("a.txt"), b"hello").unwrap();
        assert_eq!(std::fs::read(dir.path().join("a.txt")).unwrap(), b"hello");
        if Path::new("/proc/self").exists() {
            assert!(!dead.exists(), "a dead writer's temporary stayed");
        }
        assert!(alive.exists() && other.exists());
    }
}
