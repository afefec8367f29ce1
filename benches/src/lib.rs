//! # benches
//!
//! Criterion benchmarks of the lbm-rs kernels (`cargo bench -p benches`). This library part holds
//! the shared setup: a periodic grid initialised with a smooth non-trivial flow, so that the
//! collision does real work.
//!
//! ```
//! use lbm_core::{Bgk, D2Q9, Kernel};
//! let mut sim = benches::periodic_case::<D2Q9, f64, _>(16, Bgk::new(0.6)?, Kernel::Simd);
//! sim.step();
//! assert_eq!(sim.time(), 1);
//! # Ok::<(), lbm_core::LbmError>(())
//! ```

use lbm_core::{Collision, Grid, Kernel, Lattice, Real, Simulation};

/// A periodic `n`^D grid with a Taylor-Green-like flow, ready to step.
pub fn periodic_case<L: Lattice, T: Real, C: Collision<L, T>>(
    n: usize,
    collision: C,
    kernel: Kernel,
) -> Simulation<L, T, C> {
    let grid = Grid::cube(L::D, n).expect("n >= 1");
    let mut sim = Simulation::new(grid, collision).with_kernel(kernel);
    let k = 2.0 * std::f64::consts::PI / n as f64;
    sim.populations_mut().fill_equilibrium(|x, y, _| {
        let (x, y) = (x as f64 * k, y as f64 * k);
        (
            T::one(),
            [
                T::c(-0.05 * x.cos() * y.sin()),
                T::c(0.05 * x.sin() * y.cos()),
                T::zero(),
            ],
        )
    });
    sim
}
