//! Helpers shared by the conduit-app integration tests.

#![allow(dead_code)]

use conduit_app::dispatch::{OperatorArg, OperatorSpec, PrecisionArg, StorageArg};
use conduit_app::ranks::Ranks;
use conduit_app::report::Report;
use conduit_app::validate::cavity::{self, Cavity};
use lbm_core::Kernel;

/// Operator parameters with the default TRT magic 3/16.
pub fn spec(operator: OperatorArg, tau: f64) -> OperatorSpec {
    OperatorSpec::new(operator, tau)
}

/// The N = 129 BGK f64 cavity at Reynolds number `re`, as `conduit validate cavity` runs it.
pub fn cavity_report(re: f64) -> Report {
    (Cavity {
        n: 129,
        re,
        kernel: Kernel::Simd,
        streaming: Default::default(),
        out: None,
        u_lid: cavity::U_LID,
        steps: None,
        max_steps: None,
        storage: StorageArg::F64,
        ranks: Ranks::one(),
    })
    .run_with(
        PrecisionArg::F64,
        spec(OperatorArg::Bgk, cavity::tau_for(re, 129)),
    )
    .unwrap()
}
