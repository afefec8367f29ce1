//! # lbm-boundaries
//!
//! Boundary conditions for [`lbm_core`]: halfway bounce-back walls, resting or moving (Ladd 1994);
//! Zou-He velocity and pressure sides (D2Q9) with inlet profiles (uniform, parabolic, power law,
//! boundary layer, smoothly ramped); do-nothing outflow; obstacles with momentum-exchange forces
//! (Ladd and Wen et al. 2014); shapes to mark solid cells. Every rule is applied before the fused
//! pull by writing the populations the boundary nodes will pull (into the halo, or into the solid
//! node a link points at), so the stream-and-collide kernel runs unchanged, with no test per cell.
//!
//! Body-force driven channel flow between two resting walls (Poiseuille):
//!
//! ```
//! use lbm_boundaries::{DomainSides, Face};
//! use lbm_core::{Bgk, D2Q9, Grid, Simulation, UniformForce};
//!
//! let (nx, ny, tau) = (4, 16, 0.8);
//! let walls = DomainSides::periodic()
//!     .with_wall(Face::YMin, [0.0; 3])
//!     .with_wall(Face::YMax, [0.0; 3]);
//! let nu = (tau - 0.5) / 3.0;
//! let force = 1e-6;
//! let mut sim = Simulation::<D2Q9, f64, _>::new(Grid::new_2d(nx, ny)?, Bgk::new(tau)?)
//!     .with_force(UniformForce([force, 0.0, 0.0]))
//!     .with_halo(walls);
//! sim.run(5000);
//! let u_max = force * (ny as f64).powi(2) / (8.0 * nu);
//! let (_, u) = sim.macroscopic(0, ny / 2, 0);
//! assert!((u[0] / u_max - 1.0).abs() < 0.02);
//! # Ok::<(), lbm_core::LbmError>(())
//! ```

mod boundaries;
mod geometry;
mod obstacle;
mod profile;
mod sides;

pub use boundaries::Boundaries;
pub use geometry::Solid;
pub use obstacle::{MomentumExchange, Obstacle, WallRule};
pub use profile::{Profile, Shape};
pub use sides::{DomainSides, Face, Side};

#[cfg(test)]
mod tests;
