//! Outputs of a conduit run: trajectories and collisions (CSV), fields (VTK image data, .vti),
//! the summary (JSON), and the progress display.

use std::io::{BufWriter, IsTerminal, Write};
use std::path::Path;

use anyhow::{Context, Result};
use lbm_entropic::EntropicStats;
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
}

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
        }
    }

    /// Steps done so far.
    pub fn set(&self, step: u64) {
        if let Some(bar) = &self.bar {
            if step.is_multiple_of(64) || step == self.total {
                bar.set_position(step);
            }
        } else if self.lines && step >= self.next_line.get() {
            eprintln!(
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

/// `trajectories.csv`: `model,particle,step,time_s,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s`.
pub fn write_trajectories(path: &Path, outcome: &Outcome) -> Result<()> {
    let mut w = create(path)?;
    writeln!(
        w,
        "model,particle,step,time_s,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s"
    )?;
    for s in &outcome.samples {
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
        )?;
    }
    w.flush()?;
    Ok(())
}

/// `collisions.csv`: `model,time_s,kind,particle,other,x_m,y_m,normal_impulse_n_s_per_m`.
pub fn write_collisions(path: &Path, outcome: &Outcome) -> Result<()> {
    let mut w = create(path)?;
    writeln!(
        w,
        "model,time_s,kind,particle,other,x_m,y_m,normal_impulse_n_s_per_m"
    )?;
    for c in &outcome.collisions {
        writeln!(
            w,
            "{},{:e},{},{},{},{:e},{:e},{:e}",
            outcome.models[c.model],
            c.time,
            c.kind,
            c.particle,
            c.other,
            c.point[0],
            c.point[1],
            c.normal_impulse
        )?;
    }
    w.flush()?;
    Ok(())
}

/// Density (kg/m^3), velocity (m/s) and disk coverage of every cell as VTK image data (ASCII),
/// points at the cell centres.
pub fn write_vti(
    path: &Path,
    fluid: &dyn FluidSide,
    scene: &Scene,
    derived: &Derived,
) -> Result<()> {
    let (nx, ny) = fluid.size();
    let (dx, dt) = (derived.dx, derived.dt);
    let rho0 = scene.fluid.density;
    let mut w = create(path)?;
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\">"
    )?;
    writeln!(
        w,
        "<ImageData WholeExtent=\"0 {} 0 {} 0 0\" Origin=\"{:e} {:e} 0\" Spacing=\"{dx:e} {dx:e} {dx:e}\">",
        nx - 1,
        ny - 1,
        0.5 * dx,
        0.5 * dx
    )?;
    writeln!(w, "<Piece Extent=\"0 {} 0 {} 0 0\">", nx - 1, ny - 1)?;
    writeln!(w, "<PointData Scalars=\"density\" Vectors=\"velocity\">")?;
    let mut cells = Vec::with_capacity(nx * ny);
    for y in 0..ny {
        for x in 0..nx {
            cells.push((fluid.macroscopic(x, y), fluid.is_solid(x, y)));
        }
    }
    writeln!(
        w,
        "<DataArray type=\"Float64\" Name=\"density\" format=\"ascii\">"
    )?;
    for ((rho, _), solid) in &cells {
        let v = if *solid { rho0 } else { rho * rho0 };
        write!(w, "{v:.9e} ")?;
    }
    writeln!(w, "\n</DataArray>")?;
    writeln!(
        w,
        "<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">"
    )?;
    let scale = dx / dt;
    for ((_, u), solid) in &cells {
        let u = if *solid { [0.0; 2] } else { *u };
        write!(w, "{:.9e} {:.9e} 0 ", u[0] * scale, u[1] * scale)?;
    }
    writeln!(w, "\n</DataArray>")?;
    writeln!(
        w,
        "<DataArray type=\"UInt8\" Name=\"solid\" format=\"ascii\">"
    )?;
    for (_, solid) in &cells {
        write!(w, "{} ", u8::from(*solid))?;
    }
    writeln!(w, "\n</DataArray>")?;
    writeln!(w, "</PointData>\n</Piece>\n</ImageData>\n</VTKFile>")?;
    w.flush()?;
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
            e.1 = f64::max(e.1, d);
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
