//! `conduit run`: the paper's conduit from a scene file.
//!
//! Each force model of the scene (resolved momentum exchange, explicit Wiberg & Smith forces) gets
//! its own fluid and its own copy of the disks, from the same initial state, and the models
//! advance side by side one step at a time (so a checkpoint holds them all at the same step).
//! A scene without disks runs the bare channel. What runs is composed once at start by type
//! (operator, coupling, effect switches); the loop calls it through one trait object per step.

pub mod checkpoint;
pub mod fluid;
pub mod output;
pub mod particles;
pub mod plot;
pub mod summary;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use lbm_boundaries::Profile;
use lbm_core::{Bgk, D2Q9, Trt};
use lbm_entropic::{Entropic, Kbc, Polynomial};
use lbm_particles::{ContactLaw, Disk, DiskCoupling, Exchange, Wall};
use serde::{Deserialize, Serialize};

use crate::scene::{Derived, ForceModel, Scene, SceneExchange, SceneOperator};
use fluid::{Channel, DiskLink, FluidSide, NoDisks, Sampled, shape_of};
use particles::{Hydro, ParticleSetup, ParticleSide};

/// Mach number at which the health monitor stops a run.
pub const HEALTH_MACH_LIMIT: f64 = lbm_core::health::DEFAULT_MACH_LIMIT;

/// One trajectory sample (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Model index into [`Outcome::models`].
    pub model: usize,
    /// Disk index.
    pub particle: usize,
    /// Time step.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Centre (m).
    pub position: [f64; 2],
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Angular velocity (rad/s).
    pub omega: f64,
}

/// The start of a contact (SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    /// Model index.
    pub model: usize,
    /// Time (s).
    pub time: f64,
    /// `"particle-particle"` or `"particle-wall"`.
    pub kind: String,
    /// First disk.
    pub particle: usize,
    /// The other disk's index, or the wall's name.
    pub other: String,
    /// Contact point (m): between the centres, or the disk's point on the wall.
    pub point: [f64; 2],
    /// Normal impulse (N s per m of depth).
    pub normal_impulse: f64,
}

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
    pub collisions: Vec<Collision>,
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
}

fn profile(scene: &Scene, derived: &Derived) -> Profile {
    let peak = scene.lattice.lattice_velocity;
    Profile::new(shape_of(scene, derived.dx), peak).ramped(derived.ramp_steps)
}

fn channel<D: DiskLink>(scene: &Scene, derived: &Derived, disks: D) -> Result<Box<dyn FluidSide>> {
    let (nx, ny, tau) = (derived.nx, derived.ny, derived.tau);
    let p = profile(scene, derived);
    // The channel starts filled with the inlet profile when there is no ramp (a developed start);
    // with a ramp it starts at rest.
    let developed = derived.ramp_steps == 0;
    let rule = scene.inlet.boundary;
    let outlet = scene.outlet.boundary;
    Ok(match scene.lattice.operator {
        SceneOperator::Bgk => Box::new(Channel::new(
            nx,
            ny,
            Bgk::new(tau)?,
            p,
            rule,
            outlet,
            disks,
            developed,
        )?),
        SceneOperator::Trt => Box::new(Channel::new(
            nx,
            ny,
            Trt::with_magic(tau, scene.lattice.trt_magic)?,
            p,
            rule,
            outlet,
            disks,
            developed,
        )?),
        SceneOperator::Entropic => Box::new(Channel::new(
            nx,
            ny,
            Entropic::<f64, Polynomial>::new(tau)?
                .with_threshold(scene.lattice.entropic_threshold)?,
            p,
            rule,
            outlet,
            disks,
            developed,
        )?),
        SceneOperator::Kbc => Box::new(Channel::new(
            nx,
            ny,
            Kbc::<f64>::new::<D2Q9>(tau)?,
            p,
            rule,
            outlet,
            disks,
            developed,
        )?),
    })
}

/// Where a failing cell lies next to a disk (within two radii of its surface): which disk, how
/// far, and that the disk's near field is then the place to look.
fn near_disk(disks: &[Disk], cell: [usize; 3], dx: f64) -> Option<String> {
    let centre = [cell[0] as f64 + 0.5, cell[1] as f64 + 0.5];
    let (k, gap, disk) = disks
        .iter()
        .enumerate()
        .map(|(k, d)| {
            (
                k,
                (centre[0] - d.center[0]).hypot(centre[1] - d.center[1]) - d.radius,
                d,
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    (gap <= 2.0 * disk.radius).then(|| {
        format!(
            "; the cell is {gap:.1} cells from the surface of disk {k} (centre at x = {:.4} m, y = {:.4} m, {:.1} cells in radius): the disk's near field went unhealthy first",
            disk.center[0] * dx,
            disk.center[1] * dx,
            disk.radius
        )
    })
}

/// What to change after a health failure, given the operator and whether the failing cell lies
/// next to a disk of the resolved model with an entropic operator (`disk_limit`).
fn health_advice(operator: SceneOperator, disk_limit: bool, derived: &Derived) -> String {
    match operator {
        SceneOperator::Entropic | SceneOperator::Kbc if disk_limit => format!(
            "; this scene already uses an entropic operator and the resolved disk coupling is the weak point: the default scene's resolved model stops at 60-100 cells across but completes at 40-50 (README, \"Not yet robust\"), so raising lattice.cells_across (now {}) may not help; fewer cells across, or particles.force_models = [\"explicit\"], may",
            derived.ny
        ),
        SceneOperator::Entropic | SceneOperator::Kbc => format!(
            "; this scene already uses an entropic operator: raise lattice.cells_across (now {}) so that tau - 1/2 = {:.1e} grows with the resolution",
            derived.ny,
            derived.tau - 0.5
        ),
        _ => "; set lattice.operator = \"kbc\" (entropic)".to_string(),
    }
}

/// Wall names, in the order of [`walls`].
pub const WALL_NAMES: [&str; 4] = ["inlet-screen", "outlet-screen", "bed", "roof"];

/// The walls the disks collide with: the bed and the roof, and screens one cell inside the open
/// ends that hold the disks in the conduit while the fluid passes.
pub fn walls(nx: usize, ny: usize) -> Vec<Wall> {
    let mut w = Wall::box_walls(nx as f64, ny as f64).to_vec();
    w[0].point = [1.0, 0.0];
    w[1].point = [nx as f64 - 1.0, 0.0];
    w
}

impl Run {
    /// Sets up every model of `scene`.
    pub fn new(scene: Scene) -> Result<Self> {
        let derived = scene.derive()?;
        let dx = derived.dx;
        let disks: Vec<Disk> = scene
            .particles
            .disk
            .iter()
            .map(|d| {
                Disk::at_rest(
                    [d.x / dx, d.y / dx],
                    d.radius / dx,
                    scene.particles.density / scene.fluid.density,
                )
            })
            .collect();
        let setup = ParticleSetup {
            disks: disks.clone(),
            walls: walls(derived.nx, derived.ny),
            gravity: [0.0, -derived.lattice_gravity],
            law: ContactLaw {
                restitution: scene.particles.restitution,
                friction: scene.particles.friction,
            },
            drag: scene.particles.drag_law,
            lift_coefficient: scene.particles.lift_coefficient,
            added_mass_coefficient: scene.particles.added_mass_coefficient,
            viscosity: derived.lattice_viscosity,
        };
        let mut models = Vec::new();
        let mut names = Vec::new();
        if disks.is_empty() {
            models.push(Model {
                fluid: channel(&scene, &derived, NoDisks)?,
                particles: None,
                resolved: false,
                particle_seconds: 0.0,
                contacts: BTreeSet::new(),
            });
            names.push("fluid".to_string());
        } else {
            for &m in &scene.particles.force_models {
                let (fluid, side, resolved) = match m {
                    ForceModel::Resolved => {
                        let exchange = match scene.particles.exchange {
                            SceneExchange::GalileanInvariant => Exchange::GalileanInvariant,
                            SceneExchange::Ladd => Exchange::Ladd,
                        };
                        let coupling = DiskCoupling::new(derived.nx, derived.ny, disks.clone())
                            .with_exchange(exchange);
                        (
                            channel(&scene, &derived, coupling)?,
                            particles::resolved(&setup, scene.effects),
                            true,
                        )
                    }
                    ForceModel::Explicit => (
                        channel(&scene, &derived, NoDisks)?,
                        particles::explicit(&setup, scene.effects),
                        false,
                    ),
                };
                models.push(Model {
                    fluid,
                    particles: Some(side),
                    resolved,
                    particle_seconds: 0.0,
                    contacts: BTreeSet::new(),
                });
                names.push(m.name().to_string());
            }
        }
        let outcome = Outcome {
            entropic: vec![None; models.len()],
            models: names,
            steps: 0,
            samples: Vec::new(),
            collisions: Vec::new(),
            impulses: 0,
            wall_seconds: 0.0,
            phases: Phases::default(),
            failure: None,
            fields: Vec::new(),
        };
        let mut run = Self {
            scene,
            derived,
            models,
            outcome,
            base: Phases::default(),
        };
        run.record_samples();
        Ok(run)
    }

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
        for (m, model) in self.models.iter().enumerate() {
            let Some(p) = &model.particles else { continue };
            for (k, d) in p.disks().iter().enumerate() {
                self.outcome.samples.push(Sample {
                    model: m,
                    particle: k,
                    step,
                    time: step as f64 * dt,
                    position: [d.center[0] * dx, d.center[1] * dx],
                    velocity: [d.velocity[0] * dx / dt, d.velocity[1] * dx / dt],
                    omega: d.omega / dt,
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
            let start = Instant::now();
            let contacts_before = p.contact_seconds();
            if model.resolved {
                let (f, t) = model.fluid.hydro();
                p.advance(Hydro::Resolved {
                    forces: f,
                    torques: t,
                });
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
                self.outcome.collisions.push(Collision {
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

    /// After a step: the trajectory sample and the health check due at it (a failure goes into
    /// the outcome).
    fn monitor(&mut self) {
        let (step, total) = (self.outcome.steps, self.derived.steps);
        if step.is_multiple_of(self.derived.trajectory_every) || step == total {
            self.record_samples();
        }
        if step.is_multiple_of(self.derived.health_every) || step == total {
            for (m, model) in self.models.iter().enumerate() {
                if let Err(e) = model.fluid.health(HEALTH_MACH_LIMIT) {
                    let near = model
                        .particles
                        .as_ref()
                        .and_then(|p| near_disk(p.disks(), e.cell, self.derived.dx));
                    let operator = self.scene.lattice.operator;
                    // Next to a resolved disk, with an entropic operator already, the
                    // generic remedies (a finer grid among them) do not apply; the advice
                    // says what does.
                    let disk_limit = model.resolved
                        && near.is_some()
                        && matches!(operator, SceneOperator::Entropic | SceneOperator::Kbc);
                    let advice = health_advice(operator, disk_limit, &self.derived);
                    let finding = if disk_limit {
                        e.finding()
                    } else {
                        e.to_string()
                    };
                    let near = near.unwrap_or_default();
                    self.outcome.failure = Some(format!(
                        "model {}: {finding} (time {:.4} s){near}{advice}",
                        self.outcome.models[m],
                        step as f64 * self.derived.dt
                    ));
                    break;
                }
            }
        }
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

    /// Runs to the scene's end (or the first unhealthy state), writing into `out` as it goes.
    pub fn run_to_end(&mut self, options: &Options) -> Result<()> {
        let total = self.derived.steps;
        let progress = output::Progress::new(total, self.outcome.steps, options);
        let start = Instant::now();
        let stepping_before = self.outcome.wall_seconds;
        let mut output_seconds = 0.0;
        while self.outcome.steps < total {
            self.step();
            self.monitor();
            let step = self.outcome.steps;
            let t_out = Instant::now();
            if let Some(out) = &options.out {
                if self.derived.field_every > 0 && step.is_multiple_of(self.derived.field_every) {
                    self.write_fields(out)?;
                }
                if let Some(every) = options.checkpoint_every
                    && step.is_multiple_of(every)
                    && step < total
                    && self.outcome.failure.is_none()
                {
                    self.outcome.wall_seconds =
                        stepping_before + start.elapsed().as_secs_f64() - output_seconds;
                    self.collect_phases();
                    checkpoint::write(self, &out.join(checkpoint::file_name(step)))?;
                }
            }
            output_seconds += t_out.elapsed().as_secs_f64();
            progress.set(step);
            if self.outcome.failure.is_some() {
                break;
            }
        }
        progress.finish();
        let elapsed = start.elapsed().as_secs_f64();
        self.outcome.wall_seconds = stepping_before + elapsed - output_seconds;
        self.outcome.phases.output += output_seconds;
        self.collect_phases();
        Ok(())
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

    /// Writes the fields of every model at the current step into `out/fields`.
    pub fn write_fields(&mut self, out: &Path) -> Result<()> {
        let dir = out.join("fields");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        for (m, model) in self.models.iter().enumerate() {
            let name = format!("{}_{:08}.vti", self.outcome.models[m], self.outcome.steps);
            output::write_vti(
                &dir.join(&name),
                model.fluid.as_ref(),
                &self.scene,
                &self.derived,
            )?;
            self.outcome.fields.push(format!("fields/{name}"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failing_cell_next_to_a_disk_names_the_disk() {
        // Node (x, y) sits at (x + 1/2, y + 1/2): the cell (15, 10) is hypot(5.5, 0.5) - 4 = 1.52
        // cells from the surface of a disk of radius 4 centred at (10, 10).
        let disks = [
            Disk::at_rest([40.0, 10.0], 3.0, 2.5),
            Disk::at_rest([10.0, 10.0], 4.0, 2.5),
        ];
        let note = near_disk(&disks, [15, 10, 0], 1e-3).expect("next to disk 1");
        assert!(
            note.contains("1.5 cells from the surface of disk 1"),
            "{note}"
        );
        assert!(note.contains("x = 0.0100 m"), "{note}");
        // More than two radii from every surface: no note.
        assert_eq!(near_disk(&disks, [25, 10, 0], 1e-3), None);
        assert_eq!(near_disk(&[], [15, 10, 0], 1e-3), None);
    }

    #[test]
    fn advice_after_a_failure_fits_the_operator_and_the_place() {
        let derived = Scene::default().derive().expect("the default scene");
        let bgk = health_advice(SceneOperator::Bgk, true, &derived);
        assert!(bgk.contains("lattice.operator = \"kbc\""), "{bgk}");
        let refine = health_advice(SceneOperator::Kbc, false, &derived);
        assert!(
            refine.contains("raise lattice.cells_across (now 50)"),
            "{refine}"
        );
        let disk = health_advice(SceneOperator::Entropic, true, &derived);
        assert!(
            disk.contains("may not help") && disk.contains("\"explicit\""),
            "{disk}"
        );
    }
}
