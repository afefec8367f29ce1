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

/// Schaefer & Turek (1996) case 2D-1 with the command's defaults (20 cells per diameter, TRT,
/// quadratic interpolated walls, lattice peak inflow 0.01): cD and cL inside the published
/// bounds 5.57-5.59 and 0.0104-0.0110 (refdata/schaefer_turek_1996_2d1.csv; measured 5.5757 and
/// 0.01075).
#[test]
fn cylinder_2d1_with_its_defaults_lies_inside_the_published_bounds() {
    use conduit_app::validate::cylinder;
    let report = cylinder::execute(&cylinder::Args::default()).unwrap();
    assert_eq!(report.operator, "trt");
    assert!(report.passed && report.stable, "{:?}", report.error);
    let (cd, cl) = (report.error["cd"], report.error["cl"]);
    assert!((5.57..=5.59).contains(&cd), "cD {cd}");
    assert!((0.0104..=0.0110).contains(&cl), "cL {cl}");
}

/// Schaefer & Turek (1996) case 2D-2 at 20 cells per diameter (the default is 40, too slow for
/// this suite; docs/accuracy.md) and a lattice peak inflow of 0.015: the Strouhal number within
/// 1% of 0.30 and cD max within 1% of 3.23 (published bounds 0.295-0.305 and 3.22-3.24;
/// measured 0.3017 and 3.206). The lift's amplitude needs the finer grid: cL max 0.881 here
/// against 0.99-1.01, 0.988 at 40 cells.
#[test]
fn cylinder_2d2_sheds_at_the_published_frequency_at_20_cells() {
    use conduit_app::validate::cylinder::{self, CylinderCase};
    let report = cylinder::execute(&cylinder::Args {
        case: CylinderCase::Periodic,
        n: Some(20),
        u_peak: 0.015,
        ..cylinder::Args::default()
    })
    .unwrap();
    assert!(report.stable, "{:?}", report.error);
    let (st, cd) = (report.error["strouhal"], report.error["cd_max"]);
    assert!((st / 0.30 - 1.0).abs() < 0.01, "St {st}");
    assert!((cd / 3.23 - 1.0).abs() < 0.01, "cD max {cd}");
}

/// Schaefer & Turek (1996) case 2D-3 (the inflow one half sine over 8 s) with the command's
/// defaults but at 10 and 20 cells per diameter (the default 40 takes 160 s) converges towards
/// John's (2004, Int. J. Numer. Meth. Fluids 44:777) reference values cD max 2.950921575, cL max
/// 0.47795 and dp(8 s) -0.1116: each error falls at least by half when the grid is halved
/// (measured 10x, 5.4x and 5x), and the times of the largest drag and lift lie within 0.2 s of
/// 3.936 s and 5.693 s at 20 cells (measured 3.91 s and 5.72 s).
#[test]
fn cylinder_2d3_converges_towards_johns_reference() {
    use conduit_app::validate::cylinder::{self, CylinderCase};
    let run = |n: usize| {
        let report = cylinder::execute(&cylinder::Args {
            case: CylinderCase::Unsteady,
            n: Some(n),
            ..cylinder::Args::default()
        })
        .unwrap();
        assert!(
            report.stable,
            "n = {n}: {:?}",
            report.details["health_failure"]
        );
        report
    };
    let (coarse, fine) = (run(10), run(20));
    for (key, reference) in [
        ("cd_max", 2.950921575),
        ("cl_max", 0.47795),
        ("dp_end", -0.1116),
    ] {
        let (e10, e20) = (
            (coarse.error[key] - reference).abs(),
            (fine.error[key] - reference).abs(),
        );
        assert!(
            e20 <= 0.5 * e10,
            "{key}: error {e10} at 10 cells, {e20} at 20"
        );
    }
    let at = |key: &str| fine.details[key].as_f64().unwrap();
    assert!(
        (at("cd_max_time_s") - 3.93625).abs() < 0.2,
        "{}",
        at("cd_max_time_s")
    );
    assert!(
        (at("cl_max_time_s") - 5.693125).abs() < 0.2,
        "{}",
        at("cl_max_time_s")
    );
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
