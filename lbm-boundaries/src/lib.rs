//! # lbm-boundaries
//!
//! Boundary conditions for [`lbm_core`]. So far: halfway bounce-back walls, resting or moving
//! (Ladd 1994), on any side of the domain, applied through the halo so that the fused
//! stream-and-collide kernel runs unchanged. Other sides stay periodic.
//!
//! Body-force driven channel flow between two resting walls (Poiseuille):
//!
//! ```
//! use lbm_boundaries::{DomainWalls, Face};
//! use lbm_core::{Bgk, D2Q9, Grid, Simulation, UniformForce};
//!
//! let (nx, ny, tau) = (4, 16, 0.8);
//! let walls = DomainWalls::periodic()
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

mod walls;

pub use walls::{DomainWalls, Face, Side};
