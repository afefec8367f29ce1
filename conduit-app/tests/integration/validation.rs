//! Physics validation of the core kernel through the same code the `conduit` command runs.

use crate::common;

use common::spec;
use conduit_app::dispatch::{LatticeArg, OperatorArg, PrecisionArg, StorageArg};
use conduit_app::ranks::Ranks;
use conduit_app::report::observed_order;
use conduit_app::validate::poiseuille::{self, Drive, Poiseuille};
use conduit_app::validate::taylor_green::{CONVERGENCE_NS, TaylorGreen};
use lbm_core::Kernel;

/// Taylor-Green vortex, diffusive scaling: second-order convergence of the relative L2 velocity
/// error (refdata/lbm_analytical_and_accuracy.csv: 1.964e-2, 4.848e-3, 1.218e-3 at N = 16, 32, 64
/// for BGK, tau = 0.8, computed independently).
#[test]
fn taylor_green_is_second_order_for_bgk_and_trt() {
    for op in [OperatorArg::Bgk, OperatorArg::Trt] {
        let errs: Vec<f64> = CONVERGENCE_NS
            .iter()
            .map(|&n| {
                let job = TaylorGreen {
                    n,
                    kernel: Kernel::Simd,
                    streaming: Default::default(),
                    steps: None,
                    storage: StorageArg::F64,
                    ranks: Ranks::one(),
                };
                (job)
                    .run_with(LatticeArg::D2q9, PrecisionArg::F64, spec(op, 0.8))
                    .unwrap()
                    .l2_velocity
            })
            .collect();
        let order = observed_order(&CONVERGENCE_NS, &errs);
        assert!(
            (1.9..=2.1).contains(&order),
            "{op:?}: order {order}, errors {errs:?}"
        );
        if op == OperatorArg::Bgk {
            // The independent numpy run of the reference table, to 1%.
            for (e, r) in errs.iter().zip([1.964e-2, 4.848e-3, 1.218e-3]) {
                assert!((e / r - 1.0).abs() < 0.01, "error {e} vs reference {r}");
            }
        }
    }
}

/// Storage precision costs what it rounds: the Taylor-Green vortex at N = 32 (BGK, tau 0.8)
/// keeps its error against the analytical solution (refdata 4.848e-3) when its populations are
/// stored in f32 under f64 compute (to 1e-4 of the f64 error; measured 3.4e-6) and in IEEE half
/// precision shifted by their weights under f32 compute (to 5%; measured 0.4%).
#[test]
fn taylor_green_keeps_its_error_in_reduced_storage() {
    let run = |precision, storage| {
        let job = TaylorGreen {
            n: 32,
            kernel: Kernel::Simd,
            streaming: Default::default(),
            steps: None,
            storage,
            ranks: Ranks::one(),
        };
        job.run_with(LatticeArg::D2q9, precision, spec(OperatorArg::Bgk, 0.8))
            .unwrap()
            .l2_velocity
    };
    let reference = 4.848e-3;
    let exact = run(PrecisionArg::F64, StorageArg::F64);
    assert!((exact / reference - 1.0).abs() < 0.01, "f64: {exact}");
    let single = run(PrecisionArg::F64, StorageArg::F32);
    assert!(
        (single / exact - 1.0).abs() < 1e-4,
        "f32 storage: {single} vs {exact}"
    );
    let half = run(PrecisionArg::F32, StorageArg::F16);
    assert!((half / reference - 1.0).abs() < 0.05, "f16 storage: {half}");
}

/// D3Q19 (and D3Q27) carry the plane vortex at the analytical decay rate 2 nu k^2, within 2% at N = 32.
#[test]
fn three_d_lattices_decay_at_the_analytical_rate() {
    for lattice in [LatticeArg::D3q19, LatticeArg::D3q27] {
        let job = TaylorGreen {
            n: 32,
            kernel: Kernel::Simd,
            streaming: Default::default(),
            steps: None,
            storage: StorageArg::F64,
            ranks: Ranks::one(),
        };
        let run = (job)
            .run_with(lattice, PrecisionArg::F64, spec(OperatorArg::Bgk, 0.8))
            .unwrap();
        assert!(
            (run.decay_rate_ratio - 1.0).abs() < 0.02,
            "{lattice:?}: ratio {}",
            run.decay_rate_ratio
        );
        assert!(run.l2_velocity < 0.01);
    }
}

/// Halfway bounce-back Poiseuille is exact at Lambda = 3/16: BGK at tau = 1/2 + sqrt(3/16), TRT with
/// magic 3/16 at any tau (Ginzburg & d'Humieres 2003; refdata: relL2 1.6e-12 at N = 8).
#[test]
fn poiseuille_is_exact_at_magic_three_sixteenths() {
    let bgk = (Poiseuille {
        n: 16,
        kernel: Kernel::Simd,
        streaming: Default::default(),
        drive: Drive::Body,
    })
    .run_with(
        PrecisionArg::F64,
        spec(OperatorArg::Bgk, poiseuille::exact_tau()),
    )
    .unwrap();
    assert!(bgk.l2_velocity < 1e-10, "BGK: {}", bgk.l2_velocity);
    let trt = (Poiseuille {
        n: 16,
        kernel: Kernel::Scalar,
        streaming: Default::default(),
        drive: Drive::Body,
    })
    .run_with(PrecisionArg::F64, spec(OperatorArg::Trt, 0.7))
    .unwrap();
    assert!(trt.l2_velocity < 1e-10, "TRT: {}", trt.l2_velocity);
}

/// Away from Lambda = 3/16 the wall slip (F/nu)(16 Lambda - 3)/24 makes the error second order.
#[test]
fn poiseuille_is_second_order_elsewhere() {
    for tau in [0.6, 1.2] {
        let ns = [8, 16, 32];
        let errs: Vec<f64> = ns
            .iter()
            .map(|&n| {
                (Poiseuille {
                    n,
                    kernel: Kernel::Simd,
                    streaming: Default::default(),
                    drive: Drive::Body,
                })
                .run_with(PrecisionArg::F64, spec(OperatorArg::Bgk, tau))
                .unwrap()
                .l2_velocity
            })
            .collect();
        let order = observed_order(&ns, &errs);
        assert!(
            (1.9..=2.1).contains(&order),
            "tau {tau}: order {order}, errors {errs:?}"
        );
        // The slip predicted by the refdata formula, turned into a relative L2 error.
        let n = 32.0;
        let nu = (tau - 0.5) / 3.0;
        let force = 8.0 * nu * poiseuille::U_MAX / (n * n);
        let slip = force / nu * (16.0 * (tau - 0.5f64).powi(2) - 3.0) / 24.0;
        let norm: f64 = (0..32)
            .map(|j| {
                let y = j as f64 + 0.5;
                (force / (2.0 * nu) * y * (n - y)).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        let predicted = slip.abs() * (32.0f64).sqrt() / norm;
        assert!(
            (errs[2] / predicted - 1.0).abs() < 0.01,
            "tau {tau}: {} vs predicted {predicted}",
            errs[2]
        );
    }
}
