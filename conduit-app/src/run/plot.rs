//! `trajectories.png`: one panel per force model, the conduit outline, every disk's path (one
//! colour per disk, a circle at its final position and size) and the collision points (crosses).
//! The height is drawn exaggerated (the conduit is 20 times longer than high), so each panel
//! keeps a readable aspect; the panels carry no text, the CSV files hold the numbers.

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

use super::Outcome;
use crate::scene::Scene;

/// Image width in pixels.
const WIDTH: u32 = 1600;
/// Panel height in pixels.
const PANEL_HEIGHT: u32 = 400;

/// Draws the trajectories of `outcome` into `path`.
pub fn draw(path: &Path, outcome: &Outcome, scene: &Scene) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    let panels = outcome.models.len().max(1);
    let root = BitMapBackend::new(path, (WIDTH, PANEL_HEIGHT * panels as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (l, h) = (scene.conduit.length, scene.conduit.height);
    for (m, area) in root.split_evenly((panels, 1)).iter().enumerate() {
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .build_cartesian_2d(0.0..l, 0.0..h)
            .map_err(|e| err(&e))?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, 0.0), (l, h)],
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
            if path.is_empty() {
                continue;
            }
            let last = *path.last().expect("non-empty");
            chart
                .draw_series(LineSeries::new(path, colour.stroke_width(2)))
                .map_err(|e| err(&e))?;
            // The disk at its final position, to scale in pixels along x.
            let pixels = (disk.radius / l * f64::from(WIDTH)).max(2.0) as i32;
            chart
                .draw_series(std::iter::once(Circle::new(
                    last,
                    pixels,
                    colour.stroke_width(2),
                )))
                .map_err(|e| err(&e))?;
        }
        chart
            .draw_series(
                outcome
                    .collisions
                    .iter()
                    .filter(|c| c.model == m)
                    .map(|c| Cross::new((c.point[0], c.point[1]), 4, BLACK.stroke_width(1))),
            )
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
