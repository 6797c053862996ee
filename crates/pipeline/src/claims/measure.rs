//! The image measures behind the figure claims ([`super`]): pure functions of linear images
//! and pixel masks, so each can be tested on synthetic images.
//!
//! Noise: a measure that would be biased by Monte Carlo noise (a variance) is taken as the
//! covariance of two renders with different seeds, whose noise is independent, so it
//! estimates the noise-free image's value.

/// A linear RGB image, row 0 at the top.
#[derive(Clone, Debug)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[f64; 3]>,
}

impl Image {
    /// Reads an `image.exr` the renderer wrote.
    pub fn read(path: &std::path::Path) -> Result<Image, String> {
        let (w, h, px, _) =
            clothc_render::film::read_exr(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Image {
            width: w as usize,
            height: h as usize,
            rgb: px
                .iter()
                .map(|c| [c.x as f64, c.y as f64, c.z as f64])
                .collect(),
        })
    }

    /// Rec. 709 luminance per pixel.
    pub fn luminance(&self) -> Vec<f64> {
        self.rgb.iter().map(|c| lum(*c)).collect()
    }

    /// A grey image of each pixel's colour along `e` (`rgb · e`), whose luminance is that.
    pub fn channel(&self, e: [f64; 3]) -> Image {
        self.map(|_, c| {
            let v = c[0] * e[0] + c[1] * e[1] + c[2] * e[2];
            [v, v, v]
        })
    }

    /// The per-pixel mean of two images of the same size.
    pub fn mean_with(&self, other: &Image) -> Image {
        self.map(|i, a| {
            let b = other.rgb[i];
            [
                0.5 * (a[0] + b[0]),
                0.5 * (a[1] + b[1]),
                0.5 * (a[2] + b[2]),
            ]
        })
    }

    /// The image of `f(index, rgb)` per pixel.
    fn map(&self, f: impl Fn(usize, [f64; 3]) -> [f64; 3]) -> Image {
        Image {
            width: self.width,
            height: self.height,
            rgb: self.rgb.iter().enumerate().map(|(i, &c)| f(i, c)).collect(),
        }
    }
}

/// Rec. 709 luminance.
pub fn lum(c: [f64; 3]) -> f64 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Chromaticity `rgb / (r + g + b)` (a third each for black).
pub fn chroma(c: [f64; 3]) -> [f64; 3] {
    let s = c[0] + c[1] + c[2];
    if s > 0.0 {
        [c[0] / s, c[1] / s, c[2] / s]
    } else {
        [1.0 / 3.0; 3]
    }
}

/// Mean RGB over the pixels of `mask` (`None` when it is empty).
pub fn mean_rgb(img: &Image, mask: &[bool]) -> Option<[f64; 3]> {
    let mut s = [0.0; 3];
    let mut n = 0usize;
    for (c, _) in img.rgb.iter().zip(mask).filter(|(_, &m)| m) {
        for k in 0..3 {
            s[k] += c[k];
        }
        n += 1;
    }
    (n > 0).then(|| s.map(|v| v / n as f64))
}

/// The mask shrunk by `r` pixels: a pixel stays when every pixel within the
/// `(2r + 1)²` square around it is in the mask (and inside the image).
pub fn erode(mask: &[bool], width: usize, height: usize, r: usize) -> Vec<bool> {
    let sum = integral(width, height, |i| if mask[i] { 1.0 } else { 0.0 });
    let full = ((2 * r + 1) * (2 * r + 1)) as f64;
    (0..width * height)
        .map(|i| {
            let (x, y) = (i % width, i / width);
            x >= r
                && y >= r
                && x + r < width
                && y + r < height
                && box_sum(&sum, width, x - r, y - r, x + r + 1, y + r + 1) == full
        })
        .collect()
}

/// Distance in pixels from `(cx, cy)` to the nearest pixel centre outside `mask` (or the
/// image's edge, whichever is nearer).
pub fn distance_to_edge(mask: &[bool], width: usize, height: usize, cx: f64, cy: f64) -> f64 {
    let mut d = cx.min(cy).min(width as f64 - cx).min(height as f64 - cy);
    for (i, _) in mask.iter().enumerate().filter(|(_, &m)| !m) {
        let (x, y) = ((i % width) as f64 + 0.5, (i / width) as f64 + 0.5);
        d = d.min(((x - cx).powi(2) + (y - cy).powi(2)).sqrt());
    }
    d.max(0.0)
}

/// On-arm against off-arm luminance around a light's image.
#[derive(Clone, Copy, Debug)]
pub struct Arms {
    /// Mean luminance of the pixels within [`ARM_HALF_WIDTH_DEG`] of the arm directions.
    pub on: f64,
    /// Mean luminance of the pixels as close to the bisectors between them.
    pub off: f64,
    pub ratio: f64,
    pub pixels: usize,
}

/// [`arms`] clips luminance at this multiple of the ring's median.
pub const FIREFLY_CLIP: f64 = 5.0;

/// Half-width of the angular sectors [`arms`] compares.
pub const ARM_HALF_WIDTH_DEG: f64 = 10.0;

/// Compares the luminance along two image directions (`dirs`, angles in radians of the arms
/// through the light, each taken both ways) with the luminance along the bisectors between
/// them, over the ring `r0 ≤ |x − centre| < r1` restricted to `mask`: the same distances from
/// the light on and off the arms. Means over opposite sectors, so that a smooth gradient
/// across the ring cancels; of luminances clipped at [`FIREFLY_CLIP`] × the ring's median,
/// so that a few fireflies of a low-sample render cannot make or hide an arm. `None` when
/// a sector holds no pixel.
pub fn arms(
    img: &Image,
    mask: &[bool],
    centre: (f64, f64),
    dirs: [f64; 2],
    r0: f64,
    r1: f64,
) -> Option<Arms> {
    let half = ARM_HALF_WIDTH_DEG.to_radians();
    let pi = std::f64::consts::PI;
    // Angular distance modulo π (a line through the light).
    let dist = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(pi);
        d.min(pi - d)
    };
    let bis = {
        // The bisector of the two lines (modulo π), and the one perpendicular to it.
        let (a, b) = (dirs[0].rem_euclid(pi), dirs[1].rem_euclid(pi));
        let m = if (a - b).abs() > 0.5 * pi {
            0.5 * (a + b) + 0.5 * pi
        } else {
            0.5 * (a + b)
        };
        [m, m + 0.5 * pi]
    };
    let (mut on, mut off, mut all) = (Vec::new(), Vec::new(), Vec::new());
    for (i, c) in img.rgb.iter().enumerate() {
        if !mask[i] {
            continue;
        }
        let dx = (i % img.width) as f64 + 0.5 - centre.0;
        let dy = (i / img.width) as f64 + 0.5 - centre.1;
        let r = (dx * dx + dy * dy).sqrt();
        if r < r0 || r >= r1 {
            continue;
        }
        let phi = dy.atan2(dx);
        let l = lum(*c);
        all.push(l);
        if dirs.iter().any(|&d| dist(phi, d) < half) {
            on.push(l);
        } else if bis.iter().any(|&d| dist(phi, d) < half) {
            off.push(l);
        }
    }
    if on.is_empty() || off.is_empty() {
        return None;
    }
    let pixels = on.len() + off.len();
    let cap = FIREFLY_CLIP * median(all)?;
    let mean = |v: &[f64]| v.iter().map(|&x| x.min(cap)).sum::<f64>() / v.len() as f64;
    let (on, off) = (mean(&on), mean(&off));
    Some(Arms {
        on,
        off,
        ratio: if off > 0.0 { on / off } else { f64::INFINITY },
        pixels,
    })
}

/// The median (the mean of the two middle values for an even count); `None` when empty.
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The fine-scale contrast of two renders of one view over `region`: the luminance minus its
/// mean over the `(2r + 1)²` box around each pixel (a high-pass that keeps every spatial
/// frequency above about `1 / (2r + 1)` cycles per pixel), as the covariance of the two
/// high-passed images over the region, divided by the product of their mean luminances.
/// Its square root is the relative RMS contrast of the noise-free image at scales finer
/// than the box. Only region pixels whose whole box lies in `support` count, so nothing
/// outside the surface measured (background, silhouette) enters the box. `None` when no
/// pixel qualifies.
pub fn fine_contrast(
    a: &Image,
    b: &Image,
    support: &[bool],
    region: &[bool],
    r: usize,
) -> Option<f64> {
    let f = fine_covariance(a, b, support, region, r)?;
    Some(if f.mean_a > 0.0 && f.mean_b > 0.0 {
        f.cov / (f.mean_a * f.mean_b)
    } else {
        0.0
    })
}

/// What [`fine_covariance`] measures: the high-passed images' covariance per pixel and the
/// two images' mean luminance, over the pixels counted.
#[derive(Clone, Copy, Debug)]
pub struct FineCovariance {
    pub cov: f64,
    pub mean_a: f64,
    pub mean_b: f64,
    pub pixels: usize,
}

/// The covariance behind [`fine_contrast`], not yet made relative.
pub fn fine_covariance(
    a: &Image,
    b: &Image,
    support: &[bool],
    region: &[bool],
    r: usize,
) -> Option<FineCovariance> {
    let (w, h) = (a.width, a.height);
    let inside = erode(support, w, h, r);
    let la = a.luminance();
    let lb = b.luminance();
    let sa = integral(w, h, |i| la[i]);
    let sb = integral(w, h, |i| lb[i]);
    let area = ((2 * r + 1) * (2 * r + 1)) as f64;
    let (mut cov, mut ma, mut mb, mut n) = (0.0, 0.0, 0.0, 0usize);
    for i in 0..w * h {
        if !(inside[i] && region[i]) {
            continue;
        }
        let (x, y) = (i % w, i / w);
        let (x0, y0, x1, y1) = (x - r, y - r, x + r + 1, y + r + 1);
        let ha = la[i] - box_sum(&sa, w, x0, y0, x1, y1) / area;
        let hb = lb[i] - box_sum(&sb, w, x0, y0, x1, y1) / area;
        cov += ha * hb;
        ma += la[i];
        mb += lb[i];
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let k = n as f64;
    Some(FineCovariance {
        cov: cov / k,
        mean_a: ma / k,
        mean_b: mb / k,
        pixels: n,
    })
}

/// The contrast of two renders of one view in a band of spatial frequencies: over the
/// `n × n` patch centred at `centre`, the luminance relative to its mean, Hann-windowed,
/// and the cross-power spectrum of the two renders summed over the frequencies
/// `f_lo ≤ |f| ≤ f_hi` (cycles per pixel), divided by the window's energy: the variance the
/// noise-free image's relative luminance has in that band (its square root an RMS
/// contrast). `None` when the patch leaves the image or `support`, or is dark.
pub fn band_power(
    a: &Image,
    b: &Image,
    support: &[bool],
    centre: (usize, usize),
    n: usize,
    f_lo: f64,
    f_hi: f64,
) -> Option<f64> {
    let (w, h) = (a.width, a.height);
    if !patch_fits(support, w, h, centre, n) {
        return None;
    }
    let (x0, y0) = (centre.0 - n / 2, centre.1 - n / 2);
    let idx = |x: usize, y: usize| (y0 + y) * w + x0 + x;
    let hann: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * (i as f64 + 0.5) / n as f64).cos())
        .collect();
    let spectrum = |img: &Image| -> Option<Vec<(f64, f64)>> {
        let l: Vec<f64> = (0..n * n)
            .map(|k| lum(img.rgb[idx(k % n, k / n)]))
            .collect();
        let mean = l.iter().sum::<f64>() / (n * n) as f64;
        if mean <= 0.0 {
            return None;
        }
        let x: Vec<(f64, f64)> = (0..n * n)
            .map(|k| ((l[k] / mean - 1.0) * hann[k % n] * hann[k / n], 0.0))
            .collect();
        Some(dft2(&x, n))
    };
    let (fa, fb) = (spectrum(a)?, spectrum(b)?);
    let freq = |k: usize| {
        let k = if k > n / 2 {
            k as f64 - n as f64
        } else {
            k as f64
        };
        k / n as f64
    };
    let mut p = 0.0;
    for ky in 0..n {
        for kx in 0..n {
            let f = freq(kx).hypot(freq(ky));
            if f >= f_lo && f <= f_hi {
                let (x, y) = (fa[ky * n + kx], fb[ky * n + kx]);
                p += x.0 * y.0 + x.1 * y.1;
            }
        }
    }
    let energy: f64 = hann.iter().map(|v| v * v).sum::<f64>().powi(2);
    Some(p / ((n * n) as f64 * energy))
}

/// Whether the `n × n` patch centred at `centre` (at least 4 px) lies in the `width × height`
/// image and wholly in `support`: where [`band_power`] can measure.
pub fn patch_fits(
    support: &[bool],
    width: usize,
    height: usize,
    centre: (usize, usize),
    n: usize,
) -> bool {
    let (Some(x0), Some(y0)) = (centre.0.checked_sub(n / 2), centre.1.checked_sub(n / 2)) else {
        return false;
    };
    n >= 4
        && x0 + n <= width
        && y0 + n <= height
        && (0..n * n).all(|k| support[(y0 + k / n) * width + x0 + k % n])
}

/// The 2-D discrete Fourier transform of an `n × n` complex array (rows, then columns; a
/// direct O(n³) transform, ample for the patches measured here).
fn dft2(x: &[(f64, f64)], n: usize) -> Vec<(f64, f64)> {
    let tw: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let a = -2.0 * std::f64::consts::PI * k as f64 / n as f64;
            (a.cos(), a.sin())
        })
        .collect();
    let line = |get: &dyn Fn(usize) -> (f64, f64)| -> Vec<(f64, f64)> {
        (0..n)
            .map(|k| {
                let mut s = (0.0, 0.0);
                for j in 0..n {
                    let (v, t) = (get(j), tw[(j * k) % n]);
                    s.0 += v.0 * t.0 - v.1 * t.1;
                    s.1 += v.0 * t.1 + v.1 * t.0;
                }
                s
            })
            .collect()
    };
    let mut rows = vec![(0.0, 0.0); n * n];
    for y in 0..n {
        let r = line(&|j| x[y * n + j]);
        rows[y * n..(y + 1) * n].copy_from_slice(&r);
    }
    let mut out = vec![(0.0, 0.0); n * n];
    for xx in 0..n {
        let c = line(&|j| rows[j * n + xx]);
        for (y, v) in c.into_iter().enumerate() {
            out[y * n + xx] = v;
        }
    }
    out
}

/// The mean of `values` (an image `width` wide) over the `(2r + 1)²` box around each pixel,
/// the box clipped to the image.
pub fn box_mean(values: &[f64], width: usize, height: usize, r: usize) -> Vec<f64> {
    let s = integral(width, height, |i| values[i]);
    (0..width * height)
        .map(|i| {
            let (x, y) = (i % width, i / width);
            let (x0, y0) = (x.saturating_sub(r), y.saturating_sub(r));
            let (x1, y1) = ((x + r + 1).min(width), (y + r + 1).min(height));
            box_sum(&s, width, x0, y0, x1, y1) / ((x1 - x0) * (y1 - y0)) as f64
        })
        .collect()
}

/// The `q`-quantile (`0 ≤ q ≤ 1`, nearest rank) of the values where `mask` is set.
pub fn quantile(values: &[f64], mask: &[bool], q: f64) -> Option<f64> {
    let mut v: Vec<f64> = values
        .iter()
        .zip(mask)
        .filter(|(_, &m)| m)
        .map(|(&x, _)| x)
        .collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let k = ((q.clamp(0.0, 1.0) * (v.len() - 1) as f64).round()) as usize;
    Some(v[k])
}

/// Summed-area table with a zero first row and column: `(width + 1) × (height + 1)`.
fn integral(width: usize, height: usize, f: impl Fn(usize) -> f64) -> Vec<f64> {
    let w1 = width + 1;
    let mut s = vec![0.0; w1 * (height + 1)];
    for y in 0..height {
        let mut row = 0.0;
        for x in 0..width {
            row += f(y * width + x);
            s[(y + 1) * w1 + x + 1] = s[y * w1 + x + 1] + row;
        }
    }
    s
}

/// Sum over `[x0, x1) × [y0, y1)` from an [`integral`] table of an image `width` wide.
fn box_sum(s: &[f64], width: usize, x0: usize, y0: usize, x1: usize, y1: usize) -> f64 {
    let w1 = width + 1;
    s[y1 * w1 + x1] - s[y0 * w1 + x1] - s[y1 * w1 + x0] + s[y0 * w1 + x0]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: usize, h: usize, f: impl Fn(f64, f64) -> f64) -> Image {
        Image {
            width: w,
            height: h,
            rgb: (0..w * h)
                .map(|i| {
                    let v = f((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                    [v, v, v]
                })
                .collect(),
        }
    }

    /// A cross of luminance 3 on 1 along x and y through (32, 32).
    fn cross(x: f64, y: f64) -> f64 {
        if (x - 32.0).abs() < 4.0 || (y - 32.0).abs() < 4.0 {
            3.0
        } else {
            1.0
        }
    }

    /// The arms of `img` along x and y (or `dirs`) through (32, 32), ring 4–30 px.
    fn arms_xy(img: &Image, mask: &[bool], dirs: Option<[f64; 2]>) -> Option<Arms> {
        let d = dirs.unwrap_or([0.0, 0.5 * std::f64::consts::PI]);
        arms(img, mask, (32.0, 32.0), d, 4.0, 30.0)
    }

    #[test]
    fn arms_find_a_cross_along_its_directions_only() {
        let img = image(64, 64, cross);
        let all = vec![true; 64 * 64];
        let on = arms_xy(&img, &all, None).unwrap();
        assert!(on.ratio > 1.5, "{on:?}");
        // Asked along the diagonals, the same cross is off-arm.
        let q = 0.25 * std::f64::consts::PI;
        let diag = arms_xy(&img, &all, Some([q, 3.0 * q])).unwrap();
        assert!(diag.ratio < 0.7, "{diag:?}");
        // A uniform image has no arms.
        let f = arms_xy(&image(64, 64, |_, _| 2.0), &all, Some([0.0, 1.0])).unwrap();
        assert!((f.ratio - 1.0).abs() < 1e-12);
        // A linear gradient across the ring cancels between opposite sectors.
        let grad = image(64, 64, |x, y| 1.0 + 0.02 * x + 0.01 * y);
        let g = arms_xy(&grad, &all, None).unwrap();
        assert!((g.ratio - 1.0).abs() < 0.01, "{g:?}");
        // A few fireflies off the arms are clipped, not taken for the cross's absence.
        let mut spots = img.clone();
        for k in 0..6 {
            spots.rgb[(20 + k) * 64 + 20 + k] = [1e4; 3];
        }
        let s = arms_xy(&spots, &all, None).unwrap();
        assert!(s.ratio > 1.3, "{s:?}");
        // Outside the mask nothing counts.
        assert!(arms_xy(&img, &vec![false; 64 * 64], None).is_none());
    }

    #[test]
    fn fine_contrast_sees_texture_not_gradients_or_independent_noise() {
        let all = vec![true; 96 * 96];
        // A smooth gradient has almost no fine contrast.
        let grad = image(96, 96, |x, _| 1.0 + x / 96.0);
        let g = fine_contrast(&grad, &grad, &all, &all, 3).unwrap();
        assert!(g.abs() < 1e-6, "{g}");
        // A 4-pixel checker of ±0.5 around 1 has a relative variance of 0.25.
        let checker = |x: f64, y: f64| {
            if ((x / 2.0).floor() as i64 + (y / 2.0).floor() as i64) % 2 == 0 {
                1.5
            } else {
                0.5
            }
        };
        let c = image(96, 96, checker);
        let v = fine_contrast(&c, &c, &all, &all, 4).unwrap();
        assert!((v - 0.25).abs() < 0.02, "{v}");
        // Noise that differs between two renders averages out of the covariance.
        let mut s = 1u64;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut noisy = |img: &Image| Image {
            rgb: img.rgb.iter().map(|c| c.map(|v| v + 2.0 * rnd())).collect(),
            ..img.clone()
        };
        let (a, b) = (noisy(&c), noisy(&c));
        let v = fine_contrast(&a, &b, &all, &all, 4).unwrap();
        assert!((v - 0.25).abs() < 0.03, "{v}");
        let alone = fine_contrast(&a, &a, &all, &all, 4).unwrap();
        assert!(
            alone > v + 0.05,
            "one image's own noise adds to its variance: {alone}"
        );
    }

    #[test]
    fn band_power_finds_a_grating_in_its_band_only() {
        let all = vec![true; 64 * 64];
        // A grating of period 4 px (0.25 cycles/px), contrast ±0.2 on 1: variance 0.02.
        let g = image(64, 64, |x, _| {
            1.0 + 0.2 * (2.0 * std::f64::consts::PI * x / 4.0).sin()
        });
        let p = band_power(&g, &g, &all, (32, 32), 48, 0.2, 0.3).unwrap();
        assert!((p - 0.02).abs() < 0.002, "{p}");
        let outside = band_power(&g, &g, &all, (32, 32), 48, 0.05, 0.15).unwrap();
        assert!(outside.abs() < 1e-3, "{outside}");
        // The patch must lie in the image and in the support.
        assert!(band_power(&g, &g, &all, (10, 32), 48, 0.2, 0.3).is_none());
        let mut hole = all.clone();
        hole[32 * 64 + 32] = false;
        assert!(band_power(&g, &g, &hole, (32, 32), 48, 0.2, 0.3).is_none());
        assert!(patch_fits(&all, 64, 64, (32, 32), 64) && !patch_fits(&all, 64, 64, (32, 32), 66));
        assert!(!patch_fits(&hole, 64, 64, (32, 32), 8) && patch_fits(&hole, 64, 64, (10, 10), 8));
    }

    #[test]
    fn erode_and_edges() {
        let (w, h) = (20, 10);
        let mask: Vec<bool> = (0..w * h).map(|i| (i % w) >= 5).collect();
        let e = erode(&mask, w, h, 2);
        assert!(!e[3 * w + 6] && e[3 * w + 7] && !e[w + 10] && e[2 * w + 10]);
        let d = distance_to_edge(&mask, w, h, 10.0, 5.0);
        assert!((d - 5.0).abs() < 1e-9, "{d}");
        assert_eq!(chroma([0.0; 3]), [1.0 / 3.0; 3]);
        assert_eq!(mean_rgb(&image(2, 2, |_, _| 1.0), &[false; 4]), None);
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(vec![]), None);
        let vals: Vec<f64> = (0..10).map(|i| i as f64).collect();
        assert_eq!(quantile(&vals, &[true; 10], 0.8), Some(7.0));
        assert_eq!(quantile(&vals, &[false; 10], 0.5), None);
        let m = box_mean(&vals, 5, 2, 1);
        assert_eq!(m[0], (0.0 + 1.0 + 5.0 + 6.0) / 4.0);
        assert_eq!(m[7], (1.0 + 2.0 + 3.0 + 6.0 + 7.0 + 8.0) / 6.0);
    }
}
