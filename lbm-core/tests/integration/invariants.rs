//! Property tests of the invariants of collision, equilibrium and streaming.

use crate::common;

use common::{max_difference, random_state};
use lbm_core::lattice::mirrored;
use lbm_core::moments::{density_momentum, equilibrium};
use lbm_core::{Bgk, Collision, D2Q9, D3Q19, D3Q27, Grid, Lane, Lattice, Real, Simulation, Trt};
use proptest::prelude::*;

/// Mass and momentum before and after one collision of random positive populations.
fn conserves<L: Lattice, C: Collision<L, f64>>(
    c: &C,
    raw: &[f64],
    force: Option<[f64; 3]>,
) -> Result<(), TestCaseError> {
    let mut f = L::pops_from_fn(|i| raw[i % raw.len()] * (1.0 + i as f64 * 0.01));
    let (rho0, j0) = density_momentum::<L, f64>(&f);
    c.collide(&mut f, force.as_ref());
    let (rho1, j1) = density_momentum::<L, f64>(&f);
    let scale: f64 = raw.iter().map(|v| v.abs()).sum::<f64>() * L::Q as f64;
    prop_assert!(
        (rho1 - rho0).abs() <= 1e-14 * scale,
        "mass {rho0} -> {rho1}"
    );
    let fz = force.unwrap_or([0.0; 3]);
    for a in 0..3 {
        // Guo forcing adds exactly F to the momentum; without force momentum is conserved.
        prop_assert!(
            (j1[a] - j0[a] - fz[a]).abs() <= 1e-14 * scale,
            "momentum {a}: {} -> {}",
            j0[a],
            j1[a]
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn bgk_and_trt_conserve_mass_and_momentum(
        raw in prop::collection::vec(0.001f64..1.0, 27),
        tau in 0.5001f64..=2.0,
        magic in 0.01f64..1.0,
    ) {
        conserves::<D2Q9, _>(&Bgk::<f64>::new(tau).unwrap(), &raw, None)?;
        conserves::<D2Q9, _>(&Trt::<f64>::with_magic(tau, magic).unwrap(), &raw, None)?;
        conserves::<D3Q19, _>(&Bgk::<f64>::new(tau).unwrap(), &raw, None)?;
        conserves::<D3Q19, _>(&Trt::<f64>::with_magic(tau, magic).unwrap(), &raw, None)?;
        conserves::<D3Q27, _>(&Bgk::<f64>::new(tau).unwrap(), &raw, None)?;
        conserves::<D3Q27, _>(&Trt::<f64>::with_magic(tau, magic).unwrap(), &raw, None)?;
    }

    #[test]
    fn guo_forcing_adds_exactly_the_force(
        raw in prop::collection::vec(0.001f64..1.0, 19),
        tau in 0.5001f64..=2.0,
        force in prop::array::uniform3(-1e-3f64..1e-3),
    ) {
        let f2 = [force[0], force[1], 0.0];
        conserves::<D2Q9, _>(&Bgk::<f64>::new(tau).unwrap(), &raw, Some(f2))?;
        conserves::<D2Q9, _>(&Trt::<f64>::new(tau).unwrap(), &raw, Some(f2))?;
        conserves::<D3Q19, _>(&Bgk::<f64>::new(tau).unwrap(), &raw, Some(force))?;
        conserves::<D3Q19, _>(&Trt::<f64>::new(tau).unwrap(), &raw, Some(force))?;
    }

    #[test]
    fn equilibrium_reproduces_its_moments(
        rho in 0.5f64..2.0,
        u in prop::array::uniform3(-0.15f64..0.15),
    ) {
        fn check<L: Lattice>(rho: f64, mut u: [f64; 3]) -> Result<(), TestCaseError> {
            if L::D == 2 { u[2] = 0.0; }
            let feq = equilibrium::<L, f64>(rho, u);
            let (r, j) = density_momentum::<L, f64>(&feq);
            prop_assert!((r - rho).abs() < 1e-14);
            for a in 0..3 {
                prop_assert!((j[a] - rho * u[a]).abs() < 1e-14);
            }
            Ok(())
        }
        check::<D2Q9>(rho, u)?;
        check::<D3Q19>(rho, u)?;
        check::<D3Q27>(rho, u)?;
    }

    /// Equilibrium is the fixed point of both operators.
    #[test]
    fn equilibrium_is_a_fixed_point(rho in 0.5f64..2.0, u in prop::array::uniform3(-0.1f64..0.1), tau in 0.51f64..2.0) {
        let u = [u[0], u[1], 0.0];
        let feq = equilibrium::<D2Q9, f64>(rho, u);
        for trt in [false, true] {
            let mut f = feq;
            if trt {
                Collision::<D2Q9, f64>::collide(&Trt::<f64>::new(tau).unwrap(), &mut f, None);
            } else {
                Collision::<D2Q9, f64>::collide(&Bgk::<f64>::new(tau).unwrap(), &mut f, None);
            }
            for i in 0..9 {
                prop_assert!((f[i] - feq[i]).abs() < 1e-15);
            }
        }
    }
}

/// Streaming alone: a collision that leaves the populations unchanged.
#[derive(Clone, Copy)]
struct StreamOnly;

impl<L: Lattice, T: Real> Collision<L, T> for StreamOnly {
    fn name(&self) -> &'static str {
        "stream-only"
    }
    fn relaxation_time(&self) -> T {
        T::one()
    }
    fn collide<V: Lane<Scalar = T>>(&self, _f: &mut L::Pops<V>, _force: Option<&[V; 3]>) {}
}

fn streaming_moves_and_conserves<L: Lattice>(grid: Grid, seed: u64) -> Result<(), TestCaseError> {
    let mut sim = Simulation::<L, f64, _>::new(grid, StreamOnly);
    random_state(sim.populations_mut(), seed, 0.5);
    let before = sim.populations().clone();
    let sums0 = before.population_sums();
    sim.step();
    let after = sim.populations();
    let (nx, ny, nz) = (grid.nx() as i64, grid.ny() as i64, grid.nz() as i64);
    for z in 0..grid.nz() {
        for y in 0..grid.ny() {
            for x in 0..grid.nx() {
                for i in 0..L::Q {
                    let c = L::C[i];
                    let xs = (x as i64 - c[0] as i64).rem_euclid(nx) as usize;
                    let ys = (y as i64 - c[1] as i64).rem_euclid(ny) as usize;
                    let zs = (z as i64 - c[2] as i64).rem_euclid(nz) as usize;
                    prop_assert_eq!(after.get(i, x, y, z), before.get(i, xs, ys, zs));
                }
            }
        }
    }
    for (a, b) in sums0.iter().zip(after.population_sums()) {
        prop_assert!((a - b).abs() <= 1e-13 * a.abs());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Periodic streaming moves every population by exactly c_i and so conserves each population sum.
    #[test]
    fn periodic_streaming_conserves_population_sums(seed in any::<u64>(), nx in 1usize..20, ny in 1usize..12, nz in 1usize..5) {
        streaming_moves_and_conserves::<D2Q9>(Grid::new_2d(nx, ny).unwrap(), seed)?;
        streaming_moves_and_conserves::<D3Q19>(Grid::new_3d(nx, ny, nz).unwrap(), seed)?;
        streaming_moves_and_conserves::<D3Q27>(Grid::new_3d(nx.min(9), ny, nz).unwrap(), seed)?;
    }

    /// A state mirrored along an axis evolves into the mirrored result (lattice symmetry).
    #[test]
    fn step_commutes_with_mirroring(seed in any::<u64>(), tau in 0.52f64..1.5, axis in 0usize..3, trt in any::<bool>()) {
        fn check<L: Lattice, C: Collision<L, f64> + Clone>(grid: Grid, c: C, seed: u64, axis: usize) -> Result<(), TestCaseError> {
            let axis = axis % L::D;
            let mut a = Simulation::<L, f64, _>::new(grid, c.clone());
            random_state(a.populations_mut(), seed, 0.3);
            let mut b = Simulation::<L, f64, _>::new(grid, c);
            let n = [grid.nx(), grid.ny(), grid.nz()];
            let mirror = |p: [usize; 3]| { let mut q = p; q[axis] = n[axis] - 1 - p[axis]; q };
            for z in 0..grid.nz() { for y in 0..grid.ny() { for x in 0..grid.nx() {
                let [mx, my, mz] = mirror([x, y, z]);
                for i in 0..L::Q {
                    let v = a.populations().get(mirrored::<L>(i, axis), mx, my, mz);
                    b.populations_mut().set(i, x, y, z, v);
                }
            }}}
            a.run(5);
            b.run(5);
            for z in 0..grid.nz() { for y in 0..grid.ny() { for x in 0..grid.nx() {
                let [mx, my, mz] = mirror([x, y, z]);
                for i in 0..L::Q {
                    let va = a.populations().get(mirrored::<L>(i, axis), mx, my, mz);
                    let vb = b.populations().get(i, x, y, z);
                    prop_assert!((va - vb).abs() < 1e-14, "{} dir {i} at ({x},{y},{z}): {va} vs {vb}", L::NAME);
                }
            }}}
            Ok(())
        }
        if trt {
            check::<D2Q9, _>(Grid::new_2d(11, 7).unwrap(), Trt::<f64>::new(tau).unwrap(), seed, axis)?;
            check::<D3Q19, _>(Grid::new_3d(5, 6, 4).unwrap(), Trt::<f64>::new(tau).unwrap(), seed, axis)?;
        } else {
            check::<D2Q9, _>(Grid::new_2d(11, 7).unwrap(), Bgk::<f64>::new(tau).unwrap(), seed, axis)?;
            check::<D3Q27, _>(Grid::new_3d(5, 6, 4).unwrap(), Bgk::<f64>::new(tau).unwrap(), seed, axis)?;
        }
    }
}

#[test]
fn random_state_helper_is_positive() {
    let mut sim = Simulation::<D2Q9, f64, _>::new(Grid::new_2d(4, 4).unwrap(), StreamOnly);
    random_state(sim.populations_mut(), 1, 0.5);
    assert!(sim.populations().population_sums().iter().all(|s| *s > 0.0));
    assert_eq!(
        max_difference(sim.populations(), &sim.populations().clone()),
        0.0
    );
}
