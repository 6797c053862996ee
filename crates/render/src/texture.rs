//! Textures: a constant RGB or an image looked up by UV with bilinear filtering
//! and repeat wrapping. `v = 0` is the bottom row of the image (pbrt-v4 and
//! Mitsuba 3 agree). PNG/8-bit images are decoded from sRGB to linear; EXR is
//! read as linear.

use crate::math::Rgb;
use glam::Vec2;
use std::path::Path;
use std::sync::Arc;

/// A linear RGB raster, row 0 at the top.
#[derive(Debug, Clone)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<Rgb>,
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl RgbImage {
    /// Loads PNG/JPEG (sRGB) or EXR/HDR (linear) by extension, within the image limits of
    /// [`clothc_bundle::limits`]: the file's bytes, each side and the decoder's memory,
    /// checked before the pixels are decoded.
    pub fn load(path: &Path) -> Result<RgbImage, String> {
        use clothc_bundle::limits::{
            check_exr_headers, check_memory, human_bytes, read_limited, ExrLimits,
            MAX_IMAGE_DECODED_BYTES, MAX_IMAGE_FILE_BYTES, MAX_IMAGE_SIDE,
        };
        let format = image::ImageFormat::from_path(path).map_err(|e| e.to_string())?;
        let bytes = read_limited(path, MAX_IMAGE_FILE_BYTES, "an image")?;
        // The image crate's EXR decoder allocates what the header says before its limits
        // apply (a fuzzed header asked for 473 GB): check the headers first.
        if format == image::ImageFormat::OpenExr {
            let decoded = check_exr_headers(&bytes, &ExrLimits::image())?;
            if decoded > MAX_IMAGE_DECODED_BYTES {
                return Err(format!(
                    "the image would decode to {decoded} bytes, more than the {} an image may take",
                    human_bytes(MAX_IMAGE_DECODED_BYTES)
                ));
            }
            check_memory(2 * decoded, "decoding the image")?;
        }
        let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_IMAGE_SIDE);
        limits.max_image_height = Some(MAX_IMAGE_SIDE);
        limits.max_alloc = Some(MAX_IMAGE_DECODED_BYTES);
        reader.limits(limits);
        let img = reader.decode().map_err(|e| e.to_string())?;
        let linear_input = matches!(
            path.extension()
                .and_then(|e| e.to_str())
                .map(|e| e.to_ascii_lowercase())
                .as_deref(),
            Some("exr") | Some("hdr")
        );
        let rgb = img.to_rgb32f();
        let (width, height) = rgb.dimensions();
        if width == 0 || height == 0 {
            return Err("the image is empty".into());
        }
        let data = rgb
            .pixels()
            .map(|p| {
                let c = Rgb::new(p.0[0], p.0[1], p.0[2]);
                if linear_input {
                    c
                } else {
                    Rgb::new(
                        srgb_to_linear(c.x),
                        srgb_to_linear(c.y),
                        srgb_to_linear(c.z),
                    )
                }
            })
            .collect();
        Ok(RgbImage {
            width,
            height,
            data,
        })
    }

    #[inline]
    pub fn texel(&self, x: i64, y: i64) -> Rgb {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.rem_euclid(self.height as i64) as usize;
        self.data[y * self.width as usize + x]
    }

    /// Bilinear lookup at `uv` with repeat wrapping, `v` up.
    pub fn bilinear(&self, uv: Vec2) -> Rgb {
        let x = uv.x * self.width as f32 - 0.5;
        let y = (1.0 - uv.y) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let a = self.texel(xi, yi) * (1.0 - fx) + self.texel(xi + 1, yi) * fx;
        let b = self.texel(xi, yi + 1) * (1.0 - fx) + self.texel(xi + 1, yi + 1) * fx;
        a * (1.0 - fy) + b * fy
    }
}

/// A spatially varying RGB value.
#[derive(Debug, Clone)]
pub enum Texture {
    Constant(Rgb),
    Image {
        image: Arc<RgbImage>,
        scale: Rgb,
        uv_scale: Vec2,
    },
}

impl Texture {
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Image {
                image,
                scale,
                uv_scale,
            } => image.bilinear(uv * *uv_scale) * *scale,
        }
    }

    /// Largest value any lookup can return (per channel).
    pub fn max_value(&self) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Image { image, scale, .. } => {
                image.data.iter().fold(Rgb::ZERO, |m, c| m.max(*c)) * *scale
            }
        }
    }

    pub fn min_value(&self) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Image { image, scale, .. } => {
                image
                    .data
                    .iter()
                    .fold(Rgb::splat(f32::INFINITY), |m, c| m.min(*c))
                    * *scale
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_repeat_and_v_up() {
        // 2x1 image: left red, right green; 1x2: top white, bottom black.
        let img = RgbImage {
            width: 1,
            height: 2,
            data: vec![Rgb::ONE, Rgb::ZERO],
        };
        assert_eq!(img.bilinear(Vec2::new(0.5, 0.75)), Rgb::ONE);
        assert_eq!(img.bilinear(Vec2::new(0.5, 0.25)), Rgb::ZERO);
        assert_eq!(img.bilinear(Vec2::new(3.5, 1.25)), Rgb::ZERO);
        let img = RgbImage {
            width: 2,
            height: 1,
            data: vec![Rgb::X, Rgb::Y],
        };
        let c = img.bilinear(Vec2::new(0.5, 0.5));
        assert!((c - Rgb::new(0.5, 0.5, 0.0)).length() < 1e-6);
    }
}
