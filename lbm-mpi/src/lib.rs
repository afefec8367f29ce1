//! Domain decomposition for lbm-core simulations, with results identical for any rank count.
//!
//! A domain is cut into [`Blocks`], one per rank: slabs across x, y or z, or blocks cut along
//! two or three axes, whichever leaves the least halo per rank ([`Blocks::new`]; any counts with
//! [`Blocks::with_counts`]). Each rank runs an ordinary [`lbm_core::Simulation`] on its block
//! ([`Blocks::local_grid`]) whose halo rule is a [`SubdomainSides`]: before each fused
//! stream-and-collide it sends, axis by axis, the populations that leave through each cut face
//! to the neighbour there (only those, [`lbm_core::Populations::pack_face`]; the edges and
//! corners between cuts travel on with the later axis) and applies the domain's own sides where
//! the block holds them. Collision is local and the pull reads its neighbours from the halo, so
//! every rank computes exactly what the whole domain computes on its cells: bit for bit, for
//! any number of ranks and threads per rank.
//!
//! Ranks talk through a [`Transport`]: `lbm_mpi_rsmpi::World` (the `lbm-mpi-rsmpi` crate: rsmpi
//! over the system's Open MPI or MPICH, run under `mpirun`), or [`Threads`], ranks as threads of
//! one process, which tests the decomposition on a machine without MPI. The MPI transport is a
//! crate of its own so that enabling it recompiles nothing built on this one.
//!
//! Diagnostics that need the whole field (an error against a reference, a steady-state test)
//! can have it on every rank: [`Blocks::gather_whole`] gathers the blocks on rank 0 in rank order
//! and broadcasts the assembled field, and [`load_interior_values`] loads it into a whole-domain
//! [`lbm_core::Populations`]; [`Shared`] lets successive runs and gathers use one rank's
//! transport in turn. The conduit application's Taylor-Green, cavity, Couette and shear-layer
//! validations run this way under `mpirun`, with the one-rank report bit for bit.
//!
//! A halo rule that works after the sides and reads more of the neighbours than the pull does
//! (the conduit's disk coupling: the refill of an uncovered cell averages its neighbours) can
//! exchange whole edge cells, or the crossing populations again after changing edge cells,
//! with [`SubdomainSides::exchange_edge_cells`]; the conduit's `run` under `mpirun` does.
//!
//! Not yet here (issue 22): sides other than periodic and walls normal to an uncut axis (an
//! inlet across the cut), the exchange overlapped with the interior update.
//!
//! ```
//! use lbm_core::{Bgk, D2Q9, Grid, Simulation};
//! use lbm_boundaries::DomainSides;
//! use lbm_mpi::{Blocks, SubdomainSides, Threads, Transport, interior_values};
//!
//! let global = Grid::new_2d(32, 24).unwrap();
//! let blocks = Blocks::new(global, 3).unwrap();
//! let parts: Vec<Vec<f64>> = std::thread::scope(|s| {
//!     let ranks: Vec<_> = Threads::world(3)
//!         .into_iter()
//!         .map(|transport| {
//!             s.spawn(move || {
//!                 let rank = transport.rank();
//!                 let halo = SubdomainSides::new(&DomainSides::<f64>::periodic(), &blocks, transport)
//!                     .unwrap();
//!                 let mut sim = Simulation::<D2Q9, f64, _>::new(blocks.local_grid(rank), Bgk::new(0.8).unwrap())
//!                     .with_halo(halo);
//!                 sim.run(10);
//!                 interior_values(sim.populations())
//!             })
//!         })
//!         .collect();
//!     ranks.into_iter().map(|r| r.join().unwrap()).collect()
//! });
//! assert_eq!(blocks.assemble(&parts, 9).len(), 32 * 24 * 9);
//! ```

pub mod blocks;
pub mod check;
pub mod subdomain;
pub mod transport;

pub use blocks::{Blocks, DecompositionError, interior_values, load_interior_values};
pub use subdomain::SubdomainSides;
pub use transport::{Shared, Threads, Transport};
