//! The field files of a run: each model's fields and disks at one step as VTK image and poly
//! data (whole, or one piece per rank with the parallel image naming them), and the `.pvd`
//! series that list them.

use std::path::Path;

use anyhow::Result;
use lbm_particles::Disk;

use crate::run::fluid::FluidSide;
use crate::scene::{Derived, Scene};

/// The disk covering node (x, y) (its centre at x + 1/2, y + 1/2, lattice units): the one whose
/// surface is farthest outside the node, if any reaches it.
fn covering_disk(disks: &[Disk], x: usize, y: usize) -> Option<usize> {
    let p = [x as f64 + 0.5, y as f64 + 0.5];
    disks
        .iter()
        .enumerate()
        .map(|(k, d)| (k, d.radius - (p[0] - d.center[0]).hypot(p[1] - d.center[1])))
        .filter(|&(_, inside)| inside >= 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

/// What one frame of a model's fields and disks is computed from.
pub struct Frame<'a> {
    /// Whether the model's disks are resolved (their cells then carry the rigid-body motion).
    pub resolved: bool,
    /// The step of the frame.
    pub step: u64,
    /// The model's fluid (on several ranks, synced: the whole field).
    pub fluid: &'a dyn FluidSide,
    /// The model's disks.
    pub disks: &'a [Disk],
    /// The scene (the reference density).
    pub scene: &'a Scene,
    /// The lattice's units.
    pub derived: &'a Derived,
}

/// The files of one frame of a model whose fields each rank writes a piece of (VTK's parallel
/// image): the `.pvti` and the disks' `.vtp`, which the first rank writes, and the pieces.
pub struct PieceNames {
    /// `<model>_<step>.pvti`, naming every rank's piece.
    pub parallel: String,
    /// `<model>_disks_<step>.vtp`.
    pub disks: String,
    /// Every rank's piece, `<model>_<step>_p<rank>.vti`, in rank order.
    pub pieces: Vec<String>,
}

/// The point columns of rank `rank`'s piece of a field `nx` points wide cut into `column_starts`
/// (each rank's first column, in rank order): its own columns and the next rank's first, which
/// VTK's pieces share (so that the assembled image has no gap between them).
fn piece_columns(
    nx: usize,
    column_starts: &[usize],
    rank: usize,
) -> std::ops::RangeInclusive<usize> {
    let end = column_starts.get(rank + 1).copied().unwrap_or(nx - 1);
    column_starts[rank]..=end
}

impl Frame<'_> {
    /// Writes the frame of model `model` into `dir`: `<model>_<step>.vti` (image data, points
    /// at the cell centres: `density` kg/m^3, `pressure` Pa relative to the reference density,
    /// `velocity` m/s, `vorticity` 1/s, `solid`: 0 in fluid, disk id + 1 inside a disk) and
    /// `<model>_disks_<step>.vtp` (each disk a polygon with its `id`, `radius` m, `centre` m,
    /// `velocity` m/s and `angular_velocity` rad/s). In the resolved model the cells inside a
    /// disk carry its rigid-body velocity (also at step 0, before the coupling first covers
    /// them); the explicit model's fluid does not see its disks, so its cells keep their fluid
    /// velocity and `solid` only marks the disk outlines. Returns the two file names.
    pub fn write_whole(&self, dir: &Path, model: &str) -> Result<[String; 2]> {
        let field = format!("{model}_{:08}.vti", self.step);
        self.write_fields(&dir.join(&field), 0..=self.fluid.size().0 - 1)?;
        Ok([field, self.write_disks(dir, model)?])
    }

    /// Writes rank `rank`'s piece of the frame's fields (the columns `piece_columns` gives it,
    /// the same values as the whole frame's there), and on the first rank the `.pvti` naming
    /// every rank's piece and the disks' `.vtp`. `column_starts`: each rank's first column.
    pub fn write_piece(
        &self,
        dir: &Path,
        model: &str,
        column_starts: &[usize],
        rank: usize,
    ) -> Result<PieceNames> {
        let (nx, ny) = self.fluid.size();
        let step = self.step;
        let pieces: Vec<String> = (0..column_starts.len())
            .map(|r| format!("{model}_{step:08}_p{r}.vti"))
            .collect();
        let arrays = self.write_fields(
            &dir.join(&pieces[rank]),
            piece_columns(nx, column_starts, rank),
        )?;
        let parallel = format!("{model}_{step:08}.pvti");
        let disks = format!("{model}_disks_{step:08}.vtp");
        if rank == 0 {
            let images: Vec<_> = (0..column_starts.len())
                .map(|r| {
                    let columns = piece_columns(nx, column_starts, r);
                    (self.image(columns, ny), pieces[r].clone())
                })
                .collect();
            let whole = self.image(0..=nx - 1, ny);
            crate::vtk::write_parallel_image(&dir.join(&parallel), &whole, &arrays, &images)?;
            self.write_disks(dir, model)?;
        }
        Ok(PieceNames {
            parallel,
            disks,
            pieces,
        })
    }

    /// The image of the point columns `columns` (every row).
    fn image(&self, columns: std::ops::RangeInclusive<usize>, ny: usize) -> crate::vtk::Image {
        let dx = self.derived.dx;
        crate::vtk::Image {
            size: (columns.end() + 1 - columns.start(), ny),
            start: (*columns.start(), 0),
            origin: [0.5 * dx, 0.5 * dx],
            spacing: dx,
        }
    }

    /// Writes the fields of the point columns `columns` into `path` (every column: the whole
    /// frame; the values of a column do not depend on which columns a file holds); returns
    /// the arrays written.
    fn write_fields(
        &self,
        path: &Path,
        columns: std::ops::RangeInclusive<usize>,
    ) -> Result<Vec<crate::vtk::ArrayInfo>> {
        let (fluid, disks, resolved) = (self.fluid, self.disks, self.resolved);
        let (nx, ny) = fluid.size();
        let (dx, dt) = (self.derived.dx, self.derived.dt);
        let rho0 = self.scene.fluid.density;
        let speed = dx / dt;
        // p = c_s^2 (rho - rho0), with c_s^2 = 1/3 in lattice units.
        let pressure_scale = rho0 * speed * speed / 3.0;
        // The vorticity's differences reach one column past each side.
        let (first, last) = (*columns.start(), *columns.end());
        let reach = first.saturating_sub(1)..=(last + 1).min(nx - 1);
        let width = reach.end() + 1 - reach.start();
        let cells = (last + 1 - first) * ny;
        let mut density = Vec::with_capacity(cells);
        let mut pressure = Vec::with_capacity(cells);
        let mut solid = Vec::with_capacity(cells);
        // Lattice velocity of every node reached (the rigid-body motion in covered cells), for
        // the vorticity's differences.
        let mut u = Vec::with_capacity(width * ny);
        for y in 0..ny {
            for x in reach.clone() {
                let disk = covering_disk(disks, x, y);
                let covered = fluid.is_solid(x, y);
                let own = columns.contains(&x);
                if own {
                    solid.push(disk.map_or(0, |k| k as i32 + 1));
                }
                match (resolved, disk) {
                    (true, Some(k)) => {
                        let d = &disks[k];
                        let r = [x as f64 + 0.5 - d.center[0], y as f64 + 0.5 - d.center[1]];
                        u.push([
                            d.velocity[0] - d.omega * r[1],
                            d.velocity[1] + d.omega * r[0],
                        ]);
                        if own {
                            density.push(rho0 as f32);
                            pressure.push(0.0f32);
                        }
                    }
                    _ => {
                        let (rho, v) = if covered {
                            (1.0, [0.0; 2])
                        } else {
                            fluid.macroscopic(x, y)
                        };
                        u.push(v);
                        if own {
                            density.push((rho * rho0) as f32);
                            pressure.push(((rho - 1.0) * pressure_scale) as f32);
                        }
                    }
                }
            }
        }
        let at = |x: usize, y: usize| u[y * width + x - reach.start()];
        // Central differences inside, one-sided at the edges; per cell, then per second.
        let derivative = |i: usize, n: usize, f: &dyn Fn(usize) -> f64| -> f64 {
            if n < 2 {
                0.0
            } else if i == 0 {
                f(1) - f(0)
            } else if i == n - 1 {
                f(n - 1) - f(n - 2)
            } else {
                0.5 * (f(i + 1) - f(i - 1))
            }
        };
        let mut velocity = Vec::with_capacity(3 * cells);
        let mut vorticity = Vec::with_capacity(cells);
        for y in 0..ny {
            for x in columns.clone() {
                let v = at(x, y);
                velocity.extend([(v[0] * speed) as f32, (v[1] * speed) as f32, 0.0]);
                let dv_dx = derivative(x, nx, &|i| at(i, y)[1]);
                let du_dy = derivative(y, ny, &|j| at(x, j)[0]);
                vorticity.push(((dv_dx - du_dy) / dt) as f32);
            }
        }
        let time = self.step as f64 * dt;
        let mut arrays = crate::vtk::Appended::default();
        let ids = [
            arrays.f32("density", 1, &density),
            arrays.f32("pressure", 1, &pressure),
            arrays.f32("velocity", 3, &velocity),
            arrays.f32("vorticity", 1, &vorticity),
            arrays.i32("solid", &solid),
        ];
        let image = self.image(columns, ny);
        crate::vtk::write_image(path, &image, time, &arrays, &ids)?;
        Ok(arrays.infos(&ids))
    }

    /// Writes `<model>_disks_<step>.vtp` into `dir`; returns its name.
    fn write_disks(&self, dir: &Path, model: &str) -> Result<String> {
        let (dx, dt) = (self.derived.dx, self.derived.dt);
        let speed = dx / dt;
        let time = self.step as f64 * dt;
        let disks = self.disks;
        // Each disk as a 64-sided polygon, so that it shows without a glyph filter.
        const SIDES: usize = 64;
        let mut polygons = crate::vtk::Polygons {
            points: Vec::with_capacity(SIDES * disks.len()),
            sides: vec![SIDES; disks.len()],
        };
        for d in disks {
            for i in 0..SIDES {
                let a = std::f64::consts::TAU * i as f64 / SIDES as f64;
                polygons.points.push([
                    (d.center[0] + d.radius * a.cos()) * dx,
                    (d.center[1] + d.radius * a.sin()) * dx,
                    0.0,
                ]);
            }
        }
        let mut cells = crate::vtk::Appended::default();
        let id: Vec<i32> = (0..disks.len() as i32).collect();
        let radius: Vec<f64> = disks.iter().map(|d| d.radius * dx).collect();
        let centre: Vec<f64> = disks
            .iter()
            .flat_map(|d| [d.center[0] * dx, d.center[1] * dx, 0.0])
            .collect();
        let disk_velocity: Vec<f64> = disks
            .iter()
            .flat_map(|d| [d.velocity[0] * speed, d.velocity[1] * speed, 0.0])
            .collect();
        let omega: Vec<f64> = disks.iter().map(|d| d.omega / dt).collect();
        let cell_ids = [
            cells.i32("id", &id),
            cells.f64("radius", 1, &radius),
            cells.f64("centre", 3, &centre),
            cells.f64("velocity", 3, &disk_velocity),
            cells.f64("angular_velocity", 1, &omega),
        ];
        let shapes = format!("{model}_disks_{:08}.vtp", self.step);
        crate::vtk::write_polygons(&dir.join(&shapes), &polygons, time, cells, &cell_ids)?;
        Ok(shapes)
    }
}

/// Writes `<model>.pvd` into `dir` for each model: every frame listed in `fields` (paths
/// `fields/<model>_<step>.vti` or `.pvti` and `fields/<model>_disks_<step>.vtp`) at its physical time, the
/// field as part 0 and the disks as part 1, so ParaView opens one time series per model.
pub fn write_collections(dir: &Path, models: &[String], fields: &[String], dt: f64) -> Result<()> {
    for model in models {
        let prefix = format!("{model}_");
        let mut entries: Vec<crate::vtk::Entry> = fields
            .iter()
            .filter_map(|f| {
                let name = Path::new(f).file_name()?.to_str()?;
                let stem = name.strip_prefix(&prefix)?;
                // A frame's field is one `.vti` or a parallel `.pvti`; its pieces
                // (`<model>_<step>_p<rank>.vti`) are not listed (the `.pvti` names them).
                let (part, step) = match stem.strip_prefix("disks_") {
                    Some(rest) => (1, rest.strip_suffix(".vtp")?),
                    None => (
                        0,
                        stem.strip_suffix(".pvti")
                            .or_else(|| stem.strip_suffix(".vti"))?,
                    ),
                };
                let step: u64 = step.parse().ok()?;
                Some(crate::vtk::Entry {
                    time: step as f64 * dt,
                    part,
                    file: name.to_string(),
                })
            })
            .collect();
        entries.sort_by(|a, b| a.time.total_cmp(&b.time).then(a.part.cmp(&b.part)));
        entries.dedup();
        crate::vtk::write_collection(&dir.join(format!("{model}.pvd")), &entries)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each rank's piece holds its own columns and the next rank's first (VTK's pieces share
    /// their boundary points); the last piece ends at the last column.
    #[test]
    fn pieces_share_one_column_with_the_next() {
        let starts = [0, 334, 667];
        assert_eq!(piece_columns(1000, &starts, 0), 0..=334);
        assert_eq!(piece_columns(1000, &starts, 1), 334..=667);
        assert_eq!(piece_columns(1000, &starts, 2), 667..=999);
        assert_eq!(piece_columns(50, &[0], 0), 0..=49);
    }
}
