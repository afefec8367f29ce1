//! Outputs of a conduit run: trajectories, forces and collisions (CSV), fields and disks (VTK
//! image and poly data in one `.pvd` series per model), the summary (JSON), and the progress
//! display.

use std::io::{BufWriter, IsTerminal, Write};
use std::path::Path;

use anyhow::{Context, Result};
use lbm_entropic::EntropicStats;
use lbm_particles::Disk;
use serde::{Deserialize, Serialize};

use super::fluid::FluidSide;
use super::{Options, Outcome};
use crate::scene::{Derived, Scene};

/// Entropic alpha statistics of one model, summed over the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AlphaSummary {
    /// Node updates at which alpha was solved.
    pub solved: u64,
    /// Iterations over all solves.
    pub iterations: u64,
    /// Most iterations at one node.
    pub max_iterations: u64,
    /// Solves that fell back (no descent, positivity limit, unconverged, non-positive).
    pub failed: u64,
    /// Smallest alpha solved.
    pub alpha_min: Option<f64>,
    /// Largest alpha solved.
    pub alpha_max: Option<f64>,
}

impl AlphaSummary {
    /// Adds the statistics `s` of a further stretch of steps.
    pub fn add(&mut self, s: &EntropicStats) {
        self.solved += s.solved;
        self.iterations += s.iterations;
        self.max_iterations = self.max_iterations.max(s.max_iterations);
        self.failed += s.failed();
        if s.solved > 0 {
            self.alpha_min = Some(self.alpha_min.map_or(s.alpha_min, |a| a.min(s.alpha_min)));
            self.alpha_max = Some(self.alpha_max.map_or(s.alpha_max, |a| a.max(s.alpha_max)));
        }
    }

    /// Mean iterations per solved node.
    pub fn mean_iterations(&self) -> f64 {
        if self.solved == 0 {
            0.0
        } else {
            self.iterations as f64 / self.solved as f64
        }
    }
}

/// Progress: a bar with ETA on a terminal, a line every 10% otherwise, nothing when quiet.
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    lines: bool,
    next_line: std::cell::Cell<u64>,
    last_line: std::cell::Cell<std::time::Instant>,
}

/// Longest quiet stretch of a run printing progress lines (s): a long run says it is alive.
pub const PROGRESS_LINE_SECONDS: f64 = 60.0;

impl Progress {
    /// Progress over `total` steps, `done` of them already done.
    pub fn new(total: u64, done: u64, options: &Options) -> Self {
        let tty = options.progress_bar && std::io::stderr().is_terminal();
        let bar = (options.progress && tty).then(|| {
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} steps  {per_sec}  ETA {eta}",
                )
                .expect("a valid template"),
            );
            bar.set_position(done);
            bar
        });
        Self {
            bar,
            total,
            lines: options.progress && !tty,
            next_line: std::cell::Cell::new(done + total.div_ceil(10)),
            last_line: std::cell::Cell::new(std::time::Instant::now()),
        }
    }

    /// Steps done so far.
    pub fn set(&self, step: u64) {
        if let Some(bar) = &self.bar {
            if step.is_multiple_of(64) || step == self.total {
                bar.set_position(step);
            }
        } else if self.lines
            && (step >= self.next_line.get()
                || (step.is_multiple_of(64)
                    && self.last_line.get().elapsed().as_secs_f64() > PROGRESS_LINE_SECONDS))
        {
            self.last_line.set(std::time::Instant::now());
            crate::errln!(
                "step {step}/{} ({:.0}%)",
                self.total,
                100.0 * step as f64 / self.total as f64
            );
            self.next_line.set(step + self.total.div_ceil(10));
        }
    }

    /// Ends the display.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

fn create(path: &Path) -> Result<BufWriter<std::fs::File>> {
    let f =
        std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(BufWriter::new(f))
}

/// Header of `trajectories.csv`.
pub const TRAJECTORIES_HEADER: &str =
    "model,particle,step,time_s,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s";
/// Header of `collisions.csv`.
/// `other` names the partner as before (a disk's index or a wall's name); `partner_kind`
/// (`particle` or `wall`), `other_particle` (the disk's index, empty for a wall) and `wall`
/// (the wall's name, empty for a disk) give it one type per column.
pub const COLLISIONS_HEADER: &str = "model,time_s,kind,particle,other,x_m,y_m,normal_impulse_n_s_per_m,partner_kind,other_particle,wall";

/// Header of `forces.csv`: the hydrodynamic force and torque, the explicit model's terms (empty
/// for the resolved model), and the buoyant weight, per unit depth.
pub const FORCES_HEADER: &str = "model,particle,step,time_s,fx_n_per_m,fy_n_per_m,torque_n_m_per_m,drag_x_n_per_m,drag_y_n_per_m,lift_y_n_per_m,added_mass_x_n_per_m,added_mass_y_n_per_m,buoyant_weight_y_n_per_m";

fn write_force(w: &mut impl Write, outcome: &Outcome, s: &super::Sample) -> std::io::Result<()> {
    write!(
        w,
        "{},{},{},{:e},{:e},{:e},{:e},",
        outcome.models[s.model], s.particle, s.step, s.time, s.force[0], s.force[1], s.torque
    )?;
    match s.terms {
        Some(t) => write!(
            w,
            "{:e},{:e},{:e},{:e},{:e},",
            t.drag[0], t.drag[1], t.lift[1], t.added_mass[0], t.added_mass[1]
        )?,
        None => write!(w, ",,,,,")?,
    }
    writeln!(w, "{:e}", s.buoyant_weight[1])
}

/// `forces.csv`: see [`FORCES_HEADER`].
pub fn write_forces(path: &Path, outcome: &Outcome) -> Result<()> {
    let mut w = create(path)?;
    writeln!(w, "{FORCES_HEADER}")?;
    for s in &outcome.samples {
        write_force(&mut w, outcome, s)?;
    }
    w.flush()?;
    Ok(())
}

fn write_sample(w: &mut impl Write, outcome: &Outcome, s: &super::Sample) -> std::io::Result<()> {
    writeln!(
        w,
        "{},{},{},{:e},{:e},{:e},{:e},{:e},{:e}",
        outcome.models[s.model],
        s.particle,
        s.step,
        s.time,
        s.position[0],
        s.position[1],
        s.velocity[0],
        s.velocity[1],
        s.omega
    )
}

fn write_contact(w: &mut impl Write, outcome: &Outcome, c: &super::Contact) -> std::io::Result<()> {
    let pair = c.kind == "particle-particle";
    let (partner, other_particle, wall) = if pair {
        ("particle", c.other.as_str(), "")
    } else {
        ("wall", "", c.other.as_str())
    };
    writeln!(
        w,
        "{},{:e},{},{},{},{:e},{:e},{:e},{partner},{other_particle},{wall}",
        outcome.models[c.model],
        c.time,
        c.kind,
        c.particle,
        c.other,
        c.point[0],
        c.point[1],
        c.normal_impulse
    )
}

/// `trajectories.csv`: `model,particle,step,time_s,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s`.
pub fn write_trajectories(path: &Path, outcome: &Outcome) -> Result<()> {
    let mut w = create(path)?;
    writeln!(w, "{TRAJECTORIES_HEADER}")?;
    for s in &outcome.samples {
        write_sample(&mut w, outcome, s)?;
    }
    w.flush()?;
    Ok(())
}

/// `collisions.csv`: see [`COLLISIONS_HEADER`].
pub fn write_collisions(path: &Path, outcome: &Outcome) -> Result<()> {
    let mut w = create(path)?;
    writeln!(w, "{COLLISIONS_HEADER}")?;
    for c in &outcome.collisions {
        write_contact(&mut w, outcome, c)?;
    }
    w.flush()?;
    Ok(())
}

/// `trajectories.csv`, `collisions.csv` and `forces.csv` written as the run goes: every sample and contact is
/// appended once and the files are flushed at each health check, so a run that is stopped keeps
/// what it computed.
pub struct CsvSink {
    trajectories: BufWriter<std::fs::File>,
    forces: BufWriter<std::fs::File>,
    forces_path: std::path::PathBuf,
    collisions: BufWriter<std::fs::File>,
    trajectories_path: std::path::PathBuf,
    collisions_path: std::path::PathBuf,
    samples: usize,
    contacts: usize,
}

impl CsvSink {
    /// Creates both files in `out` with every row `outcome` holds so far (a resumed run starts
    /// from its checkpoint's rows, so rows written after the checkpoint are replaced).
    pub fn create(out: &Path, outcome: &Outcome) -> Result<Self> {
        let trajectories_path = out.join("trajectories.csv");
        let collisions_path = out.join("collisions.csv");
        let forces_path = out.join("forces.csv");
        let mut sink = Self {
            trajectories: create(&trajectories_path)?,
            forces: create(&forces_path)?,
            forces_path,
            collisions: create(&collisions_path)?,
            trajectories_path,
            collisions_path,
            samples: 0,
            contacts: 0,
        };
        writeln!(sink.trajectories, "{TRAJECTORIES_HEADER}")
            .with_context(|| format!("cannot write {}", sink.trajectories_path.display()))?;
        writeln!(sink.collisions, "{COLLISIONS_HEADER}")
            .with_context(|| format!("cannot write {}", sink.collisions_path.display()))?;
        writeln!(sink.forces, "{FORCES_HEADER}")
            .with_context(|| format!("cannot write {}", sink.forces_path.display()))?;
        sink.append(outcome)?;
        sink.flush()?;
        Ok(sink)
    }

    /// Appends the samples and contacts recorded since the last call.
    pub fn append(&mut self, outcome: &Outcome) -> Result<()> {
        for s in &outcome.samples[self.samples..] {
            write_sample(&mut self.trajectories, outcome, s)
                .with_context(|| format!("cannot write {}", self.trajectories_path.display()))?;
            write_force(&mut self.forces, outcome, s)
                .with_context(|| format!("cannot write {}", self.forces_path.display()))?;
        }
        self.samples = outcome.samples.len();
        for c in &outcome.collisions[self.contacts..] {
            write_contact(&mut self.collisions, outcome, c)
                .with_context(|| format!("cannot write {}", self.collisions_path.display()))?;
        }
        self.contacts = outcome.collisions.len();
        Ok(())
    }

    /// Pushes what is buffered to the files.
    pub fn flush(&mut self) -> Result<()> {
        self.trajectories
            .flush()
            .with_context(|| format!("cannot write {}", self.trajectories_path.display()))?;
        self.collisions
            .flush()
            .with_context(|| format!("cannot write {}", self.collisions_path.display()))?;
        self.forces
            .flush()
            .with_context(|| format!("cannot write {}", self.forces_path.display()))?;
        Ok(())
    }
}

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

/// Mean and largest distance (m) between the trajectories of each disk in two models, over the
/// samples both have.
pub fn trajectory_difference(outcome: &Outcome, a: usize, b: usize) -> Vec<serde_json::Value> {
    use std::collections::BTreeMap;
    let mut first: BTreeMap<(usize, u64), [f64; 2]> = BTreeMap::new();
    for s in outcome.samples.iter().filter(|s| s.model == a) {
        first.insert((s.particle, s.step), s.position);
    }
    let mut per: BTreeMap<usize, (f64, f64, usize)> = BTreeMap::new();
    for s in outcome.samples.iter().filter(|s| s.model == b) {
        if let Some(p) = first.get(&(s.particle, s.step)) {
            let d = ((p[0] - s.position[0]).powi(2) + (p[1] - s.position[1]).powi(2)).sqrt();
            let e = per.entry(s.particle).or_insert((0.0, 0.0, 0));
            e.0 += d;
            // A non-finite position must show as such, never as a distance of 0 (f64::max
            // would drop the NaN).
            e.1 = if d.is_nan() || e.1.is_nan() {
                f64::NAN
            } else {
                e.1.max(d)
            };
            e.2 += 1;
        }
    }
    per.into_iter()
        .map(|(k, (sum, max, n))| {
            serde_json::json!({
                "particle": k,
                "mean_distance_m": sum / n.max(1) as f64,
                "max_distance_m": max,
                "samples": n,
            })
        })
        .collect()
}

/// Whether every disk of every model stayed inside the conduit.
pub fn inside_conduit(outcome: &Outcome, scene: &Scene) -> bool {
    let (l, h) = (scene.conduit.length, scene.conduit.height);
    outcome.samples.iter().all(|s| {
        let r = scene.particles.disk[s.particle].radius;
        s.position[0] - r >= -1e-12
            && s.position[0] + r <= l + 1e-12
            && s.position[1] - r >= -1e-12
            && s.position[1] + r <= h + 1e-12
    })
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
