//! Entropic operator through the `conduit validate` cases: identical to BGK where no node passes
//! the threshold, second order on a smooth flow otherwise, and stable where BGK diverges.

use conduit_app::dispatch::{LatticeArg, OperatorArg, OperatorSpec, PrecisionArg, StorageArg};
use conduit_app::ranks::Ranks;
use conduit_app::report::observed_order;
use conduit_app::validate::cavity::Cavity;
use conduit_app::validate::shear_layer::ShearLayer;
use conduit_app::validate::taylor_green::{CONVERGENCE_NS, TaylorGreen};
use lbm_core::Kernel;

fn entropic(tau: f64, threshold: f64) -> OperatorSpec {
    OperatorSpec {
        threshold,
        ..OperatorSpec::new(OperatorArg::Entropic, tau)
    }
}

fn taylor_green(spec: OperatorSpec, n: usize) -> conduit_app::validate::taylor_green::TgRun {
    let job = TaylorGreen {
        n,
        kernel: Kernel::Simd,
        streaming: Default::default(),
        steps: None,
        storage: StorageArg::F64,
        ranks: Ranks::one(),
    };
    (job)
        .run_with(LatticeArg::D2q9, PrecisionArg::F64, spec)
        .unwrap()
}

/// Taylor-Green, tau 0.8 (analytical decaying vortex): with a threshold no node reaches the
/// entropic operator is BGK (alpha = 2 everywhere), so the errors agree to 1e-10; with the default
/// threshold 1e-2 some nodes are solved and the error stays second order.
#[test]
fn taylor_green_is_bgk_below_threshold_and_second_order_above() {
    let bgk = taylor_green(OperatorSpec::new(OperatorArg::Bgk, 0.8), 32);
    let quiet = taylor_green(entropic(0.8, 1e9), 32);
    assert!((quiet.l2_velocity - bgk.l2_velocity).abs() < 1e-10);
    assert_eq!(quiet.entropic.as_ref().unwrap()["solved"], 0);
    let errs: Vec<f64> = CONVERGENCE_NS
        .iter()
        .map(|&n| {
            let run = taylor_green(entropic(0.8, 1e-2), n);
            if n == 16 {
                assert!(run.entropic.as_ref().unwrap()["solved"].as_u64().unwrap() > 0);
            }
            run.l2_velocity
        })
        .collect();
    let order = observed_order(&CONVERGENCE_NS, &errs);
    assert!((order - 2.0).abs() < 0.1, "order {order}, errors {errs:?}");
}

fn shear_layer(op: OperatorArg, re: f64) -> conduit_app::report::Report {
    let job = ShearLayer {
        n: 64,
        re,
        kappa: 80.0,
        delta: 0.05,
        u0: 0.04,
        periods: 4.0,
        kernel: Kernel::Simd,
        streaming: Default::default(),
        ranks: Ranks::one(),
    };
    let mut spec = OperatorSpec::new(op, job.tau());
    spec.threshold = lbm_entropic::DEFAULT_THRESHOLD;
    (job).run_with(PrecisionArg::F64, spec).unwrap()
}

/// Double shear layer, N = 64, Re = 30000 (kappa 80, delta 0.05, u0 0.04; Minion & Brown 1997):
/// BGK diverges (detected by the health check, reported with its step), the entropic operator
/// stays finite over 4 L/u0 and keeps E/E0 in (0.9, 1.0] (measured 0.951).
#[test]
fn shear_layer_bgk_diverges_entropic_survives() {
    let bgk = shear_layer(OperatorArg::Bgk, 30_000.0);
    assert!(!bgk.stable);
    assert!(bgk.details["diverged_at_step"].as_u64().unwrap() < 6400);
    let ent = shear_layer(OperatorArg::Entropic, 30_000.0);
    assert!(ent.stable, "{:?}", ent.details["health_failure"]);
    let ratio = ent.error["kinetic_energy_ratio"];
    assert!(ratio > 0.9 && ratio <= 1.0, "E/E0 {ratio}");
    assert_eq!(ent.steps, 6400);
}

fn lbmpy_cavity(op: OperatorArg) -> conduit_app::report::Report {
    let job = Cavity {
        n: 40,
        re: 0.05 * 40.0 / ((1.0 / 1.9999 - 0.5) / 3.0),
        kernel: Kernel::Simd,
        streaming: Default::default(),
        out: None,
        u_lid: 0.05,
        steps: Some(1000),
        max_steps: None,
        storage: StorageArg::F64,
        ranks: Ranks::one(),
    };
    (job)
        .run_with(PrecisionArg::F64, OperatorSpec::new(op, 1.0 / 1.9999))
        .unwrap()
}

/// lbmpy's entropic test case (lbmpy_tests/test_entropic.py test_entropic_methods, refdata/entropic_lbm_reference.csv: 40^2 cavity, omega 1.9999, lid 0.05,
/// 1000 steps): BGK diverges, the entropic operator stays finite.
#[test]
fn lbmpy_cavity_bgk_diverges_entropic_survives() {
    let bgk = lbmpy_cavity(OperatorArg::Bgk);
    assert!(!bgk.stable);
    let ent = lbmpy_cavity(OperatorArg::Entropic);
    assert!(ent.stable, "{:?}", ent.details["health_failure"]);
    assert_eq!(ent.steps, 1000);
}

/// KBC (Karlin, Boesch & Chikatamarla 2014, Phys. Rev. E 90:031302, whose Fig. 2 is this double
/// shear layer): finite where BGK diverges, at Re 30000, 1e5 and 1e6, E/E0 in (0.9, 1.0]
/// (measured 0.956, 0.972 and 0.978).
#[test]
fn kbc_survives_the_shear_layer() {
    for re in [30_000.0, 100_000.0, 1_000_000.0] {
        let kbc = shear_layer(OperatorArg::Kbc, re);
        assert!(kbc.stable, "Re {re}: {:?}", kbc.details["health_failure"]);
        let ratio = kbc.error["kinetic_energy_ratio"];
        assert!(ratio > 0.9 && ratio <= 1.0, "Re {re}: E/E0 {ratio}");
        assert_eq!(kbc.steps, 6400);
    }
}

/// Taylor-Green, tau 0.8 (analytical decaying vortex): KBC keeps second order on a smooth flow
/// (its higher moments relax at the entropic rate, the shear ones at the BGK rate).
#[test]
fn kbc_is_second_order_on_taylor_green() {
    let errs: Vec<f64> = CONVERGENCE_NS
        .iter()
        .map(|&n| taylor_green(OperatorSpec::new(OperatorArg::Kbc, 0.8), n).l2_velocity)
        .collect();
    let order = observed_order(&CONVERGENCE_NS, &errs);
    assert!((order - 2.0).abs() < 0.1, "order {order}, errors {errs:?}");
}

/// The alpha entropic operator on the double shear layer at Re 1e5 and 1e6 (N = 64, 4 L/u0):
/// finite, E/E0 in (0.9, 1.0] (measured 0.96 at both).
#[test]
fn the_alpha_operator_survives_the_shear_layer_at_re_1e5_and_1e6() {
    for re in [100_000.0, 1_000_000.0] {
        let ent = shear_layer(OperatorArg::Entropic, re);
        assert!(ent.stable, "Re {re}: {:?}", ent.details["health_failure"]);
        let ratio = ent.error["kinetic_energy_ratio"];
        assert!(ratio > 0.9 && ratio <= 1.0, "Re {re}: E/E0 {ratio}");
    }
}

/// lbmpy's 40^2 cavity at omega 1.9999 (tau - 1/2 = 2.5e-5, lid 0.05, 1000 steps): KBC stays
/// finite now that the diagonal link through each lid corner bounces back at the mean of the
/// two walls' velocities. With the lid's full velocity on that link (the rule before) the
/// top-right corner node reached Mach 0.84 and the run stopped at step 850.
#[test]
fn kbc_survives_lbmpys_cavity_with_the_corner_links_at_the_mean_wall_velocity() {
    let kbc = lbmpy_cavity(OperatorArg::Kbc);
    assert!(kbc.stable, "{:?}", kbc.details["health_failure"]);
    assert_eq!(kbc.steps, 1000);
}

/// Taylor-Green at tau - 1/2 = 1e-5 (N = 32, u0 0.04, 5 convective times N/u0 = 4000 steps):
/// both entropic operators stay finite, their L2 velocity error against the analytical vortex
/// below 1% (measured 0.65% KBC, 0.77% alpha; BGK 0.79%, and TRT with magic 3/16 diverges).
#[test]
fn taylor_green_at_tau_minus_half_1e_5_stays_finite_with_the_entropic_operators() {
    use conduit_app::validate::OperatorArgs;
    use conduit_app::validate::taylor_green::{Args, execute};
    for op in [OperatorArg::Kbc, OperatorArg::Entropic] {
        let report = execute(&Args {
            n: 32,
            tau: 0.5 + 1e-5,
            steps: Some(4000),
            op: OperatorArgs::with(op, PrecisionArg::F64),
            ..Default::default()
        })
        .unwrap();
        assert!(
            report.stable && report.passed,
            "{op:?}: {:?}",
            report.details
        );
        let l2 = report.error["l2_velocity"];
        assert!(l2 < 0.01, "{op:?}: L2 {l2}");
    }
}

/// The N = 129 cavity at Re 3200 (tau 0.512) with `conduit validate cavity`'s own code, capped at
/// `passages` lid passages N / U, the entropic operator's limiter at `entropy_limit` (None: the
/// case's default).
fn cavity_3200_limited(
    op: OperatorArg,
    passages: f64,
    entropy_limit: Option<f64>,
) -> conduit_app::report::Report {
    use conduit_app::validate::OperatorArgs;
    use conduit_app::validate::cavity::{Args, U_LID, execute};
    execute(&Args {
        n: 129,
        re: 3200.0,
        max_steps: Some((passages * 129.0 / U_LID) as u64),
        op: OperatorArgs {
            entropy_limit,
            ..OperatorArgs::with(op, PrecisionArg::F64)
        },
        ..Default::default()
    })
    .unwrap()
}

/// The same with the case's defaults.
fn cavity_3200(op: OperatorArg, passages: f64) -> conduit_app::report::Report {
    cavity_3200_limited(op, passages, None)
}

/// Lid-driven cavity, N = 33, Re 100 (tau 0.599; Ghia, Ghia & Shin 1982, Tables I and II): the
/// alpha operator with the case's defaults is within the case's tolerance (0.02) of Ghia's
/// centrelines, and its limiter, which the case switches on only where tau - 1/2 < 0.03, scales
/// no node. With the limiter at 2e-4 here it scaled the coarse grid's own shear (about 27 nodes
/// per step) and missed the tolerance: du 0.0212, against 0.0100 without it.
#[test]
fn the_coarse_re100_cavity_passes_with_the_alpha_operator_and_no_limiter() {
    use conduit_app::validate::OperatorArgs;
    use conduit_app::validate::cavity::{Args, execute};
    let report = execute(&Args {
        n: 33,
        re: 100.0,
        op: OperatorArgs::with(OperatorArg::Entropic, PrecisionArg::F64),
        ..Default::default()
    })
    .unwrap();
    assert!(report.passed, "{:?}", report.error);
    assert_eq!(report.details["entropic"]["entropy_limited"], 0);
    assert!(report.details["entropic"]["entropy_limit"].is_null());
}

/// Lid-driven cavity, N = 129, Re 3200 (Ghia, Ghia & Shin 1982, Tables I and II): KBC stays
/// finite, and after 100 lid passages its centrelines are within 0.05 of every tabulated point
/// (measured 0.022 / 0.020). The steady state, reached at 363 passages (`conduit validate
/// cavity --re 3200 --operator kbc`, 190 s), is closer still: 0.0144 / 0.0209. BGK diverges
/// within 300 steps.
#[test]
fn kbc_holds_the_re3200_cavity_within_005_of_ghia() {
    let kbc = cavity_3200(OperatorArg::Kbc, 100.0);
    assert!(kbc.stable, "{:?}", kbc.details["health_failure"]);
    let (du, dv) = (kbc.error["max_du_ghia"], kbc.error["max_dv_ghia"]);
    assert!(du < 0.05 && dv < 0.05, "du {du}, dv {dv}");
}

/// Why the alpha entropic operator stopped at the Re 3200 cavity's lid corner, and its cure.
/// Without the non-equilibrium entropy limiter (`entropy_limit = inf`) the top-right corner
/// node's non-equilibrium part grows within a few thousand steps until the node reaches Mach
/// 0.5 (the entropy equality gives alpha up to 2.5 there, past 2 / beta = 2.048, a negative
/// effective viscosity; capping alpha at 2 only delays it, the growth being BGK's at
/// tau = 0.512). With the cavity case's default limit, 2e-4 (Brownlee, Gorban & Levesley 2008:
/// the non-equilibrium part scaled back where Delta S / rho passes it; about 54 of the 16641
/// nodes per step, along the lid) it stays finite, and after 100 lid passages its centrelines are within 0.05 of
/// Ghia's (measured 0.024 / 0.016; at the steady state, 363 passages, 0.027 / 0.020).
#[test]
fn the_entropy_limiter_keeps_the_alpha_operator_at_the_re3200_cavity_lid() {
    let unlimited = cavity_3200_limited(OperatorArg::Entropic, 100.0, Some(f64::INFINITY));
    assert!(!unlimited.stable);
    let failure = &unlimited.details["health_failure"];
    assert_eq!(failure["cell"][1], 128, "{failure:?}");
    assert!(failure["step"].as_u64().unwrap() < 10_000, "{failure:?}");
    let ent = cavity_3200(OperatorArg::Entropic, 100.0);
    assert!(ent.stable, "{:?}", ent.details["health_failure"]);
    assert!(ent.details["entropic"]["entropy_limited"].as_u64().unwrap() > 0);
    let (du, dv) = (ent.error["max_du_ghia"], ent.error["max_dv_ghia"]);
    assert!(du < 0.05 && dv < 0.05, "du {du}, dv {dv}");
}
