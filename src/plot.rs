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

/// The series colours, in turn (eight, so that a per-source plot of up to
/// seven sources and an "excluded" series never repeat a colour).
const PALETTE: [RGBColor; 8] = [
    RED,
    BLUE,
    GREEN,
    MAGENTA,
    CYAN,
    BLACK,
    RGBColor(255, 140, 0),
    RGBColor(128, 128, 128),
];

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
    let y1 = with_legend_headroom(y0, y1, series.len() + bands.len(), CHART_PLOT_PX);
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
    let palette = PALETTE;
    draw_bands(&mut chart, bands, &palette, path)?;
    draw_all(&mut chart, series, &palette, path)?;
    draw_legend(&mut chart).map_err(|e| perr(path, e))?;
    root.present().map_err(|e| perr(path, e))?;
    Ok(())
}

type Chart2d<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draws each band as a light polygon in the palette's colours in turn,
/// with its legend entry; non-finite points are left out.
fn draw_bands(
    chart: &mut Chart2d<'_, '_>,
    bands: &[Band],
    palette: &[RGBColor],
    path: &Path,
) -> Result<(), PlotError> {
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
    Ok(())
}

/// Writes an x-y chart with equal scales on both axes (a map, an orbit
/// seen from above) to an SVG file; the legend has its own strip on top.
pub fn map_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    const W: u32 = 800;
    const H: u32 = 800;
    let root = SVGBackend::new(path, (W, H)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let all = || series.iter().flat_map(|s| s.points.iter());
    let (x0, x1) = bounds(all(), |p| p.0);
    let (y0, y1) = bounds(all(), |p| p.1);
    // The plotting area is about (W - 115) x (H - 105) px: pad the shorter
    // span so that one unit is as long on both axes, then add the legend's
    // strip on top (the x span grows with it to keep the scales equal).
    let (pw, ph) = ((W - 115) as f64, (H - 105) as f64);
    let per_px = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (xc, yc) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (ya, mut yb) = (yc - 0.5 * per_px * ph, yc + 0.5 * per_px * ph);
    let top = with_legend_headroom(ya, yb, series.len(), ph);
    let grow = (top - yb) / (yb - ya);
    yb = top;
    let half_x = 0.5 * per_px * pw * (1.0 + grow);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(xc - half_x..xc + half_x, ya..yb)
        .map_err(|e| perr(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| perr(path, e))?;
    let palette = PALETTE;
    draw_all(&mut chart, series, &palette, path)?;
    draw_legend(&mut chart).map_err(|e| perr(path, e))?;
    root.present().map_err(|e| perr(path, e))?;
    Ok(())
}

/// Draws each series, dots or a line, in the palette's colours in turn,
/// with its legend entry; non-finite points are left out.
fn draw_all(
    chart: &mut Chart2d<'_, '_>,
    series: &[Series],
    palette: &[RGBColor],
    path: &Path,
) -> Result<(), PlotError> {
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
    Ok(())
}

/// Height of one legend row, px (12-px label font plus spacing; generous).
const LEGEND_ROW_PX: f64 = 18.0;
/// Legend margin inside its box, px.
const LEGEND_MARGIN_PX: u32 = 8;
/// The plotting area's height in a 600-px chart (less caption, margins and
/// the x label area), px; a lower estimate, so the headroom is never short.
const CHART_PLOT_PX: f64 = 470.0;

/// The upper y bound that leaves an empty strip at the top, tall enough
/// for a legend of `entries` rows: the legend sits there, above every data
/// point, and never covers one.
pub fn with_legend_headroom(y0: f64, y1: f64, entries: usize, plot_px: f64) -> f64 {
    if entries == 0 {
        return y1;
    }
    let legend_px = entries as f64 * LEGEND_ROW_PX + 2.0 * LEGEND_MARGIN_PX as f64 + 10.0;
    let frac = (legend_px / plot_px).min(0.8);
    y1 + (y1 - y0) * frac / (1.0 - frac)
}

/// The legend in the strip [`with_legend_headroom`] keeps free.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .margin(LEGEND_MARGIN_PX)
        .label_font(("sans-serif", 12))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
}

/// One panel of [`panels_chart`]: a y label and its series.
pub struct Panel<'a> {
    /// The y axis label.
    pub y_label: &'a str,
    /// The series.
    pub series: Vec<Series<'a>>,
}

/// One panel of [`band_panels_chart`]: a y label, its series and its
/// shaded bands (band `i` in the colour of series `i`).
pub struct BandPanel<'a> {
    /// The y axis label.
    pub y_label: &'a str,
    /// The series.
    pub series: Vec<Series<'a>>,
    /// The bands (e.g. ±3σ), drawn under the series.
    pub bands: Vec<Band<'a>>,
}

/// Writes panels stacked vertically that share the x axis label (the
/// paper's Fig. 2 layout: one coordinate per panel) to an SVG file.
pub fn panels_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<(), PlotError> {
    let views: Vec<(&str, &[Series], &[Band])> = panels
        .iter()
        .map(|p| (p.y_label, p.series.as_slice(), &[][..]))
        .collect();
    stacked(path, title, x_label, &views)
}

/// [`panels_chart`] with shaded bands in each panel (errors and their ±kσ
/// in radial / in-track / cross-track, say).
pub fn band_panels_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[BandPanel],
) -> Result<(), PlotError> {
    let views: Vec<(&str, &[Series], &[Band])> = panels
        .iter()
        .map(|p| (p.y_label, p.series.as_slice(), p.bands.as_slice()))
        .collect();
    stacked(path, title, x_label, &views)
}

/// The panels of [`panels_chart`] and [`band_panels_chart`].
fn stacked(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[(&str, &[Series], &[Band])],
) -> Result<(), PlotError> {
    const PANEL_PX: u32 = 230;
    let height = 40 + PANEL_PX * panels.len().max(1) as u32;
    let root = SVGBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| perr(path, e))?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    let palette = PALETTE;
    // Plotting height of one panel: less margins and the x label area.
    let plot_px = PANEL_PX as f64 - 2.0 * 8.0 - 40.0;
    for (&(y_label, series, bands), area) in panels.iter().zip(&areas) {
        let band_pts: Vec<(f64, f64)> = bands
            .iter()
            .flat_map(|b| b.points.iter().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]))
            .collect();
        let pts = || {
            series
                .iter()
                .flat_map(|s| s.points.iter())
                .chain(band_pts.iter())
        };
        let (x0, x1) = bounds(pts(), |p| p.0);
        let (y0, y1) = bounds(pts(), |p| p.1);
        let y1 = with_legend_headroom(y0, y1, series.len() + bands.len(), plot_px);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| perr(path, e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(|e| perr(path, e))?;
        draw_bands(&mut chart, bands, &palette, path)?;
        draw_all(&mut chart, series, &palette, path)?;
        draw_legend(&mut chart).map_err(|e| perr(path, e))?;
    }
    root.present().map_err(|e| perr(path, e))?;
    Ok(())
}

/// Writes a "two dimensions plus time" view (the paper's Fig. 1): points
/// (x, y, t) in a 3-D box with t vertical, the true world-line as a line
/// drawn over them.
pub fn worldline_3d(
    path: &Path,
    title: &str,
    axes: [&str; 3],
    truth: &[(f64, f64, f64)],
    fixes: &[(f64, f64, f64)],
) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let all: Vec<(f64, f64, f64)> = truth
        .iter()
        .chain(fixes)
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
        .collect();
    let xs: Vec<(f64, f64)> = all.iter().map(|p| (p.0, p.1)).collect();
    let ts: Vec<(f64, f64)> = all.iter().map(|p| (p.2, 0.0)).collect();
    let (x0, x1) = bounds(xs.iter(), |p| p.0);
    let (y0, y1) = bounds(xs.iter(), |p| p.1);
    let (t0, t1) = bounds(ts.iter(), |p| p.0);
    // Equal horizontal scales, as in a map.
    let half = 0.5 * (x1 - x0).max(y1 - y0);
    let (xc, yc) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let caption = format!(
        "{title}   [axes: {} →, {} into the page, {} ↑]",
        axes[0], axes[1], axes[2]
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 18))
        .margin(20)
        .build_cartesian_3d(xc - half..xc + half, t0..t1, yc - half..yc + half)
        .map_err(|e| perr(path, e))?;
    chart.with_projection(|mut pb| {
        pb.yaw = 0.6;
        pb.pitch = 0.25;
        pb.scale = 0.85;
        pb.into_matrix()
    });
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.12))
        .max_light_lines(4)
        .draw()
        .map_err(|e| perr(path, e))?;
    chart
        .draw_series(
            fixes
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
                .map(|&(x, y, t)| Circle::new((x, t, y), 2, BLUE.filled())),
        )
        .map_err(|e| perr(path, e))?
        .label("reconstructed")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
    chart
        .draw_series(LineSeries::new(
            truth.iter().map(|&(x, y, t)| (x, t, y)),
            RED.stroke_width(3),
        ))
        .map_err(|e| perr(path, e))?
        .label("true world-line")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    // The projected box leaves the top-left corner of the canvas empty.
    draw_legend(&mut chart).map_err(|e| perr(path, e))?;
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
        let q = dir.join("b.svg");
        panels_chart(
            &q,
            "panels",
            "reception",
            &[
                Panel {
                    y_label: "x [m]",
                    series: vec![Series {
                        label: "x",
                        points: vec![(0.0, 1.0), (1.0, -1.0)],
                        dots: true,
                    }],
                },
                Panel {
                    y_label: "Δt [ns]",
                    series: vec![],
                },
            ],
        )
        .unwrap();
        let s = std::fs::read_to_string(&q).unwrap();
        assert!(s.contains("x [m]") && s.contains("Δt [ns]"));
        let w = dir.join("c.svg");
        worldline_3d(
            &w,
            "rest",
            ["x [m]", "y [m]", "t [s]"],
            &[(0.0, 0.0, 0.0), (0.0, 0.0, 1.0)],
            &[(0.5, -0.2, 0.3), (f64::NAN, 0.0, 0.0)],
        )
        .unwrap();
        assert!(std::fs::read_to_string(&w)
            .unwrap()
            .contains("true world-line"));
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn legend_headroom_is_above_every_point() {
        for n in [1usize, 3, 6] {
            let (y0, y1) = (-2.0, 5.0);
            let top = with_legend_headroom(y0, y1, n, CHART_PLOT_PX);
            // The empty strip above y1, in pixels, holds the legend box.
            let strip_px = (top - y1) / (top - y0) * CHART_PLOT_PX;
            let legend_px = n as f64 * LEGEND_ROW_PX + 2.0 * LEGEND_MARGIN_PX as f64 + 5.0;
            assert!(strip_px >= legend_px, "{n}: {strip_px} < {legend_px}");
            // ... and not much more than it.
            assert!(strip_px < legend_px + 12.0, "{n}: {strip_px}");
        }
        assert_eq!(with_legend_headroom(0.0, 1.0, 0, CHART_PLOT_PX), 1.0);
    }
}
