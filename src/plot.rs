//! SVG plots (adapter: file output). Text is written as SVG `<text>`, so no
//! font files are needed.

use std::path::Path;

use plotters::prelude::*;
use thiserror::Error;

/// A plot could not be written.
#[derive(Debug, Error)]
#[error("could not draw {path}: {why}")]
pub struct PlotError {
    /// The output file.
    pub path: String,
    /// What went wrong.
    pub why: String,
}

fn perr(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        why: e.to_string(),
    }
}

/// A named series of (x, y) points.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// Draw as dots (true) or a line (false).
    pub dots: bool,
}

/// A shaded band between a lower and an upper curve, e.g. ±1σ.
pub struct Band<'a> {
    /// Legend label.
    pub label: &'a str,
    /// (x, lower, upper) points, in x order.
    pub points: Vec<(f64, f64, f64)>,
}

/// Axis range covering all points with a 5 % margin (never empty).
fn bounds<'p>(
    points: impl Iterator<Item = &'p (f64, f64)>,
    f: impl Fn(&(f64, f64)) -> f64,
) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in points {
        let v = f(p);
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// Writes an x-y chart of several series to an SVG file.
pub fn xy_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    xy_chart_with_bands(path, title, x_label, y_label, series, &[])
}

/// Writes an x-y chart of shaded bands (drawn first, light colours) and
/// series to an SVG file. Band `i` has the colour of series `i`.
pub fn xy_chart_with_bands(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    bands: &[Band],
) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let band_pts: Vec<(f64, f64)> = bands
        .iter()
        .flat_map(|b| b.points.iter().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]))
        .collect();
    let all = || {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .chain(band_pts.iter())
    };
    let (x0, x1) = bounds(all(), |p| p.0);
    let (y0, y1) = bounds(all(), |p| p.1);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| perr(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| perr(path, e))?;
    let palette = [RED, BLUE, GREEN, MAGENTA, CYAN, BLACK];
    for (i, b) in bands.iter().enumerate() {
        let color = palette[i % palette.len()];
        let pts: Vec<(f64, f64, f64)> = b
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
            .collect();
        if pts.len() < 2 {
            continue;
        }
        let poly: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (p.0, p.2))
            .chain(pts.iter().rev().map(|p| (p.0, p.1)))
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly,
                color.mix(0.18).filled(),
            )))
            .map_err(|e| perr(path, e))?
            .label(b.label)
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 4), (x + 20, y + 4)], color.mix(0.18).filled())
            });
    }
    for (i, s) in series.iter().enumerate() {
        let color = palette[i % palette.len()];
        let pts = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite());
        if s.dots {
            chart
                .draw_series(pts.map(|p| Circle::new(p, 2, color.filled())))
                .map_err(|e| perr(path, e))?
                .label(s.label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
        } else {
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(|e| perr(path, e))?
                .label(s.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| perr(path, e))?;
    root.present().map_err(|e| perr(path, e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_an_svg_with_labels() {
        let dir = std::env::temp_dir().join(format!("pulsar-nav-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.svg");
        xy_chart(
            &p,
            "title",
            "t [s]",
            "err [m]",
            &[Series {
                label: "x",
                points: vec![(0.0, 1.0), (1.0, 2.0), (2.0, f64::NAN)],
                dots: false,
            }],
        )
        .unwrap();
        let s = std::fs::read_to_string(&p).unwrap();
        assert!(s.contains("<svg") && s.contains("err [m]"));
        std::fs::remove_dir_all(dir).ok();
    }
}
