//! Unit tests of the boundary rules on small domains.

use lbm_core::flags::kind;
use lbm_core::{Bgk, CellFlags, D2Q9, D3Q19, Grid, Lattice, Populations, Simulation, Trt};
use proptest::prelude::*;

use crate::{Boundaries, DomainSides, Face, Obstacle, Profile, Shape, Side, Solid};

fn noisy(p: &mut Populations<D2Q9, f64>, seed: u64) {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let g = *p.grid();
    for y in 0..g.ny() {
        for x in 0..g.nx() {
            for i in 0..9 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let r = (state >> 11) as f64 / (1u64 << 53) as f64;
                p.set(i, x, y, 0, <D2Q9 as Lattice>::W[i] * (0.8 + 0.4 * r));
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Resting halfway bounce-back walls on every side, and an obstacle inside, conserve mass to
    /// round-off: every population sent into a wall comes back.
    #[test]
    fn closed_box_with_obstacle_conserves_mass(seed in 0u64..1000, tau in 0.51f64..2.0, trt in any::<bool>()) {
        let g = Grid::new_2d(12, 9).unwrap();
        let mut flags = CellFlags::new(g);
        Solid::Rectangle { min: [4.0, 3.0, 0.0], max: [7.0, 5.0, 1.0] }.mark(&mut flags, kind::WALL);
        let mass = |sim_f: &Populations<D2Q9, f64>| -> f64 {
            let mut m = 0.0;
            for y in 0..9 { for x in 0..12 { if flags.is_fluid(x, y, 0) {
                for i in 0..9 { m += sim_f.get(i, x, y, 0); }
            }}}
            m
        };
        let mut p = Populations::<D2Q9, f64>::new(g);
        noisy(&mut p, seed);
        let m0 = mass(&p);
        let bounds = |p: &Populations<D2Q9, f64>| Boundaries::new(DomainSides::closed_box())
            .with_obstacle(Obstacle::from_flags(&flags, p, kind::WALL, [5.5, 4.0, 0.0]));
        let m1 = if trt {
            let mut sim = Simulation::new(g, Trt::<f64>::new(tau).unwrap()).with_halo(bounds(&p));
            *sim.populations_mut() = p;
            sim.run(20);
            mass(sim.populations())
        } else {
            let mut sim = Simulation::new(g, Bgk::<f64>::new(tau).unwrap()).with_halo(bounds(&p));
            *sim.populations_mut() = p;
            sim.run(20);
            mass(sim.populations())
        };
        prop_assert!((m1 - m0).abs() < 1e-12 * m0, "mass {m0} -> {m1}");
    }
}

#[test]
fn closed_box_conserves_mass_d3q19() {
    let g = Grid::new_3d(5, 4, 3).unwrap();
    let mut sim = Simulation::<D3Q19, f64, _>::new(g, Bgk::new(0.7).unwrap())
        .with_halo(DomainSides::closed_box());
    sim.populations_mut().fill_equilibrium(|x, y, z| {
        (
            1.0 + 0.01 * (x + 2 * y + 3 * z) as f64,
            [0.02, -0.01, 0.015],
        )
    });
    let m0: f64 = sim.populations().population_sums().iter().sum();
    sim.run(30);
    let m1: f64 = sim.populations().population_sums().iter().sum();
    assert!((m1 - m0).abs() < 1e-12 * m0);
}

/// Zou-He reproduces the prescribed velocity (and the pressure side its density) exactly on its
/// nodes (Zou & He 1997), the wall-corner nodes included.
#[test]
fn zou_he_nodes_hold_their_prescribed_values() {
    let g = Grid::new_2d(24, 12).unwrap();
    let profile = Profile::new(Shape::Parabolic, 0.04);
    let sides = DomainSides::<f64>::periodic()
        .with_wall(Face::YMin, [0.0; 3])
        .with_wall(Face::YMax, [0.0; 3])
        .with(Face::XMin, Side::Velocity(profile))
        .with(Face::XMax, Side::Pressure(1.0));
    let mut sim = Simulation::<D2Q9, f64, _>::new(g, Bgk::new(0.8).unwrap()).with_halo(sides);
    sim.run(200);
    // Node values are those the collision saw: density is conserved by collision and there is no
    // force, so the post-collision moments are the pre-collision ones.
    for y in 0..12 {
        let (_, u) = sim.macroscopic(0, y, 0);
        let want = profile.velocity(y as f64 + 0.5, 12.0, 200);
        assert!(
            (u[0] - want).abs() < 1e-14,
            "inlet y {y}: {} vs {want}",
            u[0]
        );
        assert!(u[1].abs() < 1e-14);
        let (rho, u) = sim.macroscopic(23, y, 0);
        assert!((rho - 1.0).abs() < 1e-14, "outlet density {rho}");
        assert!(u[1].abs() < 1e-14);
    }
}

/// Do-nothing outflow passes a uniform plug flow through without reflection: with a uniform
/// Zou-He inlet and periodic y, the state stays uniform (pressure and velocity) to round-off.
#[test]
fn outflow_passes_plug_flow_without_reflection() {
    let g = Grid::new_2d(40, 8).unwrap();
    let u0 = 0.05;
    let sides = DomainSides::<f64>::periodic()
        .with(Face::XMin, Side::Velocity(Profile::new(Shape::Uniform, u0)))
        .with(Face::XMax, Side::Outflow);
    let mut sim = Simulation::<D2Q9, f64, _>::new(g, Bgk::new(0.7).unwrap()).with_halo(sides);
    sim.populations_mut()
        .fill_equilibrium(|_, _, _| (1.0, [u0, 0.0, 0.0]));
    sim.run(400);
    let mut worst_rho: f64 = 0.0;
    let mut worst_u: f64 = 0.0;
    for x in 0..40 {
        let (rho, u) = sim.macroscopic(x, 4, 0);
        worst_rho = worst_rho.max((rho - 1.0).abs());
        worst_u = worst_u.max((u[0] - u0).abs());
    }
    assert!(
        worst_rho < 1e-12 && worst_u < 1e-12,
        "rho {worst_rho}, u {worst_u}"
    );
}

#[test]
fn moving_lid_drives_flow_along_the_lid() {
    let g = Grid::new_2d(16, 16).unwrap();
    let lid = DomainSides::closed_box().with_wall(Face::YMax, [0.05, 0.0, 0.0]);
    let mut sim = Simulation::<D2Q9, f64, _>::new(g, Bgk::new(0.8).unwrap()).with_halo(lid);
    sim.run(500);
    let (_, top) = sim.macroscopic(8, 15, 0);
    let (_, bottom) = sim.macroscopic(8, 1, 0);
    assert!(top[0] > 0.02, "fluid under the lid follows it: {top:?}");
    assert!(bottom[0] < 0.0, "return flow near the bottom: {bottom:?}");
}

/// A symmetric obstacle in a symmetric channel feels no lift, and drag along the flow.
#[test]
fn obstacle_force_points_downstream_without_lift() {
    let g = Grid::new_2d(60, 21).unwrap();
    let mut flags = CellFlags::new(g);
    Solid::Circle {
        center: [20.0, 10.5],
        radius: 4.0,
    }
    .mark(&mut flags, kind::WALL);
    let sides = DomainSides::<f64>::periodic()
        .with_wall(Face::YMin, [0.0; 3])
        .with_wall(Face::YMax, [0.0; 3])
        .with(
            Face::XMin,
            Side::Velocity(Profile::new(Shape::Parabolic, 0.05).ramped(200)),
        )
        .with(Face::XMax, Side::Outflow);
    let sim = Simulation::<D2Q9, f64, _>::new(g, Bgk::new(0.8).unwrap());
    let obstacle = Obstacle::from_flags(&flags, sim.populations(), kind::WALL, [20.0, 10.5, 0.0]);
    assert!(obstacle.link_count() > 0);
    let mut sim = sim.with_halo(Boundaries::new(sides).with_obstacle(obstacle));
    sim.run(1500);
    let f = sim.halo().obstacles[0].force();
    assert!(f[0] > 0.0, "drag {f:?}");
    assert!(f[1].abs() < 1e-10 * f[0].abs(), "lift {f:?}");
}

/// Momentum exchange balances the driving force: in a body-force driven channel whose bottom wall
/// is an obstacle (a row of solid cells) and whose top wall is a side, the obstacle carries half of
/// the total force F * (fluid cells) at steady state.
#[test]
fn momentum_exchange_balances_the_body_force() {
    use lbm_core::UniformForce;
    let (nx, ny) = (8, 17);
    let g = Grid::new_2d(nx, ny).unwrap();
    let mut flags = CellFlags::new(g);
    Solid::Rectangle {
        min: [0.0, 0.0, 0.0],
        max: [nx as f64, 1.0, 1.0],
    }
    .mark(&mut flags, kind::WALL);
    let sides = DomainSides::<f64>::periodic().with_wall(Face::YMax, [0.0; 3]);
    let force = 1e-6;
    let sim = Simulation::<D2Q9, f64, _>::new(g, Bgk::new(0.9).unwrap());
    let obstacle = Obstacle::from_flags_periodic(
        &flags,
        sim.populations(),
        kind::WALL,
        [0.0; 3],
        [true, false, false],
    );
    assert_eq!(obstacle.link_count(), 3 * nx);
    let mut sim = sim
        .with_force(UniformForce([force, 0.0, 0.0]))
        .with_halo(Boundaries::new(sides).with_obstacle(obstacle));
    sim.run(20_000);
    let f = sim.halo().obstacles[0].force();
    let expected = force * (nx * (ny - 1)) as f64 / 2.0;
    assert!(
        (f[0] / expected - 1.0).abs() < 1e-6,
        "wall force {} vs {expected}",
        f[0]
    );
}

/// A bounce-back velocity inlet with a parabolic profile and a pressure outlet (Zou-He or
/// anti-bounce-back) carry plane Poiseuille flow: mid-channel the profile is the analytical
/// parabola u = 4 U s (H - s) / H^2 (s = y + 1/2 between halfway walls), within the O(Ma^2)
/// compressibility of the pressure drop and the O(dx^2) error of halfway bounce-back at tau = 0.8
/// (Ginzburg & d'Humieres 2003). With the zero-gradient outflow instead, the mean density grows
/// by 16% every 3000 steps here: no side fixes the pressure level.
#[test]
fn bounce_back_inlet_carries_poiseuille_flow() {
    for outlet in [Side::Pressure(1.0), Side::OpenPressure(1.0)] {
        poiseuille_through(outlet);
    }
}

fn poiseuille_through(outlet: Side<f64>) {
    let (nx, ny, peak) = (48usize, 16usize, 0.02);
    let g = Grid::new_2d(nx, ny).unwrap();
    let profile = Profile::new(Shape::Parabolic, peak);
    let sides = DomainSides::closed_box()
        .with(Face::XMin, Side::Inflow(profile))
        .with(Face::XMax, outlet);
    let mut sim =
        Simulation::<D2Q9, f64, _>::new(g, Bgk::<f64>::new(0.8).unwrap()).with_halo(sides);
    sim.populations_mut().fill_equilibrium(|_, y, _| {
        (
            1.0,
            [profile.velocity(y as f64 + 0.5, ny as f64, 0), 0.0, 0.0],
        )
    });
    sim.run(12_000);
    let h = ny as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for y in 0..ny {
        let s = y as f64 + 0.5;
        let exact = 4.0 * peak * s * (h - s) / (h * h);
        let u = sim.macroscopic(nx / 2, y, 0).1[0];
        num += (u - exact).powi(2);
        den += exact * exact;
    }
    let l2 = (num / den).sqrt();
    assert!(l2 < 1e-2, "{outlet:?}: relative L2 {l2}");
    // The inlet prescribes the velocity half a cell before the first node: the node carries it.
    let inlet = sim.macroscopic(0, ny / 2, 0).1[0];
    assert!((inlet / profile.velocity(ny as f64 / 2.0 + 0.5, h, 0) - 1.0).abs() < 2e-2);
}

/// Every value of `f`, halo and padding included, from a linear congruential sequence.
fn noisy_everywhere<T: lbm_core::Real>(f: &mut Populations<D2Q9, T>, seed: u64) {
    let mut state = seed | 1;
    for v in f.data_mut() {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *v = T::c(0.05 + 0.1 * ((state >> 11) as f64 / (1u64 << 53) as f64));
    }
}

/// Whether two buffers hold the same bits everywhere, halo and padding included.
fn same_bits<T: lbm_core::Real>(a: &Populations<D2Q9, T>, b: &Populations<D2Q9, T>) -> bool {
    a.data()
        .iter()
        .zip(b.data())
        .all(|(x, y)| x.f64().to_bits() == y.f64().to_bits())
}

/// The whole-face inlet and outlet of a 2D channel against the per-node rules they replace:
/// the same bits everywhere in the buffer, for either x-face, any kind of y-side at the ends.
fn x_face_paths_agree<T: lbm_core::Real>(seed: u64, nx: usize, ny: usize, ends: [usize; 2]) {
    let kinds = [
        Side::Periodic,
        Side::Wall([T::zero(); 3]),
        Side::Wall([T::c(0.03), T::zero(), T::zero()]),
        Side::Outflow,
    ];
    let mut sides = DomainSides::<T>::closed_box()
        .with(Face::YMin, kinds[ends[0]])
        .with(Face::YMax, kinds[ends[1]]);
    if ends.contains(&0) {
        // A periodic axis is periodic at both ends.
        sides = sides
            .with(Face::YMin, Side::Periodic)
            .with(Face::YMax, Side::Periodic);
    }
    let profile = Profile::new(Shape::PowerLaw { n: 7.0 }, 0.04).ramped(10);
    // The second grid is taller than the one the inlet's shape table was made for.
    for (face, ny) in [(Face::XMin, ny), (Face::XMax, ny), (Face::XMin, ny + 1)] {
        let grid = Grid::new_2d(nx, ny).unwrap();
        let mut start = Populations::<D2Q9, T>::new(grid);
        noisy_everywhere(&mut start, seed);
        let (mut whole, mut per_node) = (start.clone(), start.clone());
        sides.fill_inflow_x_2d(&mut whole, face, profile, 3);
        sides.fill_inflow(&mut per_node, face, profile, 3);
        assert!(
            same_bits(&whole, &per_node),
            "inflow at {face:?}, ends {ends:?}, {nx} x {ny}"
        );
        let (mut whole, mut per_node) = (start.clone(), start.clone());
        sides.fill_outflow_x_2d(&mut whole, face);
        sides.fill_outflow(&mut per_node, face);
        assert!(
            same_bits(&whole, &per_node),
            "outflow at {face:?}, ends {ends:?}, {nx} x {ny}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn whole_x_face_fills_match_the_per_node_rules(
        seed in any::<u64>(),
        nx in 2usize..9,
        ny in 1usize..7,
        ends in [0usize..4, 0usize..4],
    ) {
        x_face_paths_agree::<f64>(seed, nx, ny, ends);
        x_face_paths_agree::<f32>(seed, nx, ny, ends);
    }
}

/// The direction of `L` with velocity `c`.
fn direction<L: Lattice>(c: [i32; 3]) -> usize {
    (0..L::Q).find(|&i| L::C[i] == c).unwrap()
}

/// What halfway bounce-back with Ladd's term returns along `i` for a wall moving at `u`.
fn bounced<L: Lattice>(f: &Populations<L, f64>, i: usize, cell: [usize; 3], u: [f64; 3]) -> f64 {
    let cu: f64 = (0..3).map(|a| L::C[i][a] as f64 * u[a]).sum();
    f.get(L::OPPOSITE[i], cell[0], cell[1], cell[2]) + 2.0 * L::W[i] * cu / L::CS2
}

/// A lid meeting a resting side wall: the diagonal link through the corner point, where the wall
/// velocity jumps from U to 0, bounces back at the mean velocity U/2; the links through the lid
/// alone, next to it, at U; and the side wall's own links at rest.
#[test]
fn lid_corner_links_bounce_back_at_the_mean_wall_velocity() {
    let g = Grid::new_2d(6, 5).unwrap();
    let lid = [0.1, 0.0, 0.0];
    let sides = DomainSides::closed_box().with_wall(Face::YMax, lid);
    let mut f = Populations::<D2Q9, f64>::new(g);
    noisy(&mut f, 7);
    sides.fill(&mut f, 0);
    let down_left = direction::<D2Q9>([-1, -1, 0]);
    let down_right = direction::<D2Q9>([1, -1, 0]);
    let left = direction::<D2Q9>([-1, 0, 0]);
    let half = [0.05, 0.0, 0.0];
    let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
    let (right_corner, left_corner) = ([5, 4, 0], [0, 4, 0]);
    let pulled = crate::sides::pulled::<D2Q9, f64, f64>;
    assert!(close(
        pulled(&f, down_left, right_corner),
        bounced(&f, down_left, right_corner, half)
    ));
    assert!(close(
        pulled(&f, down_right, left_corner),
        bounced(&f, down_right, left_corner, half)
    ));
    assert!(close(
        pulled(&f, down_left, [4, 4, 0]),
        bounced(&f, down_left, [4, 4, 0], lid)
    ));
    assert!(close(
        pulled(&f, left, right_corner),
        bounced(&f, left, right_corner, [0.0; 3])
    ));
}

/// Two moving walls meeting at a corner: the corner link takes the mean of both velocities,
/// whichever wall's rule runs last; over a periodic side the lid's end links keep the full lid
/// velocity (they cross the lid, not an edge).
#[test]
fn corner_links_take_the_mean_of_the_walls_meeting_there() {
    let g = Grid::new_2d(6, 5).unwrap();
    let (lid, side) = ([0.1, 0.0, 0.0], [0.0, -0.06, 0.0]);
    let sides = DomainSides::closed_box()
        .with_wall(Face::YMax, lid)
        .with_wall(Face::XMax, side);
    let mut f = Populations::<D2Q9, f64>::new(g);
    noisy(&mut f, 11);
    sides.fill(&mut f, 0);
    let down_left = direction::<D2Q9>([-1, -1, 0]);
    let corner = [5, 4, 0];
    let mean = [0.05, -0.03, 0.0];
    let got = crate::sides::pulled::<D2Q9, f64, f64>(&f, down_left, corner);
    assert!((got - bounced(&f, down_left, corner, mean)).abs() < 1e-15);

    let periodic = DomainSides::periodic()
        .with_wall(Face::YMin, [0.0; 3])
        .with_wall(Face::YMax, lid);
    let mut f = Populations::<D2Q9, f64>::new(g);
    noisy(&mut f, 13);
    periodic.fill(&mut f, 0);
    let got = crate::sides::pulled::<D2Q9, f64, f64>(&f, down_left, corner);
    assert!((got - bounced(&f, down_left, corner, lid)).abs() < 1e-15);
}

/// D3Q19: a link through the edge where a moving lid meets a resting wall bounces back at half
/// the lid velocity, the generic (3D) path agreeing with the 2D one.
#[test]
fn lid_edge_links_bounce_back_at_the_mean_wall_velocity_d3q19() {
    let g = Grid::new_3d(5, 4, 3).unwrap();
    let lid = [0.1, 0.0, 0.0];
    let sides = DomainSides::closed_box().with_wall(Face::ZMax, lid);
    let mut f = Populations::<D3Q19, f64>::new(g);
    f.fill_equilibrium(|x, y, z| {
        (
            1.0 + 0.01 * (x + 2 * y + 3 * z) as f64,
            [0.02, -0.01, 0.015],
        )
    });
    sides.fill(&mut f, 0);
    let i = direction::<D3Q19>([-1, 0, -1]);
    let edge = [4, 1, 2];
    let got = crate::sides::pulled::<D3Q19, f64, f64>(&f, i, edge);
    assert!((got - bounced(&f, i, edge, [0.05, 0.0, 0.0])).abs() < 1e-15);
    let inside = [3, 1, 2];
    let got = crate::sides::pulled::<D3Q19, f64, f64>(&f, i, inside);
    assert!((got - bounced(&f, i, inside, lid)).abs() < 1e-15);
}

/// Runs `steps` with both streaming schemes from the same noisy state and counts the values of
/// the cells `keep` selects whose bits differ (in-place streaming must give none), and returns
/// the force the halo rule measured last in each (also identical).
fn streaming_difference<L: Lattice, H: lbm_core::HaloRule<L, f64> + Clone>(
    grid: Grid,
    halo: H,
    steps: u64,
    keep: impl Fn(usize, usize, usize) -> bool,
) -> usize {
    let run = |streaming| {
        let mut sim = Simulation::<L, f64, _>::new(grid, Trt::new(0.56).unwrap())
            .with_halo(halo.clone())
            .with_streaming(streaming);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        sim.populations_mut().fill_equilibrium(|x, y, z| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            let r = (state >> 11) as f64 / (1u64 << 53) as f64;
            (
                1.0 + 0.02 * r,
                [
                    0.03 * r,
                    -0.02 * (x % 3) as f64 * r,
                    0.01 * (y + z) as f64 * r / 9.0,
                ],
            )
        });
        sim.run(steps);
        sim
    };
    let (two, one) = (
        run(lbm_core::Streaming::TwoLattice),
        run(lbm_core::Streaming::InPlace),
    );
    let g = grid;
    let mut differ = 0;
    for z in 0..g.nz() {
        for y in 0..g.ny() {
            for x in (0..g.nx()).filter(|&x| keep(x, y, z)) {
                for i in 0..L::Q {
                    let (a, b) = (
                        two.populations().get(i, x, y, z),
                        one.populations().get(i, x, y, z),
                    );
                    differ += usize::from(a.to_bits() != b.to_bits());
                }
            }
        }
    }
    differ
}

/// Every side rule and an interpolated obstacle work on the in-place layouts unchanged, through
/// `Populations::index`: the populations match the two-lattice run bit for bit, after an odd
/// and an even number of steps.
#[test]
fn every_side_and_obstacle_give_the_same_bits_streaming_in_place() {
    let g = Grid::new_2d(29, 13).unwrap();
    let lid = DomainSides::closed_box().with_wall(Face::YMax, [0.08, 0.0, 0.0]);
    let profile = Profile::new(Shape::Parabolic, 0.04);
    let zou_he = DomainSides::closed_box()
        .with(Face::XMin, Side::Velocity(profile))
        .with(Face::XMax, Side::Pressure(1.0));
    let bounce_inlet = DomainSides::closed_box()
        .with(Face::XMin, Side::Inflow(profile))
        .with(Face::XMax, Side::Outflow)
        .with_wall(Face::YMin, [0.01, 0.0, 0.0]);
    let open = DomainSides::periodic()
        .with(Face::XMin, Side::Inflow(profile))
        .with(Face::XMax, Side::OpenPressure(1.0));
    let mut flags = CellFlags::new(g);
    let disk = Solid::Circle {
        center: [11.3, 6.7],
        radius: 3.4,
    };
    disk.mark(&mut flags, kind::WALL);
    let p = Populations::<D2Q9, f64>::new(g);
    let obstacle = Obstacle::from_flags(&flags, &p, kind::WALL, [11.3, 6.7, 0.0])
        .interpolated(&disk, &flags, &p)
        .with_velocity([0.01, -0.005, 0.0]);
    let quadratic = Obstacle::from_flags(&flags, &p, kind::WALL, [11.3, 6.7, 0.0])
        .with_wall_rule(crate::WallRule::Quadratic, &disk, &flags, &p)
        .with_velocity([0.01, -0.005, 0.0]);
    let with_disk = Boundaries::new(zou_he.clone()).with_obstacle(obstacle);
    let with_quadratic_disk = Boundaries::new(zou_he.clone()).with_obstacle(quadratic);
    for steps in [5, 6] {
        let all = |_: usize, _: usize, _: usize| true;
        assert_eq!(
            streaming_difference::<D2Q9, _>(g, lid.clone(), steps, all),
            0,
            "lid"
        );
        assert_eq!(
            streaming_difference::<D2Q9, _>(g, zou_he.clone(), steps, all),
            0,
            "Zou-He"
        );
        assert_eq!(
            streaming_difference::<D2Q9, _>(g, bounce_inlet.clone(), steps, all),
            0,
            "inflow"
        );
        assert_eq!(
            streaming_difference::<D2Q9, _>(g, open.clone(), steps, all),
            0,
            "open"
        );
        let fluid = |x, y, z| flags.is_fluid(x, y, z);
        assert_eq!(
            streaming_difference::<D2Q9, _>(g, with_disk.clone(), steps, fluid),
            0,
            "obstacle"
        );
        assert_eq!(
            streaming_difference::<D2Q9, _>(g, with_quadratic_disk.clone(), steps, fluid),
            0,
            "obstacle, quadratic walls"
        );
        let g3 = Grid::new_3d(7, 6, 5).unwrap();
        let box3 = DomainSides::closed_box()
            .with_wall(Face::ZMax, [0.05, 0.02, 0.0])
            .with(Face::XMin, Side::Inflow(profile))
            .with(Face::XMax, Side::Outflow);
        assert_eq!(
            streaming_difference::<D3Q19, _>(g3, box3, steps, all),
            0,
            "D3Q19 box"
        );
        let channel3 = DomainSides::periodic()
            .with_wall(Face::YMin, [0.0; 3])
            .with_wall(Face::YMax, [0.04, 0.0, 0.01]);
        assert_eq!(
            streaming_difference::<D3Q19, _>(g3, channel3, steps, all),
            0,
            "D3Q19 channel"
        );
    }
}

/// Sides on populations stored in less precision: a step of a lid-driven box, a channel with an
/// inflow and an outflow, each stored in f32 and f16 and in both streaming schemes, is the step
/// in f64 on the decoded values, rounded where it stores. The ghost values a side computes (the
/// moving lid's and the inflow's Ladd term) are stored too, so rounded before the pull reads
/// them: a pulled value is off by at most half an ulp of its deviation from w_i, which the
/// relaxation (|1 - omega| and omega times the moments, each below 1 here) does not grow past
/// one ulp; with the rounding of the result, two ulps of the largest deviation bound the
/// difference.
#[test]
fn sides_on_stored_populations_step_as_the_exact_step_rounded() {
    use lbm_core::{Stored, Streaming};
    fn worst<S: Stored<f64>>(sides: DomainSides<f64>, streaming: Streaming, ulp: f64) -> f64 {
        let grid = Grid::new_2d(13, 9).unwrap();
        let mut exact = Simulation::<D2Q9, f64, _>::new(grid, Bgk::new(0.6).unwrap())
            .with_halo(sides)
            .with_streaming(streaming);
        noisy(exact.populations_mut(), 3);
        let mut stored = exact.clone().with_storage::<S>();
        let mut worst: f64 = 0.0;
        for _ in 0..4 {
            *exact.populations_mut() = stored.populations().to_storage::<f64>();
            exact.step();
            stored.step();
            let rounded = exact.populations().to_storage::<S>();
            let mut deviation: f64 = 0.0;
            let mut differ: f64 = 0.0;
            for y in 0..9 {
                for x in 0..13 {
                    for i in 0..9 {
                        let a = rounded.get(i, x, y, 0);
                        let b = stored.populations().get(i, x, y, 0);
                        deviation = deviation.max((a - <D2Q9 as Lattice>::W[i]).abs());
                        differ = differ.max((a - b).abs());
                    }
                }
            }
            worst = worst.max(differ / (2.0 * ulp * deviation));
        }
        worst
    }
    let lid = DomainSides::closed_box().with_wall(Face::YMax, [0.05, 0.0, 0.0]);
    let channel = DomainSides::closed_box()
        .with(
            Face::XMin,
            Side::Inflow(Profile::new(Shape::Parabolic, 0.03)),
        )
        .with(Face::XMax, Side::Outflow);
    let resting = DomainSides::closed_box();
    for streaming in [Streaming::TwoLattice, Streaming::InPlace] {
        for sides in [lid.clone(), channel.clone()] {
            let f32_worst = worst::<f32>(sides.clone(), streaming, f32::EPSILON as f64);
            let f16_worst = worst::<half::f16>(sides, streaming, 2f64.powi(-10));
            assert!(
                f32_worst <= 1.0,
                "f32 {streaming:?}: {f32_worst} of the bound"
            );
            assert!(
                f16_worst <= 1.0,
                "f16 {streaming:?}: {f16_worst} of the bound"
            );
        }
        // Resting walls copy stored values as they are (opposite directions share a weight):
        // nothing is rounded but the collision's result.
        assert_eq!(worst::<f32>(resting.clone(), streaming, 1.0), 0.0);
        assert_eq!(worst::<half::f16>(resting.clone(), streaming, 1.0), 0.0);
    }
}

/// Relative L2 error of force-driven plane Poiseuille flow, periodic along x, between two plane
/// walls `offset` cells past the halfway points of the links (walls at y = 1 + offset and
/// ny - 1 - offset), with `rule` on both, against the exact parabola
/// u = g (y - y_b)(y_t - y) / (2 nu).
fn offset_channel_error(rule: crate::WallRule, ny: usize, offset: f64, tau: f64) -> f64 {
    use lbm_core::UniformForce;
    let nx = 4;
    let g = Grid::new_2d(nx, ny).unwrap();
    let (bed, roof) = (1.0 + offset, ny as f64 - 1.0 - offset);
    let below = Solid::Rectangle {
        min: [-1.0, -1.0, -1.0],
        max: [nx as f64 + 1.0, bed, 2.0],
    };
    let above = Solid::Rectangle {
        min: [-1.0, roof, -1.0],
        max: [nx as f64 + 1.0, ny as f64 + 1.0, 2.0],
    };
    let mut flags = CellFlags::new(g);
    below.mark(&mut flags, kind::WALL);
    above.mark(&mut flags, kind::WALL);
    let populations = Populations::<D2Q9, f64>::new(g);
    let placed = |solid: &Solid, other: &Solid| {
        let mut own = CellFlags::new(g);
        solid.mark(&mut own, kind::WALL);
        // The other wall's cells are solid but not this obstacle's (any flag but FLUID and WALL).
        other.mark(&mut own, kind::OUTLET);
        let periodic_x = [true, false, false];
        Obstacle::from_flags_periodic(&own, &populations, kind::WALL, [0.0; 3], periodic_x)
            .with_wall_rule(rule, solid, &flags, &populations)
    };
    let force = 1e-6;
    let mut sim = Simulation::<D2Q9, f64, _>::new(g, Trt::new(tau).unwrap())
        .with_force(UniformForce([force, 0.0, 0.0]))
        .with_halo(
            Boundaries::new(DomainSides::periodic())
                .with_obstacle(placed(&below, &above))
                .with_obstacle(placed(&above, &below)),
        );
    // About 7 viscous times H^2 / nu at tau = 0.6: steady to round-off.
    sim.run(30_000 * (ny * ny) as u64 / 196);
    let nu = (tau - 0.5) / 3.0;
    let (mut num, mut den) = (0.0, 0.0);
    for y in (0..ny).filter(|&y| flags.is_fluid(1, y, 0)) {
        let s = y as f64 + 0.5;
        let exact = force / (2.0 * nu) * (s - bed) * (roof - s);
        num += (sim.macroscopic(1, y, 0).1[0] - exact).powi(2);
        den += exact * exact;
    }
    (num / den).sqrt()
}

/// Bouzidi, Firdaouss & Lallemand (2001, Phys. Fluids 13:3452): between plane walls off the
/// halfway points, the interpolated rules are second order (observed order >= 1.8 from about 12
/// to 24 cells across; measured 2.01-2.02) and the quadratic rule at least as close as the
/// linear one (measured 1.5-2.5x closer at tau 0.6, 1.2-1.5x at tau 1: both leave a
/// viscosity-dependent slip under TRT); halfway bounce-back puts the wall up to half a link from
/// where it is, a first-order error (order 1.0 +- 0.1; measured 1.02-1.04) at least 10x theirs
/// at 24 cells (measured 14-24x). The
/// links at the periodic ends read their interpolation nodes across the side (without that
/// they fell back to halfway and all three rules were first order).
#[test]
fn interpolated_walls_carry_poiseuille_flow_between_offset_walls() {
    use crate::WallRule;
    for tau in [0.6, 1.0] {
        for offset in [0.2, 0.35] {
            let errors = |rule| {
                let (coarse, fine) = (
                    offset_channel_error(rule, 14, offset, tau),
                    offset_channel_error(rule, 26, offset, tau),
                );
                // Channel heights ny - 2 - 2 offset.
                let refinement = (24.0 - 2.0 * offset) / (12.0 - 2.0 * offset);
                (fine, (coarse / fine).ln() / refinement.ln())
            };
            let (halfway, halfway_order) = errors(WallRule::Halfway);
            let (linear, linear_order) = errors(WallRule::Interpolated);
            let (quadratic, quadratic_order) = errors(WallRule::Quadratic);
            let case = format!("tau {tau}, offset {offset}");
            assert!(
                (halfway_order - 1.0).abs() < 0.1,
                "{case}: halfway order {halfway_order}"
            );
            assert!(linear_order >= 1.8, "{case}: linear order {linear_order}");
            assert!(
                quadratic_order >= 1.8,
                "{case}: quadratic order {quadratic_order}"
            );
            assert!(
                quadratic <= linear,
                "{case}: quadratic {quadratic}, linear {linear}"
            );
            assert!(
                halfway >= 10.0 * linear,
                "{case}: halfway {halfway}, linear {linear}"
            );
        }
    }
}
