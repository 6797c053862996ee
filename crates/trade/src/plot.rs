//! `pareto.png`: error against total time, log–log, one colour per fabric × lighting, each
//! series' Pareto front drawn as a line. Every point is labelled with its setting while a
//! series has at most 12; a bigger sweep labels its fronts' points only (`trade.csv` lists
//! every point).

use plotters::prelude::*;

/// One point: its series name, total seconds, relative RMSE and label.
pub struct Point<'a> {
    pub series: &'a str,
    pub seconds: f64,
    pub error: f64,
    pub label: &'a str,
}

/// The indices of the points on the Pareto front (no other point is both faster and more
/// accurate), in order of time.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in order {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

/// The power of ten at or below `x` (> 0): log axes span whole decades, so each has ticks.
fn decade_below(x: f64) -> f64 {
    10f64.powf(x.log10().floor())
}

/// The power of ten above `x` (> 0).
fn decade_above(x: f64) -> f64 {
    10f64.powf(x.log10().floor() + 1.0)
}

/// The most points of a series that are all labelled.
const LABEL_ALL: usize = 12;

/// The smallest error drawn: errors at or below it (noise-free zero) sit on the bottom line.
const FLOOR: f64 = 1e-4;

/// The plot as PNG bytes (1200 × 800).
pub fn png(points: &[Point]) -> Result<Vec<u8>, String> {
    let (w, h) = (1200u32, 800u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(&mut buf, (w, h), points)?;
    let mut out = Vec::new();
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&buf, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

fn draw(buf: &mut [u8], size: (u32, u32), points: &[Point]) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (mut t0, mut t1, mut e0, mut e1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for p in points {
        t0 = t0.min(p.seconds.max(1e-3));
        t1 = t1.max(p.seconds.max(1e-3));
        e0 = e0.min(p.error.max(FLOOR));
        e1 = e1.max(p.error.max(FLOOR));
    }
    if points.is_empty() {
        (t0, t1, e0, e1) = (0.1, 1.0, 0.01, 0.1);
    }
    let mut chart = ChartBuilder::on(&root)
        .caption("clothc trade: error against time", ("sans-serif", 28))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (decade_below(t0)..decade_above(t1)).log_scale(),
            (decade_below(e0)..decade_above(e1)).log_scale(),
        )
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("total time (s): compile + precompute + render")
        .y_desc("relative RMSE against the explicit reference (noise removed)")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(|x| e(&x))?;
    let mut names: Vec<&str> = points.iter().map(|p| p.series).collect();
    names.dedup();
    names.sort();
    names.dedup();
    for (k, name) in names.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let pts: Vec<&Point> = points.iter().filter(|p| p.series == *name).collect();
        let xy: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (p.seconds.max(1e-3), p.error.max(FLOOR)))
            .collect();
        let front = pareto_front(&xy);
        chart
            .draw_series(LineSeries::new(
                front.iter().map(|&i| xy[i]),
                colour.stroke_width(2),
            ))
            .map_err(|x| e(&x))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        chart
            .draw_series(xy.iter().map(|&c| Circle::new(c, 4, colour.filled())))
            .map_err(|x| e(&x))?;
        // Every point is labelled while a series has few enough for the labels to be read;
        // beyond that only the front's (the others are what no one should choose).
        let labelled: Vec<usize> = if pts.len() <= LABEL_ALL {
            (0..pts.len()).collect()
        } else {
            front.clone()
        };
        chart
            .draw_series(labelled.iter().map(|&i| {
                Text::new(
                    pts[i].label.to_string(),
                    xy[i],
                    ("sans-serif", 11).into_font(),
                )
            }))
            .map_err(|x| e(&x))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_keeps_only_undominated_points() {
        let pts = [(1.0, 0.5), (2.0, 0.6), (3.0, 0.1), (0.5, 0.9), (4.0, 0.1)];
        assert_eq!(pareto_front(&pts), vec![3, 0, 2]);
    }
}
