//! The immersed-boundary coupling: Galilean invariance, momentum conservation, the no-slip the
//! multi-direct forcing reaches, and the torque of circular Couette flow against its analytical
//! value.

use lbm_core::moments::density_momentum;
use lbm_core::{Bgk, D2Q9, Grid, Periodic, Simulation};
use lbm_particles::{Disk, ImmersedDisks, ImmersedParams, Particles, WithImmersed};

type Immersed = WithImmersed<Periodic, Bgk<f64>>;
type Sim = Simulation<D2Q9, f64, Bgk<f64>, lbm_core::NoForce, Immersed>;

fn periodic_box(
    n: usize,
    disks: Vec<Disk>,
    tau: f64,
    params: ImmersedParams,
) -> Simulation<D2Q9, f64, Bgk<f64>, lbm_core::NoForce, Immersed> {
    let bgk = Bgk::new(tau).unwrap();
    let halo = WithImmersed {
        sides: Periodic,
        disks: ImmersedDisks::new(n, n, disks, params).unwrap(),
        operator: bgk,
    };
    Simulation::<D2Q9, f64, _>::new(Grid::new_2d(n, n).unwrap(), bgk).with_halo(halo)
}

fn total_momentum(sim: &Simulation<D2Q9, f64, Bgk<f64>, lbm_core::NoForce, Immersed>) -> [f64; 2] {
    let n = sim.grid().nx();
    let mut j = [0.0; 2];
    for y in 0..n {
        for x in 0..n {
            let (_, m) = density_momentum::<D2Q9, f64>(&sim.populations().cell(x, y, 0));
            j[0] += m[0];
            j[1] += m[1];
        }
    }
    j
}

/// A disk carried at the velocity of a uniform periodic flow (the flow it would have if it were
/// not there) feels no force and no torque while it crosses cells, and leaves the flow uniform:
/// the coupling does not depend on the frame (Galilean invariance, which the momentum exchange
/// meets only with the Galilean-invariant form of Wen et al. 2014 and an exact refill).
#[test]
fn carried_disk_feels_nothing() {
    let (n, u0) = (48, [0.05, 0.02]);
    let mut disk = Disk::at_rest([21.3, 23.7], 6.2, 2.0);
    disk.velocity = u0;
    let mut sim = periodic_box(n, vec![disk], 0.8, ImmersedParams::default());
    sim.populations_mut()
        .fill_equilibrium(|_, _, _| (1.0, [u0[0], u0[1], 0.0]));
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        sim.step();
        let h = &sim.halo().disks;
        worst = worst
            .max(h.forces()[0][0].hypot(h.forces()[0][1]))
            .max(h.torques()[0].abs());
        if std::env::var("DEBUG_IB").is_ok() {
            println!("{:?} {:?} {:?}", h.forces(), h.torques(), h.report());
        }
        disk.center = [disk.center[0] + u0[0], disk.center[1] + u0[1]];
        sim.halo_mut().disks.set_disks(&[disk]).unwrap();
    }
    let mut deviation: f64 = 0.0;
    for y in 0..n {
        for x in 0..n {
            let (_, u) = sim.halo().disks.macroscopic(sim.populations(), x, y);
            deviation = deviation
                .max((u[0] - u0[0]).abs())
                .max((u[1] - u0[1]).abs());
        }
    }
    println!("carried disk: largest |F| or |T| {worst:.2e}, flow deviation {deviation:.2e}");
    assert!(worst < 1e-12, "force or torque {worst}");
    assert!(deviation < 1e-13, "flow deviation {deviation}");
}

/// The fluid's momentum inside `disk`: sum over cells of the inside fraction times rho u (the
/// velocity with the immersed force's half step taken out).
fn inside_momentum(sim: &Sim, disk: &Disk) -> [f64; 2] {
    let n = sim.grid().nx();
    let mut p = [0.0; 2];
    for y in 0..n {
        for x in 0..n {
            let r = [
                x as f64 + 0.5 - disk.center[0],
                y as f64 + 0.5 - disk.center[1],
            ];
            let phi = lbm_particles::immersed::inside_fraction(r, disk.radius);
            let (rho, u) = sim.halo().disks.macroscopic(sim.populations(), x, y);
            p = [p[0] + phi * rho * u[0], p[1] + phi * rho * u[1]];
        }
    }
    p
}

/// The fluid gains exactly the momentum the disks lose: in a periodic box with nothing else
/// acting, the force on the disk is minus the change of the whole fluid's momentum over the step
/// plus the change of the momentum inside the disk over the step before (Kempe & Froehlich
/// 2012, one step behind), to round-off; and
/// the markers' slip falls with every pass of the multi-direct forcing.
#[test]
fn momentum_is_conserved_and_the_slip_falls() {
    let n = 48;
    let mut disk = Disk::at_rest([24.0, 24.0], 7.0, 2.0);
    disk.velocity = [0.03, -0.01];
    disk.omega = 0.004;
    let mut sim = periodic_box(n, vec![disk], 0.7, ImmersedParams::default());
    // The disk is held where it is: its inside is the same cells every step.
    let mut last_inside: Option<[f64; 2]> = None;
    for step in 0..30 {
        let (before, inside) = (total_momentum(&sim), inside_momentum(&sim, &disk));
        sim.step();
        let after = total_momentum(&sim);
        let h = &sim.halo().disks;
        let report = h.report();
        let f = h.forces()[0];
        // The inside fluid's inertia lags one step (InnerFluid::Lagged): its change over the
        // previous step.
        let lag = last_inside.map_or([0.0; 2], |l| [inside[0] - l[0], inside[1] - l[1]]);
        for a in 0..2 {
            let expected = -(after[a] - before[a]) + lag[a];
            assert!(
                (f[a] - expected).abs() < 1e-12,
                "step {step}: F {f:?}, expected {expected}"
            );
        }
        last_inside = Some(inside);
        if step == 0 {
            assert!(report.slip_before > 0.02, "{report:?}");
        }
        // Three passes of a Jacobi iteration whose gain is a little over one (the markers'
        // supports overlap) take about four fifths of the slip away.
        assert!(report.slip_after < 0.25 * report.slip_before, "{report:?}");
    }
}

/// Circular Couette flow between an inner disk turning at omega and an outer circle at rest,
/// both immersed boundaries: at steady state the torque on the inner disk is
/// 4 pi mu omega R1^2 R2^2 / (R2^2 - R1^2) per unit depth (e.g. Batchelor 1967, An Introduction
/// to Fluid Dynamics, section 4.5). The torque depends on the inner radius by 2 / R1 + 2 R1 /
/// (R2^2 - R1^2) = 20% per cell here, so 2% holds the effective radius to 0.1 cell, which the
/// retraction of Breugem (2012) is for (measured: +0.6% with the defaults).
#[test]
fn couette_torque_matches_the_analytical_value() {
    let error = couette_error(ImmersedParams::default());
    assert!(error.abs() < 0.02, "torque error {error}");
}

/// The Couette torque's error for each kernel and retraction (run by hand: `--ignored`).
#[test]
#[ignore]
fn couette_by_kernel_and_retraction() {
    for delta in [lbm_particles::Delta::Roma3, lbm_particles::Delta::Peskin4] {
        for retraction in [0.0, 0.2, 0.3, 0.4, 0.5] {
            let p = ImmersedParams {
                delta,
                retraction,
                ..ImmersedParams::default()
            };
            println!(
                "{delta:?} r_d {retraction}: {:+.2}%",
                100.0 * couette_error(p)
            );
        }
    }
}

fn couette_error(params: ImmersedParams) -> f64 {
    let (n, r1, r2, omega, tau) = (64, 12.0, 28.0, 0.002, 0.8);
    let mut inner = Disk::at_rest([32.0, 32.0], r1, 2.0);
    inner.omega = omega;
    let outer = Disk::at_rest([32.0, 32.0], r2, 2.0);
    let mut sim = periodic_box(n, vec![inner, outer], tau, params);
    // The viscous time (R2 - R1)^2 / nu = 2560 steps, run over twice (its slowest mode decays in 260).
    for _ in 0..6_000 {
        sim.step();
        // The inner disk turns: keep its angle (its markers turn with it).
        inner.angle += omega;
        sim.halo_mut().disks.set_disks(&[inner, outer]).unwrap();
    }
    let mu = (tau - 0.5) / 3.0;
    let exact = 4.0 * std::f64::consts::PI * mu * omega * r1 * r1 * r2 * r2 / (r2 * r2 - r1 * r1);
    let torque = -sim.halo().disks.torques()[0];
    let outer_torque = sim.halo().disks.torques()[1];
    let error = (torque - exact) / exact;
    println!(
        "Couette: torque {torque:.5} (outer {outer_torque:.5}) vs {exact:.5}: {:+.2}%, slip {:?}",
        100.0 * error,
        sim.halo().disks.report()
    );
    error
}

/// The surface speed omega R of a sand disk (2.65 times the fluid's density) set spinning in
/// fluid at rest, freely turning under the immersed boundary's torque, for `steps` steps.
fn free_spin(tau: f64, radius: f64, virtual_mass: f64, steps: usize) -> Vec<f64> {
    let n = 48;
    let mut disk = Disk::at_rest([24.0, 24.0], radius, 2.65);
    disk.omega = 0.01 / radius;
    let params = ImmersedParams::default();
    let bgk = Bgk::new(tau).unwrap();
    let halo = WithImmersed {
        sides: Periodic,
        disks: ImmersedDisks::new(n, n, vec![disk], params).unwrap(),
        operator: bgk,
    };
    let mut sim = Simulation::<D2Q9, f64, _>::new(Grid::new_2d(n, n).unwrap(), bgk).with_halo(halo);
    let mut particles: Particles = Particles::new(vec![disk], vec![]);
    particles.fluid_density = 1.0;
    particles.virtual_mass = virtual_mass;
    let mut speeds = Vec::new();
    for _ in 0..steps {
        sim.step();
        let h = &sim.halo().disks;
        let (forces, torques) = (h.forces().to_vec(), h.torques().to_vec());
        particles.step(1.0, &forces, &torques);
        sim.halo_mut().disks.set_disks(&particles.disks).unwrap();
        let speed = particles.disks[0].omega * radius;
        speeds.push(speed);
        if !speed.is_finite() || speed.abs() > 1.0 {
            break;
        }
    }
    speeds
}

/// The forcing takes from a disk in one step the momentum that brings the fluid around its
/// markers to its velocity; where that fluid's inertia rivals the disk's (small disks, rotation)
/// an explicit update overshoots and diverges: a sand disk of 4 cells radius does within 120
/// steps at tau = 0.5005 with the virtual mass of 1 the momentum exchange uses. With the virtual
/// mass [`ImmersedParams::virtual_mass`] (the forcing's own gain and the lagged inside fluid
/// added) the spin of disks of 3 to 8 cells radius never exceeds its start over 400 steps down
/// to tau = 0.5005 (no energy from nowhere), and at tau = 0.51 it decays.
#[test]
fn spin_settles_with_the_forcing_mass() {
    let unstable = free_spin(0.5005, 4.0, 1.0, 400);
    assert!(
        unstable.len() < 400,
        "a virtual mass of 1 alone held: {:?}",
        unstable.last()
    );
    for tau in [0.51, 0.501, 0.5005] {
        for radius in [3.0, 4.0, 6.0, 8.0] {
            let c = ImmersedParams::default().virtual_mass(radius);
            let speeds = free_spin(tau, radius, c, 400);
            assert_eq!(speeds.len(), 400, "tau {tau}, R {radius}: diverged");
            let peak = speeds.iter().fold(0.0f64, |m, s| m.max(s.abs()));
            assert!(
                peak <= 0.01,
                "tau {tau}, R {radius}: omega R reached {peak}"
            );
            if tau > 0.505 {
                assert!(
                    speeds[399].abs() < speeds[40].abs(),
                    "tau {tau}, R {radius}: no decay"
                );
            }
        }
    }
}
