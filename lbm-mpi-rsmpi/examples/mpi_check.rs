//! Under `mpirun -n K`: checks that K MPI ranks step bit for bit as one whole domain.
//!
//! `mpirun -n 2 target/release/examples/mpi_check` runs the checks (2D periodic, a cavity, the
//! conduit's channel cut across x, 3D periodic; with an even number of ranks above 2 also
//! blocks cut along two axes; both streaming schemes) and exits with status 1 on any
//! difference. The speed of a decomposed run is `mpirun -n K conduit bench`
//! (docs/scaling.md).

use lbm_boundaries::{DomainSides, Face, Profile, Shape, Side};
use lbm_core::{D2Q9, D3Q19, Grid, Lattice, Streaming};
use lbm_mpi::check::{block, differing, structured_state, whole_domain};
use lbm_mpi::{Blocks, Transport};
use lbm_mpi_rsmpi::World;

/// Runs `steps` on this rank's slab across `axis` and, on rank 0, the whole domain; false
/// where any value differs (on rank 0; the other ranks return true).
fn agrees<L: Lattice>(
    grid: Grid,
    axis: usize,
    sides: &DomainSides<f64>,
    streaming: Streaming,
    steps: u64,
) -> bool {
    let size = World::new().expect("MPI is initialised").size();
    let slabs = Blocks::along(grid, axis, size).expect("a slab per rank");
    agrees_on::<L>(grid, slabs, sides, streaming, steps)
}

/// As [`agrees`], on `blocks`.
fn agrees_on<L: Lattice>(
    grid: Grid,
    blocks: Blocks,
    sides: &DomainSides<f64>,
    streaming: Streaming,
    steps: u64,
) -> bool {
    let mut transport = World::new().expect("MPI is initialised");
    let size = transport.size();
    let start = structured_state::<L>(grid);
    let mine = block(&start, &blocks, sides, transport, streaming, steps);
    let Some(parts) = transport.gather(mine) else {
        return true;
    };
    let expected = whole_domain(&start, sides, streaming, steps);
    let differ = differing(&expected, &blocks.assemble(&parts, L::Q));
    println!(
        "{size} ranks, {:?}, blocks {:?}, {streaming:?}: {differ} of {} values differ",
        [grid.nx(), grid.ny(), grid.nz()],
        blocks.counts(),
        expected.len()
    );
    differ == 0
}

fn main() {
    let universe = lbm_mpi_rsmpi::initialize().expect("MPI initialises once");
    let cavity = DomainSides::closed_box().with_wall(Face::YMax, [0.05, 0.0, 0.0]);
    // The conduit's channel: a parabolic inflow on the first rank, an outlet on the last.
    let channel = DomainSides::closed_box()
        .with(
            Face::XMin,
            Side::Inflow(Profile::new(Shape::Parabolic, 0.04)),
        )
        .with(Face::XMax, Side::OpenPressure(1.0));
    let mut ok = true;
    for streaming in [Streaming::TwoLattice, Streaming::InPlace] {
        ok &= agrees::<D2Q9>(
            Grid::new_2d(40, 29).unwrap(),
            1,
            &DomainSides::periodic(),
            streaming,
            25,
        );
        ok &= agrees::<D2Q9>(Grid::new_2d(30, 23).unwrap(), 1, &cavity, streaming, 25);
        ok &= agrees::<D2Q9>(Grid::new_2d(61, 11).unwrap(), 0, &channel, streaming, 25);
        ok &= agrees::<D3Q19>(
            Grid::new_3d(10, 9, 13).unwrap(),
            2,
            &DomainSides::periodic(),
            streaming,
            25,
        );
    }
    // Blocks cut along two axes, where the rank count allows (4 ranks: 2 x 2).
    let size = World::new().map_or(1, |w| w.size());
    if size > 2 && size.is_multiple_of(2) {
        for streaming in [Streaming::TwoLattice, Streaming::InPlace] {
            let grid = Grid::new_2d(30, 23).unwrap();
            let counts = Blocks::with_counts(grid, [2, size / 2, 1]).expect("blocks");
            ok &= agrees_on::<D2Q9>(grid, counts, &DomainSides::periodic(), streaming, 25);
            ok &= agrees_on::<D2Q9>(grid, counts, &cavity, streaming, 25);
            let grid = Grid::new_3d(10, 9, 13).unwrap();
            let counts = Blocks::with_counts(grid, [1, 2, size / 2]).expect("blocks");
            ok &= agrees_on::<D3Q19>(grid, counts, &DomainSides::periodic(), streaming, 25);
        }
    }
    let rank = World::new().map_or(0, |w| w.rank());
    drop(universe);
    if rank == 0 {
        println!("{}", if ok { "identical" } else { "DIFFERENT" });
    }
    if !ok {
        std::process::exit(1);
    }
}
