//! # lbm-core
//!
//! The lattice Boltzmann foundation of lbm-rs: lattice descriptors ([`D2Q9`], [`D3Q19`],
//! [`D3Q27`]), structure-of-arrays storage with a halo, fused stream-and-collide steps (a
//! two-lattice pull or in place) that run scalar or SIMD (AVX-512, AVX2 or NEON picked at run
//! time, the scalar kernel elsewhere) and in parallel over rows, the
//! [`Collision`] trait with [`Bgk`] and [`Trt`], Guo forcing, moments, unit conversion and
//! run-time health checks. Lattice units throughout: dx = dt = 1, cs^2 = 1/3,
//! nu = cs^2 (tau - 1/2).
//!
//! A decaying shear wave on a periodic D2Q9 grid, checked against its analytical decay rate:
//!
//! ```
//! use lbm_core::{Bgk, D2Q9, Grid, Simulation};
//!
//! let n = 32;
//! let tau = 0.8;
//! let mut sim = Simulation::<D2Q9, f64, _>::new(Grid::new_2d(n, n)?, Bgk::new(tau)?);
//! let k = 2.0 * std::f64::consts::PI / n as f64;
//! let u0 = 1e-3;
//! sim.populations_mut()
//!     .fill_equilibrium(|_, y, _| (1.0, [u0 * (k * y as f64).sin(), 0.0, 0.0]));
//! sim.run(200);
//! let nu = (tau - 0.5) / 3.0;
//! let expected = u0 * (-nu * k * k * 200.0).exp();
//! let (_, u) = sim.macroscopic(0, n / 4, 0); // sin(k y) = 1 here
//! assert!((u[0] / expected - 1.0).abs() < 0.01);
//! # Ok::<(), lbm_core::LbmError>(())
//! ```

pub mod collision;
pub mod dispatch;
pub mod error;
pub mod flags;
pub mod forcing;
pub mod grid;
pub mod halo;
pub mod health;
pub mod lane;
mod lane_math;
pub mod lattice;
pub mod moments;
pub mod populations;
mod prefetch;
mod pushing;
pub mod real;
pub mod simulation;
pub mod storage;
pub mod stream;
pub mod units;

pub use collision::{Bgk, Collision, Trt};
pub use error::LbmError;
pub use flags::CellFlags;
pub use forcing::{BodyForce, NoForce, UniformForce};
pub use grid::Grid;
pub use halo::{HaloRule, Periodic};
pub use health::{HealthError, HealthIssue, HealthReport};
pub use lane::Lane;
pub use lattice::{D2Q9, D3Q19, D3Q27, Lattice};
pub use populations::{Layout, Populations};
pub use real::Real;
pub use simulation::Simulation;
pub use storage::{StorageJob, Stored};
pub use stream::{Kernel, Streaming};
pub use units::Units;
