//! Checking a decomposition against the whole domain: the same run on blocks and on one grid,
//! compared bit for bit (what the tests and `lbm-mpi-rsmpi`'s `examples/mpi_check` do; a user can run it on a new
//! machine or MPI library).

use lbm_boundaries::DomainSides;
use lbm_core::{Bgk, Grid, Lattice, Populations, Simulation, Streaming};

use crate::blocks::{Blocks, interior_values};
use crate::subdomain::SubdomainSides;
use crate::transport::Transport;

/// Relaxation time of the check runs: close to 1/2, so that the non-equilibrium parts, and any
/// wrong halo value, persist.
const TAU: f64 = 0.52;

/// A state with structure along every axis (a Taylor-Green-like velocity, a density ripple) on
/// `grid`, at equilibrium.
pub fn structured_state<L: Lattice>(grid: Grid) -> Populations<L, f64> {
    let mut f = Populations::new(grid);
    let (nx, ny, nz) = (grid.nx() as f64, grid.ny() as f64, grid.nz() as f64);
    let turn = std::f64::consts::TAU;
    f.fill_equilibrium(|x, y, z| {
        let (a, b, c) = (
            turn * x as f64 / nx,
            turn * y as f64 / ny,
            turn * z as f64 / nz,
        );
        let u = [
            0.05 * a.sin() * b.cos() + 0.01 * c.sin(),
            -0.05 * a.cos() * b.sin(),
            if grid.dim() == 3 {
                0.02 * (a + c).cos()
            } else {
                0.0
            },
        ];
        (1.0 + 0.01 * (a + 2.0 * b).sin(), u)
    });
    f
}

/// The interior values ([`interior_values`]) of the whole domain after `steps` BGK steps from
/// `start`.
pub fn whole_domain<L: Lattice>(
    start: &Populations<L, f64>,
    sides: &DomainSides<f64>,
    streaming: Streaming,
    steps: u64,
) -> Vec<f64> {
    let mut sim = Simulation::<L, f64, _>::new(*start.grid(), Bgk::new(TAU).expect("tau > 1/2"))
        .with_halo(sides.clone())
        .with_streaming(streaming);
    sim.populations_mut()
        .data_mut()
        .copy_from_slice(start.data());
    sim.run(steps);
    interior_values(sim.populations())
}

/// The interior values of `transport`'s block after the same steps from its part of `start`.
pub fn block<L: Lattice, X: Transport>(
    start: &Populations<L, f64>,
    blocks: &Blocks,
    sides: &DomainSides<f64>,
    transport: X,
    streaming: Streaming,
    steps: u64,
) -> Vec<f64> {
    let rank = transport.rank();
    let halo = SubdomainSides::new(sides, blocks, transport).expect("sides a block supports");
    let mut sim =
        Simulation::<L, f64, _>::new(blocks.local_grid(rank), Bgk::new(TAU).expect("tau"))
            .with_halo(halo)
            .with_streaming(streaming);
    let local = blocks.scatter(start, rank);
    sim.populations_mut()
        .data_mut()
        .copy_from_slice(local.data());
    sim.run(steps);
    interior_values(sim.populations())
}

/// How many values of `a` and `b` differ in any bit (or in count).
pub fn differing(a: &[f64], b: &[f64]) -> usize {
    let differ = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count();
    differ + a.len().abs_diff(b.len())
}
