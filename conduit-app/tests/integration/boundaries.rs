//! Boundary-condition validation through the same code the `conduit validate` cases run.

use crate::common;

use common::{cavity_report, spec};
use conduit_app::dispatch::{OperatorArg, PrecisionArg};
use conduit_app::validate::couette::Couette;
use conduit_app::validate::poiseuille::{self, Drive, Poiseuille};
use lbm_core::Kernel;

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
        let report = (Couette {
            n: 32,
            kernel: Kernel::Simd,
            streaming: Default::default(),
            ranks: conduit_app::ranks::Ranks::one(),
        })
        .run_with(PrecisionArg::F64, spec(op, tau))
        .unwrap();
        let l2 = report.error["l2_velocity"];
        assert!(l2 < 1e-6, "{op:?} tau {tau}: {l2}");
    }
}

/// Pressure-driven Poiseuille between Zou-He density sides and halfway walls at Lambda = 3/16: the
/// profile is the analytical one for the realised pressure gradient to within 1e-6 relative L2 at
/// N = 32 (measured 2.0e-7 BGK, 2.3e-7 TRT), and that gradient is within 1e-4 of the prescribed
/// (rho_in - rho_out) / (nx - 1) (measured 6.5e-6). Analytical solution: u = G y (H - y) / (2 nu),
/// G = -dp/dx (Zou & He 1997, Phys. Fluids 9:1591, section IV).
#[test]
fn zou_he_pressure_poiseuille_matches_the_profile() {
    for (op, tau) in [
        (OperatorArg::Bgk, poiseuille::exact_tau()),
        (OperatorArg::Trt, 0.8),
    ] {
        let run = (Poiseuille {
            n: 32,
            kernel: Kernel::Simd,
            streaming: Default::default(),
            drive: Drive::Pressure,
        })
        .run_with(PrecisionArg::F64, spec(op, tau))
        .unwrap();
        assert!(run.failure.is_none());
        let realised = run.l2_velocity_realised_gradient.unwrap();
        assert!(realised < 1e-6, "{op:?}: {realised}");
        let defect = run.pressure_gradient_defect.unwrap();
        assert!(defect.abs() < 1e-4, "{op:?}: gradient defect {defect}");
        // Against the prescribed drop the profile is off by about that defect, no more.
        let nominal = run.l2_velocity;
        assert!(
            nominal < 2.0 * defect.abs() + 1e-6,
            "{op:?}: nominal {nominal}"
        );
    }
}

/// Lid-driven cavity at Re 100, N = 129: centreline velocities within 0.02 of Ghia, Ghia & Shin
/// (1982), Tables I and II (measured: 5.3e-3 and 7.1e-3).
#[test]
fn cavity_re100_matches_ghia() {
    let report = cavity_report(100.0);
    assert!(report.stable);
    let (du, dv) = (report.error["max_du_ghia"], report.error["max_dv_ghia"]);
    assert!(du <= 0.02 && dv <= 0.02, "du {du}, dv {dv}");
}

/// Schaefer & Turek (1996) case 2D-1 at 20 cells per diameter, interpolated bounce-back on the
/// cylinder: cD within [5.50, 5.65] (published bounds 5.57-5.59; measured 5.639) and cL within the
/// published bounds 0.0104-0.0110 (measured 0.01079).
#[test]
fn cylinder_2d1_drag_and_lift() {
    use conduit_app::validate::cylinder::{self, Cylinder, CylinderCase};
    let n = 20;
    let u_peak = cylinder::U_PEAK;
    let report = (Cylinder {
        case: CylinderCase::Steady,
        n,
        kernel: Kernel::Simd,
        streaming: Default::default(),
        wall: lbm_boundaries::WallRule::Interpolated,
        u_peak,
        out: None,
    })
    .run_with(
        PrecisionArg::F64,
        spec(
            OperatorArg::Bgk,
            cylinder::tau_for(CylinderCase::Steady, n, u_peak),
        ),
    )
    .unwrap();
    assert!(report.stable);
    let (cd, cl) = (report.error["cd"], report.error["cl"]);
    assert!((5.50..=5.65).contains(&cd), "cD {cd}");
    assert!((0.0104..=0.0110).contains(&cl), "cL {cl}");
}

/// Schaefer & Turek (1996) case 2D-2 with the command's own defaults (TRT, 20 cells per
/// diameter, interpolated bounce-back): it passes, the Strouhal number lies within 2% of 0.30
/// and cL max within 3% of 1.0 (published bounds 0.295-0.305 and 0.99-1.01; measured 0.2998 and
/// 1.008). With BGK, the former default, it diverges within 250 steps.
#[test]
fn cylinder_2d2_passes_with_its_defaults() {
    use conduit_app::validate::cylinder::{self, CylinderCase};
    let report = cylinder::execute(&cylinder::Args {
        case: CylinderCase::Periodic,
        ..cylinder::Args::default()
    })
    .unwrap();
    assert_eq!(report.operator, "trt");
    assert!(report.passed && report.stable, "{:?}", report.error);
    let (st, cl) = (report.error["strouhal"], report.error["cl_max"]);
    assert!((st / 0.30 - 1.0).abs() < 0.02, "St {st}");
    assert!((cl - 1.0).abs() < 0.03, "cL max {cl}");
}

/// Lid-driven cavity at Re 1000, N = 129: within 0.03 of Ghia, Ghia & Shin (1982), the
/// command's tolerance, and within 0.01 since the diagonal link through each lid corner bounces
/// back at the mean of the two walls' velocities (measured: du 0.0067, dv 0.0077; with the lid's
/// velocity on that link, before, 0.0122 and 0.0094).
#[test]
fn cavity_re1000_matches_ghia() {
    let report = cavity_report(1000.0);
    assert!(
        report.stable && report.error["steady_ratio"] <= 1.0,
        "{:?}",
        report.error
    );
    let (du, dv) = (report.error["max_du_ghia"], report.error["max_dv_ghia"]);
    assert!(du <= 0.01 && dv <= 0.01, "du {du}, dv {dv}");
}
