//! Double periodic shear layer: a stability test for under-resolved, high-Reynolds flow.
//!
//! On an N x N periodic box (L = N), u = u0 tanh(kappa (y/L - 1/4)) for y <= L/2 and
//! u0 tanh(kappa (3/4 - y/L)) above, v = delta u0 sin(2 pi (x/L + 1/4)) (Minion & Brown 1997; the
//! entropic-LBM test of Karlin, Boesch & Chikatamarla 2014 and of lbmpy), kappa = 80, delta = 0.05,
//! u0 = 0.04, nu = u0 L / Re. The layers roll up into vortices; at high Re on a coarse grid BGK
//! diverges, a stable operator stays finite and loses a little kinetic energy. The case reports
//! `stable`, the step and cell of a divergence, the kinetic-energy ratio E(t) / E(0) at the end,
//! and the entropic alpha statistics.

use anyhow::Result;
use lbm_core::{Collision, Grid, Kernel, Lattice, Real, Simulation};
use serde_json::json;

use super::ranked::Ranked;
use super::{
    OperatorArgs, Stepper, blank_report, check_grid_memory_streaming, check_n, entropic_json,
    failure_json, run_checked,
};
use crate::dispatch::{
    Job, LatticeArg, OperatorArg, OperatorSpec, OperatorStats, PrecisionArg, dispatch_2d,
};
use crate::report::Report;

/// Reference cited in the report.
pub const REFERENCE: &str = "double periodic shear layer (Minion & Brown 1997, J. Comput. Phys. 138:734; entropic LBM stability: Karlin, Boesch & Chikatamarla 2014, Phys. Rev. E 90:031302); stable means no NaN, rho > 0, Ma < 0.5 throughout";

/// Shear-layer parameters.
#[derive(Clone, Debug)]
pub struct ShearLayer {
    /// Cells per side.
    pub n: usize,
    /// Reynolds number u0 L / nu.
    pub re: f64,
    /// Layer steepness kappa.
    pub kappa: f64,
    /// Perturbation amplitude delta.
    pub delta: f64,
    /// Velocity scale u0 (lattice units).
    pub u0: f64,
    /// Run length in convective times L / u0.
    pub periods: f64,
    /// Code path.
    pub kernel: Kernel,
    /// Two-lattice or in-place streaming.
    pub streaming: lbm_core::Streaming,
    /// The ranks the box is cut across (one slab each; the report is the same for any count).
    pub ranks: crate::ranks::Ranks,
}

impl ShearLayer {
    /// The relaxation time of this Reynolds number and grid.
    pub fn tau(&self) -> f64 {
        3.0 * self.u0 * self.n as f64 / self.re + 0.5
    }

    /// Steps of the run.
    pub fn steps(&self) -> u64 {
        (self.periods * self.n as f64 / self.u0).round() as u64
    }

    /// The initial velocity at node (x, y).
    pub fn velocity(&self, x: usize, y: usize) -> [f64; 2] {
        let l = self.n as f64;
        let (xs, ys) = (x as f64 / l, y as f64 / l);
        let u = if ys <= 0.5 {
            self.u0 * (self.kappa * (ys - 0.25)).tanh()
        } else {
            self.u0 * (self.kappa * (0.75 - ys)).tanh()
        };
        let v = self.delta * self.u0 * (2.0 * std::f64::consts::PI * (xs + 0.25)).sin();
        [u, v]
    }
}

/// Kinetic energy sum_x rho u^2 / 2 over the grid.
fn kinetic_energy<L: Lattice, T: Real, C: Collision<L, T>>(
    sim: &Simulation<L, T, C, lbm_core::NoForce, lbm_core::Periodic>,
) -> f64 {
    let g = *sim.grid();
    let mut e = 0.0;
    for y in 0..g.ny() {
        for x in 0..g.nx() {
            let (rho, u) = sim.macroscopic(x, y, 0);
            e += 0.5 * rho.f64() * (u[0].f64().powi(2) + u[1].f64().powi(2));
        }
    }
    e
}

impl ShearLayer {
    /// Runs with the precision and operator chosen at run time, on D2Q9 (a plain function:
    /// its instantiations are compiled once, in this crate).
    pub fn run_with(self, precision: PrecisionArg, spec: OperatorSpec) -> Result<Report> {
        crate::dispatch::dispatch_2d(precision, spec, self)
    }
}

impl Job for ShearLayer {
    type Output = Report;

    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats>(
        self,
        collision: C,
    ) -> Result<Report> {
        anyhow::ensure!(L::D == 2, "the shear-layer case runs on d2q9");
        let n = self.n;
        let mut sim = Simulation::new(Grid::new_2d(n, n)?, collision)
            .with_kernel(self.kernel)
            .with_streaming(self.streaming);
        sim.populations_mut().fill_equilibrium(|x, y, _| {
            let [u, v] = self.velocity(x, y);
            (T::one(), [T::c(u), T::c(v), T::zero()])
        });
        let sides = lbm_boundaries::DomainSides::periodic();
        let mut sim = Ranked::new(sim, &sides, &self.ranks)?;
        let e0 = kinetic_energy(&sim);
        let _ = sim.take_entropic_stats();
        let steps = self.steps();
        let timed = run_checked(&mut sim, steps, None);
        sim.sync();
        let stable = timed.failure.is_none();
        let ratio = if stable {
            kinetic_energy(&sim) / e0
        } else {
            f64::NAN
        };
        let mut report = blank_report("shear-layer", "d2q9", n, REFERENCE);
        report.steps = timed.steps;
        report.wall_seconds = timed.wall_seconds;
        report.mlups = (n * n) as f64 * timed.steps as f64 / timed.wall_seconds.max(1e-12) / 1e6;
        report.stable = stable;
        report.error.insert("kinetic_energy_ratio".into(), ratio);
        // A stable run loses energy to viscosity (and, entropic, to alpha < 2) but never gains it.
        report
            .tolerance
            .insert("kinetic_energy_ratio_min".into(), 0.9);
        report
            .tolerance
            .insert("kinetic_energy_ratio_max".into(), 1.0);
        let mut details = json!({
            "re": self.re, "tau": self.tau(), "kappa": self.kappa, "delta": self.delta,
            "u0": self.u0, "periods": self.periods, "steps_planned": steps,
            "diverged_at_step": timed.failure.as_ref().map(|e| e.step),
            "health_failure": timed.failure.as_ref().map(|e| failure_json(e, sim.collision().name())),
        });
        if let Some(stats) = entropic_json(&sim, timed.steps, (n * n) as u64) {
            details["entropic"] = stats;
        }
        report.details = details;
        Ok(report)
    }
}

/// `validate shear-layer` options.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Cells per side.
    #[arg(long, default_value_t = 64, value_parser = super::count, allow_negative_numbers = true)]
    pub n: usize,
    /// Reynolds number u0 N / nu.
    #[arg(long, default_value_t = 30000.0, allow_negative_numbers = true)]
    pub re: f64,
    /// Run length in convective times N / u0.
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true)]
    pub periods: f64,
    /// Shear-layer steepness kappa.
    #[arg(long, default_value_t = 80.0, allow_negative_numbers = true)]
    pub kappa: f64,
    /// Transverse perturbation amplitude delta.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub delta: f64,
    /// Velocity scale u0, lattice units.
    #[arg(long, default_value_t = 0.04, allow_negative_numbers = true)]
    pub u0: f64,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

impl Default for Args {
    /// The command's own defaults.
    fn default() -> Self {
        Self {
            n: 64,
            re: 30000.0,
            periods: 4.0,
            kappa: 80.0,
            delta: 0.05,
            u0: 0.04,
            op: OperatorArgs::default(),
        }
    }
}

/// `conduit validate shear-layer`.
pub fn execute(a: &Args) -> Result<Report> {
    // The case tests stabilisation: its default is KBC (BGK and TRT diverge here; see --operator).
    let op = a.op.with_default(OperatorArg::Kbc);
    check_n("--n", a.n, 4, "cells per side")?;
    check_grid_memory_streaming(
        "--n",
        (a.n as u128) * (a.n as u128),
        LatticeArg::D2q9,
        op.precision,
        op.streaming,
    )?;
    let positive = |name: &str, v: f64| -> Result<()> {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            anyhow::bail!("--{name} = {v} is out of range: a finite value > 0")
        }
    };
    positive("re", a.re)?;
    positive("periods", a.periods)?;
    positive("kappa", a.kappa)?;
    if !(a.u0 > 0.0 && a.u0 < 0.3) {
        anyhow::bail!("--u0 = {} is out of range: 0 < u0 < 0.3 (Mach < 0.5)", a.u0);
    }
    if !(a.delta >= 0.0 && a.delta < 1.0) {
        anyhow::bail!("--delta = {} is out of range: 0 <= delta < 1", a.delta);
    }
    let job = ShearLayer {
        n: a.n,
        re: a.re,
        kappa: a.kappa,
        delta: a.delta,
        u0: a.u0,
        periods: a.periods,
        kernel: op.kernel.into(),
        streaming: op.streaming.into(),
        ranks: crate::ranks::Ranks::world(),
    };
    let ranks = job.ranks.count();
    let sp = op.spec(
        job.tau(),
        "--re with --n and --u0 (lower --re or refine the grid)",
    )?;
    let mut report = op.finish(dispatch_2d(op.precision, sp, job)?, LatticeArg::D2q9)?;
    report.details["ranks"] = ranks.into();
    Ok(report)
}
