//! # lbm-particles
//!
//! Resolved rigid disks moving through a 2D lattice Boltzmann fluid, for lbm-rs. This crate will
//! hold disk state (centre, velocity, angle, angular velocity, radius, density), rasterisation to
//! cell flags, moving bounce-back links, momentum-exchange forces and torques (Wen et al. 2014
//! Galilean-invariant form and the Ladd form), refilling of uncovered cells, leap-frog integration,
//! impulse-based particle-wall and particle-particle collisions with rotation, and the explicit
//! drag/lift/added-mass/gravity force model. It builds on the core crate's cell flags:
//!
//! ```
//! use lbm_core::{CellFlags, Grid, flags::kind};
//! let flags = CellFlags::new(Grid::new_2d(8, 8)?);
//! assert_eq!(flags.count(kind::FLUID), 64);
//! # Ok::<(), lbm_core::LbmError>(())
//! ```
