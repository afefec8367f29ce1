//! The SIMD and scalar code paths agree, and results do not depend on the thread count.

use crate::common;

use common::{max_difference, random_state};
use lbm_core::{
    Bgk, Collision, D2Q9, D3Q19, Grid, Kernel, Lattice, Real, Simulation, Trt, UniformForce,
};

fn paths_agree<L: Lattice, T: Real, C: Collision<L, T> + Clone>(
    grid: Grid,
    c: C,
    tol: f64,
    forced: bool,
) {
    let run = |kernel| {
        let force = UniformForce([T::c(1e-5), T::c(-2e-5), T::zero()]);
        let mut sim = Simulation::<L, T, _>::new(grid, c.clone()).with_kernel(kernel);
        random_state(sim.populations_mut(), 42, 0.2);
        if forced {
            let mut sim = sim.with_force(force);
            sim.run(10);
            sim.populations().clone()
        } else {
            sim.run(10);
            sim.populations().clone()
        }
    };
    let scalar = run(Kernel::Scalar);
    let simd = run(Kernel::Simd);
    let diff = max_difference(&scalar, &simd);
    assert!(
        diff <= tol,
        "{} {}: scalar and SIMD differ by {diff}",
        L::NAME,
        T::NAME
    );
}

/// Grids whose rows are not a multiple of any SIMD width exercise the scalar tail as well.
#[test]
fn simd_and_scalar_give_the_same_populations() {
    let g2 = Grid::new_2d(37, 9).unwrap();
    let g3 = Grid::new_3d(19, 5, 4).unwrap();
    for forced in [false, true] {
        paths_agree::<D2Q9, f64, _>(g2, Bgk::new(0.6).unwrap(), 1e-15, forced);
        paths_agree::<D2Q9, f64, _>(g2, Trt::new(0.55).unwrap(), 1e-15, forced);
        paths_agree::<D2Q9, f32, _>(g2, Bgk::new(0.6).unwrap(), 1e-6, forced);
        paths_agree::<D2Q9, f32, _>(g2, Trt::new(0.55).unwrap(), 1e-6, forced);
        paths_agree::<D3Q19, f64, _>(g3, Bgk::new(0.7).unwrap(), 1e-15, forced);
        paths_agree::<D3Q19, f32, _>(g3, Trt::new(0.7).unwrap(), 1e-6, forced);
    }
}

fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// Lines are independent, so 1 and 2 threads give bitwise identical populations.
#[test]
fn results_are_bitwise_identical_for_any_thread_count() {
    // 256 x 130 cells: the parallel split has more than one task (tasks hold >= 16k cells).
    let grid = Grid::new_2d(256, 130).unwrap();
    let run = |threads| {
        with_threads(threads, || {
            let mut sim = Simulation::<D2Q9, f64, _>::new(grid, Trt::new(0.6).unwrap());
            random_state(sim.populations_mut(), 7, 0.2);
            sim.run(6);
            sim.populations().data().to_vec()
        })
    };
    let one = run(1);
    let two = run(2);
    assert!(
        one.iter()
            .zip(&two)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );

    let grid3 = Grid::new_3d(40, 30, 20).unwrap();
    let run3 = |threads| {
        with_threads(threads, || {
            let mut sim = Simulation::<D3Q19, f32, _>::new(grid3, Bgk::new(0.6).unwrap());
            random_state(sim.populations_mut(), 9, 0.2);
            sim.run(4);
            sim.populations().data().to_vec()
        })
    };
    assert!(
        run3(1)
            .iter()
            .zip(&run3(2))
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}
