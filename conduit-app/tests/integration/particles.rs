//! Resolved particles through the `conduit validate` cases.

use conduit_app::validate::particles::{dkt, sedimentation};

/// One disk settling in a closed channel (rho_s / rho_f = 1.25, Re_p ~ 14): the terminal velocity
/// changes by less than 2% between the two finest of 8, 12, 18 cells per diameter (grid
/// convergence; measured 0.78%), and the disk settles straight down the centreline.
#[test]
fn sedimentation_converges_with_the_grid() {
    let report = sedimentation(&[8, 12, 18], None).unwrap();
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
