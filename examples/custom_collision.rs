//! A collision operator written outside the library and plugged into `Simulation` through the
//! `Collision` trait: the incompressible BGK model of He & Luo (1997, J. Stat. Phys. 88:927),
//! whose equilibrium uses the momentum j in place of rho u,
//! f_i^eq = w_i [rho + 3 c_i.j + 4.5 (c_i.j)^2 - 1.5 j.j] (rho0 = 1).
//! It runs the same monomorphised kernels (scalar or SIMD) as the built-in operators. A decaying
//! shear wave checks it against the analytical decay rate exp(-nu k^2 t).
//!
//! `cargo run --release --example custom_collision`

use lbm_core::moments::{density_momentum, equilibrium_base, equilibrium_i};
use lbm_core::{Collision, D2Q9, Grid, Lane, Lattice, Real, Simulation};

/// He & Luo's incompressible BGK; no body force (a forced flow needs a forcing term here).
#[derive(Clone, Copy, Debug)]
struct IncompressibleBgk {
    tau: f64,
}

impl<L: Lattice, T: Real> Collision<L, T> for IncompressibleBgk {
    fn name(&self) -> &'static str {
        "incompressible-bgk"
    }

    fn relaxation_time(&self) -> T {
        T::c(self.tau)
    }

    fn collide<V: Lane<Scalar = T>>(&self, f: &mut L::Pops<V>, force: Option<&[V; 3]>) {
        debug_assert!(force.is_none(), "this operator takes no body force");
        let (rho, j) = density_momentum::<L, V>(f);
        let one = V::splat(rho.token(), T::one());
        // w_i (1 + 3 c.j + 4.5 (c.j)^2 - 1.5 j.j) + w_i (rho - 1).
        let base = equilibrium_base::<L, V>(&j);
        let omega = T::c(1.0 / self.tau);
        L::for_each_direction(|i| {
            let feq = equilibrium_i::<L, V>(i, one, &j, base) + (rho - one) * T::c(L::W[i]);
            f[i] = f[i] + (feq - f[i]) * omega;
        });
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (n, tau, u0) = (32, 0.8, 1e-3);
    let operator = IncompressibleBgk { tau };
    let mut sim = Simulation::<D2Q9, f64, _>::new(Grid::new_2d(n, n)?, operator);
    let k = std::f64::consts::TAU / n as f64;
    sim.populations_mut()
        .fill_equilibrium(|_, y, _| (1.0, [u0 * (k * y as f64).sin(), 0.0, 0.0]));
    let steps = 400;
    sim.run(steps);
    let nu = (tau - 0.5) / 3.0;
    let expected = u0 * (-nu * k * k * steps as f64).exp();
    // sin(k y) = 1 at y = n / 4.
    let measured = sim.macroscopic(0, n / 4, 0).1[0];
    let error = (measured / expected - 1.0).abs();
    println!(
        "{}: shear wave after {steps} steps: u = {measured:.6e}, analytical {expected:.6e}, relative difference {error:.2e}",
        <IncompressibleBgk as Collision<D2Q9, f64>>::name(&operator)
    );
    if error > 0.01 {
        return Err(format!("the decay is {error:.2e} off the analytical one").into());
    }
    Ok(())
}
