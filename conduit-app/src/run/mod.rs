//! `conduit run`: the paper's conduit from a scene file.
//!
//! Each force model of the scene (resolved momentum exchange, explicit Wiberg & Smith forces) gets
//! its own fluid and its own copy of the disks, from the same initial state, and the models
//! advance side by side one step at a time (so a checkpoint holds them all at the same step).
//! A scene without disks runs the bare channel. What runs is composed once at start by type
//! (operator, coupling, effect switches); the loop calls it through one trait object per step.

pub mod build;
pub mod checkpoint;
pub mod command;
pub mod fluid;
pub mod folder;
mod frames;
mod monitor;
pub mod output;
pub mod particles;
pub mod patches;
pub mod plot;
pub mod ranked;
mod records;
pub mod signals;
pub mod summary;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use lbm_mpi::Transport;
use lbm_particles::Disk;
use serde::{Deserialize, Serialize};

use crate::dispatch::OperatorArg;
use crate::scene::{Derived, FieldFiles, Scene, SceneHold};
pub use build::{WALL_NAMES, walls};
use fluid::{FluidSide, Sampled};
use particles::{Hydro, ParticleSide};
pub use records::{Contact, ModelValidity, Sample, SampleTerms};

/// Mach number at which the health monitor stops a run.
pub const HEALTH_MACH_LIMIT: f64 = lbm_core::health::DEFAULT_MACH_LIMIT;

/// Phase times (s), summed over the models.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Phases {
    /// Stream-collide.
    pub fluid: f64,
    /// Domain sides.
    pub boundaries: f64,
    /// Particles: coupling or explicit forces, and integration (contacts excluded).
    pub particles: f64,
    /// Contacts.
    pub collisions: f64,
    /// Output files.
    pub output: f64,
}

/// What a run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Outcome {
    /// Model names, in order (`"fluid"` for a scene without disks).
    pub models: Vec<String>,
    /// Steps done.
    pub steps: u64,
    /// Trajectory samples.
    pub samples: Vec<Sample>,
    /// Contacts.
    pub collisions: Vec<Contact>,
    /// Impulses applied (every sub-step of a lasting contact counts).
    pub impulses: u64,
    /// Stepping wall time (s), all models.
    pub wall_seconds: f64,
    /// Phase times.
    pub phases: Phases,
    /// Entropic statistics per model (none for BGK and TRT).
    pub entropic: Vec<Option<output::AlphaSummary>>,
    /// Health failure, if the run was stopped.
    pub failure: Option<String>,
    /// VTK files written (relative to the output folder).
    pub fields: Vec<String>,
    /// The signal that stopped the run (`"SIGINT"`, `"SIGTERM"`), if one did.
    #[serde(default)]
    pub interrupted: Option<String>,
    /// Identity of the run, kept across checkpoints: an output folder belongs to one run.
    #[serde(default)]
    pub run_id: String,
    /// Validity figures per model.
    #[serde(default)]
    pub validity: Vec<ModelValidity>,
}

/// Run options from the command line.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Output folder.
    pub out: Option<PathBuf>,
    /// Steps between checkpoints.
    pub checkpoint_every: Option<u64>,
    /// Draw a progress bar (a terminal) instead of periodic lines.
    pub progress_bar: bool,
    /// Print progress at all.
    pub progress: bool,
    /// Checkpoints kept in the output folder (older ones are removed; 0 keeps all).
    pub keep_checkpoints: usize,
    /// Stop cleanly on SIGINT/SIGTERM: finish the step, flush the outputs, write a last
    /// checkpoint when checkpointing, and mark the outcome interrupted.
    pub handle_signals: bool,
}

struct Model {
    fluid: Box<dyn FluidSide>,
    particles: Option<Box<dyn ParticleSide>>,
    resolved: bool,
    particle_seconds: f64,
    contacts: BTreeSet<(usize, i64)>,
}

/// The whole state of a run in progress.
pub struct Run {
    scene: Scene,
    derived: Derived,
    models: Vec<Model>,
    outcome: Outcome,
    /// Phase times of the stretch before a restart.
    base: Phases,
    /// The ranks the fluids are cut across (one: not cut); only the first writes.
    ranks: crate::ranks::Ranks,
}

impl Run {
    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The derived lattice.
    pub fn derived(&self) -> &Derived {
        &self.derived
    }

    /// What the run produced so far.
    pub fn outcome(&self) -> &Outcome {
        &self.outcome
    }

    fn record_samples(&mut self) {
        let (dx, dt) = (self.derived.dx, self.derived.dt);
        let step = self.outcome.steps;
        // The lattice mass unit is rho dx^3 (a cell), so a lattice force on a slab one cell deep is
        // F_lat rho dx^4 / dt^2 N, that is F_lat rho dx^3 / dt^2 N per m of depth.
        let force_scale = self.scene.fluid.density * dx * dx * dx / (dt * dt);
        let torque_scale = force_scale * dx;
        let gravity = self.derived.lattice_gravity;
        let si = |f: [f64; 2]| f.map(|v| v * force_scale);
        for (m, model) in self.models.iter().enumerate() {
            let Some(p) = &model.particles else { continue };
            let hydro = p.hydro_forces();
            for (k, d) in p.disks().iter().enumerate() {
                let h = hydro.get(k).copied().unwrap_or_default();
                self.outcome.samples.push(Sample {
                    model: m,
                    particle: k,
                    step,
                    time: step as f64 * dt,
                    position: [d.center[0] * dx, d.center[1] * dx],
                    velocity: [d.velocity[0] * dx / dt, d.velocity[1] * dx / dt],
                    omega: d.omega / dt,
                    force: si(h.force),
                    torque: h.torque * torque_scale,
                    terms: h.terms.map(|t| SampleTerms {
                        drag: si(t.drag),
                        lift: si(t.lift),
                        added_mass: si(t.added_mass),
                    }),
                    buoyant_weight: si([0.0, -(d.mass() - d.area()) * gravity]),
                });
            }
        }
    }

    /// Advances every model by `steps` steps, without health checks, samples or output (for
    /// benchmarks that time the stepping alone).
    pub fn advance(&mut self, steps: u64) {
        for _ in 0..steps {
            self.step();
        }
    }

    /// Advances every model by one step.
    fn step(&mut self) {
        let (dx, dt) = (self.derived.dx, self.derived.dt);
        let time = (self.outcome.steps + 1) as f64 * dt;
        // Force per unit depth, lattice -> SI: rho dx^3 / dt^2 per dx of depth.
        let impulse_scale = self.scene.fluid.density * dx * dx * dx / dt;
        let step = self.outcome.steps;
        let carried = (step < self.derived.release_steps
            && self.scene.particles.hold == SceneHold::Carried)
            .then(|| build::profile(&self.scene, &self.derived));
        let height = self.derived.ny as f64;
        for (m, model) in self.models.iter_mut().enumerate() {
            if model.resolved
                && let Some(p) = &model.particles
            {
                model.fluid.set_disks(p.disks());
            }
            model.fluid.step();
            let Some(p) = model.particles.as_mut() else {
                continue;
            };
            // Held until the release: at rest, or carried with the undisturbed flow.
            if step < self.derived.release_steps {
                if let Some(inlet) = &carried {
                    p.carry(&|c| carried_motion(inlet, height, c, step));
                }
                continue;
            }
            let start = Instant::now();
            let contacts_before = p.contact_seconds();
            if model.resolved {
                let (f, t) = model.fluid.hydro();
                p.advance(Hydro::Resolved {
                    forces: f,
                    torques: t,
                });
            } else if let Some(patches) = model.fluid.flow_near(p.disks()) {
                p.advance(Hydro::Explicit(&patches));
            } else {
                p.advance(Hydro::Explicit(&Sampled(model.fluid.as_ref())));
            }
            let contacts = p.contact_seconds() - contacts_before;
            model.particle_seconds += start.elapsed().as_secs_f64() - contacts;
            // A collision is the start of a contact: a lasting one (a disk resting on the bed)
            // applies an impulse every step but is recorded once.
            let mut now = BTreeSet::new();
            let events = p.take_events();
            self.outcome.impulses += events.len() as u64;
            for e in events {
                let other = match (e.second, e.wall) {
                    (Some(j), _) => j as i64,
                    (None, Some(w)) => -1 - w as i64,
                    (None, None) => continue,
                };
                now.insert((e.first, other));
                if model.contacts.contains(&(e.first, other)) {
                    continue;
                }
                let a = p.disks()[e.first];
                let (kind, name, point) = match e.second {
                    Some(j) => {
                        let b = p.disks()[j];
                        let s = a.radius / (a.radius + b.radius);
                        let pt = [0, 1].map(|k| a.center[k] + s * (b.center[k] - a.center[k]));
                        ("particle-particle", j.to_string(), pt)
                    }
                    None => {
                        let w = walls(self.derived.nx, self.derived.ny)[e.wall.unwrap_or(0)];
                        let pt = [0, 1].map(|k| a.center[k] - a.radius * w.normal[k]);
                        let name = WALL_NAMES[e.wall.unwrap_or(0).min(3)].to_string();
                        ("particle-wall", name, pt)
                    }
                };
                self.outcome.collisions.push(Contact {
                    model: m,
                    time,
                    kind: kind.to_string(),
                    particle: e.first,
                    other: name,
                    point: point.map(|v| v * dx),
                    normal_impulse: e.normal_impulse * impulse_scale,
                });
            }
            model.contacts = now;
        }
        self.outcome.steps += 1;
    }

    /// Advances every model by `steps` steps with the samples and health checks of a run but no
    /// output (what `conduit bench --scene` times); stops at the first health failure.
    pub fn advance_monitored(&mut self, steps: u64) -> Result<()> {
        for _ in 0..steps {
            self.step();
            self.monitor();
            if let Some(failure) = &self.outcome.failure {
                bail!("{failure}");
            }
        }
        Ok(())
    }

    /// Runs to the scene's end (or the first unhealthy state, or a signal), writing into `out` as
    /// it goes: samples and contacts appended to the CSVs, fields, checkpoints. A failure to write
    /// stops the run with what it computed kept in the outcome, and is returned.
    pub fn run_to_end(&mut self, options: &Options) -> Result<()> {
        let total = self.derived.steps;
        let signal = if options.handle_signals {
            Some(signals::Watch::install()?)
        } else {
            None
        };
        // On several ranks every rank computes the same outcome and only the first writes.
        let root = self.ranks.is_root();
        let mut sink = match &options.out {
            Some(out) if root => Some(output::CsvSink::create(out, &self.outcome)?),
            _ => None,
        };
        if let Some(out) = &options.out
            && self.derived.field_every > 0
        {
            let written = if self.outcome.steps == 0 {
                // The initial state is frame 0 of the series.
                self.write_fields(out)
            } else {
                // A resumed run lists only the frames up to its checkpoint.
                self.write_collections(out)
            };
            // Every rank stops with the first failing rank's reason (rank 0 prints it).
            self.ranks
                .agree(written.context("could not write the first fields"))?;
        }
        let progress = output::Progress::new(total, self.outcome.steps, options);
        let start = Instant::now();
        let stepping_before = self.outcome.wall_seconds;
        let mut output_seconds = 0.0;
        let mut write_error = None;
        while self.outcome.steps < total {
            self.step();
            self.monitor();
            let step = self.outcome.steps;
            let t_out = Instant::now();
            let interrupted = self.agree_on_signal(signal.as_ref().and_then(|s| s.received()));
            if let Some(name) = interrupted {
                self.outcome.interrupted = Some(name.to_string());
            }
            if options.out.is_some() {
                let fields_due =
                    self.derived.field_every > 0 && step.is_multiple_of(self.derived.field_every);
                let checkpoint_due = options.checkpoint_every.is_some_and(|every| {
                    step < total
                        && self.outcome.failure.is_none()
                        && (step.is_multiple_of(every) || interrupted.is_some())
                });
                if fields_due || checkpoint_due {
                    // Every rank gathers, whatever the first one's writing does below.
                    self.sync_fluids();
                }
                if checkpoint_due {
                    self.outcome.wall_seconds =
                        stepping_before + start.elapsed().as_secs_f64() - output_seconds;
                    self.collect_phases();
                }
            }
            if let Some(out) = options.out.as_ref() {
                let last = interrupted.is_some() || self.outcome.failure.is_some();
                let flush_due = last || step.is_multiple_of(self.derived.health_every);
                let written = (|| -> Result<()> {
                    // Only rank 0 has a sink, and only rank 0 writes checkpoints; every rank
                    // writes its piece of the fields where they are written per rank.
                    if let Some(sink) = sink.as_mut() {
                        sink.append(&self.outcome)?;
                        if flush_due {
                            sink.flush()?;
                        }
                    }
                    if self.derived.field_every > 0 && step.is_multiple_of(self.derived.field_every)
                    {
                        self.write_fields(out)?;
                    }
                    if let Some(every) = options.checkpoint_every
                        && root
                        && step < total
                        && self.outcome.failure.is_none()
                        && (step.is_multiple_of(every) || interrupted.is_some())
                    {
                        checkpoint::write(self, &out.join(checkpoint::file_name(step)))?;
                        if options.keep_checkpoints > 0 {
                            checkpoint::prune(out, options.keep_checkpoints)?;
                        }
                    }
                    Ok(())
                })();
                if let Err(e) = written {
                    write_error = Some(e);
                }
            }
            output_seconds += t_out.elapsed().as_secs_f64();
            progress.set(step);
            let stop = self.outcome.failure.is_some() || interrupted.is_some();
            let failed = self
                .ranks
                .first_message(write_error.as_ref().map(|e| format!("{e:#}")));
            if let Some((rank, message)) = failed {
                // Every rank stops with the first failing rank's reason (rank 0 prints it).
                write_error = Some(if self.ranks.count() > 1 {
                    crate::ranks::Agreed {
                        rank,
                        ranks: self.ranks.count(),
                        message,
                    }
                    .into()
                } else {
                    write_error.expect("one rank fails only with its own error")
                });
                break;
            }
            if stop {
                break;
            }
        }
        progress.finish();
        let elapsed = start.elapsed().as_secs_f64();
        self.outcome.wall_seconds = stepping_before + elapsed - output_seconds;
        self.outcome.phases.output += output_seconds;
        self.collect_phases();
        if let Some(sink) = sink.as_mut()
            && write_error.is_none()
        {
            sink.append(&self.outcome)?;
            sink.flush()?;
        }
        match write_error {
            Some(e) => Err(e.context(format!(
                "the run stopped at step {} because an output could not be written",
                self.outcome.steps
            ))),
            None => Ok(()),
        }
    }

    /// Phase times (this process's stretch plus the one before a restart) and entropic
    /// statistics into the outcome.
    fn collect_phases(&mut self) {
        let mut phases = self.base;
        phases.output = self.outcome.phases.output;
        for (m, model) in self.models.iter().enumerate() {
            let t = model.fluid.times();
            phases.fluid += t.fluid;
            phases.boundaries += t.boundaries;
            phases.particles += t.coupling + model.particle_seconds;
            if let Some(p) = &model.particles {
                phases.collisions += p.contact_seconds();
            }
            if let Some(s) = model.fluid.take_entropic_stats() {
                self.outcome.entropic[m]
                    .get_or_insert_with(output::AlphaSummary::default)
                    .add(&s);
            }
        }
        self.outcome.phases = phases;
    }

    /// Adds time spent writing outputs outside the loop.
    pub fn add_output_seconds(&mut self, seconds: f64) {
        self.outcome.phases.output += seconds;
    }

    /// Gathers the whole field of every model's fluid where it is cut across ranks (every rank
    /// calls this at the same step).
    pub fn sync_fluids(&mut self) {
        for model in &mut self.models {
            model.fluid.sync();
        }
    }

    /// The signal any rank received (SIGTERM before SIGINT), so that every rank stops at the
    /// same step.
    fn agree_on_signal(&self, here: Option<&'static str>) -> Option<&'static str> {
        let Some(mut t) = self.ranks.transport() else {
            return here;
        };
        let code = match here {
            Some("SIGTERM") => 2.0,
            Some(_) => 1.0,
            None => 0.0,
        };
        let all = t.all_gather(vec![code]);
        match all.iter().map(|v| v[0]).fold(0.0, f64::max) {
            2.0 => Some("SIGTERM"),
            1.0 => Some("SIGINT"),
            _ => None,
        }
    }

    /// The density and velocity of every cell of every model, as bit patterns, with whether a
    /// disk covers it (gathered first where the fluid is cut across ranks; every rank calls
    /// this at the same step): what the field files hold, for comparing runs bit for bit.
    pub fn fluid_bits(&mut self) -> Vec<u64> {
        self.sync_fluids();
        let mut bits = Vec::new();
        for model in &self.models {
            let (nx, ny) = model.fluid.size();
            for y in 0..ny {
                for x in 0..nx {
                    let (rho, u) = model.fluid.macroscopic(x, y);
                    let solid = u64::from(model.fluid.is_solid(x, y));
                    bits.extend([rho.to_bits(), u[0].to_bits(), u[1].to_bits(), solid]);
                }
            }
        }
        bits
    }

    /// The fluid velocity (m/s) of model `model` in the cell holding `point` (m): None outside
    /// the conduit, in a covered cell or for a model index out of range (gathered first where
    /// the fluid is cut across ranks; every rank calls this at the same step).
    pub fn fluid_velocity(&mut self, model: usize, point: [f64; 2]) -> Option<[f64; 2]> {
        self.sync_fluids();
        let (dx, dt) = (self.derived.dx, self.derived.dt);
        let fluid = &self.models.get(model)?.fluid;
        let (nx, ny) = fluid.size();
        let cell = point.map(|v| v / dx);
        if !(cell[0] >= 0.0 && cell[1] >= 0.0) {
            return None;
        }
        let (x, y) = (cell[0] as usize, cell[1] as usize);
        if x >= nx || y >= ny || fluid.is_solid(x, y) {
            return None;
        }
        Some(fluid.macroscopic(x, y).1.map(|u| u * dx / dt))
    }

    /// The ranks this run's fluids are cut across.
    pub fn ranks(&self) -> &crate::ranks::Ranks {
        &self.ranks
    }
}

/// The motion of a disk centred at `c` carried by the undisturbed flow of `inlet` (a channel
/// `height` cells high, lattice units) at `step`: the profile's velocity at the centre's height,
/// and half the flow's vorticity -du/dy, at which a torque-free disk turns in shear (Jeffery
/// 1922).
fn carried_motion(
    inlet: &lbm_boundaries::Profile,
    height: f64,
    c: [f64; 2],
    step: u64,
) -> ([f64; 2], f64) {
    let u = |y: f64| inlet.velocity(y, height, step);
    let shear = u(c[1] + 0.5) - u(c[1] - 0.5);
    ([u(c[1]), 0.0], -0.5 * shear)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A carried disk moves with the undisturbed power-law flow: the peak on the centreline,
    /// without turning there; below it slower, turning clockwise at half the vorticity -du/dy.
    #[test]
    fn a_carried_disk_moves_and_turns_with_the_undisturbed_flow() {
        let inlet = lbm_boundaries::Profile::new(lbm_boundaries::Shape::PowerLaw { n: 7.0 }, 0.025);
        let (v, omega) = carried_motion(&inlet, 50.0, [100.0, 25.0], 0);
        assert!((v[0] - 0.025).abs() < 1e-15 && v[1] == 0.0 && omega.abs() < 1e-15);
        let y = 10.0;
        let (v, omega) = carried_motion(&inlet, 50.0, [100.0, y], 0);
        let u = |y: f64| 0.025 * (y / 25.0).powf(1.0 / 7.0);
        assert!((v[0] - u(y)).abs() < 1e-12);
        let du_dy = 0.025 / 7.0 / 25.0 * (y / 25.0).powf(1.0 / 7.0 - 1.0);
        assert!(
            omega < 0.0 && (omega + 0.5 * du_dy).abs() < 1e-3 * du_dy,
            "{omega}"
        );
        let mut disks = [Disk::at_rest([100.0, y], 2.0, 2.5)];
        particles::carry(&mut disks, &|c| carried_motion(&inlet, 50.0, c, 0));
        assert!((disks[0].center[0] - (100.0 + v[0])).abs() < 1e-12);
        assert_eq!(disks[0].center[1], y);
        assert_eq!((disks[0].velocity, disks[0].omega), (v, omega));
    }
}
