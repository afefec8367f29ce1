//! Lid-driven cavity at Re = 100 with lbm-core and lbm-boundaries alone, and an output loop of
//! its own: the run stops once the flow is steady, prints the vertical centreline, and compares
//! it with Ghia, Ghia & Shin (1982, J. Comput. Phys. 48:387, Table I).
//!
//! `cargo run --release --example cavity`

use lbm_boundaries::{DomainSides, Face};
use lbm_core::{Bgk, D2Q9, Grid, Simulation};

/// Ghia et al.'s u / U_lid on the vertical centreline at Re = 100: (y, u).
const GHIA_RE100: [(f64, f64); 8] = [
    (0.9766, 0.84123),
    (0.9531, 0.68717),
    (0.8516, 0.23151),
    (0.6172, -0.13641),
    (0.4531, -0.21090),
    (0.2813, -0.15662),
    (0.1016, -0.06434),
    (0.0547, -0.03717),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (n, u_lid, re) = (65, 0.1, 100.0);
    // Re = U N / nu, nu = (tau - 1/2) / 3 in lattice units.
    let tau = 3.0 * u_lid * n as f64 / re + 0.5;
    let lid = DomainSides::closed_box().with_wall(Face::YMax, [u_lid, 0.0, 0.0]);
    let mut sim =
        Simulation::<D2Q9, f64, _>::new(Grid::new_2d(n, n)?, Bgk::new(tau)?).with_halo(lid);
    // Node (x, y) sits at ((x + 1/2) / n, (y + 1/2) / n): column n / 2 is the centreline.
    let centreline = |sim: &Simulation<D2Q9, f64, _, _, _>| -> Vec<f64> {
        (0..n)
            .map(|y| sim.macroscopic(n / 2, y, 0).1[0] / u_lid)
            .collect()
    };
    let mut previous = centreline(&sim);
    loop {
        sim.run(1000);
        let now = centreline(&sim);
        let change = now
            .iter()
            .zip(&previous)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!(
            "step {:6}: largest change of u / U over 1000 steps {change:.2e}",
            sim.time()
        );
        previous = now;
        if change < 1e-6 || sim.time() >= 200_000 {
            break;
        }
    }
    let u_at = |y: f64| {
        let s = y * n as f64 - 0.5;
        let j = (s.floor() as usize).min(n - 2);
        let w = s - j as f64;
        previous[j] * (1.0 - w) + previous[j + 1] * w
    };
    println!("\n     y   u/U (here)   u/U (Ghia et al. 1982)");
    let mut worst: f64 = 0.0;
    for (y, ghia) in GHIA_RE100 {
        let u = u_at(y);
        worst = worst.max((u - ghia).abs());
        println!("{y:6.4}   {u:10.5}   {ghia:10.5}");
    }
    println!("\nlargest difference {worst:.4} of the lid speed (N = {n}, tau = {tau:.4})");
    if worst > 0.02 {
        return Err(format!("the centreline is {worst:.4} off Ghia's, more than 0.02").into());
    }
    Ok(())
}
