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
    draw_legend(&mut chart, path)?;
    root.present().map_err(|e| err(path, e))
}

type LineChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The legend box every line figure draws.
fn draw_legend<'a, 'b: 'a>(chart: &mut LineChart<'a, 'b>, path: &Path) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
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

/// Panels stacked vertically sharing the x axis (`x_desc`), to an SVG file. With `equal_axes`
/// and a single panel, x and y get the same scale (for paths in a plane).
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
            let half = ((x1 - x0).max(y1 - y0)) / 2.0;
            let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            (x0, x1, y0, y1) = (cx - half, cx + half, cy - half, cy + half);
        }
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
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
        draw_legend(&mut chart, path)?;
    }
    root.present().map_err(|e| err(path, e))
}
