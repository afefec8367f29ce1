//! A disk settling under gravity in a closed box, with lbm-core, lbm-boundaries and
//! lbm-particles alone: the fluid steps with the disk's coupling in its halo (interpolated
//! moving-wall bounce-back, momentum exchange), the particle system takes the force and torque
//! and moves the disk, and the loop hands the new position back. It prints the settling speed
//! and its Reynolds number once the speed is steady.
//!
//! `cargo run --release --example settling_disk`

use lbm_boundaries::DomainSides;
use lbm_core::{Bgk, D2Q9, Grid, Simulation};
use lbm_particles::{Disk, DiskCoupling, Particles, Wall, WithDisks};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Lattice units: a disk of radius 5 cells, 1.5 times as dense as the fluid, in a box
    // 8 diameters wide; nu = (tau - 1/2) / 3.
    let (nx, ny, tau) = (80, 200, 0.6);
    let (radius, density_ratio, gravity) = (5.0, 1.5, 1e-4);
    let disk = Disk::at_rest([nx as f64 / 2.0, ny as f64 - 40.0], radius, density_ratio);
    let mut particles: Particles =
        Particles::new(vec![disk], Wall::box_walls(nx as f64, ny as f64).to_vec());
    particles.gravity = [0.0, -gravity];
    particles.fluid_density = 1.0;
    let halo = WithDisks {
        sides: DomainSides::<f64>::closed_box(),
        disks: DiskCoupling::new(nx, ny, vec![disk]),
    };
    let mut sim =
        Simulation::<D2Q9, f64, _>::new(Grid::new_2d(nx, ny)?, Bgk::new(tau)?).with_halo(halo);
    let nu = (tau - 0.5) / 3.0;
    let mut speeds = Vec::new();
    for step in 1..=6000u64 {
        sim.halo_mut().disks.set_disks(&particles.disks);
        sim.step();
        let coupling = &sim.halo().disks;
        let (forces, torques) = (coupling.forces().to_vec(), coupling.torques().to_vec());
        particles.step(1.0, &forces, &torques);
        let d = &particles.disks[0];
        speeds.push(-d.velocity[1]);
        if step % 1000 == 0 {
            println!(
                "step {step:5}: centre ({:6.2}, {:6.2}), settling speed {:.3e}",
                d.center[0], d.center[1], -d.velocity[1]
            );
        }
    }
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let (before, last) = (mean(&speeds[4000..5000]), mean(&speeds[5000..]));
    let re = last * 2.0 * radius / nu;
    println!(
        "\nsettling speed {last:.4e} (lattice units), Reynolds number U d / nu = {re:.2}; change over the last 1000 steps {:.2}%",
        100.0 * (last / before - 1.0)
    );
    if !(last > 0.0 && (last / before - 1.0).abs() < 0.05) {
        return Err("the disk did not settle at a steady speed".into());
    }
    Ok(())
}
