//! Decaying Taylor-Green vortex against its analytical solution.
//!
//! u = -U0 cos(kx) sin(ky) exp(-2 nu k^2 t), v = U0 sin(kx) cos(ky) exp(-2 nu k^2 t),
//! p = p0 - rho U0^2 / 4 (cos 2kx + cos 2ky) exp(-4 nu k^2 t) (Taylor & Green 1937; see
//! `shared/refdata/lbm_analytical_and_accuracy.csv`). Diffusive scaling: U0 = 0.04 * 32 / N at fixed
//! tau, so the physical time t = 1 / (2 nu k^2) (one e-folding of the velocity) takes N^2 / (8 pi^2 nu)
//! steps and the error falls as N^-2. On 3D lattices the vortex lies in the x-y plane of an N^3
//! periodic box (uniform in z), which the 3D equations admit unchanged.

use anyhow::{Result, bail};
use lbm_core::{Collision, Grid, Kernel, Lattice, Real, Simulation};
use serde_json::json;

use super::Stepper;
use super::ranked::Ranked;
use super::{
    OperatorArgs, blank_report, check_grid_memory_streaming, check_n, entropic_json, failure_json,
    run_checked,
};
use crate::dispatch::{
    Job, LatticeArg, OperatorSpec, OperatorStats, PrecisionArg, StorageArg, dispatch,
};
use crate::report::{Report, expect_second_order};

/// Reference cited in the reports.
pub const REFERENCE: &str = "analytical decaying Taylor-Green vortex (Taylor & Green 1937), u ~ exp(-2 nu k^2 t); expected second-order convergence in diffusive scaling (refdata/lbm_analytical_and_accuracy.csv)";

/// Resolutions of `--convergence`.
pub const CONVERGENCE_NS: [usize; 4] = [16, 32, 64, 128];

/// Result of one Taylor-Green run.
#[derive(Clone, Debug)]
pub struct TgRun {
    /// Resolution.
    pub n: usize,
    /// Steps run.
    pub steps: u64,
    /// Stepping time.
    pub wall_seconds: f64,
    /// Relative L2 velocity error at the final time.
    pub l2_velocity: f64,
    /// Measured decay rate of the velocity amplitude divided by 2 nu k^2.
    pub decay_rate_ratio: f64,
    /// Health failure, if the run diverged.
    pub failure: Option<serde_json::Value>,
    /// Entropic operator: its alpha statistics over the run (None for BGK and TRT).
    pub entropic: Option<serde_json::Value>,
}

/// One Taylor-Green run at resolution `n`.
pub struct TaylorGreen {
    /// Resolution.
    pub n: usize,
    /// Code path.
    pub kernel: Kernel,
    /// Two-lattice or in-place streaming.
    pub streaming: lbm_core::Streaming,
    /// Run this many steps instead of one e-folding time of the velocity (which takes
    /// N^2 / (8 pi^2 nu) steps: millions close to tau = 1/2).
    pub steps: Option<u64>,
    /// What the populations are stored in (at most the compute precision).
    pub storage: StorageArg,
    /// The ranks the box is cut across (one slab each; the report is the same for any count).
    pub ranks: crate::ranks::Ranks,
}

/// The analytical vortex at `(x, y)` and time `t` on an `n`-cell period: density and (u, v).
fn analytic(n: usize, nu: f64, x: usize, y: usize, t: f64) -> (f64, [f64; 2]) {
    let k = 2.0 * std::f64::consts::PI / n as f64;
    let u0 = 0.04 * 32.0 / n as f64;
    let (x, y) = (x as f64 * k, y as f64 * k);
    let decay = (-2.0 * nu * k * k * t).exp();
    let rho = 1.0 - 3.0 * u0 * u0 / 4.0 * ((2.0 * x).cos() + (2.0 * y).cos()) * decay * decay;
    (
        rho,
        [
            -u0 * x.cos() * y.sin() * decay,
            u0 * x.sin() * y.cos() * decay,
        ],
    )
}

impl TaylorGreen {
    /// Runs with the lattice, precision and operator chosen at run time (a plain function: its
    /// instantiations are compiled once, in this crate).
    pub fn run_with(
        self,
        lattice: LatticeArg,
        precision: PrecisionArg,
        spec: OperatorSpec,
    ) -> Result<TgRun> {
        crate::dispatch::dispatch(lattice, precision, spec, self)
    }
}

impl Job for TaylorGreen {
    type Output = TgRun;

    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats>(
        self,
        collision: C,
    ) -> Result<TgRun> {
        let n = self.n;
        let tau = collision.relaxation_time().f64();
        let nu = (tau - 0.5) / 3.0;
        let grid = Grid::cube(L::D, n)?;
        let mut sim = Simulation::new(grid, collision)
            .with_kernel(self.kernel)
            .with_streaming(self.streaming);
        sim.populations_mut().fill_equilibrium(|x, y, _| {
            let (rho, [u, v]) = analytic(n, nu, x, y, 0.0);
            (T::c(rho), [T::c(u), T::c(v), T::zero()])
        });
        let storage = self.storage;
        storage.run(StoredVortex { tg: self, sim })?
    }
}

/// The vortex run once its populations are set, for any storage.
struct StoredVortex<L: Lattice, T: Real, C> {
    tg: TaylorGreen,
    sim: Simulation<L, T, C>,
}

impl<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats> lbm_core::StorageJob<T>
    for StoredVortex<L, T, C>
{
    type Output = Result<TgRun>;

    fn run<S: lbm_core::Stored<T>>(self) -> Result<TgRun> {
        let n = self.tg.n;
        let sides = lbm_boundaries::DomainSides::periodic();
        let mut sim = Ranked::new(self.sim.with_storage::<S>(), &sides, &self.tg.ranks)?;
        let nu = (sim.collision().relaxation_time().f64() - 0.5) / 3.0;
        let k = 2.0 * std::f64::consts::PI / n as f64;
        let energy = |sim: &Simulation<L, T, C, lbm_core::NoForce, lbm_core::Periodic, S>| -> f64 {
            let g = *sim.grid();
            let mut e = 0.0;
            for z in 0..g.nz() {
                for y in 0..g.ny() {
                    for x in 0..g.nx() {
                        let (_, u) = sim.macroscopic(x, y, z);
                        e += u.iter().map(|c| c.f64() * c.f64()).sum::<f64>();
                    }
                }
            }
            e
        };
        let e0 = energy(&sim);
        let _ = sim.take_entropic_stats();
        let steps = self
            .tg
            .steps
            .unwrap_or_else(|| (1.0 / (2.0 * nu * k * k)).round() as u64);
        let timed = run_checked(&mut sim, steps, None);
        sim.sync();
        let t = timed.steps as f64;
        let g = *sim.grid();
        let (mut num, mut den) = (0.0, 0.0);
        for z in 0..g.nz() {
            for y in 0..g.ny() {
                for x in 0..g.nx() {
                    let (_, u) = sim.macroscopic(x, y, z);
                    let (_, ua) = analytic(n, nu, x, y, t);
                    let ua = [ua[0], ua[1], 0.0];
                    for a in 0..3 {
                        num += (u[a].f64() - ua[a]).powi(2);
                        den += ua[a] * ua[a];
                    }
                }
            }
        }
        let e1 = energy(&sim);
        // Amplitude decays at half the energy's rate.
        let measured_rate = -(e1 / e0).ln() / (2.0 * t);
        Ok(TgRun {
            n,
            steps: timed.steps,
            wall_seconds: timed.wall_seconds,
            l2_velocity: if timed.failure.is_some() {
                f64::NAN
            } else {
                (num / den).sqrt()
            },
            decay_rate_ratio: if timed.failure.is_some() {
                f64::NAN
            } else {
                measured_rate / (2.0 * nu * k * k)
            },
            failure: timed
                .failure
                .as_ref()
                .map(|e| failure_json(e, sim.collision().name())),
            entropic: entropic_json(&sim, timed.steps, g.cells() as u64),
        })
    }
}

/// Builds the report of one run or of a convergence series.
pub fn report(runs: &[TgRun], convergence: bool, dim_cells: impl Fn(usize) -> f64) -> Report {
    let stable = runs.iter().all(|r| r.failure.is_none());
    let steps: u64 = runs.iter().map(|r| r.steps).sum();
    let wall: f64 = runs.iter().map(|r| r.wall_seconds).sum();
    let updates: f64 = runs.iter().map(|r| dim_cells(r.n) * r.steps as f64).sum();
    let last = runs.last().expect("at least one run");
    let mut error = std::collections::BTreeMap::new();
    let mut tolerance = std::collections::BTreeMap::new();
    error.insert("l2_velocity".into(), last.l2_velocity);
    error.insert(
        "decay_rate_error".into(),
        (last.decay_rate_ratio - 1.0).abs(),
    );
    if !convergence {
        tolerance.insert("decay_rate_error".into(), 0.02);
    }
    let rows: Vec<serde_json::Value> = runs
        .iter()
        .map(|r| {
            json!({
                "n": r.n, "steps": r.steps, "wall_seconds": r.wall_seconds,
                "l2_velocity": r.l2_velocity, "decay_rate_ratio": r.decay_rate_ratio,
                "entropic": r.entropic,
                "health_failure": r.failure,
            })
        })
        .collect();
    let mut details = json!({ "runs": rows });
    if let Some(f) = runs.iter().find_map(|r| r.failure.clone()) {
        details["health_failure"] = f;
    }
    let mut report = blank_report("taylor-green", "", last.n, REFERENCE);
    report.steps = steps;
    report.wall_seconds = wall;
    report.mlups = updates / wall.max(1e-12) / 1e6;
    report.stable = stable;
    report.error = error;
    report.tolerance = tolerance;
    report.details = details;
    if convergence {
        let series: Vec<(usize, f64)> = runs.iter().map(|r| (r.n, r.l2_velocity)).collect();
        expect_second_order(&mut report, &series);
    }
    report
}

/// Default cells per side.
pub const DEFAULT_N: usize = 32;
/// Default relaxation time.
pub const DEFAULT_TAU: f64 = 0.8;

/// `validate taylor-green` options.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Cells per side.
    #[arg(long, default_value_t = DEFAULT_N, value_parser = super::count, allow_negative_numbers = true)]
    pub n: usize,
    /// Lattice.
    #[arg(long, value_enum, default_value = "d2q9")]
    pub lattice: LatticeArg,
    /// Relaxation time (> 0.5).
    #[arg(long, default_value_t = DEFAULT_TAU, allow_negative_numbers = true)]
    pub tau: f64,
    /// Run N = 16, 32, 64, 128 and report the observed order.
    #[arg(long)]
    pub convergence: bool,
    /// Run this many steps instead of one e-folding time (a stability test close to tau = 1/2,
    /// where that takes millions): the error is then reported, and only stability judged.
    #[arg(long, value_parser = super::steps, conflicts_with = "convergence", allow_negative_numbers = true)]
    pub steps: Option<u64>,
    /// With `--convergence`: write `convergence.csv` (`n,l2_velocity`) and `convergence.png`
    /// (the error against n on log-log axes, with the second-order slope) here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// What the populations are kept in between steps [default: the --precision]: f32 under
    /// f64 compute, f16 under f32 compute (IEEE half, scaled by 2^15: FP16S), each stored
    /// shifted by the lattice weights and computed in the --precision.
    #[arg(long, value_enum)]
    pub storage: Option<StorageArg>,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

impl Default for Args {
    fn default() -> Self {
        Self {
            n: DEFAULT_N,
            lattice: LatticeArg::D2q9,
            tau: DEFAULT_TAU,
            convergence: false,
            steps: None,
            out: None,
            storage: None,
            op: OperatorArgs::default(),
        }
    }
}

/// `convergence.csv` and `convergence.png`: the error of each run against n, with the
/// second-order slope through the coarsest point.
fn write_convergence(dir: &std::path::Path, runs: &[TgRun], series: &str) -> Result<()> {
    use super::plot::{Panel, Series};
    use anyhow::Context;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut text = String::from("n,l2_velocity\n");
    for r in runs {
        text.push_str(&format!("{},{:e}\n", r.n, r.l2_velocity));
    }
    let path = dir.join("convergence.csv");
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    // log10 on both axes, so that slopes read directly.
    let log = |n: usize, e: f64| ((n as f64).log10(), e.log10());
    let first = &runs[0];
    let slope: Vec<(f64, f64)> = runs
        .iter()
        .map(|r| {
            log(
                r.n,
                first.l2_velocity * (first.n as f64 / r.n as f64).powi(2),
            )
        })
        .collect();
    super::plot::draw(
        &dir.join("convergence.png"),
        "Taylor-Green vortex: grid convergence against the analytical solution",
        &[Panel {
            title: series.into(),
            x_label: "log10 n (cells per side)".into(),
            y_label: "log10 of the relative L2 velocity error (-)".into(),
            lines: vec![
                Series::new(
                    "lbm-rs",
                    runs.iter().map(|r| log(r.n, r.l2_velocity)).collect(),
                ),
                Series::new("second order, error ~ n^-2", slope),
            ],
            markers: Vec::new(),
        }],
    )
}

/// `conduit validate taylor-green`.
pub fn execute(a: &Args) -> Result<Report> {
    let sp = a.op.spec(a.tau, "--tau")?;
    let storage = StorageArg::resolve(a.storage, a.op.precision)?;
    let ns: Vec<usize> = if a.convergence {
        CONVERGENCE_NS.to_vec()
    } else {
        check_n("--n", a.n, 4, "cells per side")?;
        vec![a.n]
    };
    let dim = if a.lattice == LatticeArg::D2q9 { 2 } else { 3 };
    for &n in &ns {
        check_grid_memory_streaming(
            "--n",
            (n as u128).pow(dim),
            a.lattice,
            a.op.precision,
            a.op.streaming,
        )?;
    }
    let nu = (a.tau - 0.5) / 3.0;
    let k = 2.0 * std::f64::consts::PI / a.n as f64;
    if !a.convergence && a.steps.is_none() && (1.0 / (2.0 * nu * k * k)).round() < 1.0 {
        bail!(
            "--tau = {} is out of range for --n = {}: the vortex decays within one step (t = 1/(2 nu k^2) < 1/2); lower --tau or raise --n",
            a.tau,
            a.n
        );
    }
    if a.out.is_some() && !a.convergence {
        bail!("--out: taylor-green writes its convergence plot with --convergence only");
    }
    let ranks = crate::ranks::Ranks::world();
    let mut runs = Vec::new();
    for &n in &ns {
        let job = TaylorGreen {
            n,
            kernel: a.op.kernel.into(),
            streaming: a.op.streaming.into(),
            steps: a.steps,
            storage,
            ranks: ranks.clone(),
        };
        runs.push(dispatch(a.lattice, a.op.precision, sp, job)?);
    }
    if let Some(dir) = a.out.as_ref().filter(|_| ranks.is_root()) {
        let series = format!(
            "{}, {}, {} stored as {}, tau = {}",
            a.lattice.name(),
            a.op.operator().name(),
            a.op.precision.name(),
            storage.name(),
            a.tau
        );
        write_convergence(dir, &runs, &series)?;
    }
    let mut report = report(&runs, a.convergence, |n| (n as f64).powi(dim as i32));
    if a.steps.is_some() {
        // Over a fixed number of steps close to tau = 1/2 the vortex barely decays, and its
        // measured rate is round-off: the run is a stability test with its error reported.
        report.tolerance.remove("decay_rate_error");
        report.details["fixed_steps"] = a.steps.into();
    }
    report.stamp(&a.op.provenance(a.lattice));
    report.details["tau"] = a.tau.into();
    report.details["ranks"] = ranks.count().into();
    report.details["storage"] = storage.name().into();
    report.judge();
    Ok(report)
}
