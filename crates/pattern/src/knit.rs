//! Knitted patterns → [`Fabric`]: the stitch chart is parsed and each row becomes one periodic
//! yarn (a course) made of interlocking loops.
//!
//! Loop model: the parametric half loop of Choi & Lo (2003, "An energy model of plain knitted
//! fabric", Textile Research Journal 73(8)): for `t ∈ [0, 1]`, from the loop's base to the top
//! of its head,
//!
//! ```text
//! x(t) = a t³ − 1.5 a t² + 0.5 (a + w) t
//! y(t) = 0.5 (c + 2e) (1 − cos πt)
//! z(t) = 0.5 (t_h − d) (1 − cos 2πt)        (Choi & Lo; the blend used here is below)
//! ```
//!
//! with loop width `w`, course spacing `c`, yarn diameter `d`, and `a`, `e`, `t_h` derived as the
//! model prescribes: `a > 2w` is chosen so that the two extrema `β₁,₂ = ½(1 ∓ √((a − 2w)/3a))`
//! of `x` are one diameter apart (the loop's neck holds one yarn), `e = (c/2)(1/cos πβ₁ − 1)` is
//! the overlap of a head with the row above, and the fabric thickness is
//! `t_h = d (2 / (cos 2πβ₃ − cos 2πβ₄) + 1)` at the interlacing points `β₃ < β₄` where
//! `x(β₃) = x(β₄)` and `y(β₄) − y(β₃) = c` (kept within [2d, 4d]). The second half of the loop
//! mirrors the first about the loop's centre line, so a stitch spans `[0, w]` and the next starts
//! where it ends.
//!
//! Depth: with `Z = t_h − d`, a loop's legs sit at `+Z/2` for a knit and `−Z/2` for a purl (a purl
//! is the same loop seen from the other face); its head sits on the far side of the legs of the
//! loop above that is pulled through it, and its base, where it joins its neighbours, on the far
//! side of its own legs (averaged between two neighbours of different kinds). Between these the
//! depth follows Choi & Lo's `1 − cos 2πt` profile, so the head passes behind the legs of the loop
//! above (front view, knit) and the legs pull through the head of the loop below.
//!
//! Mirror symmetry: reverse stockinette is stockinette mirrored through the mid-plane
//! (`z → −z`), so its front maps are stockinette's back maps with `height` and the normals' z
//! negated (and, for twisted yarns, the twist handedness mirrored, as a mirror image of a helix
//! is).
//!
//! Cables: a `C4F`/`C4B`/`C6F`/`C6B` in row `r` moves the heads of the loops of row `r − 1`
//! under it by half the cable's width (the right half to the left, the left half to the right),
//! shearing those loops smoothly from base to head; the half that crosses in front is lifted by
//! `0.6 d`, the other pushed back as much. The crossing loops are drawn out to span two courses
//! (2 + 2 cables) or three (3 + 3), their heads rising past the cable row, as the tension of a
//! real cross pulls them; the cable row's own stitches are knit and cover those heads.
//!
//! Limits — what the model lacks for a dense knit: the loop's centreline needs a loop width
//! of at least 4 yarn diameters (`LoopShape::new`), so at a DK gauge of 22 stitches per
//! 10 cm the yarn can be at most 1.14 mm, where a relaxed DK yarn is about 2 mm. Real yarn
//! at that gauge is squeezed where loops press on each other: its plies spread and flatten at
//! the contacts and stay round between them, and the loops are jammed. Here the cross-section
//! is one ellipse for the whole yarn (`compression`, the same all along it), with no contact
//! between yarns, so a dense jersey is approximated by a thinner centreline with a flatter,
//! wider cross-section (`patterns/jersey-dk-*.ron`: 1.1 mm, compression 0.5). Closer loops
//! would need a contact model (yarn–yarn collision, e.g. the relaxation of Kaldor et al. 2008
//! or Yuksel et al. 2012's stitch meshes) and a cross-section that varies along the yarn.

use glam::{DVec2, DVec3};

use crate::error::{Diagnostic, PatternError};
use crate::fabric::{Fabric, PlyStructure, YarnCurve, YarnKind};
use crate::spec_knit::KnitSpec;
use crate::woven::Source;

/// The most stitches a tile may hold.
const MAX_STITCHES: usize = 1 << 14;

/// Points per half loop of a course's centreline.
const POINTS_PER_HALF_LOOP: usize = 20;

/// One cell of a parsed chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stitch {
    Knit,
    Purl,
}

/// A cable crossing in the chart: row, first column, half width, front or back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cable {
    pub row: usize,
    pub col: usize,
    pub half: usize,
    pub front: bool,
}

/// A parsed chart: `stitches[row][col]`, bottom row first.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedChart {
    pub stitches: Vec<Vec<Stitch>>,
    pub cables: Vec<Cable>,
}

/// Parses chart rows (bottom row first). Errors name the row and column (1-based).
pub fn parse_chart(rows: &[String]) -> Result<ParsedChart, String> {
    if rows.is_empty() {
        return Err("the chart has no rows".into());
    }
    let mut stitches = Vec::new();
    let mut cables = Vec::new();
    let mut width = None;
    for (r, row) in rows.iter().enumerate() {
        let chars: Vec<char> = row.chars().collect();
        let mut cells = Vec::new();
        let mut i = 0;
        while i < chars.len() {
            let ch = chars[i];
            let col = cells.len() + 1;
            match ch {
                c if c.is_whitespace() => i += 1,
                'K' | 'k' => {
                    cells.push(Stitch::Knit);
                    i += 1;
                }
                'P' | 'p' => {
                    cells.push(Stitch::Purl);
                    i += 1;
                }
                'C' | 'c' => {
                    let tok: String = chars[i..(i + 3).min(chars.len())].iter().collect();
                    let (n, front) = match tok.to_ascii_uppercase().as_str() {
                        "C4F" => (4, true),
                        "C4B" => (4, false),
                        "C6F" => (6, true),
                        "C6B" => (6, false),
                        _ => {
                            return Err(format!(
                                "row {}, column {col}: unknown cable `{tok}`, expected C4F, C4B, C6F or C6B",
                                r + 1
                            ))
                        }
                    };
                    if let Some(w) = width {
                        if cells.len() + n > w {
                            return Err(format!(
                                "row {}, column {col}: {tok} needs {n} stitches but only {} remain in the {w}-stitch chart",
                                r + 1,
                                w - cells.len()
                            ));
                        }
                    }
                    cables.push(Cable {
                        row: r,
                        col: cells.len(),
                        half: n / 2,
                        front,
                    });
                    cells.extend(std::iter::repeat_n(Stitch::Knit, n));
                    i += 3;
                }
                other => {
                    return Err(format!(
                        "row {}, column {col}: unknown symbol {other:?}, expected K, P, C4F, C4B, C6F or C6B",
                        r + 1
                    ))
                }
            }
        }
        if cells.is_empty() {
            return Err(format!("row {} is empty", r + 1));
        }
        match width {
            None => width = Some(cells.len()),
            Some(w) if w != cells.len() => {
                return Err(format!(
                "row {} has {} stitches, but row 1 has {w}: every row must be as wide as the first",
                r + 1,
                cells.len()
            ))
            }
            _ => {}
        }
        stitches.push(cells);
    }
    Ok(ParsedChart { stitches, cables })
}

impl ParsedChart {
    /// The chart repeated to `rows × cols` stitches (each a multiple of the chart's size).
    pub fn tiled(&self, rows: usize, cols: usize) -> ParsedChart {
        let (r0, c0) = (self.stitches.len(), self.stitches[0].len());
        let stitches = (0..rows)
            .map(|r| (0..cols).map(|c| self.stitches[r % r0][c % c0]).collect())
            .collect();
        let mut cables = Vec::new();
        for rr in 0..rows / r0 {
            for cc in 0..cols / c0 {
                cables.extend(self.cables.iter().map(|k| Cable {
                    row: k.row + rr * r0,
                    col: k.col + cc * c0,
                    ..*k
                }));
            }
        }
        ParsedChart { stitches, cables }
    }
}

/// Colourwork rows → colours per stitch, bottom row first. Errors name row and column.
fn parse_colorwork(cw: &crate::spec_knit::Colorwork) -> Result<Vec<Vec<crate::spec::Rgb>>, String> {
    if cw.rows.is_empty() {
        return Err("no rows".into());
    }
    let mut out = Vec::new();
    for (r, row) in cw.rows.iter().enumerate() {
        let cells: Result<Vec<_>, String> = row
            .chars()
            .filter(|c| !c.is_whitespace())
            .enumerate()
            .map(|(k, ch)| {
                cw.palette.get(&ch.to_string()).copied().ok_or_else(|| {
                    let names: Vec<String> = cw.palette.keys().map(|n| format!("`{n}`")).collect();
                    format!(
                        "row {}, column {}: `{ch}` is not in the palette ({})",
                        r + 1,
                        k + 1,
                        names.join(", ")
                    )
                })
            })
            .collect();
        let cells = cells?;
        if cells.is_empty() {
            return Err(format!("row {} is empty", r + 1));
        }
        if let Some(first) = out.first().map(|f: &Vec<_>| f.len()) {
            if cells.len() != first {
                return Err(format!(
                    "row {} has {} stitches, but row 1 has {first}",
                    r + 1,
                    cells.len()
                ));
            }
        }
        out.push(cells);
    }
    Ok(out)
}

/// The Choi–Lo half loop for one gauge and yarn.
#[derive(Debug, Clone, Copy)]
pub struct LoopShape {
    pub w: f64,
    pub c: f64,
    pub a: f64,
    pub e: f64,
    /// Fabric thickness `t_h`.
    pub thickness: f64,
}

impl LoopShape {
    /// Solves for `a`, `e` and `t_h`; `None` where the gauge cannot hold the yarn.
    pub fn new(w: f64, c: f64, d: f64) -> Option<Self> {
        if w < 4.0 * d || c < 1.5 * d || c > 2.5 * w {
            return None;
        }
        let neck = |a: f64| {
            let s = ((a - 2.0 * w) / (3.0 * a)).sqrt();
            let (b1, b2) = (0.5 * (1.0 - s), 0.5 * (1.0 + s));
            let x = |t: f64| a * t * t * t - 1.5 * a * t * t + 0.5 * (a + w) * t;
            (x(b1) - x(b2), b1)
        };
        let (mut lo, mut hi) = (2.0 * w * (1.0 + 1e-9), 2000.0 * w);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if neck(mid).0 < d {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let a = 0.5 * (lo + hi);
        let b1 = neck(a).1;
        let e = 0.5 * c * (1.0 / (std::f64::consts::PI * b1).cos() - 1.0);
        let mut shape = LoopShape {
            w,
            c,
            a,
            e,
            thickness: 3.0 * d,
        };
        // Interlacing points: x(b3) = x(b4), y(b4) − y(b3) = c.
        let mut best = (f64::INFINITY, 0.0, 0.0);
        let n = 400;
        for i in 1..n {
            let t3 = i as f64 / n as f64 * 0.5;
            let x3 = shape.x(t3);
            // The other root of x(t) = x3 above t3, by bisection on the falling branch.
            let (mut l, mut h) = (0.5, 1.0);
            if (shape.x(l) - x3) * (shape.x(h) - x3) > 0.0 {
                continue;
            }
            for _ in 0..60 {
                let m = 0.5 * (l + h);
                if (shape.x(l) - x3) * (shape.x(m) - x3) <= 0.0 {
                    h = m;
                } else {
                    l = m;
                }
            }
            let t4 = 0.5 * (l + h);
            let err = (shape.y(t4) - shape.y(t3) - c).abs();
            if err < best.0 {
                best = (err, t3, t4);
            }
        }
        let tau = std::f64::consts::TAU;
        let denom = (tau * best.1).cos() - (tau * best.2).cos();
        if best.0 < 0.05 * c && denom > 1e-6 {
            shape.thickness = d * (2.0 / denom + 1.0);
        }
        shape.thickness = shape.thickness.clamp(2.0 * d, 4.0 * d);
        Some(shape)
    }

    pub fn x(&self, t: f64) -> f64 {
        self.a * t * t * t - 1.5 * self.a * t * t + 0.5 * (self.a + self.w) * t
    }

    pub fn y(&self, t: f64) -> f64 {
        0.5 * (self.c + 2.0 * self.e) * (1.0 - (std::f64::consts::PI * t).cos())
    }
}

/// Lowers a knit pattern.
pub fn lower_knit(spec: &KnitSpec, src: &Source) -> Result<Fabric, PatternError> {
    let diag = |path: &[&str], msg: String| -> PatternError {
        let d = Diagnostic::new(src.file, msg).field(path.join("."));
        match crate::parse::locate_field(src.text, path) {
            Some((l, c)) => d.at(src.text, l, c),
            None => d,
        }
        .into()
    };
    let chart =
        parse_chart(&spec.chart.rows()).map_err(|m| diag(&["chart"], format!("chart: {m}")))?;
    let colorwork = match &spec.colorwork {
        Some(cw) => Some(parse_colorwork(cw).map_err(|m| diag(&["colorwork"], m))?),
        None => None,
    };
    // The tile covers the chart, the colourwork and the row stripes together.
    let (mut rows, mut cols) = (chart.stitches.len(), chart.stitches[0].len());
    if let Some(cw) = &colorwork {
        rows = crate::weave::lcm(rows, cw.len());
        cols = crate::weave::lcm(cols, cw[0].len());
    }
    if !spec.row_colors.is_empty() {
        rows = crate::weave::lcm(rows, spec.row_colors.len());
    }
    if rows.saturating_mul(cols) > MAX_STITCHES {
        return Err(diag(
            &["chart"],
            format!("the chart, colourwork and row colours repeat together only over {cols} × {rows} stitches; at most {MAX_STITCHES} are allowed"),
        ));
    }
    let chart = chart.tiled(rows, cols);
    let (w, c) = spec.gauge.loop_mm();
    let (w, c) = (w as f64, c as f64);
    let y = &spec.yarn;
    let d = y.diameter as f64;
    let d_shown = y.diameter;
    let shape = LoopShape::new(w, c, d).ok_or_else(|| {
        diag(
            &["gauge"],
            format!(
                "loops {w:.2} mm wide and {c:.2} mm tall cannot hold a {d_shown} mm yarn: the loop model needs a width of at least 4 diameters ({:.2} mm) and a course spacing from 1.5 diameters ({:.2} mm) to 2.5 loop widths; change the gauge or the yarn diameter",
                4.0 * d,
                1.5 * d
            ),
        )
    })?;
    let rows = chart.stitches.len();
    let cols = chart.stitches[0].len();
    let tile = DVec2::new(cols as f64 * w, rows as f64 * c);
    let sign = |s: Stitch| if s == Stitch::Knit { 1.0 } else { -1.0 };
    let depth = 0.5 * (shape.thickness - d);

    // Head displacement (in stitches) and crossing depth per loop, from the cables above.
    let mut shift = vec![vec![0.0f64; cols]; rows];
    let mut lift = vec![vec![0.0f64; cols]; rows];
    // Extra height of a crossing loop: it spans `half` courses instead of one.
    let mut stretch = vec![vec![0.0f64; cols]; rows];
    // Which loop of the row above pulls through each head.
    let mut above: Vec<Vec<usize>> = vec![(0..cols).collect(); rows];
    for cab in &chart.cables {
        let below = (cab.row + rows - 1) % rows;
        for k in 0..2 * cab.half {
            let col = cab.col + k;
            let right_half = k >= cab.half;
            let dx = if right_half {
                -(cab.half as f64)
            } else {
                cab.half as f64
            };
            shift[below][col] = dx;
            stretch[below][col] = (cab.half - 1) as f64 * c;
            lift[below][col] = if right_half == cab.front {
                0.6 * d
            } else {
                -0.6 * d
            };
            above[below][col] = (col as isize + dx as isize) as usize;
        }
    }

    let mut appearance = y.appearance;
    if let Some(col) = y.color {
        appearance.k_rd = col;
        appearance.k_td = col;
    }
    let plies = PlyStructure {
        count: y.plies,
        twist: (y.ply_twist as f64).to_radians(),
        direction: y.ply_direction,
        fiber_twist: (y.fiber_twist as f64).to_radians(),
        fiber_direction: y.fiber_direction,
    };
    let width = d / (y.compression as f64).sqrt();
    if width > 0.5 * w {
        return Err(diag(
            &["yarn", "compression"],
            format!(
                "a {d_shown} mm yarn flattened to compression {} is {width:.2} mm wide, too wide for {w:.2} mm loops: at most half the loop width ({:.2} mm) fits; raise the compression, thin the yarn or loosen the gauge",
                y.compression,
                0.5 * w
            ),
        ));
    }
    let thick = d * (y.compression as f64).sqrt();
    let mut yarns = Vec::with_capacity(rows);
    for r in 0..rows {
        let row = &chart.stitches[r];
        let up = &chart.stitches[(r + 1) % rows];
        let y0 = r as f64 * c;
        let mut pts = Vec::with_capacity(cols * 2 * POINTS_PER_HALF_LOOP + 1);
        for k in 0..cols {
            let s = sign(row[k]);
            let z_leg = s * depth;
            let z_head = -sign(up[above[r][k] % cols]) * depth;
            let join = |o: usize| -0.5 * (s + sign(row[o])) * depth;
            let z_left = join((k + cols - 1) % cols);
            let z_right = join((k + 1) % cols);
            let x0 = k as f64 * w;
            for half in 0..2 {
                for m in 0..POINTS_PER_HALF_LOOP {
                    let f = m as f64 / POINTS_PER_HALF_LOOP as f64;
                    // Parameter along the whole loop: t ∈ [0, 2).
                    let (t, z_base) = if half == 0 {
                        (f, z_left)
                    } else {
                        (1.0 + f, z_right)
                    };
                    let tl = if half == 0 { t } else { 2.0 - t };
                    let x = if half == 0 {
                        shape.x(tl)
                    } else {
                        w - shape.x(tl)
                    };
                    let yy = shape.y(tl) * (1.0 + stretch[r][k] / (c + 2.0 * shape.e));
                    let blend = 0.5 * (1.0 - (std::f64::consts::TAU * tl).cos());
                    let z_end = if tl <= 0.5 { z_base } else { z_head };
                    let rise = 0.5 * (1.0 - (std::f64::consts::PI * tl).cos());
                    let z = z_end + (z_leg - z_end) * blend + lift[r][k] * rise;
                    let xs = shift[r][k] * w * rise;
                    pts.push(DVec3::new(x0 + x + xs, y0 + yy, z));
                }
            }
        }
        let first = pts[0];
        pts.push(first + DVec3::new(tile.x, 0.0, 0.0));
        let mut appearance = appearance;
        if !spec.row_colors.is_empty() {
            let col = spec.row_colors[r % spec.row_colors.len()];
            appearance.k_rd = col;
            appearance.k_td = col;
        }
        let segment_colors = match &colorwork {
            Some(cw) => {
                let row = &cw[r % cw.len()];
                (0..cols)
                    .flat_map(|k| std::iter::repeat_n(row[k % row.len()], 2 * POINTS_PER_HALF_LOOP))
                    .collect()
            }
            None => Vec::new(),
        };
        yarns.push(
            YarnCurve {
                kind: YarnKind::Course,
                thread: r,
                yarn_name: "yarn".into(),
                points: pts,
                period: DVec2::new(tile.x, 0.0),
                half_width: 0.5 * width,
                half_thickness: 0.5 * thick,
                plies,
                appearance,
                ply_rate: 0.0,
                effective_ply_twist: 0.0,
                segment_colors,
            }
            .finish(),
        );
    }
    let rows_text = chart
        .stitches
        .iter()
        .rev()
        .map(|r| {
            r.iter()
                .map(|s| if *s == Stitch::Knit { 'K' } else { 'P' })
                .collect()
        })
        .collect();
    Ok(Fabric {
        name: spec.name.clone().unwrap_or_default(),
        tile,
        yarns,
        interlacement_rows: rows_text,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_symbols_and_errors() {
        let c = parse_chart(&["PP C4F PP".into(), "PPKKKKPP".into()]).unwrap();
        assert_eq!(c.stitches[0].len(), 8);
        assert_eq!(
            c.cables,
            vec![Cable {
                row: 0,
                col: 2,
                half: 2,
                front: true
            }]
        );
        let e = parse_chart(&["KK".into(), "KKK".into()]).unwrap_err();
        assert!(e.contains("row 2 has 3 stitches, but row 1 has 2"), "{e}");
        let e = parse_chart(&["KKKK".into(), "KX".into()]).unwrap_err();
        assert!(e.contains("row 2, column 2: unknown symbol 'X'"), "{e}");
        let e = parse_chart(&["KKKK".into(), "KKC4F".into()]).unwrap_err();
        assert!(
            e.contains("row 2, column 3: C4F needs 4 stitches but only 2 remain"),
            "{e}"
        );
        let e = parse_chart(&["C5F".into()]).unwrap_err();
        assert!(e.contains("unknown cable `C5F`"), "{e}");
    }

    #[test]
    fn loop_shape_follows_the_model() {
        let s = LoopShape::new(4.5, 3.3, 1.1).unwrap();
        assert!(s.a > 2.0 * s.w);
        assert!(
            (s.x(1.0) - 0.5 * s.w).abs() < 1e-12,
            "a half loop ends at the loop's centre"
        );
        assert!(s.e > 0.0 && s.e < s.c);
        assert!((2.2..=4.4).contains(&s.thickness), "t_h = {}", s.thickness);
        assert!(
            LoopShape::new(3.0, 3.3, 1.1).is_none(),
            "too narrow for the yarn"
        );
    }
}
