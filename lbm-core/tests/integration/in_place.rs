//! In-place (AA-pattern) streaming gives the two-lattice populations bit for bit, on every
//! lattice, precision, code path and thread count, after odd and even numbers of steps.

use crate::common;

use common::random_state;
use lbm_core::{
    Bgk, Collision, D2Q9, D3Q19, D3Q27, Grid, Kernel, Lattice, Layout, Real, Simulation, Streaming,
    Trt, UniformForce,
};

/// Runs `steps` from the same random state with both schemes and returns the largest number of
/// interior values that differ in their bits (0 expected).
fn bits_that_differ<L: Lattice, T: Real, C: Collision<L, T> + Clone>(
    grid: Grid,
    c: C,
    kernel: Kernel,
    forced: bool,
    steps: u64,
) -> usize {
    let run = |streaming| {
        let sim = Simulation::<L, T, _>::new(grid, c.clone())
            .with_kernel(kernel)
            .with_streaming(streaming);
        let force = UniformForce([T::c(1e-5), T::c(-2e-5), T::c(3e-6)]);
        let mut sim = sim.with_force(if forced {
            force
        } else {
            UniformForce([T::zero(); 3])
        });
        random_state(sim.populations_mut(), 11, 0.2);
        sim.run(steps);
        (sim.populations().clone(), sim.populations().layout())
    };
    let (two, two_layout) = run(Streaming::TwoLattice);
    let (one, one_layout) = run(Streaming::InPlace);
    assert_eq!(two_layout, Layout::Plain);
    let expected = if steps % 2 == 1 {
        Layout::Pushed
    } else {
        Layout::Swapped
    };
    assert!(
        steps == 0 || one_layout == expected,
        "{one_layout:?} after {steps} steps"
    );
    let g = grid;
    let mut differ = 0;
    for z in 0..g.nz() {
        for y in 0..g.ny() {
            for x in 0..g.nx() {
                for i in 0..L::Q {
                    if one.get(i, x, y, z).f64().to_bits() != two.get(i, x, y, z).f64().to_bits() {
                        differ += 1;
                    }
                }
            }
        }
    }
    differ
}

/// Rows not a multiple of any SIMD width (37, 19) exercise the scalar tail; periodic wraps cross
/// every face and corner in both layouts.
#[test]
fn in_place_streaming_gives_the_two_lattice_populations_bit_for_bit() {
    let g2 = Grid::new_2d(37, 9).unwrap();
    let g3 = Grid::new_3d(19, 5, 4).unwrap();
    for kernel in [Kernel::Simd, Kernel::Scalar] {
        for steps in [1, 2, 7] {
            for forced in [false, true] {
                let cases = [
                    bits_that_differ::<D2Q9, f64, _>(
                        g2,
                        Bgk::new(0.6).unwrap(),
                        kernel,
                        forced,
                        steps,
                    ),
                    bits_that_differ::<D2Q9, f32, _>(
                        g2,
                        Trt::new(0.55).unwrap(),
                        kernel,
                        forced,
                        steps,
                    ),
                    bits_that_differ::<D3Q19, f64, _>(
                        g3,
                        Trt::new(0.7).unwrap(),
                        kernel,
                        forced,
                        steps,
                    ),
                    bits_that_differ::<D3Q27, f32, _>(
                        g3,
                        Bgk::new(0.7).unwrap(),
                        kernel,
                        forced,
                        steps,
                    ),
                ];
                assert_eq!(cases, [0; 4], "{kernel:?}, {steps} steps, forced {forced}");
            }
        }
    }
}

/// The in-place scheme holds one buffer and its split over threads does not change a bit.
/// Populations beyond the cache (two lattices of 18 MB) with rows of 37 cells: the kernels ask
/// for the next lines ahead, and the x wrap of 1764 lines is split between two threads.
#[test]
fn beyond_the_cache_in_place_still_gives_the_two_lattice_populations_bit_for_bit() {
    let grid = Grid::new_3d(37, 40, 40).unwrap();
    let differ = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| {
            bits_that_differ::<D3Q19, f64, _>(grid, Bgk::new(0.6).unwrap(), Kernel::Simd, true, 3)
        });
    assert_eq!(differ, 0);
}

#[test]
fn in_place_results_do_not_depend_on_the_thread_count() {
    let grid = Grid::new_2d(256, 130).unwrap();
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut sim = Simulation::<D2Q9, f64, _>::new(grid, Trt::new(0.6).unwrap())
                    .with_streaming(Streaming::InPlace);
                random_state(sim.populations_mut(), 7, 0.2);
                sim.run(5);
                sim.populations().plain_data().into_owned()
            })
    };
    let (one, two) = (run(1), run(2));
    assert!(
        one.iter()
            .zip(&two)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}

/// Switching back to two lattices mid-run continues the same evolution: the state is
/// re-laid out plain and the second buffer comes back.
#[test]
fn a_run_can_change_streaming_between_steps() {
    let grid = Grid::new_2d(33, 17).unwrap();
    let mut reference = Simulation::<D2Q9, f64, _>::new(grid, Bgk::new(0.7).unwrap());
    random_state(reference.populations_mut(), 3, 0.1);
    let mut switched = reference.clone().with_streaming(Streaming::InPlace);
    reference.run(9);
    switched.run(5);
    let mut switched = switched.with_streaming(Streaming::TwoLattice);
    assert_eq!(switched.populations().layout(), Layout::Plain);
    switched.run(4);
    assert_eq!(
        reference.populations().data(),
        switched.populations().data()
    );
}

/// `Auto` (the default) streams in place from 1 MiB of two-lattice storage on in 2D (8 MiB in
/// 3D) and never allocates the second buffer there; smaller lattices keep two (faster while both
/// fit in L2).
#[test]
fn auto_streaming_is_decided_by_the_lattice_size() {
    let small =
        Simulation::<D2Q9, f64, _>::new(Grid::new_2d(64, 64).unwrap(), Bgk::new(0.6).unwrap());
    assert_eq!(small.streaming(), Streaming::TwoLattice);
    let mut large =
        Simulation::<D2Q9, f64, _>::new(Grid::new_2d(256, 256).unwrap(), Bgk::new(0.6).unwrap());
    assert_eq!(large.streaming(), Streaming::InPlace);
    large.step();
    assert_eq!(large.populations().layout(), Layout::Pushed);
    let cube = |n| {
        Simulation::<D3Q19, f64, _>::new(Grid::new_3d(n, n, n).unwrap(), Bgk::new(0.6).unwrap())
    };
    assert_eq!(cube(24).streaming(), Streaming::TwoLattice);
    assert_eq!(cube(32).streaming(), Streaming::InPlace);
    assert_eq!(Streaming::Auto.resolve(2, 512 << 10), Streaming::InPlace);
    assert_eq!(
        Streaming::Auto.resolve(2, (512 << 10) - 1),
        Streaming::TwoLattice
    );
    assert_eq!(Streaming::Auto.resolve(3, 4 << 20), Streaming::InPlace);
    assert_eq!(
        Streaming::Auto.resolve(3, (4 << 20) - 1),
        Streaming::TwoLattice
    );
    // Memory estimates count two buffers wherever a grid of either dimension could hold two.
    assert_eq!(Streaming::Auto.buffers((4 << 20) - 1), 2);
    assert_eq!(Streaming::Auto.buffers(4 << 20), 1);
    assert_eq!(
        Streaming::TwoLattice.resolve(2, 1 << 40),
        Streaming::TwoLattice
    );
}
