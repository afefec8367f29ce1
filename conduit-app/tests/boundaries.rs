//! Boundary-condition validation through the same code the `conduit validate` cases run.

use conduit_app::dispatch::{LatticeArg, OperatorArg, OperatorSpec, PrecisionArg, dispatch};
use conduit_app::validate::cavity::{self, Cavity};
use conduit_app::validate::couette::Couette;
use lbm_core::Kernel;

fn spec(operator: OperatorArg, tau: f64) -> OperatorSpec {
    OperatorSpec {
        operator,
        tau,
        magic: 3.0 / 16.0,
    }
}

/// Plane Couette flow: the linear profile u = U y / H is reproduced by halfway bounce-back with the
/// moving-wall term to well within 1e-6 relative L2 at N = 32, for BGK and TRT at several tau
/// (analytical solution; no curvature, so no discretisation error).
#[test]
fn couette_matches_the_linear_profile() {
    for (op, tau) in [
        (OperatorArg::Bgk, 0.8),
        (OperatorArg::Bgk, 0.55),
        (OperatorArg::Trt, 1.3),
    ] {
        let report = dispatch(
            LatticeArg::D2q9,
            PrecisionArg::F64,
            spec(op, tau),
            Couette {
                n: 32,
                kernel: Kernel::Simd,
            },
        )
        .unwrap();
        let l2 = report.error["l2_velocity"];
        assert!(l2 < 1e-6, "{op:?} tau {tau}: {l2}");
    }
}

/// Lid-driven cavity at Re 100, N = 129: centreline velocities within 0.02 of Ghia, Ghia & Shin
/// (1982), Tables I and II (measured: 5.2e-3 and 6.0e-3).
#[test]
fn cavity_re100_matches_ghia() {
    let re = 100.0;
    let report = dispatch(
        LatticeArg::D2q9,
        PrecisionArg::F64,
        spec(OperatorArg::Bgk, cavity::tau_for(re, 129)),
        Cavity {
            n: 129,
            re,
            kernel: Kernel::Simd,
            out: None,
        },
    )
    .unwrap();
    assert!(report.stable);
    let (du, dv) = (report.error["max_du_ghia"], report.error["max_dv_ghia"]);
    assert!(du <= 0.02 && dv <= 0.02, "du {du}, dv {dv}");
}
