//! Invariants of the impulse collisions (proptest): a pair's momentum is conserved, kinetic energy
//! never grows for e <= 1 and mu >= 0, nothing overlaps after resolution, a mirrored collision
//! gives the mirrored result; the cell-list broad phase finds exactly the brute-force pairs.

use lbm_particles::broad_phase::near_pairs_brute_force;
use lbm_particles::{
    ContactLaw, Disk, Off, On, Particles, Regime, Wall, collide_pair, collide_wall, near_pairs,
};
use proptest::prelude::*;

fn disk(c: [f64; 2], r: f64, rho: f64, v: [f64; 2], w: f64) -> Disk {
    Disk {
        center: c,
        velocity: v,
        angle: 0.0,
        omega: w,
        radius: r,
        density: rho,
    }
}

fn momentum(d: &[Disk]) -> [f64; 2] {
    let mut p = [0.0; 2];
    for x in d {
        p[0] += x.mass() * x.velocity[0];
        p[1] += x.mass() * x.velocity[1];
    }
    p
}

/// Angular momentum about the origin: sum of m (x cross v) + I omega.
fn angular_momentum(d: &[Disk]) -> f64 {
    d.iter()
        .map(|x| {
            x.mass() * (x.center[0] * x.velocity[1] - x.center[1] * x.velocity[0])
                + x.inertia() * x.omega
        })
        .sum()
}

fn touching_pair(
    ra: f64,
    rb: f64,
    angle: f64,
    va: [f64; 2],
    vb: [f64; 2],
    wa: f64,
    wb: f64,
    rho: [f64; 2],
) -> (Disk, Disk) {
    let n = [angle.cos(), angle.sin()];
    let a = disk([0.3, -0.2], ra, rho[0], va, wa);
    let d = ra + rb;
    let b = disk([0.3 + d * n[0], -0.2 + d * n[1]], rb, rho[1], vb, wb);
    (a, b)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn pair_impulse_conserves_momentum_and_never_adds_energy(
        ra in 0.1f64..2.0, rb in 0.1f64..2.0, angle in 0.0f64..6.3,
        va in proptest::array::uniform2(-2.0f64..2.0), vb in proptest::array::uniform2(-2.0f64..2.0),
        wa in -3.0f64..3.0, wb in -3.0f64..3.0,
        rho in proptest::array::uniform2(0.5f64..5.0),
        e in 0.0f64..=1.0, mu in 0.0f64..1.5,
    ) {
        let (mut a, mut b) = touching_pair(ra, rb, angle, va, vb, wa, wb, rho);
        let p0 = momentum(&[a, b]);
        let l0 = angular_momentum(&[a, b]);
        let e0 = a.kinetic_energy() + b.kinetic_energy();
        let law = ContactLaw { restitution: e, friction: mu };
        collide_pair(&mut a, &mut b, law, 1e-9, true);
        let p1 = momentum(&[a, b]);
        let scale = 1.0 + p0[0].abs() + p0[1].abs();
        prop_assert!((p1[0] - p0[0]).abs() < 1e-12 * scale && (p1[1] - p0[1]).abs() < 1e-12 * scale);
        // The impulse acts at the contact point: angular momentum about any point is conserved.
        prop_assert!((angular_momentum(&[a, b]) - l0).abs() < 1e-11 * (1.0 + l0.abs()));
        let e1 = a.kinetic_energy() + b.kinetic_energy();
        prop_assert!(e1 <= e0 * (1.0 + 1e-12) + 1e-15, "energy {e0} -> {e1}");
        // After the impulse the contact no longer approaches.
        let again = collide_pair(&mut a, &mut b, law, 1e-9, true);
        prop_assert!(again.regime == Regime::None || again.normal < 1e-12 * (1.0 + e0));
    }

    #[test]
    fn wall_impulse_never_adds_energy(
        r in 0.1f64..2.0, v in proptest::array::uniform2(-2.0f64..2.0), w in -3.0f64..3.0,
        e in 0.0f64..=1.0, mu in 0.0f64..1.5, rho in 0.5f64..5.0,
    ) {
        let wall = Wall { point: [0.0, 0.0], normal: [0.0, 1.0] };
        let mut d = disk([0.7, r], r, rho, v, w);
        let e0 = d.kinetic_energy();
        let out = collide_wall(&mut d, &wall, ContactLaw { restitution: e, friction: mu }, 1e-9, true);
        prop_assert!(d.kinetic_energy() <= e0 * (1.0 + 1e-12) + 1e-15);
        if v[1] < 0.0 {
            prop_assert!(out.regime != Regime::None);
            // Normal velocity reversed and scaled by e.
            prop_assert!((d.velocity[1] + e * v[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn mirrored_collision_gives_mirrored_result(
        ra in 0.1f64..2.0, rb in 0.1f64..2.0, angle in 0.0f64..6.3,
        va in proptest::array::uniform2(-2.0f64..2.0), vb in proptest::array::uniform2(-2.0f64..2.0),
        wa in -3.0f64..3.0, wb in -3.0f64..3.0, e in 0.0f64..=1.0, mu in 0.0f64..1.5,
    ) {
        let rho = [2.5, 1.2];
        let law = ContactLaw { restitution: e, friction: mu };
        let (mut a, mut b) = touching_pair(ra, rb, angle, va, vb, wa, wb, rho);
        // Mirror in the plane x = 0: x -> -x, v_x -> -v_x, omega -> -omega.
        let mirror = |d: &Disk| Disk {
            center: [-d.center[0], d.center[1]],
            velocity: [-d.velocity[0], d.velocity[1]],
            omega: -d.omega,
            ..*d
        };
        let (mut ma, mut mb) = (mirror(&a), mirror(&b));
        collide_pair(&mut a, &mut b, law, 1e-9, true);
        collide_pair(&mut ma, &mut mb, law, 1e-9, true);
        for (x, m) in [(a, ma), (b, mb)] {
            let y = mirror(&x);
            prop_assert!((y.velocity[0] - m.velocity[0]).abs() < 1e-12);
            prop_assert!((y.velocity[1] - m.velocity[1]).abs() < 1e-12);
            prop_assert!((y.omega - m.omega).abs() < 1e-11);
        }
    }

    #[test]
    fn no_overlap_after_a_step(
        seeds in proptest::collection::vec((0.5f64..9.5, 0.5f64..9.5, -1.0f64..1.0, -1.0f64..1.0), 2..30),
    ) {
        let disks: Vec<Disk> = seeds.iter().map(|&(x, y, vx, vy)| disk([x, y], 0.3, 2.5, [vx, vy], 0.0)).collect();
        let mut p: Particles = Particles::new(disks, Wall::box_walls(10.0, 10.0).to_vec());
        let zeros = vec![[0.0; 2]; p.disks.len()];
        let torques = vec![0.0; p.disks.len()];
        p.step(0.05, &zeros, &torques);
        p.step(0.05, &zeros, &torques);
        // Separation resolves chains to round-off; a dense random packing may need more sweeps, so
        // the test allows 1e-9 of a radius.
        for (i, j) in near_pairs(&p.disks, 0.0) {
            let (a, b) = (&p.disks[i], &p.disks[j]);
            let d = ((a.center[0] - b.center[0]).powi(2) + (a.center[1] - b.center[1]).powi(2)).sqrt();
            prop_assert!(d >= a.radius + b.radius - 1e-9, "overlap {} between {i} and {j}", a.radius + b.radius - d);
        }
        for d in &p.disks {
            for w in &p.walls {
                prop_assert!(w.distance(d.center) >= d.radius - 1e-9);
            }
        }
    }

    #[test]
    fn cell_list_finds_the_brute_force_pairs(
        seeds in proptest::collection::vec((0.0f64..20.0, 0.0f64..20.0, 0.05f64..0.8), 0..200),
        margin in 0.0f64..0.5,
    ) {
        let disks: Vec<Disk> = seeds.iter().map(|&(x, y, r)| disk([x, y], r, 1.0, [0.0; 2], 0.0)).collect();
        prop_assert_eq!(near_pairs(&disks, margin), near_pairs_brute_force(&disks, margin));
    }
}

/// Without rotation the spins are neither used nor changed, and a glancing wall contact with
/// friction slows the sliding but leaves omega at zero.
#[test]
fn rotation_off_leaves_spin_alone() {
    let walls = Wall::box_walls(10.0, 10.0).to_vec();
    let d = disk([5.0, 1.0], 1.0, 2.5, [1.0, -1.0], 0.0);
    let mut off: Particles<Off, On> = Particles::new(vec![d], walls.clone());
    let mut on: Particles<On, On> = Particles::new(vec![d], walls);
    for p in [&mut off.disks, &mut on.disks] {
        p[0].center[1] = 1.0;
    }
    off.step(1e-3, &[[0.0; 2]], &[0.0]);
    on.step(1e-3, &[[0.0; 2]], &[0.0]);
    assert_eq!(off.disks[0].omega, 0.0);
    assert!(
        on.disks[0].omega != 0.0,
        "friction spins the disk when rotation is on"
    );
    assert!(off.take_events().len() == 1 && on.take_events().len() == 1);
}

/// A disk in free fall without fluid accelerates at g exactly under leap-frog (constant force):
/// v = g t, and with buoyancy at (1 - rho_f / rho_p) g.
#[test]
fn free_fall_with_buoyancy() {
    let d = disk([5.0, 50.0], 1.0, 2.5, [0.0; 2], 0.0);
    let mut p: Particles = Particles::new(vec![d], Vec::new());
    p.gravity = [0.0, -9.81];
    p.fluid_density = 1.0;
    for _ in 0..100 {
        p.step(0.01, &[[0.0; 2]], &[0.0]);
    }
    let want = -9.81 * (1.0 - 1.0 / 2.5) * 1.0;
    assert!((p.disks[0].velocity[1] - want).abs() < 1e-12);
}

/// With `min_gap` the position corrections keep that gap: disks pressed on a bed and onto each
/// other by gravity settle min_gap apart (to the slack), never closer.
#[test]
fn min_gap_is_kept_between_disks_and_from_walls() {
    let bed = Wall {
        point: [0.0, 0.0],
        normal: [0.0, 1.0],
    };
    let low = disk([10.0, 3.5], 3.0, 2.5, [0.0, -0.2], 0.0);
    let high = disk([10.5, 10.0], 2.0, 2.5, [0.0, -0.3], 0.0);
    let mut p: Particles = Particles::new(vec![low, high], vec![bed]);
    p.gravity = [0.0, -0.01];
    p.fluid_density = 1.0;
    p.contact_gap = 1.0;
    p.min_gap = 1.0;
    let mut closest_pair = f64::INFINITY;
    let mut closest_wall = f64::INFINITY;
    for _ in 0..400 {
        p.step(1.0, &[[0.0; 2]; 2], &[0.0; 2]);
        let (a, b) = (&p.disks[0], &p.disks[1]);
        let d = (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]);
        closest_pair = closest_pair.min(d - a.radius - b.radius);
        for x in &p.disks {
            closest_wall = closest_wall.min(bed.distance(x.center) - x.radius);
        }
    }
    assert!(closest_pair >= 1.0 - 1e-9, "pair gap {closest_pair}");
    assert!(closest_wall >= 1.0 - 1e-9, "wall gap {closest_wall}");
    // Resting: the lower disk sits on the bed at the gap (to a fraction of a cell).
    assert!((bed.distance(p.disks[0].center) - 3.0 - 1.0).abs() < 0.05);
}
