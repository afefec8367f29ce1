//! # lbm-particles
//!
//! Rigid disks for 2D lattice Boltzmann simulations, usable by any LBM code: disk state
//! (centre, velocity, angle, angular velocity, radius, density), impulse-based particle-particle
//! and particle-wall collisions with restitution and Coulomb friction (sticking and sliding) and
//! rotation, short-range repulsion, a uniform-cell-list broad phase (O(N)), and leap-frog
//! integration with gravity and buoyancy; and three ways to get the hydrodynamic force: resolved
//! momentum exchange with a D2Q9 fluid ([`DiskCoupling`]), a resolved immersed boundary with
//! multi-direct forcing ([`ImmersedDisks`]), or the explicit drag/lift/added-mass model of
//! Wiberg & Smith ([`ExplicitForces`]). Rotation, contacts, gravity, lift and added mass
//! are compile-time switches ([`On`]/[`Off`]): a switched-off effect is not computed at all.
//!
//! Two equal disks meeting head-on with e = 1 exchange their velocities:
//!
//! ```
//! use lbm_particles::{ContactLaw, Disk, collide_pair};
//!
//! let mut a = Disk::at_rest([0.0, 0.0], 1.0, 2.5);
//! let mut b = Disk::at_rest([2.0, 0.0], 1.0, 2.5);
//! a.velocity = [1.0, 0.0];
//! let law = ContactLaw { restitution: 1.0, friction: 0.3 };
//! collide_pair(&mut a, &mut b, law, 0.0, true);
//! assert!(a.velocity[0].abs() < 1e-15 && (b.velocity[0] - 1.0).abs() < 1e-15);
//! ```

pub mod broad_phase;
pub mod contact;
pub mod coupling;
pub mod disk;
pub mod effects;
pub mod explicit;
pub mod immersed;
pub mod lubrication;
pub mod system;

pub use broad_phase::near_pairs;
pub use contact::{
    ContactLaw, Impulse, Regime, Repulsion, Wall, collide_pair, collide_wall, separate_pair,
    separate_wall,
};
pub use coupling::{
    Columns, ColumnsError, DiskCoupling, Exchange, Refill, SurfaceRule, Tally, WithDisks,
};
pub use disk::Disk;
pub use effects::{Off, On, Switch};
pub use explicit::{DragLaw, ExplicitForces, FlowField, ForceTerms, LiftVelocity, VelocityGrid};
pub use immersed::{
    Delta, ImmersedDisks, ImmersedError, ImmersedParams, ImmersedReport, InnerFluid, WithImmersed,
};
pub use lubrication::Lubrication;
pub use system::{ContactEvent, Particles};
