//! `bench` under `mpirun -n K` (a binary built with MPI): the same periodic box cut into K blocks
//! (lbm-mpi), one per rank, timed from a common start; the slowest rank's time counts.

use std::time::Instant;

use anyhow::Result;
use lbm_boundaries::DomainSides;
use lbm_core::{Collision, Grid, Lattice, Real, Simulation};
use lbm_mpi::{Blocks, Shared, SubdomainSides, Transport};

use super::{Bench, BenchRun, fill_vortex};

/// Runs `bench` on this rank's block of `grid` (the blocks with the least halo,
/// [`Blocks::new`]); on rank 0 the result covers every rank.
pub fn run<L: Lattice, T: Real, C: Collision<L, T>>(
    bench: &Bench,
    grid: Grid,
    collision: C,
    mut world: Shared,
) -> Result<BenchRun> {
    if bench.storage.name() != T::NAME {
        anyhow::bail!(
            "--storage = {}: under mpirun the populations are stored in the --precision ({}) only",
            bench.storage.name(),
            T::NAME
        );
    }
    let (rank, ranks) = (world.rank(), world.size());
    let blocks = Blocks::new(grid, ranks)?;
    let halo = SubdomainSides::new(&DomainSides::periodic(), &blocks, world.clone())?;
    let mut sim = Simulation::new(blocks.local_grid(rank), collision)
        .with_kernel(bench.kernel)
        .with_halo(halo)
        .with_streaming(bench.streaming);
    fill_vortex(sim.populations_mut(), grid, blocks.offset(rank));
    sim.run(3.min(bench.steps));
    // Every rank starts the clock after the slowest has warmed up.
    world.gather(Vec::new());
    let exchanged = sim.halo().exchange_seconds();
    let start = Instant::now();
    sim.run(bench.steps);
    let wall = start.elapsed().as_secs_f64();
    let exchange = sim.halo().exchange_seconds() - exchanged;
    let healthy = sim.health(lbm_core::health::DEFAULT_MACH_LIMIT).is_ok();
    let parts = world.gather(vec![wall, f64::from(u8::from(healthy)), exchange]);
    let slowest = |parts: &[Vec<f64>], k: usize| parts.iter().map(|p| p[k]).fold(0.0, f64::max);
    let (wall, stable, exchange) = match parts {
        Some(parts) => (
            slowest(&parts, 0),
            parts.iter().all(|p| p[1] == 1.0),
            slowest(&parts, 2),
        ),
        None => (wall, healthy, exchange),
    };
    Ok(BenchRun {
        cells: grid.cells(),
        wall_seconds: wall,
        mlups: grid.cells() as f64 * bench.steps as f64 / wall / 1e6,
        bytes_per_update: 2 * L::Q * std::mem::size_of::<T>(),
        storage: T::NAME,
        stable,
        streaming: sim.streaming().name(),
        ranks,
        exchange_seconds_per_step: Some(exchange / bench.steps as f64),
        blocks: Some(blocks.counts()),
    })
}
