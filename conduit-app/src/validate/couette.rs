//! Plane Couette flow: resting bottom wall, top wall moving at U, periodic along x.
//!
//! Analytical steady profile u(y) = U y / H with the halfway walls at y = 0 and y = H = n (nodes at
//! j + 1/2). A linear profile has no curvature, so halfway bounce-back with Ladd's moving-wall term
//! reproduces it to round-off for any tau (e.g. Krueger et al., The Lattice Boltzmann Method, 2017,
//! sec. 5.3).

use anyhow::Result;
use lbm_boundaries::{DomainSides, Face};
use lbm_core::{Collision, Grid, Kernel, Lattice, Real, Simulation};
use serde_json::json;

use super::ranked::Ranked;
use super::{
    OperatorArgs, blank_report, check_grid_memory_streaming, check_n, relative_l2, run_to_steady,
};
use crate::dispatch::{Job, LatticeArg, OperatorSpec, OperatorStats, PrecisionArg, dispatch_2d};
use crate::report::Report;

/// Reference cited in the report.
pub const REFERENCE: &str = "analytical Couette profile u = U y / H; halfway bounce-back with Ladd (1994) moving-wall correction";
/// Wall velocity, lattice units.
pub const U_WALL: f64 = 0.05;
/// Cells along the periodic direction.
pub const NX: usize = 16;

/// One Couette run with channel width `n`.
pub struct Couette {
    /// Channel width in cells.
    pub n: usize,
    /// Code path.
    pub kernel: Kernel,
    /// Two-lattice or in-place streaming.
    pub streaming: lbm_core::Streaming,
    /// The ranks the channel is cut across (one slab each; the report is the same for any count).
    pub ranks: crate::ranks::Ranks,
}

impl Couette {
    /// Runs with the precision and operator chosen at run time, on D2Q9 (a plain function:
    /// its instantiations are compiled once, in this crate).
    pub fn run_with(self, precision: PrecisionArg, spec: OperatorSpec) -> Result<Report> {
        crate::dispatch::dispatch_2d(precision, spec, self)
    }
}

impl Job for Couette {
    type Output = Report;

    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats>(
        self,
        collision: C,
    ) -> Result<Report> {
        anyhow::ensure!(L::D == 2, "the Couette case runs on d2q9");
        let h = self.n;
        let tau = collision.relaxation_time().f64();
        let nu = (tau - 0.5) / 3.0;
        let sides = DomainSides::periodic()
            .with_wall(Face::YMin, [T::zero(); 3])
            .with_wall(Face::YMax, [T::c(U_WALL), T::zero(), T::zero()]);
        let sim = Simulation::new(Grid::new_2d(NX, h)?, collision)
            .with_halo(sides.clone())
            .with_kernel(self.kernel)
            .with_streaming(self.streaming);
        let mut sim = Ranked::new(sim, &sides, &self.ranks)?;
        let profile = |sim: &Ranked<L, T, C, DomainSides<T>, T>| -> Vec<f64> {
            (0..h)
                .map(|y| sim.macroscopic(NX / 2, y, 0).1[0].f64())
                .collect()
        };
        let analytic: Vec<f64> = (0..h)
            .map(|j| U_WALL * (j as f64 + 0.5) / h as f64)
            .collect();
        let max_steps =
            ((60.0 * (h * h) as f64 / (nu * std::f64::consts::PI.powi(2))) as u64).max(1000);
        let steady = run_to_steady(
            &mut sim,
            profile,
            100,
            super::poiseuille::steady_tolerance::<T>(),
            max_steps,
            None,
        );
        let mut report = blank_report("couette", "d2q9", h, REFERENCE);
        report.steps = steady.steps;
        report.wall_seconds = steady.wall_seconds;
        report.mlups = (NX * h) as f64 * steady.steps as f64 / steady.wall_seconds.max(1e-12) / 1e6;
        report.stable = steady.failure.is_none();
        let l2 = if report.stable {
            relative_l2(&steady.probe, &analytic)
        } else {
            f64::NAN
        };
        report.error.insert("l2_velocity".into(), l2);
        report
            .error
            .insert("steady_residual".into(), steady.residual);
        report.tolerance.insert("l2_velocity".into(), 1e-6);
        report.details =
            json!({ "u_wall": U_WALL, "nx": NX, "tau": tau, "health_failure": steady.failure });
        Ok(report)
    }
}

/// Default channel width in cells.
pub const DEFAULT_N: usize = 32;
/// Default relaxation time.
pub const DEFAULT_TAU: f64 = 0.8;

/// `validate couette` options.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Channel width in cells.
    #[arg(long, default_value_t = DEFAULT_N, value_parser = super::count, allow_negative_numbers = true)]
    pub n: usize,
    /// Relaxation time (> 0.5).
    #[arg(long, default_value_t = DEFAULT_TAU, allow_negative_numbers = true)]
    pub tau: f64,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

/// `conduit validate couette`.
pub fn execute(a: &Args) -> Result<Report> {
    check_n("--n", a.n, 4, "cells across the channel")?;
    check_grid_memory_streaming(
        "--n",
        (a.n as u128) * NX as u128,
        LatticeArg::D2q9,
        a.op.precision,
        a.op.streaming,
    )?;
    let sp = a.op.spec(a.tau, "--tau")?;
    let job = Couette {
        n: a.n,
        kernel: a.op.kernel.into(),
        streaming: a.op.streaming.into(),
        ranks: crate::ranks::Ranks::world(),
    };
    let ranks = job.ranks.count();
    let mut report =
        a.op.finish(dispatch_2d(a.op.precision, sp, job)?, LatticeArg::D2q9)?;
    report.details["ranks"] = ranks.into();
    Ok(report)
}
