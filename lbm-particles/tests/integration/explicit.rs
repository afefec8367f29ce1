//! The explicit force model against closed-form solutions of its own equations: terminal settling
//! velocity (drag = buoyant weight), release into a uniform stream with added mass (Riccati
//! solution), pure added-mass response to an accelerating fluid, lift in a linear shear, and the
//! rotlet torque in solid-body rotation. Fields that are linear in space are interpolated exactly
//! by the bilinear sampler, so these comparisons hold to round-off where time is exact.

use lbm_particles::{
    Disk, DragLaw, ExplicitForces, FlowField, LiftVelocity, Off, On, Particles, VelocityGrid, Wall,
};

/// A field given by a closure, sampled at the cell centres of an nx x ny grid.
struct Analytic<F: Fn([f64; 2]) -> [f64; 2]> {
    nx: usize,
    ny: usize,
    u: F,
}

impl<F: Fn([f64; 2]) -> [f64; 2]> FlowField for Analytic<F> {
    fn nx(&self) -> usize {
        self.nx
    }
    fn ny(&self) -> usize {
        self.ny
    }
    fn cell_velocity(&self, x: usize, y: usize) -> [f64; 2] {
        (self.u)([x as f64 + 0.5, y as f64 + 0.5])
    }
}

const RHO: f64 = 1.0;
const NU: f64 = 0.01;

fn settle(law: DragLaw, dt: f64, steps: usize) -> f64 {
    let disk = Disk::at_rest([50.0, 500.0], 2.0, 2.5);
    let mut p: Particles<Off, Off> = Particles::new(vec![disk], Vec::new());
    p.gravity = [0.0, -1e-4];
    p.fluid_density = RHO;
    let mut model: ExplicitForces<Off, On, Off> = ExplicitForces::new(RHO, NU);
    model.drag = law;
    p.added_mass = model.left_hand_added_mass();
    let still = vec![[0.0; 2]; 100 * 1000];
    let field = VelocityGrid {
        nx: 100,
        ny: 1000,
        velocity: &still,
    };
    let (mut f, mut t) = (Vec::new(), Vec::new());
    for _ in 0..steps {
        model.forces(&p.disks, &field, dt, &mut f, &mut t);
        p.step(dt, &f, &t);
    }
    -p.disks[0].velocity[1]
}

#[test]
fn terminal_velocity_balances_drag_and_buoyant_weight() {
    // (m - m_f) g = rho r C_D v^2 (drag per unit depth rho A C_D/2 v^2, A = 2 r).
    let (r, g) = (2.0, 1e-4);
    let excess = (2.5 - RHO) * std::f64::consts::PI * r * r * g;
    let c_d = 1.3;
    let exact = (excess / (RHO * r * c_d)).sqrt();
    let v = settle(DragLaw::Constant(c_d), 1.0, 20_000);
    assert!((v - exact).abs() < 1e-9 * exact, "{v} vs {exact}");

    // Cylinder law: the balance solved independently by bisection on v.
    let mut lo = 1e-9;
    let mut hi = 10.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let drag = DragLaw::Cylinder.force([mid, 0.0], r, RHO, NU)[0];
        if drag < excess { lo = mid } else { hi = mid }
    }
    let v = settle(DragLaw::Cylinder, 1.0, 20_000);
    assert!((v - lo).abs() < 1e-9 * lo, "{v} vs {lo}");
}

#[test]
fn release_into_a_uniform_stream_follows_the_riccati_solution() {
    // (m + C_m m_f) dv/dt = k (U - v)^2, k = rho r C_D, from rest:
    // U - v(t) = 1 / (1/U + k t / m_eff). Leap-frog with the force evaluated at v(t - dt/2) is first
    // order for this velocity-dependent force: the error must halve with dt.
    let (u0, r, c_d) = (0.05, 3.0, 2.0);
    let disk = Disk::at_rest([50.0, 50.0], r, 2.5);
    let m_eff = (2.5 + 1.0) * RHO * std::f64::consts::PI * r * r;
    let k = RHO * r * c_d;
    let t_end = 4.0 * m_eff / (k * u0);
    let exact = u0 - 1.0 / (1.0 / u0 + k * t_end / m_eff);
    let stream = Analytic {
        nx: 100,
        ny: 100,
        u: |_| [u0, 0.0],
    };
    let error = |dt: f64| {
        let mut p: Particles<Off, Off, Off> = Particles::new(vec![disk], Vec::new());
        p.fluid_density = RHO;
        let mut model: ExplicitForces<Off, On, Off> = ExplicitForces::new(RHO, NU);
        model.drag = DragLaw::Constant(c_d);
        p.added_mass = model.left_hand_added_mass();
        let (mut f, mut t) = (Vec::new(), Vec::new());
        let steps = (t_end / dt).round() as usize;
        for _ in 0..steps {
            model.forces(&p.disks, &stream, dt, &mut f, &mut t);
            p.step(dt, &f, &t);
        }
        (p.disks[0].velocity[0] - exact).abs() / exact
    };
    let (coarse, fine) = (error(t_end / 400.0), error(t_end / 800.0));
    assert!(fine < 2e-3, "relative error {fine}");
    let order = (coarse / fine).log2();
    assert!((order - 1.0).abs() < 0.1, "order {order}");
}

#[test]
fn added_mass_follows_an_accelerating_fluid() {
    // No drag, a neutrally buoyant disk in a uniform fluid accelerating at a: (m + C m_f) dv/dt =
    // C m_f du/dt gives dv/dt = C a / (1 + C). The first call has no du/dt yet.
    let (a, dt, steps) = (1e-5, 1.0, 50);
    let disk = Disk::at_rest([20.0, 20.0], 3.0, RHO);
    let mut p: Particles<Off, Off, Off> = Particles::new(vec![disk], Vec::new());
    p.fluid_density = RHO;
    let mut model: ExplicitForces<Off, On, Off> = ExplicitForces::new(RHO, NU);
    model.drag = DragLaw::Constant(0.0);
    model.added_mass_coefficient = 0.7;
    p.added_mass = model.left_hand_added_mass();
    let (mut f, mut t) = (Vec::new(), Vec::new());
    for n in 0..steps {
        let u = [a * n as f64 * dt, 0.0];
        let field = Analytic {
            nx: 40,
            ny: 40,
            u: move |_| u,
        };
        model.forces(&p.disks, &field, dt, &mut f, &mut t);
        p.step(dt, &f, &t);
    }
    let exact = 0.7 / 1.7 * a * (steps - 1) as f64 * dt;
    assert!((p.disks[0].velocity[0] - exact).abs() < 1e-12 * exact);

    // Switched off, nothing moves the disk and nothing is stored.
    let mut off: ExplicitForces<Off, Off, Off> = ExplicitForces::new(RHO, NU);
    off.drag = DragLaw::Constant(0.0);
    assert_eq!(off.left_hand_added_mass(), 0.0);
    let field = Analytic {
        nx: 40,
        ny: 40,
        u: |_| [1e-3, 0.0],
    };
    let _ = off.terms(&[disk], &field, dt);
    let terms = off.terms(&[disk], &field, dt);
    assert_eq!(terms[0].added_mass, [0.0; 2]);
}

#[test]
fn lift_in_a_linear_shear_is_four_rho_r2_cl_u_s() {
    // u_x = U + S (y - y_c): |v_rT|^2 - |v_rB|^2 = (U + S r)^2 - (U - S r)^2 = 4 U S r for a disk at
    // rest, so F_L = rho r C_L 4 U S r, upwards for S U > 0.
    let (u0, shear, yc, r) = (0.04, 1e-3, 30.0, 4.0);
    let field = Analytic {
        nx: 100,
        ny: 60,
        u: move |p: [f64; 2]| [u0 + shear * (p[1] - yc), 0.0],
    };
    let disk = Disk::at_rest([50.0, yc], r, 2.5);
    let mut model: ExplicitForces<On, Off, Off> = ExplicitForces::new(RHO, NU);
    let t = model.terms(&[disk], &field, 1.0)[0];
    let exact = RHO * r * model.lift_coefficient * 4.0 * u0 * shear * r;
    assert!(
        (t.lift[1] - exact).abs() < 1e-12 * exact,
        "{} vs {exact}",
        t.lift[1]
    );
    assert_eq!(t.lift[0], 0.0);

    // A disk moving with the fluid at its centre feels no lift (|v_rT| = |v_rB|).
    let mut carried = disk;
    carried.velocity = [u0, 0.0];
    assert!(model.terms(&[carried], &field, 1.0)[0].lift[1].abs() < 1e-18);

    // Switched off: no lift, same drag.
    let mut off: ExplicitForces<Off, Off, Off> = ExplicitForces::new(RHO, NU);
    let t_off = off.terms(&[disk], &field, 1.0)[0];
    assert_eq!(t_off.lift, [0.0; 2]);
    assert_eq!(t_off.drag, t.drag);
}

#[test]
fn torque_in_solid_body_rotation_is_the_rotlet() {
    // u = Omega e_z x (p - c): vorticity 2 Omega; torque 4 pi mu r^2 (Omega - omega).
    let (omega, c, r) = (2e-4, [40.0, 30.0], 5.0);
    let field = Analytic {
        nx: 80,
        ny: 60,
        u: move |p: [f64; 2]| [-omega * (p[1] - c[1]), omega * (p[0] - c[0])],
    };
    let mut model: ExplicitForces<Off, Off, On> = ExplicitForces::new(RHO, NU);
    let at_rest = Disk::at_rest(c, r, 2.5);
    let exact = 4.0 * std::f64::consts::PI * RHO * NU * r * r * omega;
    let t = model.terms(&[at_rest], &field, 1.0)[0];
    assert!(
        (t.torque - exact).abs() < 1e-12 * exact,
        "{} vs {exact}",
        t.torque
    );
    let mut spinning = at_rest;
    spinning.omega = omega;
    assert!(model.terms(&[spinning], &field, 1.0)[0].torque.abs() < 1e-18);
    let mut off: ExplicitForces<Off, Off, Off> = ExplicitForces::new(RHO, NU);
    assert_eq!(off.terms(&[at_rest], &field, 1.0)[0].torque, 0.0);
}

#[test]
fn gravity_switched_off_leaves_a_disk_at_rest() {
    let disk = Disk::at_rest([5.0, 5.0], 1.0, 2.5);
    let mut p: Particles<Off, On, Off> =
        Particles::new(vec![disk], Wall::box_walls(10.0, 10.0).to_vec());
    p.gravity = [0.0, -1.0];
    p.fluid_density = 1.0;
    p.step(1.0, &[[0.0; 2]], &[0.0]);
    assert_eq!(p.disks[0], disk);
}

#[test]
fn drag_coefficients_fall_with_reynolds_number_on_each_branch() {
    // Each correlation is a decreasing function of Re over its range (Lamb below 1, White above;
    // Schiller-Naumann below 1000).
    for (law, switch) in [(DragLaw::Cylinder, 1.0), (DragLaw::Sphere, 1000.0)] {
        let mut previous = (f64::INFINITY, 0.0);
        for k in 0..200 {
            let re = 10f64.powf(-2.0 + 5.0 * k as f64 / 199.0);
            let c = law.coefficient(re);
            assert!(c.is_finite() && c > 0.0);
            let same_branch = (previous.1 < switch) == (re < switch);
            if same_branch {
                assert!(c <= previous.0, "{law:?} at Re {re}");
            }
            previous = (c, re);
        }
    }
    // Schiller-Naumann meets the Newton value within 1% at Re = 1000.
    assert!((DragLaw::Sphere.coefficient(999.999) / 0.44 - 1.0).abs() < 0.01);
}

#[test]
fn lift_squares_the_streamwise_relative_velocity_unless_asked_for_the_magnitude() {
    // u = (U, K (y - y_c)): the vertical velocity differs between the top and the bottom of a disk
    // at rest, the streamwise one does not. Wiberg & Smith's streamwise form sees no lift; the
    // magnitude printed in Dolansky's Eq. 1 sees (K r)^2 - (K r)^2 = 0 too at the centre line, so
    // the disk sits above it: v_T = K (y_d + r - y_c), v_B = K (y_d - r - y_c), and
    // v_T^2 - v_B^2 = 4 K^2 r (y_d - y_c).
    let (u0, k, yc, yd, r) = (0.04, 1e-3, 30.0, 34.0, 3.0);
    let field = Analytic {
        nx: 100,
        ny: 60,
        u: move |p: [f64; 2]| [u0, k * (p[1] - yc)],
    };
    let disk = Disk::at_rest([50.0, yd], r, 2.5);
    let mut streamwise: ExplicitForces<On, Off, Off> = ExplicitForces::new(RHO, NU);
    assert_eq!(streamwise.lift_velocity, LiftVelocity::Streamwise);
    let lift = streamwise.terms(&[disk], &field, 1.0)[0].lift[1];
    assert!(lift.abs() < 1e-18, "{lift}");
    let mut magnitude: ExplicitForces<On, Off, Off> = ExplicitForces::new(RHO, NU);
    magnitude.lift_velocity = LiftVelocity::Magnitude;
    let lift = magnitude.terms(&[disk], &field, 1.0)[0].lift[1];
    let exact = RHO * r * magnitude.lift_coefficient * 4.0 * k * k * r * (yd - yc);
    assert!((lift - exact).abs() < 1e-9 * exact, "{lift} vs {exact}");
}
