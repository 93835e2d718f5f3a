//! SVG figures (plotters): an evaluation's confusion matrix and training curves, and stacked
//! time-series panels for platform runs (angles against setpoints, errors, paths).

use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::hgr::EpochStats;
use plotters::prelude::*;
use std::path::Path;

/// Errors of plotting: the file that could not be drawn and why.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot draw the figure: {msg}")]
pub struct PlotError {
    path: String,
    msg: String,
}

fn err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}

/// Draws `confusion[true][predicted]` as a grid of shaded cells with counts, rows normalised
/// for the shade, to an SVG file.
pub fn confusion_svg(
    path: &Path,
    title: &str,
    confusion: &[[usize; GESTURE_COUNT]; GESTURE_COUNT],
) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, (640, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(0i32..GESTURE_COUNT as i32, 0i32..GESTURE_COUNT as i32)
        .map_err(|e| err(path, e))?;
    let name = |v: &i32| -> String {
        Gesture::from_index(*v as usize)
            .map(|g| g.name().to_string())
            .unwrap_or_default()
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("predicted")
        .y_desc("true")
        .x_labels(GESTURE_COUNT)
        .y_labels(GESTURE_COUNT)
        .x_label_formatter(&name)
        .y_label_formatter(&|v: &i32| name(&(GESTURE_COUNT as i32 - 1 - *v)))
        .draw()
        .map_err(|e| err(path, e))?;
    for (t, row) in confusion.iter().enumerate() {
        let total: usize = row.iter().sum::<usize>().max(1);
        let y = (GESTURE_COUNT - 1 - t) as i32;
        for (p, &count) in row.iter().enumerate() {
            let share = count as f64 / total as f64;
            let shade = (255.0 * (1.0 - share)) as u8;
            let colour = if t == p {
                RGBColor(shade, 255, shade)
            } else {
                RGBColor(255, shade, shade)
            };
            let x = p as i32;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x, y), (x + 1, y + 1)],
                    colour.filled(),
                )))
                .map_err(|e| err(path, e))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    count.to_string(),
                    (x, y + 1),
                    ("sans-serif", 18).into_font(),
                )))
                .map_err(|e| err(path, e))?;
        }
    }
    root.present().map_err(|e| err(path, e))
}

/// Draws training curves (window accuracy per epoch, one line per user) to an SVG file.
pub fn curves_svg(
    path: &Path,
    title: &str,
    curves: &[(String, Vec<EpochStats>)],
) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let epochs = curves
        .iter()
        .map(|(_, c)| c.len())
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(1.0..epochs.max(2.0), 0.0..100.0)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("epoch")
        .y_desc("training window accuracy %")
        .draw()
        .map_err(|e| err(path, e))?;
    for (i, (user, curve)) in curves.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                curve
                    .iter()
                    .map(|s| (s.epoch as f64, 100.0 * s.window_accuracy)),
                colour.stroke_width(2),
            ))
            .map_err(|e| err(path, e))?
            .label(user.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
    }
    draw_legend(&mut chart, path, None)?;
    root.present().map_err(|e| err(path, e))
}

type LineChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The legend box every line figure draws.
fn draw_legend<'a, 'b: 'a>(
    chart: &mut LineChart<'a, 'b>,
    path: &Path,
    position: Option<SeriesLabelPosition>,
) -> Result<(), PlotError> {
    let mut labels = chart.configure_series_labels();
    if let Some(position) = position {
        labels.position(position);
    }
    labels
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(path, e))
}

/// One line of a time-series panel.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line colour (r, g, b).
    pub rgb: (u8, u8, u8),
    /// (x, y) points in x order.
    pub points: Vec<(f64, f64)>,
}

/// One panel of a stacked figure.
pub struct Panel {
    /// The panel's y-axis description (with unit).
    pub y_desc: String,
    /// Its lines.
    pub series: Vec<Series>,
}

fn range_of(series: &[Series], pick: impl Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in series.iter().flat_map(|s| s.points.iter()) {
        let v = pick(p);
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 1.0, hi + 1.0);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Margin around each panel, pixels.
const MARGIN_PX: f64 = 10.0;
/// Height of the x-axis label area, pixels.
const X_LABELS_PX: f64 = 35.0;
/// Width of the y-axis label area, pixels.
const Y_LABELS_PX: f64 = 60.0;
/// Share of the data's height added above it in an equal-axes plot, so the legend sits over
/// empty plane instead of on the path.
const LEGEND_HEADROOM: f64 = 0.35;

/// Ranges around `x` and `y` (each (low, high)) widened so one data unit spans the same number
/// of pixels on both axes of a plotting area `plot_px` (width, height) in pixels: a square in
/// the data is drawn square.
pub fn equal_scale_ranges(
    x: (f64, f64),
    y: (f64, f64),
    plot_px: (f64, f64),
) -> (f64, f64, f64, f64) {
    let (w, h) = (plot_px.0.max(1.0), plot_px.1.max(1.0));
    let per_px = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
    let (cx, cy) = ((x.0 + x.1) / 2.0, (y.0 + y.1) / 2.0);
    let (hx, hy) = (per_px * w / 2.0, per_px * h / 2.0);
    (cx - hx, cx + hx, cy - hy, cy + hy)
}

/// Panels stacked vertically sharing the x axis (`x_desc`), to an SVG file. With `equal_axes`
/// and a single panel, x and y get the same scale in pixels (for paths in a plane) and the
/// legend sits in headroom above the data.
pub fn panels_svg(
    path: &Path,
    title: &str,
    x_desc: &str,
    panels: &[Panel],
    equal_axes: bool,
) -> Result<(), PlotError> {
    let height = if equal_axes {
        720
    } else {
        220 * panels.len().max(1) as u32 + 40
    };
    let root = SVGBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| err(path, e))?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (mut x0, mut x1) = range_of(&panel.series, |p| p.0);
        let (mut y0, mut y1) = range_of(&panel.series, |p| p.1);
        if equal_axes {
            // Headroom above the path for the legend, then one metre per pixel both ways.
            y1 += LEGEND_HEADROOM * (y1 - y0);
            let (w, h) = area.dim_in_pixel();
            let plot_px = (
                f64::from(w) - 2.0 * MARGIN_PX - Y_LABELS_PX,
                f64::from(h) - 2.0 * MARGIN_PX - X_LABELS_PX,
            );
            (x0, x1, y0, y1) = equal_scale_ranges((x0, x1), (y0, y1), plot_px);
        }
        let mut chart = ChartBuilder::on(area)
            .margin(MARGIN_PX as u32)
            .x_label_area_size(X_LABELS_PX as u32)
            .y_label_area_size(Y_LABELS_PX as u32)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(panel.y_desc.as_str())
            .draw()
            .map_err(|e| err(path, e))?;
        for s in &panel.series {
            let colour = RGBColor(s.rgb.0, s.rgb.1, s.rgb.2);
            chart
                .draw_series(LineSeries::new(
                    s.points
                        .iter()
                        .copied()
                        .filter(|p| p.0.is_finite() && p.1.is_finite()),
                    colour.stroke_width(2),
                ))
                .map_err(|e| err(path, e))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
        }
        // In a plane the legend goes to the headroom's corner; elsewhere plotters' place.
        let legend_at = equal_axes.then_some(SeriesLabelPosition::UpperLeft);
        draw_legend(&mut chart, path, legend_at)?;
    }
    root.present().map_err(|e| err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_scale_ranges_give_one_unit_per_pixel_both_ways() {
        // A 0.1 m square on a 4:3 plotting area: the 4:3 rectangle the old figure drew.
        let (x0, x1, y0, y1) = equal_scale_ranges((0.0, 0.1), (0.0, 0.1), (800.0, 600.0));
        let (per_px_x, per_px_y) = ((x1 - x0) / 800.0, (y1 - y0) / 600.0);
        assert!(
            (per_px_x - per_px_y).abs() < 1e-12,
            "{per_px_x} vs {per_px_y}"
        );
        // Nothing of the data is cut, and it stays centred.
        assert!(x0 <= 0.0 && x1 >= 0.1 && y0 <= 0.0 && y1 >= 0.1);
        assert!(((x0 + x1) / 2.0 - 0.05).abs() < 1e-12);
        assert!(((y0 + y1) / 2.0 - 0.05).abs() < 1e-12);
    }

    #[test]
    fn equal_axes_figure_is_written() {
        let dir = std::env::temp_dir().join(format!("myopilot-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("square.svg");
        let square = vec![(0.0, 0.0), (0.1, 0.0), (0.1, 0.1), (0.0, 0.1), (0.0, 0.0)];
        let panel = Panel {
            y_desc: "z [m]".into(),
            series: vec![Series {
                label: "square".into(),
                rgb: (0, 0, 0),
                points: square,
            }],
        };
        panels_svg(&path, "t", "y [m]", &[panel], true).expect("svg");
        let svg = std::fs::read_to_string(&path).expect("read back");
        assert!(svg.contains("square"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
