//! Outputs of a conduit run: trajectories, forces and collisions (CSV), fields and disks (VTK
//! image and poly data in one `.pvd` series per model), the summary (JSON), and the progress
//! display.

use std::io::{BufWriter, IsTerminal, Write};
use std::path::Path;

use anyhow::{Context, Result};
use lbm_entropic::EntropicStats;
use serde::{Deserialize, Serialize};

use super::{Options, Outcome};
use crate::scene::Scene;

mod fields;
pub use fields::{Frame, PieceNames, write_collections};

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
