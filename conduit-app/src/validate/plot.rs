//! The picture a validation case writes beside its CSVs with `--out`: one or more panels, each
//! with the computed curves (lines) and the reference's values (markers), axes named with their
//! quantities and units, and a legend.

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

use crate::canvas::{Canvas, register_font};

/// A named series of (x, y) points.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A series labelled `label`.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
        }
    }
}

/// One panel: computed curves as lines, reference values as markers.
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// x axis: quantity and unit.
    pub x_label: String,
    /// y axis: quantity and unit.
    pub y_label: String,
    /// Computed curves.
    pub lines: Vec<Series>,
    /// Reference values.
    pub markers: Vec<Series>,
}

/// The range of `values` with 5% room on each side (a unit range around a single value).
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let room = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    (lo - room, hi + room)
}

/// Draws `panels` side by side under `title` into `path`.
pub fn draw(path: &Path, title: &str, panels: &[Panel]) -> Result<()> {
    register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    let columns = panels.len().max(1);
    let root = Canvas::new(path, ((640 * columns as u32).max(960), 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| err(&e))?;
    for (panel, area) in panels.iter().zip(root.split_evenly((1, columns)).iter()) {
        let all = || {
            panel
                .lines
                .iter()
                .chain(&panel.markers)
                .flat_map(|s| s.points.iter().copied())
        };
        let (x0, x1) = padded(all().map(|p| p.0));
        let (y0, y1) = padded(all().map(|p| p.1));
        // Headroom above the data for the legend (upper left).
        let y1 = y1 + 0.22 * (y1 - y0);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 17))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .x_label_formatter(&|v| format!("{v:.3}"))
            .y_label_formatter(&|v| format!("{v:.3}"))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| err(&e))?;
        for (k, s) in panel.lines.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(s.points.clone(), colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(s.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            // A curve of a few points (a convergence series) shows where its points are.
            if s.points.len() <= 24 {
                chart
                    .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                    .map_err(|e| err(&e))?;
            }
        }
        for (k, s) in panel.markers.iter().enumerate() {
            let colour = if panel.markers.len() == 1 {
                BLACK.to_rgba()
            } else {
                Palette99::pick(k + panel.lines.len()).to_rgba()
            };
            chart
                .draw_series(
                    s.points
                        .iter()
                        .map(move |&p| Circle::new(p, 4, colour.stroke_width(2))),
                )
                .map_err(|e| err(&e))?
                .label(s.label.as_str())
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
