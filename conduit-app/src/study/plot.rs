//! `study.png`: error against wall time on log-log axes, one series per operator/precision, each
//! resolution labelled once (at its fastest point), and the Pareto front (the configurations no
//! faster one beats) drawn as a dashed black line.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

use super::{Row, pareto};

/// Powers of ten bracketing `lo..hi`.
pub(crate) fn decades(lo: f64, hi: f64) -> (f64, f64) {
    (
        10f64.powf(lo.log10().floor()),
        10f64.powf(hi.log10().ceil()),
    )
}

/// What a study's error metric measures, in words and units, for an axis.
pub(crate) fn metric_label(metric: &str) -> String {
    match metric {
        "l2_velocity" => "velocity error, relative L2 norm against the exact solution (-)".into(),
        "max_centreline_error_ghia" => {
            "largest centreline velocity error against Ghia et al. (1982) (/ lid speed)".into()
        }
        "cd_relative_error" => "drag coefficient error, |cD - 5.58| / 5.58 (-)".into(),
        "trajectory_distance_over_height" => {
            "mean distance to the finest grid's trajectories (/ conduit height)".into()
        }
        "kinetic_energy_lost" => "kinetic energy lost, relative to the start (-)".into(),
        other => other.to_string(),
    }
}

/// Tick labels of a log axis: the powers of ten as 1e-3, the steps between as 2e-3, 5e-3.
pub(crate) fn log_tick(v: f64) -> String {
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    let m = m.round();
    if m >= 10.0 {
        format!("1e{}", e + 1.0)
    } else {
        format!("{m:.0}e{e}")
    }
}

/// Draws the rows of one study into `path`.
pub fn draw(path: &Path, title: &str, rows: &[Row]) -> Result<()> {
    crate::canvas::register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    let points: Vec<&Row> = rows
        .iter()
        .filter(|r| r.measured() && r.wall_seconds > 0.0)
        .collect();
    let root = crate::canvas::Canvas::new(path, (1000, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    if points.is_empty() {
        root.titled(
            &format!("{title}: no healthy run with an error to plot"),
            ("sans-serif", 22),
        )
        .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
        return Ok(());
    }
    let fold = |f: fn(&Row) -> f64, min: bool| {
        points
            .iter()
            .map(|r| f(r))
            .fold(if min { f64::INFINITY } else { 0.0 }, |a, b| {
                if min { a.min(b) } else { a.max(b) }
            })
    };
    // Room around the points (a point on a decade would sit on the frame), and on the left for
    // the resolution labels.
    let (t0, t1) = decades(
        fold(|r| r.wall_seconds, true) / 3.0,
        fold(|r| r.wall_seconds, false) * 1.3,
    );
    let (e0, e1) = decades(
        fold(|r| r.error, true) / 1.3,
        fold(|r| r.error, false) * 1.3,
    );
    let metric = &points[0].error_metric;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d((t0..t1).log_scale(), (e0..e1).log_scale())
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("wall time of the stepping (s)")
        .y_desc(metric_label(metric))
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v| log_tick(*v))
        .y_label_formatter(&|v| log_tick(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(|e| err(&e))?;
    // Each resolution is labelled once, at its fastest point: the labels of one n in several
    // series would sit on top of each other.
    let mut fastest: BTreeMap<usize, &Row> = BTreeMap::new();
    for r in &points {
        let e = fastest.entry(r.n).or_insert(r);
        if r.wall_seconds < e.wall_seconds {
            *e = r;
        }
    }
    let mut series: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in &points {
        series.entry(r.series()).or_default().push(r);
    }
    for (k, (name, mut pts)) in series.into_iter().enumerate() {
        pts.sort_by_key(|r| r.n);
        let colour = Palette99::pick(k).to_rgba();
        let line: Vec<(f64, f64)> = pts.iter().map(|r| (r.wall_seconds, r.error)).collect();
        chart
            .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(
                pts.iter()
                    .map(|r| Circle::new((r.wall_seconds, r.error), 4, colour.filled())),
            )
            .map_err(|e| err(&e))?;
    }
    let font = ("sans-serif", 14).into_font().color(&BLACK);
    chart
        .draw_series(fastest.values().map(|r| {
            EmptyElement::at((r.wall_seconds, r.error))
                + Text::new(format!("n={}", r.n), (-62, -6), font.clone())
        }))
        .map_err(|e| err(&e))?;
    let front: Vec<(f64, f64)> = pareto(rows)
        .iter()
        .map(|r| (r.wall_seconds, r.error))
        .collect();
    chart
        .draw_series(DashedLineSeries::new(front, 6, 4, BLACK.stroke_width(1)))
        .map_err(|e| err(&e))?
        .label("Pareto front")
        .legend(|(x, y)| {
            plotters::element::DashedPathElement::new(
                vec![(x, y), (x + 20, y)],
                6,
                4,
                BLACK.stroke_width(1),
            )
        });
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
