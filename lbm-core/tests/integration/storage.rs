//! Storage precision apart from compute precision: a step on populations kept in f32 or f16 is
//! the step in compute precision on the decoded values, rounded where it stores, bit for bit;
//! in place and two-lattice agree bit for bit; the scalar and SIMD paths agree.

use crate::common::random_state;
use lbm_core::{
    Bgk, Collision, D2Q9, D3Q19, Grid, Kernel, Lattice, Populations, Real, Simulation, Stored,
    Streaming, Trt, UniformForce,
};

/// Interior values of `a` and `b` whose bits differ.
fn differing<L: Lattice, T: Real, S: Stored<T>, S2: Stored<T>>(
    a: &Populations<L, T, S>,
    b: &Populations<L, T, S2>,
) -> usize {
    let g = *a.grid();
    let mut n = 0;
    for z in 0..g.nz() {
        for y in 0..g.ny() {
            for x in 0..g.nx() {
                for i in 0..L::Q {
                    if a.get(i, x, y, z).f64().to_bits() != b.get(i, x, y, z).f64().to_bits() {
                        n += 1;
                    }
                }
            }
        }
    }
    n
}

/// One step at a time from the same random state: the stored run against the exact run restarted
/// from the stored state each step and rounded after it; returns the values that differ.
fn stored_step_is_exact_step_rounded<L, T, S, C>(
    grid: Grid,
    c: C,
    kernel: Kernel,
    streaming: Streaming,
    steps: u64,
) -> usize
where
    L: Lattice,
    T: Real,
    S: Stored<T>,
    C: Collision<L, T> + Clone,
{
    let force = UniformForce([T::c(1e-5), T::c(-2e-5), T::c(3e-6)]);
    let mut exact = Simulation::<L, T, _>::new(grid, c.clone())
        .with_kernel(kernel)
        .with_streaming(streaming)
        .with_force(force);
    random_state(exact.populations_mut(), 7, 0.2);
    let mut stored = exact.clone().with_storage::<S>();
    let mut differ = 0;
    for _ in 0..steps {
        let start = stored.populations().to_storage::<T>();
        *exact.populations_mut() = start;
        exact.step();
        stored.step();
        let rounded = exact.populations().to_storage::<S>();
        differ += differing(&rounded, stored.populations());
    }
    differ
}

#[test]
fn a_stored_step_is_the_exact_step_rounded_on_every_path() {
    for streaming in [Streaming::TwoLattice, Streaming::InPlace] {
        for kernel in [Kernel::Scalar, Kernel::Simd] {
            let g2 = Grid::new_2d(21, 9).unwrap();
            let g3 = Grid::new_3d(11, 6, 5).unwrap();
            let bgk = Bgk::<f64>::new(0.6).unwrap();
            let trt = Trt::<f32>::new(0.7).unwrap();
            let cases = [
                stored_step_is_exact_step_rounded::<D2Q9, f64, f32, _>(
                    g2, bgk, kernel, streaming, 3,
                ),
                stored_step_is_exact_step_rounded::<D2Q9, f64, half::f16, _>(
                    g2, bgk, kernel, streaming, 3,
                ),
                stored_step_is_exact_step_rounded::<D2Q9, f32, half::f16, _>(
                    g2, trt, kernel, streaming, 3,
                ),
                stored_step_is_exact_step_rounded::<D3Q19, f64, f32, _>(
                    g3, bgk, kernel, streaming, 2,
                ),
                stored_step_is_exact_step_rounded::<D3Q19, f32, half::f16, _>(
                    g3, trt, kernel, streaming, 2,
                ),
            ];
            assert_eq!(cases, [0; 5], "{streaming:?}, {kernel:?}");
        }
    }
}

/// Runs `steps` with populations stored as `S` under both schemes and both code paths.
fn stored_runs_agree<L: Lattice, T: Real, S: Stored<T>>(grid: Grid, steps: u64) {
    let run = |streaming, kernel| {
        let mut sim = Simulation::<L, T, _>::new(grid, Bgk::<T>::new(0.55).unwrap())
            .with_kernel(kernel)
            .with_streaming(streaming);
        random_state(sim.populations_mut(), 3, 0.1);
        let mut sim = sim.with_storage::<S>();
        sim.run(steps);
        sim.populations().to_storage::<T>()
    };
    let reference = run(Streaming::TwoLattice, Kernel::Simd);
    for (streaming, kernel) in [
        (Streaming::InPlace, Kernel::Simd),
        (Streaming::InPlace, Kernel::Scalar),
        (Streaming::TwoLattice, Kernel::Scalar),
    ] {
        let other = run(streaming, kernel);
        assert_eq!(
            differing(&reference, &other),
            0,
            "{} stored as {}: {streaming:?} {kernel:?}",
            T::NAME,
            S::STORAGE_NAME
        );
    }
}

#[test]
fn in_place_and_two_lattice_agree_bit_for_bit_in_every_storage() {
    stored_runs_agree::<D2Q9, f64, f32>(Grid::new_2d(37, 10).unwrap(), 5);
    stored_runs_agree::<D2Q9, f32, half::f16>(Grid::new_2d(37, 10).unwrap(), 6);
    stored_runs_agree::<D3Q19, f64, half::f16>(Grid::new_3d(9, 7, 6).unwrap(), 3);
}

/// Mass is what the stored values hold: a stored run keeps the total density to the storage's
/// rounding, each step rounding each of the Q N values once (half an ulp of |f_i - w_i|).
#[test]
fn stored_runs_conserve_mass_to_their_rounding() {
    let grid = Grid::new_2d(32, 32).unwrap();
    let mut sim = Simulation::<D2Q9, f32, _>::new(grid, Bgk::<f32>::new(0.6).unwrap());
    random_state(sim.populations_mut(), 5, 0.05);
    let mut sim = sim.with_storage::<half::f16>();
    let mass = |p: &Populations<D2Q9, f32, half::f16>| p.population_sums().iter().sum::<f64>();
    let before = mass(sim.populations());
    let steps = 20;
    sim.run(steps);
    let after = mass(sim.populations());
    // |f_i - w_i| <= 0.05 w_i * (a few) here; half an f16 ulp of that per value and step, plus
    // f32 round-off of the collision.
    let cells = 32.0 * 32.0;
    let per_value = 0.5 * 2f64.powi(-10) * 0.05 * (4.0 / 9.0) + 4.0 * f32::EPSILON as f64;
    let bound = steps as f64 * 9.0 * cells * per_value;
    assert!(
        (after - before).abs() <= bound,
        "mass {before} -> {after} (bound {bound})"
    );
}
