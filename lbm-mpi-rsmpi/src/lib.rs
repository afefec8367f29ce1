//! The MPI transport of [`lbm_mpi`]: this process's rank of `MPI_COMM_WORLD`, through rsmpi over
//! the system's Open MPI or MPICH (feature `mpi`; without it the crate is empty, so a workspace
//! that holds it builds on a machine without MPI).
//!
//! ```no_run
//! # #[cfg(feature = "mpi")] {
//! use lbm_mpi::Transport;
//! // MPI runs while `universe` lives; every rank runs this same program under `mpirun -n K`.
//! let universe = lbm_mpi_rsmpi::initialize().expect("MPI initialises once");
//! let world = lbm_mpi_rsmpi::World::new().expect("MPI is initialised");
//! println!("rank {} of {}", world.rank(), world.size());
//! # drop(universe); }
//! ```
//!
//! `mpirun -n 2 target/release/examples/mpi_check` checks that the ranks step bit for bit as
//! one whole domain (built with `cargo build --release -p lbm-mpi-rsmpi --features mpi
//! --example mpi_check`).

#[cfg(feature = "mpi")]
mod world;

#[cfg(feature = "mpi")]
pub use world::{Universe, World, initialize};
