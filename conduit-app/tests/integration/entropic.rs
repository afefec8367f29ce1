//! Entropic operator through the `conduit validate` cases: identical to BGK where no node passes
//! the threshold, second order on a smooth flow otherwise, and stable where BGK diverges.

use conduit_app::dispatch::{LatticeArg, OperatorArg, OperatorSpec, PrecisionArg};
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
        out: None,
        u_lid: 0.05,
        steps: Some(1000),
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
/// shear layer): finite where BGK diverges, at Re 30000 and 1e5, E/E0 in (0.9, 1.0] (measured
/// 0.956 and 0.972). (The lbmpy cavity at omega 1.9999 is beyond it: the lid corner diverges at
/// step 850, where the alpha operator's positivity rule holds.)
#[test]
fn kbc_survives_the_shear_layer() {
    for re in [30_000.0, 100_000.0] {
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
