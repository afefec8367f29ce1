//! # benches
//!
//! Criterion benchmarks of the lbm-rs kernels (`cargo bench -p benches`). This library part holds
//! the shared setup: a periodic grid initialised with a smooth vortex flow, so that the collision
//! does real work.
//!
//! ```
//! use lbm_core::{Bgk, D2Q9, Kernel};
//! let mut sim = benches::periodic_case::<D2Q9, f64, _>(16, Bgk::new(0.6)?, Kernel::Simd);
//! sim.step();
//! assert_eq!(sim.time(), 1);
//! # Ok::<(), lbm_core::LbmError>(())
//! ```

use lbm_core::{Collision, Kernel, Lattice, Real, Simulation};

/// A periodic `n`^D grid with a Taylor-Green-like flow, ready to step (the `conduit bench` case).
pub fn periodic_case<L: Lattice, T: Real, C: Collision<L, T>>(
    n: usize,
    collision: C,
    kernel: Kernel,
) -> Simulation<L, T, C> {
    conduit_app::bench::periodic_case(n, collision, kernel).expect("n >= 1")
}
