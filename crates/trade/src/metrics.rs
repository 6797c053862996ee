//! Errors of a setting's images against the reference's, with the noise of both taken out.
//!
//! Each side is rendered twice with different seeds: `A₁, A₂` (the setting) and `R₁, R₂`
//! (the reference), and compared as the means `Ā = (A₁ + A₂)/2`, `R̄ = (R₁ + R₂)/2`. Per pixel
//! and channel, `E[(Ā − R̄)²] = b² + Var Ā + Var R̄` with `b` the bias, and `(A₁ − A₂)²/4` is
//! an unbiased estimate of `Var Ā` (likewise for `R`), so
//!
//! ```text
//! bias² = Σ [(Ā − R̄)² − (A₁ − A₂)²/4 − (R₁ − R₂)²/4] / n,   rel_rmse = √max(bias², 0) / rms(R̄)
//! ```
//!
//! is the relative RMSE the setting would have without noise (`rms(R̄)` the root mean square of
//! the reference). `noisy_rel_rmse` is the plain `rms(Ā − R̄) / rms(R̄)`, `noise_rel` the
//! setting's own noise `√(Σ (A₁ − A₂)²/4 / n) / rms(R̄)` (at its spp, one image). The mean
//! error per channel is `(mean Ā − mean R̄) / mean R̄`. FLIP (NVIDIA's ꟻLIP, LDR, through
//! `nv-flip`) compares `Ā` against `R̄` as 8-bit sRGB at exposure 0, at the default 67 pixels
//! per degree; it is 0 for identical images and at most 1.

use clothc_render::math::Rgb;

/// One image: `width × height` linear RGB pixels.
#[derive(Clone, Debug)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Rgb>,
}

impl Image {
    pub fn read(path: &std::path::Path) -> Result<Image, String> {
        let (width, height, pixels, _) =
            clothc_render::film::read_exr(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Image {
            width,
            height,
            pixels,
        })
    }

    fn srgb8(&self) -> Vec<u8> {
        use clothc_render::film::srgb8;
        self.pixels
            .iter()
            .flat_map(|c| [srgb8(c.x), srgb8(c.y), srgb8(c.z)])
            .collect()
    }
}

/// The errors of one setting (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Errors {
    pub rel_rmse: f64,
    /// `rel_rmse` of the 4 × 4-pixel block means: the error of the appearance at a scale where
    /// a sub-pixel shift (the explicit surface's parallax) does not count.
    pub rel_rmse_4x: f64,
    pub noisy_rel_rmse: f64,
    pub noise_rel: f64,
    pub mean_rel: [f64; 3],
    pub flip: f64,
}

/// The errors of the setting's two renders `a` against the reference's two `r`. All four
/// must have the same size.
pub fn errors(a: [&Image; 2], r: [&Image; 2]) -> Result<Errors, String> {
    let (w, h) = (r[0].width, r[0].height);
    if [a[0], a[1], r[1]]
        .iter()
        .any(|i| (i.width, i.height) != (w, h))
    {
        return Err("the setting's and the reference's images differ in size".into());
    }
    let n = (w * h) as usize;
    let mean = |x: &Image, y: &Image| -> Vec<Rgb> {
        x.pixels
            .iter()
            .zip(&y.pixels)
            .map(|(p, q)| (*p + *q) * 0.5)
            .collect()
    };
    let (am, rm) = (mean(a[0], a[1]), mean(r[0], r[1]));
    let (mut d2, mut va, mut vr, mut ref2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut sa, mut sr) = ([0.0f64; 3], [0.0f64; 3]);
    for k in 0..n {
        for c in 0..3 {
            let (x, y) = (am[k][c] as f64, rm[k][c] as f64);
            d2 += (x - y) * (x - y);
            let da = (a[0].pixels[k][c] - a[1].pixels[k][c]) as f64;
            let dr = (r[0].pixels[k][c] - r[1].pixels[k][c]) as f64;
            va += da * da / 4.0;
            vr += dr * dr / 4.0;
            ref2 += y * y;
            sa[c] += x;
            sr[c] += y;
        }
    }
    let m = (3 * n) as f64;
    let rms_ref = (ref2 / m).sqrt().max(1e-30);
    let bias2 = (d2 - va - vr) / m;
    let mut mean_rel = [0.0; 3];
    for c in 0..3 {
        mean_rel[c] = if sr[c] > 0.0 {
            (sa[c] - sr[c]) / sr[c]
        } else {
            0.0
        };
    }
    let rel_rmse_4x = if w >= 8 && h >= 8 {
        let b = |i: &Image| block_means(i, 4);
        errors_noise_free([&b(a[0]), &b(a[1])], [&b(r[0]), &b(r[1])])
    } else {
        bias2.max(0.0).sqrt() / rms_ref
    };
    let flip_map = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, &image_srgb(&rm, w, h)),
        nv_flip::FlipImageRgb8::with_data(w, h, &image_srgb(&am, w, h)),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let flip = nv_flip::FlipPool::from_image(&flip_map).mean() as f64;
    Ok(Errors {
        rel_rmse: bias2.max(0.0).sqrt() / rms_ref,
        rel_rmse_4x,
        noisy_rel_rmse: (d2 / m).sqrt() / rms_ref,
        noise_rel: (va / m).sqrt() / rms_ref,
        mean_rel,
        flip,
    })
}

/// The noise-free relative RMSE of the module docs (same-size images).
fn errors_noise_free(a: [&Image; 2], r: [&Image; 2]) -> f64 {
    let (mut d2, mut v, mut ref2) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..r[0].pixels.len() {
        for c in 0..3 {
            let (a1, a2) = (a[0].pixels[k][c] as f64, a[1].pixels[k][c] as f64);
            let (r1, r2) = (r[0].pixels[k][c] as f64, r[1].pixels[k][c] as f64);
            let d = 0.5 * (a1 + a2) - 0.5 * (r1 + r2);
            d2 += d * d;
            v += (a1 - a2) * (a1 - a2) / 4.0 + (r1 - r2) * (r1 - r2) / 4.0;
            ref2 += 0.25 * (r1 + r2) * (r1 + r2);
        }
    }
    ((d2 - v).max(0.0) / ref2.max(1e-30)).sqrt()
}

/// The means of `k × k` pixel blocks (a partial block at the edges is dropped).
fn block_means(i: &Image, k: u32) -> Image {
    let (w, h) = (i.width / k, i.height / k);
    let mut pixels = vec![Rgb::ZERO; (w * h) as usize];
    for y in 0..h * k {
        for x in 0..w * k {
            pixels[((y / k) * w + x / k) as usize] += i.pixels[(y * i.width + x) as usize];
        }
    }
    for p in &mut pixels {
        *p /= (k * k) as f32;
    }
    Image {
        width: w,
        height: h,
        pixels,
    }
}

fn image_srgb(p: &[Rgb], w: u32, h: u32) -> Vec<u8> {
    Image {
        width: w,
        height: h,
        pixels: p.to_vec(),
    }
    .srgb8()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(f: impl Fn(usize) -> f32) -> Image {
        Image {
            width: 64,
            height: 64,
            pixels: (0..4096).map(|k| Rgb::splat(f(k))).collect(),
        }
    }

    #[test]
    fn noise_is_taken_out_and_bias_remains() {
        // Deterministic "noise": ±0.05 from a hash, independent between the four images.
        let noise = |seed: usize| {
            move |k: usize| {
                // splitmix64 of (k, seed).
                let mut z = (k as u64 + 1) * 0x9e37_79b9_7f4a_7c15 + seed as u64 * 0xbf58_476d;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                z ^= z >> 31;
                0.5 + if z & 1 == 0 { 0.05 } else { -0.05 }
            }
        };
        let r = [img(noise(0)), img(noise(1))];
        let same = [img(noise(2)), img(noise(3))];
        let e = errors([&same[0], &same[1]], [&r[0], &r[1]]).unwrap();
        assert!(e.noisy_rel_rmse > 0.05, "{e:?}");
        assert!(e.rel_rmse < 0.02, "noise removed: {e:?}");
        // A 10 % bias stays.
        let biased = [img(|k| 1.1 * noise(2)(k)), img(|k| 1.1 * noise(3)(k))];
        let e = errors([&biased[0], &biased[1]], [&r[0], &r[1]]).unwrap();
        assert!((e.rel_rmse - 0.1).abs() < 0.02, "{e:?}");
        // The two noise draws differ in mean by about 0.05 / √4096 / 0.5 ≈ 0.2 %.
        assert!((e.mean_rel[0] - 0.1).abs() < 6e-3, "{e:?}");
        assert!(e.flip > 0.0);
        let e = errors([&r[0], &r[1]], [&r[0], &r[1]]).unwrap();
        assert_eq!((e.rel_rmse, e.flip), (0.0, 0.0));
    }
}
