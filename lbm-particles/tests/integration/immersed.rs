//! The immersed-boundary coupling: Galilean invariance, momentum conservation, the no-slip the
//! multi-direct forcing reaches, and the torque of circular Couette flow against its analytical
//! value.

use lbm_core::moments::density_momentum;
use lbm_core::{Bgk, D2Q9, Grid, Periodic, Simulation};
use lbm_particles::{Disk, ImmersedDisks, ImmersedParams, WithImmersed};

type Immersed = WithImmersed<Periodic, Bgk<f64>>;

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

/// The fluid gains exactly the momentum the disks lose: in a periodic box with nothing else
/// acting, the change of the fluid's momentum over a step is minus the force the disk felt less
/// its internal fluid's inertia (to round-off), and the markers' slip falls with every pass of
/// the multi-direct forcing.
#[test]
fn momentum_is_conserved_and_the_slip_falls() {
    let n = 48;
    let mut disk = Disk::at_rest([24.0, 24.0], 7.0, 2.0);
    disk.velocity = [0.03, -0.01];
    disk.omega = 0.004;
    let mut sim = periodic_box(n, vec![disk], 0.7, ImmersedParams::default());
    let mut inner_before: Option<[f64; 2]> = None;
    for step in 0..30 {
        let before = total_momentum(&sim);
        sim.step();
        let after = total_momentum(&sim);
        let h = &sim.halo().disks;
        let report = h.report();
        // The force on the disk is -(what the fluid gained) + d/dt (internal momentum).
        let gained = [after[0] - before[0], after[1] - before[1]];
        let inner = [h.forces()[0][0] + gained[0], h.forces()[0][1] + gained[1]];
        if step == 0 {
            assert!(
                inner[0].abs() < 1e-12 && inner[1].abs() < 1e-12,
                "{inner:?}"
            );
            assert!(report.slip_before > 0.02, "{report:?}");
        }
        // Three passes of a Jacobi iteration whose gain is a little over one (the markers'
        // supports overlap) take about four fifths of the slip away.
        assert!(report.slip_after < 0.25 * report.slip_before, "{report:?}");
        inner_before = Some(inner);
    }
    let report = sim.halo().disks.report();
    println!("{report:?}, internal inertia {inner_before:?}");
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
