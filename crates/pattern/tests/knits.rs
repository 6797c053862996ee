//! Invariants of compiled knits (the library-wide checks in `invariants.rs` cover knits too).

use std::path::Path;

use clothc_bundle::Maps;
use clothc_pattern::{load, load_str, rasterise, Fabric, RasterSettings};

fn compile_text(text: &str, resolution: u32) -> (Fabric, Maps) {
    let f = load_str(text, "knit.ron", Path::new("."))
        .unwrap_or_else(|e| panic!("{e}"))
        .lower()
        .unwrap_or_else(|e| panic!("{e}"));
    let m = rasterise(
        &f,
        RasterSettings {
            resolution,
            supersampling: 4,
        },
        &|_| {},
    );
    (f, m)
}

const FLAT_YARN: &str = "yarn: (plies: 1, ply_twist: 0.0, fiber_twist: 0.0)";

#[test]
fn stockinette_front_is_reverse_stockinette_back_mirrored() {
    let (_, st) = compile_text(&format!("Knit(chart: Stockinette, {FLAT_YARN})"), 64);
    let (_, rev) = compile_text(&format!("Knit(chart: ReverseStockinette, {FLAT_YARN})"), 64);
    // Mirroring through the mid-plane z = 0 maps one onto the other: z → −z, n_z → −n_z.
    for k in 0..st.front.len() {
        assert!(
            (st.front.height[k] + rev.back.height[k]).abs() < 1e-5,
            "height at {k}"
        );
        assert_eq!(
            st.front.coverage[k], rev.back.coverage[k],
            "coverage at {k}"
        );
        assert_eq!(st.front.id[k], rev.back.id[k]);
        let (a, b) = (st.front.normal[k], rev.back.normal[k]);
        assert!(
            (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4 && (a[2] + b[2]).abs() < 1e-4,
            "normal at {k}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn rib_knit_columns_stand_higher_on_the_front() {
    let (f, m) = compile_text("Knit(chart: Rib(2))", 128);
    let n = m.resolution as usize;
    let (mut knit, mut purl) = ((0.0, 0), (0.0, 0));
    for j in 0..n {
        for i in 0..n {
            let col = i * 4 / n; // 4 stitch columns: K K P P
            let h = m.front.height[j * n + i] as f64;
            if col < 2 {
                knit = (knit.0 + h, knit.1 + 1);
            } else {
                purl = (purl.0 + h, purl.1 + 1);
            }
        }
    }
    let (k, p) = (knit.0 / knit.1 as f64, purl.0 / purl.1 as f64);
    assert!(k > p + 0.1, "knit columns {k} mm, purl columns {p} mm");
    // The 4 × 1 stitch repeat is 18.2 × 3.3 mm: rows are repeated to keep texels near square.
    assert_eq!(f.yarns.len(), 5);
    assert!((f.tile.x / f.tile.y - 18.182 / 16.667).abs() < 0.01);
}

#[test]
fn three_ply_knit_shows_three_plies_at_the_stated_twist() {
    let (f, m) = compile_text("Knit(yarn: (plies: 3, ply_twist: 15.0))", 128);
    let mut seen = [false; 3];
    for (&id, &p) in m.front.id.iter().zip(&m.front.ply) {
        if id != 0 {
            seen[p as usize] = true;
        }
    }
    assert_eq!(seen, [true; 3]);
    // Per yarn, too: every course of a multi-row chart shows its three plies on the front.
    let (fr, mr) = compile_text(
        "Knit(chart: Garter, yarn: (plies: 3, ply_twist: 15.0))",
        128,
    );
    for y in 0..fr.yarns.len() as u32 {
        let mut seen = [false; 3];
        for (&id, &p) in mr
            .front
            .id
            .iter()
            .zip(&mr.front.ply)
            .chain(mr.back.id.iter().zip(&mr.back.ply))
        {
            if id == y + 1 {
                seen[p as usize] = true;
            }
        }
        assert_eq!(seen, [true; 3], "course {y} shows all three plies");
    }
    let eff = f.yarns[0].effective_ply_twist.to_degrees();
    assert!(
        (eff - 15.0).abs() < 1.5,
        "the tile realises a {eff}° ply twist"
    );
    let (_, one) = compile_text("Knit(yarn: (plies: 1))", 128);
    assert!(one.front.ply.iter().all(|&p| p == 0));
    assert!(one.front.normal != m.front.normal);
}

/// Direction of the centreline segment whose tube top is highest above a point, from the fabric
/// itself (brute force, with wrap; a tilted tube's vertical extent grows as `√(1 + slope²)`).
fn nearest_axis(f: &Fabric, x: f64, y: f64) -> [f64; 3] {
    let mut best = (f64::INFINITY, [0.0; 3]);
    for yarn in &f.yarns {
        for w in yarn.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            for dx in [-f.tile.x, 0.0, f.tile.x] {
                for dy in [-f.tile.y, 0.0, f.tile.y] {
                    let (px, py) = (x + dx, y + dy);
                    let (ex, ey) = (b.x - a.x, b.y - a.y);
                    let t = (((px - a.x) * ex + (py - a.y) * ey) / (ex * ex + ey * ey).max(1e-18))
                        .clamp(0.0, 1.0);
                    let (cx, cy) = (a.x + t * ex, a.y + t * ey);
                    let d2 = (px - cx).powi(2) + (py - cy).powi(2);
                    let r2 = d2 / (yarn.half_width * yarn.half_width);
                    if r2 >= 1.0 {
                        continue;
                    }
                    // The visible yarn is the one whose tube top is highest here.
                    let slope = (b.z - a.z) / (ex * ex + ey * ey).sqrt().max(1e-12);
                    let vert = yarn.half_thickness * (1.0 + slope * slope).sqrt().min(4.0);
                    let z = a.z + t * (b.z - a.z) + vert * (1.0 - r2).sqrt();
                    let score = -z;
                    if score < best.0 {
                        let l = ((b - a).length()).max(1e-18);
                        best = (score, [(b.x - a.x) / l, (b.y - a.y) / l, (b.z - a.z) / l]);
                    }
                }
            }
        }
    }
    best.1
}

#[test]
fn untwisted_knit_tangents_follow_the_centreline() {
    let (f, m) = compile_text(&format!("Knit({FLAT_YARN})"), 48);
    let n = m.resolution as usize;
    let (mut good, mut total) = (0, 0);
    for j in 0..n {
        for i in 0..n {
            let k = j * n + i;
            if m.front.coverage[k] < 1.0 {
                continue;
            }
            let x = (i as f64 + 0.5) / n as f64 * f.tile.x;
            let y = (1.0 - (j as f64 + 0.5) / n as f64) * f.tile.y;
            let a = nearest_axis(&f, x, y);
            let nn = m.front.normal[k].map(|c| c as f64);
            let an = a[0] * nn[0] + a[1] * nn[1] + a[2] * nn[2];
            let p = [a[0] - an * nn[0], a[1] - an * nn[1], a[2] - an * nn[2]];
            let pl = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt().max(1e-12);
            let t = m.front.tangent[k].map(|c| c as f64);
            let cos = ((t[0] * p[0] + t[1] * p[1] + t[2] * p[2]) / pl).abs();
            total += 1;
            // Within 18°: the texel's normal is the mean of its samples on a 1 mm tube, and this
            // oracle does not model the ply profile or segment caps where loops overlap.
            good += (cos > 0.95) as usize;
        }
    }
    let frac = good as f64 / total as f64;
    assert!(
        frac > 0.9,
        "only {frac} of covered texels have tangents along the projected centreline"
    );
}

#[test]
fn cables_move_the_loops_below_by_half_their_width() {
    let src = "Knit(chart: Rows([\"PP KKKK PP\", \"PP C4F PP\"]), yarn: (plies: 1))";
    let (f, _) = compile_text(src, 32);
    let (plain, _) = compile_text(
        "Knit(chart: Rows([\"PP KKKK PP\", \"PP KKKK PP\"]), yarn: (plies: 1))",
        32,
    );
    let w = f.tile.x / 8.0;
    // Heads are at parameter t = 1 of each loop: point 2·P·k + P of the row's polyline.
    let per_loop = f.yarns[0].points.len() / 8;
    let head =
        |fab: &Fabric, row: usize, k: usize| fab.yarns[row].points[k * per_loop + per_loop / 2];
    for k in 0..8 {
        let (moved, still) = (head(&f, 0, k), head(&plain, 0, k));
        let expect = match k {
            2 | 3 => 2.0 * w,
            4 | 5 => -2.0 * w,
            _ => 0.0,
        };
        assert!(
            (moved.x - still.x - expect).abs() < 1e-9,
            "loop {k}: head moved {} mm, expected {expect}",
            moved.x - still.x
        );
    }
    // The crossing loops span two courses: their heads rise one course higher.
    let c = f.tile.y / f.yarns.len() as f64;
    for k in 0..8 {
        let dy = head(&f, 0, k).y - head(&plain, 0, k).y;
        let expect = if (2..6).contains(&k) { c } else { 0.0 };
        assert!(
            (dy - expect).abs() < 1e-9,
            "loop {k}: head raised by {dy} mm, expected {expect}"
        );
    }
    // C4F: the right half (moving left) crosses in front.
    assert!(head(&f, 0, 4).z > head(&f, 0, 2).z);
    let (b, _) = compile_text(
        "Knit(chart: Rows([\"PP KKKK PP\", \"PP C4B PP\"]), yarn: (plies: 1))",
        32,
    );
    assert!(head(&b, 0, 4).z < head(&b, 0, 2).z, "C4B crosses behind");
}

#[test]
fn library_knits_load() {
    for name in [
        "jersey-1ply",
        "jersey-3ply",
        "rib-2x2",
        "garter",
        "seed",
        "cable-panel",
    ] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../patterns/{name}.ron"));
        let l = load(&p).unwrap_or_else(|e| panic!("{e}"));
        l.lower().unwrap_or_else(|e| panic!("{e}"));
    }
    let chart = clothc_pattern::spec_knit::Chart::CablePanel.rows();
    assert!(clothc_pattern::knit::parse_chart(&chart).unwrap().stitches[0].len() >= 12);
}

#[test]
fn colourwork_colours_each_stitch() {
    let src = "Knit(chart: Stockinette, yarn: (plies: 1), colorwork: (palette: {\"R\": (0.8, 0.1, 0.1), \"W\": (0.9, 0.9, 0.9)}, rows: [\"RWW\", \"WRW\"]))";
    let (f, m) = compile_text(src, 96);
    // The tile covers the 3 × 2 colourwork repeat of the 1 × 1 chart (rows repeated once more
    // to keep texels near square).
    assert_eq!(f.yarns.len(), 4);
    let rows = f.yarns.len() as f64;
    let n = m.resolution as usize;
    let expect = [["R", "W", "W"], ["W", "R", "W"]];
    for (r, row) in expect.iter().enumerate() {
        for (k, name) in row.iter().enumerate() {
            let mut red = 0;
            let mut total = 0;
            for j in 0..n {
                for i in 0..n {
                    // Position in stitches and rows.
                    let x = (i as f64 + 0.5) / n as f64 * 3.0;
                    let y = (1.0 - (j as f64 + 0.5) / n as f64) * rows;
                    // The visible legs of stitch (r, k) on the front, in every repeat: the legs
                    // of a Choi–Lo loop show most clearly 0.65–0.85 of a course above its base
                    // (lower down, the legs of the loop below still cover them).
                    let in_row = (y.floor() as usize) % 2 == r && (y.fract() - 0.75).abs() < 0.1;
                    if x as usize == k && in_row && m.front.id[j * n + i] != 0 {
                        total += 1;
                        red += (m.front.k_rd[j * n + i][1] < 0.5) as usize;
                    }
                }
            }
            let frac = red as f64 / total as f64;
            if *name == "R" {
                assert!(frac > 0.8, "stitch ({r}, {k}) should be red: {frac}");
            } else {
                assert!(frac < 0.2, "stitch ({r}, {k}) should be white: {frac}");
            }
        }
    }
}

#[test]
fn row_stripes_repeat_with_the_chart() {
    let src = "Knit(chart: Stockinette, row_colors: [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0)])";
    let (f, m) = compile_text(src, 64);
    assert!(f.yarns.len() >= 2);
    let red = m.front.k_rd.iter().any(|c| c[0] > 0.9 && c[2] < 0.1);
    let blue = m.front.k_rd.iter().any(|c| c[2] > 0.9 && c[0] < 0.1);
    assert!(red && blue, "both stripe colours show");
}
