//! From a scene to a run: the derived lattice, the fluid of each force model with its operator,
//! inlet, outlet and disk coupling, and the particle side with its effect switches.

use std::collections::BTreeSet;

use anyhow::Result;
use lbm_boundaries::Profile;
use lbm_core::D2Q9;
use lbm_particles::{
    ContactLaw, Disk, DiskCoupling, Exchange, ImmersedDisks, ImmersedParams, InnerFluid,
    LiftVelocity, Lubrication, Refill, SurfaceRule, Wall,
};

use super::fluid::{Channel, ChannelSetup, DiskLink, FluidSide, NoDisks, shape_of};
use super::particles::{self, ParticleSetup, RESOLVED_VIRTUAL_MASS};
use super::ranked::RankedChannel;
use super::{Model, Outcome, Phases, Run};
use crate::dispatch::{OperatorJob, OperatorStats, with_operator};
use crate::ranks::Ranks;
use crate::scene::{
    Derived, ForceModel, Scene, SceneCoupling, SceneExchange, SceneInnerFluid, SceneLiftVelocity,
    SceneRefill, SceneSurface,
};
use lbm_mpi::Shared;

/// The inlet profile of `scene`, in lattice units.
pub(crate) fn profile(scene: &Scene, derived: &Derived) -> Profile {
    let peak = scene.lattice.lattice_velocity;
    Profile::new(shape_of(scene, derived.dx), peak).ramped(derived.ramp_steps)
}

/// The channel of one model, built once its operator type is known.
struct ChannelJob<'a, D> {
    scene: &'a Scene,
    derived: &'a Derived,
    disks: D,
    /// The other ranks, if the channel is cut into slabs.
    transport: Option<Shared>,
}

impl<D: DiskLink> OperatorJob<D2Q9, f64> for ChannelJob<'_, D> {
    type Output = Box<dyn FluidSide>;

    fn run<C: lbm_core::Collision<D2Q9, f64> + Clone + OperatorStats + Send + Sync + 'static>(
        self,
        collision: C,
    ) -> Result<Box<dyn FluidSide>> {
        let (scene, derived) = (self.scene, self.derived);
        // The channel starts filled with the inlet profile when there is no ramp (a developed
        // start); with a ramp it starts at rest.
        let setup = ChannelSetup {
            nx: derived.nx,
            ny: derived.ny,
            profile: profile(scene, derived),
            rule: scene.inlet.boundary,
            outlet: scene.outlet.boundary,
            developed: derived.ramp_steps == 0,
            streaming: scene.lattice.streaming.into(),
        };
        Ok(match self.transport {
            Some(transport) => Box::new(RankedChannel::new(
                &setup, collision, self.disks, transport,
            )?),
            None => Box::new(Channel::new(&setup, collision, self.disks)?),
        })
    }
}

fn channel<D: DiskLink>(
    scene: &Scene,
    derived: &Derived,
    disks: D,
    ranks: &Ranks,
) -> Result<Box<dyn FluidSide>> {
    let spec = scene.lattice.operator_spec(derived.tau);
    with_operator::<D2Q9, f64, _>(
        spec,
        ChannelJob {
            scene,
            derived,
            disks,
            transport: ranks.transport(),
        },
    )
}

/// The immersed boundary's parameters the scene asks for.
fn immersed_params(scene: &Scene) -> ImmersedParams {
    ImmersedParams {
        inner: match scene.particles.immersed_inner_fluid {
            SceneInnerFluid::Integrated => InnerFluid::Integrated,
            SceneInnerFluid::Lagged => InnerFluid::Lagged,
            SceneInnerFluid::Rigid => InnerFluid::Rigid,
        },
        ..ImmersedParams::default()
    }
}

/// The momentum-exchange coupling of `disks` the scene asks for.
fn momentum_exchange(scene: &Scene, derived: &Derived, disks: &[Disk]) -> DiskCoupling {
    let exchange = match scene.particles.exchange {
        SceneExchange::GalileanInvariant => Exchange::GalileanInvariant,
        SceneExchange::Ladd => Exchange::Ladd,
    };
    let surface = match scene.particles.surface {
        SceneSurface::Interpolated => SurfaceRule::Interpolated,
        SceneSurface::Halfway => SurfaceRule::Halfway,
        SceneSurface::Grad => SurfaceRule::Grad { tau: derived.tau },
    };
    let refill = match scene.particles.refill {
        SceneRefill::Equilibrium => Refill::Equilibrium,
        SceneRefill::NonEquilibrium => Refill::NonEquilibrium,
    };
    DiskCoupling::new(derived.nx, derived.ny, disks.to_vec())
        .with_refill(refill)
        .with_exchange(exchange)
        .with_surface(surface)
        .with_seal(scene.particles.seal_cells)
}

/// Smallest gap (cells) the lubrication formula uses: at 1% of a cell the squeeze force is
/// already 1000 times its value at the cut-off, and an explicit particle step stays stable.
pub const LUBRICATION_FLOOR_CELLS: f64 = 0.01;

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
    /// Sets up every model of `scene` on one rank.
    pub fn new(scene: Scene) -> Result<Self> {
        Self::on(scene, Ranks::one())
    }

    /// Sets up every model of `scene` on `ranks`: each rank steps one slab of columns of every
    /// model's fluid and holds all the disks (see [`super::ranked`]); every rank then computes
    /// the same outcome, the one-rank outcome bit for bit.
    pub fn on(scene: Scene, ranks: Ranks) -> Result<Self> {
        let derived = scene.derive()?;
        memory_check(&scene, &derived)?;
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
            lift_velocity: match scene.particles.lift_velocity {
                SceneLiftVelocity::Streamwise => LiftVelocity::Streamwise,
                SceneLiftVelocity::Magnitude => LiftVelocity::Magnitude,
            },
            contact_gap: scene.particles.contact_gap_cells,
            // Lattice units: rho = 1, so mu = nu. The floor keeps the force finite at contact.
            lubrication: scene.particles.lubrication.then_some(Lubrication {
                viscosity: derived.lattice_viscosity,
                cutoff: scene.particles.lubrication_cutoff_cells,
                floor: LUBRICATION_FLOOR_CELLS,
            }),
            repulsion: scene.particles.repulsion,
            resolved_virtual_mass: match scene.particles.coupling {
                SceneCoupling::MomentumExchange => RESOLVED_VIRTUAL_MASS,
                // The markers' forcing takes momentum from a disk as fast as a mass of fluid that
                // rivals a small disk's: that much more virtual mass keeps the update stable.
                SceneCoupling::ImmersedBoundary => disks
                    .iter()
                    .map(|d| immersed_params(&scene).virtual_mass(d.radius))
                    .fold(RESOLVED_VIRTUAL_MASS, f64::max),
            },
        };
        let mut models = Vec::new();
        let mut names = Vec::new();
        if disks.is_empty() {
            models.push(Model {
                fluid: channel(&scene, &derived, NoDisks, &ranks)?,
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
                        let fluid = match scene.particles.coupling {
                            SceneCoupling::MomentumExchange => channel(
                                &scene,
                                &derived,
                                momentum_exchange(&scene, &derived, &disks),
                                &ranks,
                            )?,
                            SceneCoupling::ImmersedBoundary => {
                                let link = ImmersedDisks::new(
                                    derived.nx,
                                    derived.ny,
                                    disks.clone(),
                                    immersed_params(&scene),
                                )
                                .map_err(|e| anyhow::anyhow!("particles.disk: {e}"))?;
                                channel(&scene, &derived, link, &ranks)?
                            }
                        };
                        (fluid, particles::resolved(&setup, scene.effects), true)
                    }
                    ForceModel::Explicit => (
                        channel(&scene, &derived, NoDisks, &ranks)?,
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
            interrupted: None,
            run_id: new_run_id(),
            validity: vec![Default::default(); models.len()],
        };
        let mut run = Self {
            scene,
            derived,
            models,
            outcome,
            base: Phases::default(),
            ranks,
        };
        run.record_samples();
        Ok(run)
    }
}

/// A run's identity: the start time and the process, in hex.
fn new_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    format!("{:016x}", nanos ^ ((std::process::id() as u64) << 40))
}

/// Refuses a scene whose lattices and trajectory samples do not fit in the available memory,
/// before anything is allocated.
fn memory_check(scene: &Scene, derived: &Derived) -> Result<()> {
    let disks = scene.particles.disk.len() as u128;
    let models = if disks == 0 {
        1
    } else {
        scene.particles.force_models.len() as u128
    };
    // One or two lattices of nine f64 populations (with their halo), flags and coupling per
    // cell.
    let cells = (derived.nx as u128 + 2) * (derived.ny as u128 + 2);
    let buffers = lbm_core::Streaming::from(scene.lattice.streaming).buffers(cells * 9 * 8);
    let per_cell = buffers as u128 * 9 * 8 + 16;
    let samples = (derived.steps / derived.trajectory_every + 2) as u128 * disks * models;
    let bytes = models * cells * per_cell + samples * std::mem::size_of::<super::Sample>() as u128;
    crate::memory::ensure_fits(
        "lattice.cells_across (with conduit.length and, for the samples, run.trajectory_interval)",
        bytes,
    )
}
