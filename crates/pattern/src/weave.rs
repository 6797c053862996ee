//! Weave structures → interlacement matrices.
//!
//! An [`Interlacement`] is indexed by pick (weft thread) `i`, counted from the bottom of the tile
//! (smallest v), and warp thread `j`, counted from the left (smallest u). `up(i, j)` is true
//! where the warp passes over the weft, i.e. the warp is visible from the front.

use crate::spec::{SatinSpec, TwillSpec, Twist};

/// A periodic interlacement matrix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Interlacement {
    picks: usize,
    warps: usize,
    up: Vec<bool>,
}

impl Interlacement {
    /// Builds a matrix from a function of (pick, warp).
    pub fn from_fn(picks: usize, warps: usize, f: impl Fn(usize, usize) -> bool) -> Self {
        let mut up = Vec::with_capacity(picks * warps);
        for i in 0..picks {
            for j in 0..warps {
                up.push(f(i, j));
            }
        }
        Interlacement { picks, warps, up }
    }

    pub fn picks(&self) -> usize {
        self.picks
    }

    pub fn warps(&self) -> usize {
        self.warps
    }

    /// Warp over weft at pick `i`, warp `j` (both wrap around).
    pub fn up(&self, i: usize, j: usize) -> bool {
        self.up[(i % self.picks) * self.warps + (j % self.warps)]
    }

    /// Repeats the matrix to `picks × warps` (each must be a multiple of the current size).
    pub fn tiled(&self, picks: usize, warps: usize) -> Self {
        Interlacement::from_fn(picks, warps, |i, j| self.up(i, j))
    }

    /// Rows as text, top row first, `X` = warp up: the same notation as `Matrix` patterns.
    pub fn to_rows(&self) -> Vec<String> {
        (0..self.picks)
            .rev()
            .map(|i| {
                (0..self.warps)
                    .map(|j| if self.up(i, j) { 'X' } else { '.' })
                    .collect()
            })
            .collect()
    }

    /// Fraction of crossings where the warp is up.
    pub fn warp_fraction(&self) -> f64 {
        self.up.iter().filter(|&&u| u).count() as f64 / self.up.len() as f64
    }

    /// Plain weave.
    pub fn plain() -> Self {
        Interlacement::from_fn(2, 2, |i, j| (i + j).is_multiple_of(2))
    }

    /// Basket weave with `n` threads working together.
    pub fn basket(n: usize) -> Self {
        Interlacement::from_fn(2 * n, 2 * n, |i, j| (i / n + j / n).is_multiple_of(2))
    }

    /// Twill over/under; `Z` shifts the warp-up run one warp to the right per pick upwards.
    pub fn twill(t: &TwillSpec) -> Self {
        let p = (t.over + t.under) as usize;
        let over = t.over as usize;
        Interlacement::from_fn(p, p, |i, j| {
            let shift = match t.direction {
                Twist::Z => (j + p - i % p) % p,
                Twist::S => (j + i) % p,
            };
            shift < over
        })
    }

    /// Satin: one binding point per row and column, the next row's shifted by `step`.
    pub fn satin(s: &SatinSpec) -> Result<Self, String> {
        let n = s.shafts as usize;
        let c = s.step as usize;
        if c < 2 || c + 1 >= n || gcd(n, c) != 1 {
            return Err(format!(
                "satin step {c} does not work with {n} shafts: the step must be from 2 to {} and share no factor with the number of shafts",
                n.saturating_sub(2)
            ));
        }
        Ok(Interlacement::from_fn(n, n, |i, j| {
            let binding = (i * c) % n == j;
            // Warp-faced: warp up everywhere but the binding points.
            binding == s.weft_faced
        }))
    }

    /// Parses `Matrix` rows (first string = top row). Errors name the row and column (1-based).
    pub fn from_rows(rows: &[String]) -> Result<Self, String> {
        if rows.is_empty() {
            return Err("the matrix has no rows".into());
        }
        let warps = rows[0].chars().count();
        if warps == 0 {
            return Err("row 1 of the matrix is empty".into());
        }
        let picks = rows.len();
        let mut cells = vec![false; picks * warps];
        for (r, row) in rows.iter().enumerate() {
            let n = row.chars().count();
            if n != warps {
                return Err(format!(
                    "row {} has {n} characters, but row 1 has {warps}: every row must be as long as the first",
                    r + 1
                ));
            }
            let i = picks - 1 - r;
            for (j, ch) in row.chars().enumerate() {
                let up = match ch {
                    'X' | 'x' | '#' | '1' => true,
                    '.' | '-' | 'o' | '0' => false,
                    other => {
                        return Err(format!(
                            "row {}, column {}: unknown symbol {other:?}, expected `X` (warp up) or `.` (weft up)",
                            r + 1,
                            j + 1
                        ))
                    }
                };
                cells[i * warps + j] = up;
            }
        }
        Ok(Interlacement {
            picks,
            warps,
            up: cells,
        })
    }
}

pub(crate) fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

pub(crate) fn lcm(a: usize, b: usize) -> usize {
    a / gcd(a, b) * b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_alternates() {
        let m = Interlacement::plain();
        assert!(m.up(0, 0) && !m.up(0, 1) && !m.up(1, 0) && m.up(1, 1));
    }

    #[test]
    fn z_twill_rises_to_the_right() {
        let m = Interlacement::twill(&TwillSpec {
            over: 2,
            under: 2,
            direction: Twist::Z,
        });
        // The run of warp-up cells starting at warp 0 on pick 0 starts at warp 1 on pick 1.
        assert!(m.up(0, 0) && m.up(0, 1) && !m.up(0, 2));
        assert!(!m.up(1, 0) && m.up(1, 1) && m.up(1, 2));
        let s = Interlacement::twill(&TwillSpec {
            over: 2,
            under: 2,
            direction: Twist::S,
        });
        assert!(s.up(1, 3) && s.up(1, 0));
    }

    #[test]
    fn satin_has_one_binding_per_row_and_column() {
        let m = Interlacement::satin(&SatinSpec {
            shafts: 8,
            step: 3,
            weft_faced: false,
        })
        .unwrap();
        for i in 0..8 {
            assert_eq!((0..8).filter(|&j| !m.up(i, j)).count(), 1);
            assert_eq!((0..8).filter(|&j| !m.up(j, i)).count(), 1);
        }
        assert!(Interlacement::satin(&SatinSpec {
            shafts: 6,
            step: 2,
            weft_faced: false
        })
        .is_err());
    }

    #[test]
    fn matrix_rows_are_top_first_and_errors_name_row_and_column() {
        let m = Interlacement::from_rows(&["X.".into(), "..".into()]).unwrap();
        assert!(m.up(1, 0) && !m.up(0, 0));
        assert_eq!(m.to_rows(), vec!["X.".to_string(), "..".to_string()]);
        let e = Interlacement::from_rows(&["X.".into(), ".?".into()]).unwrap_err();
        assert!(e.contains("row 2, column 2"), "{e}");
        let e = Interlacement::from_rows(&["X.".into(), ".".into()]).unwrap_err();
        assert!(e.contains("row 2 has 1 characters"), "{e}");
    }
}
