//! A Taylor-Green vortex on a periodic D3Q19 grid (lbm-core alone): the velocity field
//! u = U (sin kx cos ky, -cos kx sin ky, 0) decays as exp(-2 nu k^2 t), its kinetic energy as
//! exp(-4 nu k^2 t); the run's decay rate is compared with that one (the lattice's own error is
//! of order (k dx)^2 / 12, 0.3% at N = 32).
//!
//! `cargo run --release --example taylor_green_3d`

use lbm_core::{Bgk, D3Q19, Grid, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (n, nz, tau, u0) = (32, 4, 0.8, 0.02);
    let k = std::f64::consts::TAU / n as f64;
    let mut sim = Simulation::<D3Q19, f64, _>::new(Grid::new_3d(n, n, nz)?, Bgk::new(tau)?);
    let field = |x: usize, y: usize| {
        let (x, y) = (k * x as f64, k * y as f64);
        [u0 * x.sin() * y.cos(), -u0 * x.cos() * y.sin(), 0.0]
    };
    // The pressure that balances the vortex, as a density: p = -rho U^2 (cos 2kx + cos 2ky) / 4.
    sim.populations_mut().fill_equilibrium(|x, y, _| {
        let (cx, cy) = ((2.0 * k * x as f64).cos(), (2.0 * k * y as f64).cos());
        (1.0 - 3.0 * u0 * u0 * (cx + cy) / 4.0, field(x, y))
    });
    let energy = |sim: &Simulation<D3Q19, f64, _>| -> f64 {
        let mut e = 0.0;
        for z in 0..nz {
            for y in 0..n {
                for x in 0..n {
                    let u = sim.macroscopic(x, y, z).1;
                    e += u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
                }
            }
        }
        e
    };
    let e0 = energy(&sim);
    let nu = (tau - 0.5) / 3.0;
    // The rate over each stretch of 50 steps: the first stretch holds the start's transient
    // (equilibrium populations carry no stress yet) and is shown, not judged.
    println!(
        "  step   energy / start   exp(-4 nu k^2 t)   decay rate over the last 50 steps / analytical"
    );
    let mut worst: f64 = 0.0;
    let (mut before, mut expected_before) = (1.0f64, 1.0f64);
    for stretch in 0..6 {
        sim.run(50);
        let t = sim.time() as f64;
        let expected = (-4.0 * nu * k * k * t).exp();
        let measured = energy(&sim) / e0;
        let rate = (measured / before).ln() / (expected / expected_before).ln();
        if stretch > 0 {
            worst = worst.max((rate - 1.0).abs());
        }
        println!(
            "{:6}   {measured:14.6}   {expected:16.6}   {rate:12.5}",
            sim.time()
        );
        (before, expected_before) = (measured, expected);
    }
    println!(
        "\nlargest relative error of the decay rate after step 50: {worst:.2e} (N = {n}, tau = {tau})"
    );
    if worst > 0.01 {
        return Err(format!("the decay rate is {worst:.2e} off the analytical one").into());
    }
    Ok(())
}
