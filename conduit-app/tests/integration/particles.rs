//! Resolved particles through the `conduit validate` cases.

use conduit_app::validate::particles::{dkt, sedimentation};
use conduit_app::validate::settling::SettlingCase;

/// One disk settling in a closed channel (rho_s / rho_f = 1.25, Re_p ~ 14): the terminal velocity
/// changes by less than 2% between the two finest of 8, 12, 18 cells per diameter (grid
/// convergence; measured 0.37%), and the disk settles straight down the centreline.
#[test]
fn sedimentation_converges_with_the_grid() {
    let report = sedimentation(&SettlingCase::sedimentation(), false, &[8, 12, 18], None).unwrap();
    assert!(report.stable);
    let change = report.error["terminal_velocity_change"];
    assert!(change < 0.02, "terminal velocity change {change}");
    let re = report.error["particle_reynolds"];
    assert!(re > 5.0 && re < 30.0, "Re_p {re}");
    assert!(report.passed);
}

/// Drafting, kissing and tumbling (Fortes, Joseph & Lundgren 1987; Glowinski et al. 2001): the
/// trailing disk catches up (closest approach), then the pair's order flips, with no overlap and no
/// health failure.
#[test]
fn dkt_drafts_kisses_and_tumbles() {
    let report = dkt(10, 4.0, None).unwrap();
    assert!(report.stable);
    assert_eq!(report.error["tumbled"], 1.0);
    let (kiss, flip) = (
        report.error["closest_approach_time_s"],
        report.error["order_flip_time_s"],
    );
    assert!(kiss < flip, "kiss {kiss} s, flip {flip} s");
    assert!(report.error["max_overlap_diameters"] < 1e-9);
}

/// A disk settling slowly (Re 0.09) on the centreline of a channel four diameters wide: its
/// settled speed matches the Stokes-limit speed from Faxen's (1946) drag on a cylinder midway
/// between two plane walls (Happel & Brenner 1965, sec. 7-5) within 5% at 16 cells per diameter
/// (issue 18; measured +1.6% at 8 and +0.43% at 16, observed order 1.9), and the error falls
/// with the grid.
#[test]
fn slow_settling_between_walls_matches_faxens_drag() {
    use conduit_app::validate::particles::SedimentationArgs;
    let args = SedimentationArgs {
        density_ratio: Some(1.5),
        width: Some(4.0),
        length: Some(12.0),
        re_ref: Some(2.0),
        tau: 1.0,
        n: vec![8, 16],
        ..SedimentationArgs::default()
    };
    let report = sedimentation(&args.case().unwrap(), true, &args.n, None).unwrap();
    assert!(report.stable);
    assert_eq!(report.details["stokes_judged"], true);
    let runs = report.details["runs"].as_array().unwrap();
    let error = |i: usize| runs[i]["settled_vs_stokes"].as_f64().unwrap().abs();
    assert!(error(1) < 0.05, "16 cells: {}", error(1));
    assert!(
        error(1) < 0.5 * error(0),
        "8: {}, 16: {}",
        error(0),
        error(1)
    );
    assert!(report.error["settled_fraction"] > 0.5);
    assert!(report.passed, "{:?}", report.error);
}

/// The Galilean pair (issue 44): with the immersed boundary the sand disk carried by a uniform
/// stream turns no more than the same disk falling through still water, plus 2 rad/s, at the
/// default scene's 50 cells across (measured +0.41 rad/s; momentum exchange +22.5). Galilean
/// invariance makes the two falls the same flow in the disk's frame, so any excess is a
/// numerical error of the coupling.
#[test]
fn an_immersed_disk_turns_alike_in_still_water_and_in_a_stream() {
    use conduit_app::scene::SceneCoupling;
    use conduit_app::validate::galilean;
    let p = galilean::pair(50, SceneCoupling::ImmersedBoundary, 0.2).unwrap();
    assert!(
        p.still.failure.is_none() && p.uniform.failure.is_none(),
        "{p:?}"
    );
    assert!(
        p.turning_excess_rad_s <= galilean::TURNING_EXCESS_RAD_S,
        "turning excess {} rad/s",
        p.turning_excess_rad_s
    );
    // Both falls were judged over the same sizeable window: the disk settled through most of
    // the conduit's lower half.
    assert!(p.still.settling_speed_m_s > 0.15, "{p:?}");
}
