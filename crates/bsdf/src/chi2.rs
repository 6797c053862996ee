//! A reusable chi-square goodness-of-fit test of a direction sampler against its pdf.
//!
//! The domain (an equal-area grid on the sphere: `nz` bands in `z = cos θ`, `nphi` sectors
//! in `φ`) is kept apart from the statistics:
//!
//! 1. **Observed**: draw `n` samples; each sample the sampler returns is binned, samples it
//!    does not return (delta lobes, failures) are counted in one extra "outside" cell.
//! 2. **Expected**: `n ∫_cell pdf dω` per cell by an adaptive quadtree of `sub × sub`
//!    midpoint rules in `(z, φ)` (so `dω = dz dφ`), refined until it agrees with itself to
//!    `tolerance` expected samples (thin ridges of sharp lobes need it), and `n (1 − ∫_sphere pdf)` for the outside cell, which checks that
//!    the pdf's missing mass is exactly the sampler's.
//! 3. **Statistics**: cells whose expected count is below `min_expected` are merged (in
//!    order of increasing expectation) until the pooled cell reaches it; a sample in a cell
//!    whose pdf integrates to zero fails the test outright; otherwise Pearson's statistic
//!    with `bins − 1` degrees of freedom gives a p-value (regularised upper incomplete
//!    gamma function).
//!
//! A test fails when the p-value is below `alpha`. Several tests in one run should correct
//! the level with [`sidak`]. [`Chi2Result::dump`] writes both histograms as text
//! (`z_bin phi_bin z phi observed expected`, `z` and `φ` in the grid's frame) for plotting.
//!
//! ```
//! use clothc_bsdf::chi2::{Chi2Grid, run};
//! use glam::Vec3;
//! // A uniform sphere sampler against its pdf 1/(4π).
//! let mut s = 0u64;
//! let mut rnd = move || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
//!                         (s >> 40) as f32 / (1u64 << 24) as f32 };
//! let grid = Chi2Grid { nz: 10, nphi: 20, sub: 4, tolerance: 0.05, max_depth: 6, pole: Vec3::Z, min_expected: 5.0 };
//! let r = run(&grid, 20_000, |_| {
//!     let z = 1.0 - 2.0 * rnd(); let p = 2.0 * std::f32::consts::PI * rnd();
//!     let r = (1.0 - z * z).max(0.0).sqrt();
//!     Some(Vec3::new(r * p.cos(), r * p.sin(), z))
//! }, |_| 1.0 / (4.0 * std::f64::consts::PI));
//! assert!(r.p_value > 1e-4 && r.zero_pdf_hits == 0);
//! ```

use glam::Vec3;
use std::f64::consts::PI;
use std::path::Path;

/// The sphere grid and the pooling threshold.
#[derive(Clone, Copy, Debug)]
pub struct Chi2Grid {
    /// Bands in `z`.
    pub nz: usize,
    /// Sectors in `φ`.
    pub nphi: usize,
    /// Midpoint sub-samples per (sub-)cell and axis for the pdf integral.
    pub sub: usize,
    /// Adaptive refinement stops when a cell's estimate changes by less than this many
    /// expected samples (e.g. 0.05).
    pub tolerance: f64,
    /// The deepest quadtree refinement of one cell.
    pub max_depth: u32,
    /// The grid's pole (its `+z` axis), unit length. Put it where the pdf has a point
    /// singularity, e.g. `−wo` for a glossy transmission lobe, whose ridges then run along
    /// lines of constant `φ` and stay resolvable; `Vec3::Z` otherwise.
    pub pole: Vec3,
    /// Cells expected to hold fewer samples than this are pooled.
    pub min_expected: f64,
}

/// The outcome of one test.
#[derive(Clone, Debug)]
pub struct Chi2Result {
    /// Pearson's statistic after pooling.
    pub chi2: f64,
    /// Degrees of freedom after pooling.
    pub dof: usize,
    /// `P(χ²_dof ≥ chi2)`.
    pub p_value: f64,
    /// Samples that fell in cells whose pdf integral is exactly zero.
    pub zero_pdf_hits: usize,
    /// Observed counts per cell (row-major, `z` bands first), then the outside cell.
    pub observed: Vec<f64>,
    /// Expected counts per cell, then the outside cell.
    pub expected: Vec<f64>,
    grid: Chi2Grid,
}

/// A rectangle in `(z, φ)`, where `dω = dz dφ`.
#[derive(Clone, Copy)]
struct Rect {
    z0: f64,
    p0: f64,
    dz: f64,
    dphi: f64,
}

impl Rect {
    /// `∫ pdf dω` by an `s × s` midpoint rule; `(x, y, pole)` is the grid's frame.
    fn midpoint(&self, s: usize, frame: &Frame, pdf: &impl Fn(Vec3) -> f64) -> f64 {
        let mut acc = 0.0;
        for a in 0..s {
            let z = self.z0 + self.dz * (a as f64 + 0.5) / s as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            for b in 0..s {
                let phi = self.p0 + self.dphi * (b as f64 + 0.5) / s as f64;
                acc += pdf(frame.to_world(r * phi.cos(), r * phi.sin(), z));
            }
        }
        acc * self.dz * self.dphi / (s * s) as f64
    }

    fn children(&self) -> [Rect; 4] {
        let (hz, hp) = (0.5 * self.dz, 0.5 * self.dphi);
        let c = |i: f64, j: f64| Rect {
            z0: self.z0 + i * hz,
            p0: self.p0 + j * hp,
            dz: hz,
            dphi: hp,
        };
        [c(0.0, 0.0), c(0.0, 1.0), c(1.0, 0.0), c(1.0, 1.0)]
    }

    /// Refines into quarters until the quarters' sum agrees with the whole to `tol`
    /// (absolute, in probability), so thin ridges and wedges of the pdf are resolved.
    fn adaptive(
        &self,
        coarse: f64,
        s: usize,
        tol: f64,
        depth: u32,
        frame: &Frame,
        pdf: &impl Fn(Vec3) -> f64,
    ) -> f64 {
        let kids = self.children();
        let vals = kids.map(|k| k.midpoint(s, frame, pdf));
        let fine: f64 = vals.iter().sum();
        if depth == 0 || (fine - coarse).abs() <= tol {
            return fine;
        }
        kids.iter()
            .zip(vals)
            .map(|(k, v)| k.adaptive(v, s, 0.5 * tol, depth - 1, frame, pdf))
            .sum()
    }
}

/// The grid's orthonormal frame in f64.
struct Frame {
    x: glam::DVec3,
    y: glam::DVec3,
    z: glam::DVec3,
}

impl Frame {
    fn new(pole: Vec3) -> Frame {
        let z = pole.as_dvec3().normalize();
        let (x, y) = z.any_orthonormal_pair();
        Frame { x, y, z }
    }
    fn to_world(&self, x: f64, y: f64, z: f64) -> Vec3 {
        (x * self.x + y * self.y + z * self.z).as_vec3()
    }
    fn to_local(&self, w: Vec3) -> glam::DVec3 {
        let w = w.as_dvec3();
        glam::DVec3::new(w.dot(self.x), w.dot(self.y), w.dot(self.z))
    }
}

impl Chi2Grid {
    fn cell(&self, frame: &Frame, w: Vec3) -> usize {
        let w = frame.to_local(w);
        let len = w.length();
        let z = (w.z / len).clamp(-1.0, 1.0);
        let iz = (((z + 1.0) * 0.5 * self.nz as f64) as usize).min(self.nz - 1);
        let phi = w.y.atan2(w.x) + PI;
        let ip = ((phi / (2.0 * PI) * self.nphi as f64) as usize).min(self.nphi - 1);
        iz * self.nphi + ip
    }

    fn center(&self, iz: usize, ip: usize) -> (f64, f64) {
        let z = -1.0 + 2.0 * (iz as f64 + 0.5) / self.nz as f64;
        let phi = 2.0 * PI * (ip as f64 + 0.5) / self.nphi as f64 - PI;
        (z, phi)
    }
}

/// Runs the test: `sample(i)` draws the i-th sample (`None` = not a direction: delta lobe
/// or failure), `pdf(w)` is the density per solid angle.
pub fn run(
    grid: &Chi2Grid,
    n: usize,
    mut sample: impl FnMut(usize) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
) -> Chi2Result {
    let cells = grid.nz * grid.nphi;
    let frame = Frame::new(grid.pole);
    let mut observed = vec![0.0; cells + 1];
    for i in 0..n {
        match sample(i) {
            Some(w) if w.is_finite() && w.length_squared() > 0.0 => {
                observed[grid.cell(&frame, w)] += 1.0
            }
            _ => observed[cells] += 1.0,
        }
    }
    let (dz, dphi) = (2.0 / grid.nz as f64, 2.0 * PI / grid.nphi as f64);
    let mut expected = vec![0.0; cells + 1];
    for iz in 0..grid.nz {
        for ip in 0..grid.nphi {
            let r = Rect {
                z0: -1.0 + dz * iz as f64,
                p0: -PI + dphi * ip as f64,
                dz,
                dphi,
            };
            let coarse = r.midpoint(grid.sub, &frame, &pdf);
            let tol = grid.tolerance / n as f64;
            let c = iz * grid.nphi + ip;
            expected[c] =
                n as f64 * r.adaptive(coarse, grid.sub, tol, grid.max_depth, &frame, &pdf);
            if expected[c] == 0.0 && observed[c] > 0.0 {
                // Before calling samples "in a zero-pdf cell", look 16× closer: a cell cut
                // by the edge of a lobe's support can miss it at every midpoint.
                expected[c] = n as f64 * r.midpoint(16 * grid.sub, &frame, &pdf);
            }
        }
    }
    let inside: f64 = expected[..cells].iter().sum();
    // Quadrature can overshoot 1 by rounding; a negative expectation is not a count.
    expected[cells] = (n as f64 - inside).max(0.0);

    let mut zero_pdf_hits = 0;
    let mut order: Vec<usize> = (0..=cells).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut chi2, mut bins) = (0.0, 0usize);
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for &c in &order {
        let (o, e) = (observed[c], expected[c]);
        if e <= 0.0 {
            if o > 0.0 && c != cells {
                zero_pdf_hits += o as usize;
            }
            pool_o += o;
            continue;
        }
        if e < grid.min_expected || pool_e > 0.0 && pool_e < grid.min_expected {
            pool_o += o;
            pool_e += e;
            if pool_e >= grid.min_expected {
                chi2 += (pool_o - pool_e).powi(2) / pool_e;
                bins += 1;
                pool_o = 0.0;
                pool_e = 0.0;
            }
            continue;
        }
        chi2 += (o - e).powi(2) / e;
        bins += 1;
    }
    if pool_e > 0.0 {
        chi2 += (pool_o - pool_e).powi(2) / pool_e;
        bins += 1;
    }
    let dof = bins.saturating_sub(1).max(1);
    Chi2Result {
        chi2,
        dof,
        p_value: gamma_q(dof as f64 / 2.0, chi2 / 2.0),
        zero_pdf_hits,
        observed,
        expected,
        grid: *grid,
    }
}

/// Šidák-corrected per-test level for `tests` tests at overall level `alpha`.
pub fn sidak(alpha: f64, tests: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / tests as f64)
}

impl Chi2Result {
    /// True if the test passes at level `alpha` (and no sample hit a zero-pdf cell).
    pub fn passes(&self, alpha: f64) -> bool {
        self.zero_pdf_hits == 0 && self.p_value >= alpha
    }

    /// Writes both histograms as text, one cell a line.
    pub fn dump(&self, path: &Path) -> std::io::Result<()> {
        use std::io::Write;
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(
            f,
            "# chi2 {} dof {} p {:e} zero_pdf_hits {}",
            self.chi2, self.dof, self.p_value, self.zero_pdf_hits
        )?;
        writeln!(f, "# z_bin phi_bin z phi observed expected")?;
        for iz in 0..self.grid.nz {
            for ip in 0..self.grid.nphi {
                let (z, phi) = self.grid.center(iz, ip);
                let c = iz * self.grid.nphi + ip;
                writeln!(
                    f,
                    "{iz} {ip} {z:.5} {phi:.5} {} {:.3}",
                    self.observed[c], self.expected[c]
                )?;
            }
        }
        let c = self.observed.len() - 1;
        writeln!(
            f,
            "outside - - - {} {:.3}",
            self.observed[c], self.expected[c]
        )
    }

    /// Asserts `passes(alpha)`; on failure dumps the histograms to
    /// `$TMPDIR/clothc-bsdf-chi2-{name}.txt` and panics with the path.
    pub fn assert_passes(&self, alpha: f64, name: &str) {
        if self.passes(alpha) {
            return;
        }
        let safe: String = name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let path = std::env::temp_dir().join(format!("clothc-bsdf-chi2-{safe}.txt"));
        let dumped = self.dump(&path).map(|_| path.display().to_string());
        panic!(
            "chi-square test `{name}` failed: chi2 = {:.2}, dof = {}, p = {:e} < {alpha:e}, \
             {} samples in zero-pdf cells; histograms: {dumped:?}",
            self.chi2, self.dof, self.p_value, self.zero_pdf_hits
        );
    }
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos (g = 7, n = 9), |error| < 1e-13 for x > 0.
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma `Q(a, x)`.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        // Series for P.
        let (mut sum, mut del, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * (-x + a * x.ln() - gln).exp()).max(0.0)
    } else {
        // Continued fraction for Q (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_q_known_values() {
        // Q(k/2, x/2) is the chi-square survival function.
        assert!((gamma_q(1.0, 1.0) - (-1.0f64).exp()).abs() < 1e-12);
        // χ²(dof=10) at 18.307: p = 0.05.
        assert!((gamma_q(5.0, 18.307 / 2.0) - 0.05).abs() < 1e-4);
        // χ²(dof=100) at 135.807: p = 0.01.
        assert!((gamma_q(50.0, 135.807 / 2.0) - 0.01).abs() < 1e-4);
        assert!((ln_gamma(10.0) - 362_880f64.ln()).abs() < 1e-10);
    }

    #[test]
    fn detects_a_wrong_pdf_and_zero_pdf_samples() {
        let grid = Chi2Grid {
            nz: 8,
            nphi: 16,
            sub: 2,
            tolerance: 0.05,
            max_depth: 4,
            pole: Vec3::Z,
            min_expected: 5.0,
        };
        // Samples all at the north pole band, claimed uniform: must fail.
        let r = run(
            &grid,
            5000,
            |i| Some(Vec3::new((i as f32).cos() * 0.1, 0.0, 1.0)),
            |_| 1.0 / (4.0 * PI),
        );
        assert!(!r.passes(1e-3));
        // A pdf that is zero on the lower hemisphere, samples there: zero-pdf hits.
        let r = run(
            &grid,
            1000,
            |_| Some(Vec3::new(0.0, 0.1, -1.0)),
            |w| {
                if w.z > 0.0 {
                    1.0 / (2.0 * PI)
                } else {
                    0.0
                }
            },
        );
        assert!(r.zero_pdf_hits > 0 && !r.passes(0.0));
        let path = std::env::temp_dir().join("clothc-bsdf-chi2-selftest.txt");
        r.dump(&path).unwrap();
        assert!(std::fs::read_to_string(&path).unwrap().contains("outside"));
    }
}
