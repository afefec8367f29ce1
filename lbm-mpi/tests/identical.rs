//! Slabs and blocks step bit for bit as the whole domain does: every interior population after
//! the same steps, for slabs of 1 to 4 ranks and blocks cut along two and three axes (ranks as
//! threads of this process), both streaming schemes, 2D and 3D.

use lbm_boundaries::{DomainSides, Face, Side};
use lbm_core::{D2Q9, D3Q19, Grid, Lattice, Streaming};
use lbm_mpi::check::{block, differing, structured_state, whole_domain};
use lbm_mpi::{Blocks, SubdomainSides, Threads};

/// Steps of every check: an odd number ends the in-place scheme in its pushed layout.
const STEPS: u64 = 25;

fn check<L: Lattice>(grid: Grid, axis: usize, sides: DomainSides<f64>, what: &str) {
    let slabs: Vec<Blocks> = (1..=4)
        .map(|ranks| Blocks::along(grid, axis, ranks).unwrap())
        .collect();
    check_blocks::<L>(grid, &slabs, sides, what);
}

/// Every decomposition in `decompositions` steps as the whole domain does.
fn check_blocks<L: Lattice>(
    grid: Grid,
    decompositions: &[Blocks],
    sides: DomainSides<f64>,
    what: &str,
) {
    let start = structured_state::<L>(grid);
    for streaming in [Streaming::TwoLattice, Streaming::InPlace] {
        let whole = whole_domain(&start, &sides, streaming, STEPS);
        assert!(whole.iter().all(|v| v.is_finite()), "{what}");
        for &blocks in decompositions {
            let parts: Vec<Vec<f64>> = std::thread::scope(|s| {
                let ranks: Vec<_> = Threads::world(blocks.ranks())
                    .into_iter()
                    .map(|t| {
                        let (start, sides) = (&start, &sides);
                        s.spawn(move || block(start, &blocks, sides, t, streaming, STEPS))
                    })
                    .collect();
                ranks.into_iter().map(|r| r.join().unwrap()).collect()
            });
            let differ = differing(&whole, &blocks.assemble(&parts, L::Q));
            assert_eq!(
                differ,
                0,
                "{what}, {streaming:?}, blocks {:?}: values that differ",
                blocks.counts()
            );
        }
    }
}

/// Blocks of the given counts.
fn blocks(grid: Grid, counts: &[[usize; 3]]) -> Vec<Blocks> {
    counts
        .iter()
        .map(|&c| Blocks::with_counts(grid, c).unwrap())
        .collect()
}

#[test]
fn periodic_2d_slabs_step_as_the_whole_domain() {
    check::<D2Q9>(
        Grid::new_2d(24, 17).unwrap(),
        1,
        DomainSides::periodic(),
        "periodic D2Q9",
    );
}

/// A lid-driven cavity (walls on every side, the lid on the last rank, the side walls' corner
/// links on the first and last), a channel walled across the cut, and one walled along it.
#[test]
fn walled_2d_slabs_step_as_the_whole_domain() {
    let grid = Grid::new_2d(20, 13).unwrap();
    let cavity = DomainSides::closed_box().with_wall(Face::YMax, [0.05, 0.0, 0.0]);
    check::<D2Q9>(grid, 1, cavity, "cavity D2Q9");
    let channel = DomainSides::closed_box()
        .with(Face::XMin, Side::Periodic)
        .with(Face::XMax, Side::Periodic);
    check::<D2Q9>(grid, 1, channel, "channel D2Q9");
    let along = DomainSides::closed_box()
        .with(Face::YMin, Side::Periodic)
        .with(Face::YMax, Side::Periodic);
    check::<D2Q9>(grid, 1, along, "periodic-y channel D2Q9");
}

/// Cuts across x: periodic, and the conduit's channel (a parabolic inflow on the first rank,
/// an open pressure outlet on the last, walls across the cut on every rank).
#[test]
fn slabs_across_x_step_as_the_whole_domain() {
    use lbm_boundaries::{Profile, Shape};
    let grid = Grid::new_2d(31, 11).unwrap();
    check::<D2Q9>(grid, 0, DomainSides::periodic(), "periodic D2Q9 across x");
    let conduit = DomainSides::closed_box()
        .with(
            Face::XMin,
            Side::Inflow(Profile::new(Shape::Parabolic, 0.04)),
        )
        .with(Face::XMax, Side::OpenPressure(1.0));
    check::<D2Q9>(grid, 0, conduit, "channel with inflow and outlet across x");
    let zou_he = DomainSides::closed_box()
        .with(
            Face::XMin,
            Side::Velocity(Profile::new(Shape::Parabolic, 0.04)),
        )
        .with(Face::XMax, Side::Outflow);
    check::<D2Q9>(grid, 0, zou_he, "Zou-He inlet and outflow across x");
    let duct = DomainSides::closed_box()
        .with(Face::XMin, Side::Periodic)
        .with(Face::XMax, Side::Periodic);
    check::<D3Q19>(
        Grid::new_3d(9, 5, 6).unwrap(),
        0,
        duct,
        "duct D3Q19 across x",
    );
}

#[test]
fn slabs_3d_step_as_the_whole_domain_across_y_and_z() {
    let grid = Grid::new_3d(8, 9, 7).unwrap();
    check::<D3Q19>(grid, 1, DomainSides::periodic(), "periodic D3Q19 across y");
    check::<D3Q19>(grid, 2, DomainSides::periodic(), "periodic D3Q19 across z");
    let duct = DomainSides::closed_box()
        .with(Face::XMin, Side::Periodic)
        .with(Face::XMax, Side::Periodic)
        .with_wall(Face::ZMax, [0.04, 0.0, 0.0]);
    check::<D3Q19>(grid, 1, duct.clone(), "duct D3Q19 across y");
    check::<D3Q19>(grid, 2, duct, "duct D3Q19 across z");
}

/// An inlet profile normal to an uncut axis is refused, the face and the rule named.
#[test]
fn an_inlet_across_the_cut_is_refused() {
    use lbm_boundaries::{Profile, Shape};
    let sides = DomainSides::<f64>::closed_box().with(
        Face::XMin,
        Side::Inflow(Profile::new(Shape::Parabolic, 0.05)),
    );
    let slabs = Blocks::along(Grid::new_2d(20, 12).unwrap(), 1, 2).unwrap();
    let transport = Threads::world(2).remove(0);
    let err = SubdomainSides::new(&sides, &slabs, transport).unwrap_err();
    assert!(err.to_string().contains("XMin side (Inflow"), "{err}");
}

/// A transport of another size than the decomposition is refused, both counts named.
#[test]
fn a_transport_of_another_size_is_refused() {
    let slabs = Blocks::new(Grid::new_2d(20, 12).unwrap(), 3).unwrap();
    let transport = Threads::world(2).remove(0);
    let err = SubdomainSides::new(&DomainSides::<f64>::periodic(), &slabs, transport).unwrap_err();
    assert!(
        err.to_string()
            .contains("2 ranks where the domain is cut into 3"),
        "{err}"
    );
}

/// Blocks cut along x and y: periodic, a cavity (walls on every side, the lid moving), a
/// channel periodic along x, with 2 x 2, 3 x 2 and 2 x 3 blocks (edges and corners between
/// cuts, walls at the blocks' corners, uneven blocks).
#[test]
fn blocks_2d_step_as_the_whole_domain() {
    let grid = Grid::new_2d(23, 16).unwrap();
    let counts = [[2, 2, 1], [3, 2, 1], [2, 3, 1]];
    check_blocks::<D2Q9>(
        grid,
        &blocks(grid, &counts),
        DomainSides::periodic(),
        "periodic D2Q9 blocks",
    );
    let cavity = DomainSides::closed_box().with_wall(Face::YMax, [0.05, 0.0, 0.0]);
    check_blocks::<D2Q9>(grid, &blocks(grid, &counts), cavity, "cavity D2Q9 blocks");
    let channel = DomainSides::closed_box()
        .with(Face::XMin, Side::Periodic)
        .with(Face::XMax, Side::Periodic);
    check_blocks::<D2Q9>(grid, &blocks(grid, &counts), channel, "channel D2Q9 blocks");
}

/// Blocks cut along two and three axes of D3Q19: periodic, and a duct periodic along x with a
/// moving wall.
#[test]
fn blocks_3d_step_as_the_whole_domain() {
    let grid = Grid::new_3d(8, 9, 7).unwrap();
    let counts = [[2, 2, 2], [1, 2, 3], [2, 1, 2], [2, 2, 1]];
    check_blocks::<D3Q19>(
        grid,
        &blocks(grid, &counts),
        DomainSides::periodic(),
        "periodic D3Q19 blocks",
    );
    let duct = DomainSides::closed_box()
        .with(Face::XMin, Side::Periodic)
        .with(Face::XMax, Side::Periodic)
        .with_wall(Face::ZMax, [0.04, 0.0, 0.0]);
    check_blocks::<D3Q19>(grid, &blocks(grid, &counts), duct, "duct D3Q19 blocks");
}

/// Where two axes are cut, a side that is not periodic or a wall is refused on every face (an
/// outlet normal to x is fine for slabs across x, not for blocks).
#[test]
fn an_outlet_with_blocks_is_refused() {
    let sides = DomainSides::<f64>::closed_box().with(Face::XMax, Side::Outflow);
    let grid = Grid::new_2d(20, 12).unwrap();
    let slabs = Blocks::along(grid, 0, 2).unwrap();
    assert!(SubdomainSides::new(&sides, &slabs, Threads::world(2).remove(0)).is_ok());
    let blocks = Blocks::with_counts(grid, [2, 2, 1]).unwrap();
    let err = SubdomainSides::new(&sides, &blocks, Threads::world(4).remove(0)).unwrap_err();
    assert!(err.to_string().contains("XMax side (Outflow"), "{err}");
    assert!(err.to_string().contains("cut along axis 1"), "{err}");
}
