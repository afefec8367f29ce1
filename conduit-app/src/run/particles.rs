//! The particle side of a conduit run, composed once at start from the scene's effect switches:
//! each switch becomes an [`On`]/[`Off`] type parameter, so a switched-off effect is not compiled
//! into the loop at all. The run loop calls the chosen type through one trait object per step
//! (never per cell).

use lbm_particles::{
    ContactEvent, ContactLaw, Disk, DragLaw, ExplicitForces, FlowField, ForceTerms, LiftVelocity,
    Lubrication, Off, On, Particles, Repulsion, Switch, Wall,
};
use serde_json::Value;

use crate::scene::{Effects, SceneDrag};

/// Virtual-mass coefficient of the resolved model (see [`lbm_particles::Particles`]).
pub const RESOLVED_VIRTUAL_MASS: f64 = 1.0;

/// The hydrodynamic input of one particle step.
pub enum Hydro<'a> {
    /// Resolved coupling: the momentum exchanged during the fluid step.
    Resolved {
        /// Force on each disk.
        forces: &'a [[f64; 2]],
        /// Torque on each disk.
        torques: &'a [f64],
    },
    /// Explicit model: the fluid velocity field to sample.
    Explicit(&'a dyn FlowField),
}

/// A set of disks advanced by one fluid step at a time (lattice units).
pub trait ParticleSide: Send {
    /// The disks.
    fn disks(&self) -> &[Disk];
    /// One step of dt = 1 under `hydro`.
    fn advance(&mut self, hydro: Hydro<'_>);
    /// One step of dt = 1 in a prescribed motion, before the release: each disk takes the
    /// velocity and angular velocity `motion` gives at its centre, and moves by them.
    fn carry(&mut self, motion: &dyn Fn([f64; 2]) -> ([f64; 2], f64)) {
        carry(self.disks_mut(), motion);
    }
    /// The disks, to move them in a prescribed motion.
    fn disks_mut(&mut self) -> &mut [Disk];
    /// The hydrodynamic force and torque of the last step on each disk (empty before the first),
    /// with the explicit model's terms.
    fn hydro_forces(&self) -> Vec<HydroForce>;
    /// Contacts since the last call.
    fn take_events(&mut self) -> Vec<ContactEvent>;
    /// Seconds spent in contacts so far.
    fn contact_seconds(&self) -> f64;
    /// The full state, for a checkpoint.
    fn save(&self) -> Value;
    /// Restores a state saved by [`ParticleSide::save`].
    fn restore(&mut self, state: Value) -> anyhow::Result<()>;
}

/// Moves `disks` one step (dt = 1) with the velocity and angular velocity `motion` gives at
/// each centre.
pub fn carry(disks: &mut [Disk], motion: &dyn Fn([f64; 2]) -> ([f64; 2], f64)) {
    for d in disks {
        let (velocity, omega) = motion(d.center);
        d.velocity = velocity;
        d.omega = omega;
        d.center = [d.center[0] + velocity[0], d.center[1] + velocity[1]];
        d.angle += omega;
    }
}

/// The hydrodynamic force on one disk in one step (lattice units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HydroForce {
    /// Force.
    pub force: [f64; 2],
    /// Torque about the centre.
    pub torque: f64,
    /// The explicit model's terms (drag, lift, added mass); none for the resolved model.
    pub terms: Option<ForceTerms>,
}

/// What both models share: the disks and the laws that move them (lattice units).
#[derive(Clone, Debug)]
pub struct ParticleSetup {
    /// Disks at rest.
    pub disks: Vec<Disk>,
    /// Walls (the bed, the roof, and screens at the open ends).
    pub walls: Vec<Wall>,
    /// Gravity (lattice units).
    pub gravity: [f64; 2],
    /// Restitution and friction.
    pub law: ContactLaw,
    /// Explicit model: drag law, C_L, C_m, lattice viscosity.
    pub drag: SceneDrag,
    /// Lift coefficient.
    pub lift_coefficient: f64,
    /// Added-mass coefficient.
    pub added_mass_coefficient: f64,
    /// Lattice viscosity.
    pub viscosity: f64,
    /// The relative velocity the explicit lift squares.
    pub lift_velocity: LiftVelocity,
    /// Gap (cells) at which contacts act and that position corrections keep.
    pub contact_gap: f64,
    /// Resolved model: lubrication below the cut-off gap.
    pub lubrication: Option<Lubrication>,
    /// Short-range repulsion over one cell.
    pub repulsion: bool,
    /// Resolved model: the virtual-mass coefficient of its disks' update
    /// ([`RESOLVED_VIRTUAL_MASS`], plus the immersed boundary's forcing gain where it couples).
    pub resolved_virtual_mass: f64,
}

impl ParticleSetup {
    fn particles<R: Switch, K: Switch, G: Switch>(&self) -> Particles<R, K, G> {
        let mut p = Particles::new(self.disks.clone(), self.walls.clone());
        p.gravity = self.gravity;
        p.fluid_density = 1.0;
        p.law = self.law;
        // Both models use the same contact rule so that their trajectories compare; at gap 0 the
        // contacts act at the physical surface.
        p.contact_gap = self.contact_gap;
        p.min_gap = self.contact_gap;
        if !self.repulsion {
            return p;
        }
        // Repulsion over one cell, scaled by the heaviest buoyant weight (as in the settling
        // validation): slows approaching disks before they can overlap.
        let weight = self
            .disks
            .iter()
            .map(|d| (d.mass() - d.area()) * self.gravity[1].abs())
            .fold(0.0, f64::max);
        if weight > 0.0 {
            p.repulsion = Some(Repulsion {
                range: 1.0,
                stiffness: 10.0 * weight,
            });
        }
        p
    }
}

struct Resolved<R: Switch, K: Switch, G: Switch> {
    particles: Particles<R, K, G>,
    last: Vec<HydroForce>,
}

struct Explicit<R: Switch, K: Switch, G: Switch, L: Switch, M: Switch> {
    particles: Particles<R, K, G>,
    model: ExplicitForces<L, M, R>,
    forces: Vec<[f64; 2]>,
    torques: Vec<f64>,
    terms: Vec<ForceTerms>,
}

fn save_particles<R: Switch, K: Switch, G: Switch>(p: &Particles<R, K, G>) -> Value {
    serde_json::to_value(p).expect("particle state is plain numbers")
}

impl<R: Switch, K: Switch, G: Switch> ParticleSide for Resolved<R, K, G> {
    fn disks(&self) -> &[Disk] {
        &self.particles.disks
    }
    fn disks_mut(&mut self) -> &mut [Disk] {
        &mut self.particles.disks
    }
    fn advance(&mut self, hydro: Hydro<'_>) {
        match hydro {
            Hydro::Resolved { forces, torques } => {
                self.last = forces
                    .iter()
                    .zip(torques)
                    .map(|(&force, &torque)| HydroForce {
                        force,
                        torque,
                        terms: None,
                    })
                    .collect();
                self.particles.step(1.0, forces, torques)
            }
            Hydro::Explicit(_) => unreachable!("the resolved side gets momentum exchange"),
        }
    }
    fn hydro_forces(&self) -> Vec<HydroForce> {
        self.last.clone()
    }
    fn take_events(&mut self) -> Vec<ContactEvent> {
        self.particles.take_events()
    }
    fn contact_seconds(&self) -> f64 {
        self.particles.contact_seconds()
    }
    fn save(&self) -> Value {
        save_particles(&self.particles)
    }
    fn restore(&mut self, state: Value) -> anyhow::Result<()> {
        self.particles = serde_json::from_value(state)?;
        Ok(())
    }
}

impl<R: Switch, K: Switch, G: Switch, L: Switch, M: Switch> ParticleSide
    for Explicit<R, K, G, L, M>
{
    fn disks(&self) -> &[Disk] {
        &self.particles.disks
    }
    fn disks_mut(&mut self) -> &mut [Disk] {
        &mut self.particles.disks
    }
    fn advance(&mut self, hydro: Hydro<'_>) {
        match hydro {
            Hydro::Explicit(field) => {
                self.terms = self.model.terms(&self.particles.disks, field, 1.0);
                self.forces.clear();
                self.torques.clear();
                self.forces.extend(self.terms.iter().map(ForceTerms::total));
                self.torques.extend(self.terms.iter().map(|t| t.torque));
                self.particles.step(1.0, &self.forces, &self.torques);
            }
            Hydro::Resolved { .. } => unreachable!("the explicit side samples the field"),
        }
    }
    fn hydro_forces(&self) -> Vec<HydroForce> {
        self.terms
            .iter()
            .map(|t| HydroForce {
                force: t.total(),
                torque: t.torque,
                terms: Some(*t),
            })
            .collect()
    }
    fn take_events(&mut self) -> Vec<ContactEvent> {
        self.particles.take_events()
    }
    fn contact_seconds(&self) -> f64 {
        self.particles.contact_seconds()
    }
    fn save(&self) -> Value {
        serde_json::json!({
            "particles": save_particles(&self.particles),
            "model": serde_json::to_value(&self.model).expect("plain numbers"),
        })
    }
    fn restore(&mut self, mut state: Value) -> anyhow::Result<()> {
        self.particles = serde_json::from_value(state["particles"].take())?;
        self.model = serde_json::from_value(state["model"].take())?;
        Ok(())
    }
}

/// Something built for a choice of the three switches both models share (rotation, contacts,
/// gravity); the dispatch turns the scene's booleans into those types once.
trait ForSwitches {
    /// Builds with the chosen switch types.
    fn build<R: Switch, K: Switch, G: Switch>(self) -> Box<dyn ParticleSide>;
}

fn dispatch_shared<B: ForSwitches>(e: Effects, b: B) -> Box<dyn ParticleSide> {
    fn by_g<R: Switch, K: Switch, B: ForSwitches>(e: Effects, b: B) -> Box<dyn ParticleSide> {
        if e.gravity {
            b.build::<R, K, On>()
        } else {
            b.build::<R, K, Off>()
        }
    }
    fn by_k<R: Switch, B: ForSwitches>(e: Effects, b: B) -> Box<dyn ParticleSide> {
        if e.collisions {
            by_g::<R, On, B>(e, b)
        } else {
            by_g::<R, Off, B>(e, b)
        }
    }
    if e.rotation {
        by_k::<On, B>(e, b)
    } else {
        by_k::<Off, B>(e, b)
    }
}

struct ResolvedBuilder<'a>(&'a ParticleSetup);

impl ForSwitches for ResolvedBuilder<'_> {
    fn build<R: Switch, K: Switch, G: Switch>(self) -> Box<dyn ParticleSide> {
        let mut particles = self.0.particles::<R, K, G>();
        // Close to tau = 1/2 the fluid barely damps the period-2 added-mass oscillation of the
        // explicit coupling (a sand disk at 2.5 cells of radius diverges within 100 steps
        // without this); the virtual-mass stabilisation removes it and is exact at steady motion.
        particles.virtual_mass = self.0.resolved_virtual_mass;
        particles.lubrication = self.0.lubrication;
        Box::new(Resolved {
            particles,
            last: Vec::new(),
        })
    }
}

struct ExplicitBuilder<'a>(&'a ParticleSetup, Effects);

impl ExplicitBuilder<'_> {
    fn with_all<R: Switch, K: Switch, G: Switch, L: Switch, M: Switch>(
        self,
    ) -> Box<dyn ParticleSide> {
        let s = self.0;
        let mut model = ExplicitForces::<L, M, R>::new(1.0, s.viscosity);
        model.drag = match s.drag {
            SceneDrag::Cylinder => DragLaw::Cylinder,
            SceneDrag::Sphere => DragLaw::Sphere,
        };
        model.lift_coefficient = s.lift_coefficient;
        model.added_mass_coefficient = s.added_mass_coefficient;
        model.lift_velocity = s.lift_velocity;
        let mut particles = s.particles::<R, K, G>();
        particles.added_mass = model.left_hand_added_mass();
        Box::new(Explicit {
            particles,
            model,
            forces: Vec::new(),
            torques: Vec::new(),
            terms: Vec::new(),
        })
    }

    fn with_lift<R: Switch, K: Switch, G: Switch, L: Switch>(self) -> Box<dyn ParticleSide> {
        if self.1.added_mass {
            self.with_all::<R, K, G, L, On>()
        } else {
            self.with_all::<R, K, G, L, Off>()
        }
    }
}

impl ForSwitches for ExplicitBuilder<'_> {
    fn build<R: Switch, K: Switch, G: Switch>(self) -> Box<dyn ParticleSide> {
        if self.1.lift {
            self.with_lift::<R, K, G, On>()
        } else {
            self.with_lift::<R, K, G, Off>()
        }
    }
}

/// The resolved model's particle side for `effects`.
pub fn resolved(setup: &ParticleSetup, effects: Effects) -> Box<dyn ParticleSide> {
    dispatch_shared(effects, ResolvedBuilder(setup))
}

/// The explicit model's particle side for `effects`.
pub fn explicit(setup: &ParticleSetup, effects: Effects) -> Box<dyn ParticleSide> {
    dispatch_shared(effects, ExplicitBuilder(setup, effects))
}
