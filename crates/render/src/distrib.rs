//! Piecewise-constant 1D and 2D distributions for importance sampling.

/// A piecewise-constant density over `[0, 1)` with `n` equal cells.
#[derive(Debug, Clone)]
pub struct Distribution1D {
    func: Vec<f32>,
    cdf: Vec<f32>,
    integral: f32,
}

impl Distribution1D {
    /// `func` must be non-negative and finite; an all-zero `func` samples uniformly.
    pub fn new(func: &[f32]) -> Self {
        let n = func.len().max(1);
        let mut cdf = vec![0.0f32; n + 1];
        let mut acc = 0.0f64;
        for i in 0..n {
            acc += func.get(i).copied().unwrap_or(0.0).max(0.0) as f64 / n as f64;
            cdf[i + 1] = acc as f32;
        }
        let integral = acc as f32;
        let mut func: Vec<f32> = func.iter().map(|f| f.max(0.0)).collect();
        if func.is_empty() {
            func.push(0.0);
        }
        if integral > 0.0 {
            for c in &mut cdf {
                *c /= integral;
            }
        } else {
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f32 / n as f32;
            }
        }
        cdf[n] = 1.0;
        Distribution1D {
            func,
            cdf,
            integral,
        }
    }

    pub fn len(&self) -> usize {
        self.func.len()
    }

    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// Density at cell `i` (relative to `[0,1)`).
    pub fn pdf(&self, i: usize) -> f32 {
        if self.integral > 0.0 {
            self.func[i] / self.integral
        } else {
            1.0
        }
    }

    /// Picks a cell: `(index, probability of that cell, u remapped into the cell)`.
    pub fn sample_discrete(&self, u: f32) -> (usize, f32, f32) {
        let n = self.func.len();
        // Largest i with cdf[i] <= u.
        let i = self
            .cdf
            .partition_point(|&c| c <= u)
            .saturating_sub(1)
            .min(n - 1);
        let w = self.cdf[i + 1] - self.cdf[i];
        (i, w, remap(u, self.cdf[i], w))
    }

    /// Continuous sample in `[0, 1)`: `(x, density, index)`.
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let (i, _, ur) = self.sample_discrete(u);
        let n = self.func.len() as f32;
        (
            ((i as f32 + ur) / n).min(1.0 - f32::EPSILON),
            self.pdf(i),
            i,
        )
    }
}

/// A piecewise-constant density over `[0,1)²` (rows = `v`), sampled by the marginal in `v`
/// then the conditional in `u`.
#[derive(Debug, Clone)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    pub fn new(func: &[f32], nu: usize, nv: usize) -> Self {
        let rows: Vec<Distribution1D> = (0..nv)
            .map(|v| Distribution1D::new(&func[v * nu..(v + 1) * nu]))
            .collect();
        let marginal = Distribution1D::new(&rows.iter().map(|r| r.integral()).collect::<Vec<_>>());
        Distribution2D { rows, marginal }
    }

    /// Returns `([u, v], density)`.
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        let (v, pv, iv) = self.marginal.sample_continuous(u[1]);
        let (x, pu, _) = self.rows[iv].sample_continuous(u[0]);
        ([x, v], pv * pu)
    }

    pub fn pdf(&self, uv: [f32; 2]) -> f32 {
        let nu = self.rows[0].len();
        let nv = self.rows.len();
        let iu = ((uv[0] * nu as f32) as usize).min(nu - 1);
        let iv = ((uv[1] * nv as f32) as usize).min(nv - 1);
        self.marginal.pdf(iv) * self.rows[iv].pdf(iu)
    }
}

/// `u`'s position within the interval `[lo, lo + w)` of a distribution it fell in, again
/// uniform in `[0, 1)` (0.5 for an empty interval), so the number that picked a cell or a
/// light can sample it too.
#[inline]
pub(crate) fn remap(u: f32, lo: f32, w: f32) -> f32 {
    if w > 0.0 {
        ((u - lo) / w).clamp(0.0, 1.0 - f32::EPSILON)
    } else {
        0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_and_continuous_agree_with_pdf() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]);
        assert_eq!(d.sample_discrete(0.1).0, 0);
        assert_eq!(d.sample_discrete(0.3).0, 2);
        let (x, p, i) = d.sample_continuous(0.625);
        assert_eq!(i, 2);
        assert!((p - 2.25).abs() < 1e-5 && x > 2.0 / 3.0 && x < 1.0);
        let z = Distribution1D::new(&[0.0, 0.0]);
        assert_eq!(z.pdf(1), 1.0);
    }

    #[test]
    fn two_d_pdf_matches_histogram() {
        let f = [1.0, 2.0, 0.0, 4.0, 1.0, 1.0];
        let d = Distribution2D::new(&f, 3, 2);
        let mut hist = [0u32; 6];
        let n = 64;
        for i in 0..n {
            for j in 0..n {
                let (uv, p) = d.sample([(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32]);
                assert!((d.pdf(uv) - p).abs() < 1e-4);
                let c = (uv[1] * 2.0) as usize * 3 + (uv[0] * 3.0) as usize;
                hist[c] += 1;
            }
        }
        let total: f32 = f.iter().sum();
        for c in 0..6 {
            let expect = f[c] / total;
            assert!(
                (hist[c] as f32 / (n * n) as f32 - expect).abs() < 0.02,
                "{hist:?}"
            );
        }
    }
}
