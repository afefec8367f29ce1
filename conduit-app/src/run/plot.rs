//! `trajectories.png`, drawn like the paper's Fig. 1: one panel per force model with the conduit
//! outline in metres, every disk's path (one colour per disk, the same in every panel), a circle
//! at each disk's final position, and the contacts (crosses for the bed and walls, diamonds
//! between disks). The conduit is 20 times longer than high, so the height is drawn exaggerated;
//! each panel's title states by how much.

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

use super::Outcome;
use crate::canvas::{Canvas, register_font};
use crate::scene::Scene;

/// Image width in pixels.
const WIDTH: u32 = 1600;
/// Panel height in pixels.
const PANEL_HEIGHT: u32 = 420;

/// What a model's panel title says it is.
fn model_title(model: &str) -> String {
    match model {
        "resolved" => "resolved model: disks on the grid, momentum exchange".into(),
        "explicit" => "explicit model: drag, lift and added mass (Wiberg & Smith)".into(),
        other => format!("{other} model"),
    }
}

/// Draws the trajectories of `outcome` into `path`.
pub fn draw(path: &Path, outcome: &Outcome, scene: &Scene) -> Result<()> {
    register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    let panels = outcome.models.len().max(1);
    let root = Canvas::new(path, (WIDTH, PANEL_HEIGHT * panels as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(
            &format!(
                "Disk trajectories, {:.2} s ({} disks); {} contacts in all",
                outcome.steps as f64 * scene_dt(outcome),
                scene.particles.disk.len(),
                outcome.collisions.len()
            ),
            ("sans-serif", 22),
        )
        .map_err(|e| err(&e))?;
    let (length, h) = (scene.conduit.length, scene.conduit.height);
    // The stretch of the conduit the disks visit (from the inlet, to the next 5 cm past the
    // farthest disk), so that short runs are not lost in a long conduit.
    let reach = outcome
        .samples
        .iter()
        .map(|s| s.position[0] + scene.particles.disk[s.particle].radius)
        .filter(|x| x.is_finite())
        .fold(0.0f64, f64::max);
    let l = if reach < 0.7 * length {
        ((reach / 0.05).floor() + 1.0) * 0.05
    } else {
        length
    };
    let shown = if l < length {
        format!("x = 0 to {l:.2} m of the {length:.2} m conduit; ")
    } else {
        String::new()
    };
    for (m, area) in root.split_evenly((panels, 1)).iter().enumerate() {
        let name = outcome.models.get(m).map_or("model", String::as_str);
        // The exaggeration is known once the plotting area is laid out; lay it out once with
        // a placeholder caption of the same height, then draw the panel.
        let build = |caption: &str| {
            ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 18))
                .margin(10)
                .margin_right(28)
                .x_label_area_size(44)
                .y_label_area_size(76)
                .build_cartesian_2d(0.0..l, 0.0..h)
        };
        let probe = build(name).map_err(|e| err(&e))?;
        let (pw, ph) = probe.plotting_area().dim_in_pixel();
        drop(probe);
        area.fill(&WHITE).map_err(|e| err(&e))?;
        let exaggeration = (f64::from(ph) / h) / (f64::from(pw) / l);
        let mut chart = build(&format!(
            "{}; {shown}height exaggerated {exaggeration:.1}x",
            model_title(name)
        ))
        .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x along the conduit (m)")
            .y_desc("y above the bed (m)")
            .x_labels(13)
            .y_labels(5)
            .x_label_formatter(&|v| format!("{v:.2}"))
            .y_label_formatter(&|v| format!("{v:.3}"))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(&e))?;
        // The bed, the lid and the inlet (the outlet too where the whole conduit shows).
        let mut outline = vec![(l, h), (0.0, h), (0.0, 0.0), (l, 0.0)];
        if l >= length {
            outline.push((l, h));
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                outline,
                BLACK.stroke_width(2),
            )))
            .map_err(|e| err(&e))?;
        for (k, disk) in scene.particles.disk.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let path: Vec<(f64, f64)> = outcome
                .samples
                .iter()
                .filter(|s| s.model == m && s.particle == k)
                .map(|s| (s.position[0], s.position[1]))
                .collect();
            let Some(&last) = path.last() else {
                continue;
            };
            chart
                .draw_series(LineSeries::new(path, colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(format!("disk {k} (r = {:.1} mm)", disk.radius * 1e3))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            // The disk at its final position, its radius to scale along x.
            let pixels = (disk.radius / l * f64::from(pw)).max(2.0) as i32;
            let last = (last.0.min(l), last.1);
            chart
                .draw_series(std::iter::once(Circle::new(
                    last,
                    pixels,
                    colour.stroke_width(2),
                )))
                .map_err(|e| err(&e))?;
        }
        let contacts = |pair: bool| {
            outcome
                .collisions
                .iter()
                .filter(move |c| c.model == m && (c.kind == "particle-particle") == pair)
                .map(|c| (c.point[0], c.point[1]))
        };
        chart
            .draw_series(contacts(false).map(|p| Cross::new(p, 5, BLACK.stroke_width(2))))
            .map_err(|e| err(&e))?
            .label("contact with a wall")
            .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
        chart
            .draw_series(contacts(true).map(|p| TriangleMarker::new(p, 6, RED.stroke_width(2))))
            .map_err(|e| err(&e))?
            .label("contact between disks")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, RED.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Seconds per step of the run, from its samples (0 before the first).
fn scene_dt(outcome: &Outcome) -> f64 {
    outcome
        .samples
        .iter()
        .rev()
        .find(|s| s.step > 0)
        .map_or(0.0, |s| s.time / s.step as f64)
}
