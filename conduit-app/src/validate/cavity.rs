//! Lid-driven square cavity against Ghia, Ghia & Shin (1982).
//!
//! N x N cells, resting halfway bounce-back walls, the top wall moving at U = 0.1 (Ma 0.17) by
//! Ladd's moving-wall term; Re = U N / nu sets tau. Run to a steady state: the relative L2 change of
//! both centreline profiles over 500 steps below 1e-7. Then u / U along the vertical centreline and
//! v / U along the horizontal one are interpolated linearly (between nodes at (j + 1/2) / N, and the
//! wall values) at Ghia's 17 points, and the largest absolute differences are reported.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use lbm_boundaries::{DomainSides, Face};
use lbm_core::{Collision, Grid, Kernel, Lattice, Real, Simulation};
use serde_json::json;

use super::Stepper;
pub use super::ghia::{GHIA_RE, ghia_table, ghia_tolerance, interpolate};
use super::ghia::{GHIA_SUSPECT, GHIA_U, GHIA_V, Table, suspect};
use super::ranked::Ranked;
use super::{OperatorArgs, blank_report, check_grid_memory_streaming, check_n, run_to_steady};
use crate::dispatch::{
    Job, LatticeArg, OperatorSpec, OperatorStats, PrecisionArg, StorageArg, dispatch_2d,
};
use crate::report::Report;

/// Reference cited in the report.
pub const REFERENCE: &str = "Ghia, Ghia & Shin (1982), J. Comput. Phys. 48:387-411, Tables I and II (u on x = 0.5, v on y = 0.5)";
/// Relative L2 change of the centreline profiles over 500 steps below which the flow is steady.
pub const STEADY_TOLERANCE: f64 = 1e-7;
/// Relative L2 change of the centreline profiles over [`drift_window`] steps (the last full
/// window of the run: `details.drift`) below which a flow
/// whose 500-step change stays above [`STEADY_TOLERANCE`] (the acoustic waves that close to
/// tau = 1/2 take long to damp) is steady: its profiles still move, but by far less than any
/// tolerance against Ghia.
pub const DRIFT_TOLERANCE: f64 = 1e-4;

/// Twenty lid passages N / U, in steps (a multiple of the 500-step interval).
pub fn drift_window(n: usize, u_lid: f64) -> u64 {
    ((20.0 * n as f64 / u_lid / 500.0).ceil() as u64).max(1) * 500
}

/// Relative L2 change from `a` to `b`.
fn relative_change(a: &[f64], b: &[f64]) -> f64 {
    let change: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let norm: f64 = b.iter().map(|y| y * y).sum();
    (change / norm.max(1e-300)).sqrt()
}

/// The entropic operator's limit on Delta S / rho in this case (`--entropy-limit`): without a
/// limiter the alpha operator diverges at the lid corner from Re 3200 on (N = 129); at 2e-4 it
/// holds Re 3200 to a steady state 0.027 / 0.020 from Ghia's centrelines (docs/accuracy.md);
/// 1e-4 also scales the lid boundary layer's own stress (0.081 off), 1e-3 leaves it unsteady.
pub const CAVITY_ENTROPY_LIMIT: f64 = 2e-4;

/// Below this tau - 1/2 the case switches its limiter on by default; above it, off. Without the
/// limiter the alpha operator diverges at tau - 1/2 = 0.0121 (Re 3200, N = 129), 0.0154 (Re 5000,
/// N = 257) and 0.0195 (Re 1000, N = 65) and holds at 0.0387 (Re 1000, N = 129) and above, where
/// the limiter only scales the coarse grid's physical stress (Re 100, N = 33: du 0.0212 with it,
/// 0.0100 without).
pub const CAVITY_LIMITER_TAU_MARGIN: f64 = 0.03;

/// The case's default limit at relaxation time `tau`: [`CAVITY_ENTROPY_LIMIT`] where
/// tau - 1/2 < [`CAVITY_LIMITER_TAU_MARGIN`], no limiter (infinity) elsewhere.
pub fn default_entropy_limit(tau: f64) -> f64 {
    if tau - 0.5 < CAVITY_LIMITER_TAU_MARGIN {
        CAVITY_ENTROPY_LIMIT
    } else {
        f64::INFINITY
    }
}

/// Lid velocity, lattice units.
pub const U_LID: f64 = 0.1;

/// The cavity job.
pub struct Cavity {
    /// Cells per side.
    pub n: usize,
    /// Reynolds number.
    pub re: f64,
    /// Code path.
    pub kernel: Kernel,
    /// Two-lattice or in-place streaming.
    pub streaming: lbm_core::Streaming,
    /// Where to write the centreline profiles.
    pub out: Option<PathBuf>,
    /// Lid velocity, lattice units ([`U_LID`] by default).
    pub u_lid: f64,
    /// Run exactly this many steps instead of to a steady state.
    pub steps: Option<u64>,
    /// Give up on a steady state after this many steps (default: a few hundred lid passages).
    pub max_steps: Option<u64>,
    /// What the populations are stored in (at most the compute precision).
    pub storage: StorageArg,
    /// The ranks the cavity is cut across (one slab each; the report is the same for any count).
    pub ranks: crate::ranks::Ranks,
}

/// The relaxation time giving Reynolds number `re` on an `n` cavity with the lid at [`U_LID`].
pub fn tau_for(re: f64, n: usize) -> f64 {
    tau_for_lid(re, n, U_LID)
}

/// The relaxation time giving Reynolds number `re` on an `n` cavity with the lid at `u_lid`.
pub fn tau_for_lid(re: f64, n: usize, u_lid: f64) -> f64 {
    3.0 * u_lid * n as f64 / re + 0.5
}

impl Cavity {
    /// Runs with the precision and operator chosen at run time, on D2Q9 (a plain function:
    /// its instantiations are compiled once, in this crate).
    pub fn run_with(self, precision: PrecisionArg, spec: OperatorSpec) -> Result<Report> {
        crate::dispatch::dispatch_2d(precision, spec, self)
    }
}

impl Cavity {
    /// `centrelines.png`: u along the vertical and v along the horizontal centreline, with
    /// Ghia et al.'s values where they tabulate this Reynolds number.
    fn draw_centrelines(&self, path: &Path, u: &[f64], v: &[f64], stable: bool) -> Result<()> {
        use super::plot::{Panel, Series};
        let n = u.len();
        let at = |k: usize| (k as f64 + 0.5) / n as f64;
        let re_int = self.re.round() as u32;
        let tabulated = (self.re - re_int as f64).abs() < 1e-9;
        let reference = |table: &str| {
            tabulated
                .then(|| ghia_table(table, re_int))
                .flatten()
                .map(|t| vec![Series::new("Ghia, Ghia & Shin (1982)", t)])
                .unwrap_or_default()
        };
        let ours = format!("lbm-rs, N = {n}{}", if stable { "" } else { " (diverged)" });
        let panels = [
            Panel {
                title: "vertical centreline x = 0.5".into(),
                x_label: "u / U_lid".into(),
                y_label: "y / L".into(),
                lines: vec![Series::new(&ours, (0..n).map(|k| (u[k], at(k))).collect())],
                markers: reference(GHIA_U)
                    .into_iter()
                    .map(|s| Series::new(s.label, s.points.iter().map(|&(y, g)| (g, y)).collect()))
                    .collect(),
            },
            Panel {
                title: "horizontal centreline y = 0.5".into(),
                x_label: "x / L".into(),
                y_label: "v / U_lid".into(),
                lines: vec![Series::new(&ours, (0..n).map(|k| (at(k), v[k])).collect())],
                markers: reference(GHIA_V),
            },
        ];
        super::plot::draw(
            path,
            &format!("Lid-driven cavity, Re = {}: centreline velocities", self.re),
            &panels,
        )
    }
}

impl Job for Cavity {
    type Output = Report;

    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats>(
        self,
        collision: C,
    ) -> Result<Report> {
        anyhow::ensure!(L::D == 2, "the cavity case runs on d2q9");
        let n = self.n;
        let u_lid = self.u_lid;
        let sides =
            DomainSides::closed_box().with_wall(Face::YMax, [T::c(u_lid), T::zero(), T::zero()]);
        let sim = Simulation::new(Grid::new_2d(n, n)?, collision)
            .with_halo(sides)
            .with_kernel(self.kernel)
            .with_streaming(self.streaming);
        let storage = self.storage;
        storage.run(StoredCavity { cavity: self, sim })?
    }
}

/// The cavity run once its sides are set, for any storage.
struct StoredCavity<L: Lattice, T: Real, C> {
    cavity: Cavity,
    sim: Simulation<L, T, C, lbm_core::NoForce, DomainSides<T>>,
}

impl<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats> lbm_core::StorageJob<T>
    for StoredCavity<L, T, C>
{
    type Output = Result<Report>;

    fn run<S: lbm_core::Stored<T>>(self) -> Result<Report> {
        let this = self.cavity;
        let sides = self.sim.halo().clone();
        let mut sim = Ranked::new(self.sim.with_storage::<S>(), &sides, &this.ranks)?;
        let n = this.n;
        let u_lid = this.u_lid;
        let mid = n / 2;
        // Centrelines through node column/row `mid` (exactly x = 0.5 when n is odd).
        let probe = |sim: &Ranked<L, T, C, DomainSides<T>, S>| -> Vec<f64> {
            let mut v: Vec<f64> = (0..n)
                .map(|y| sim.macroscopic(mid, y, 0).1[0].f64())
                .collect();
            v.extend((0..n).map(|x| sim.macroscopic(x, mid, 0).1[1].f64()));
            v
        };
        let nu = (sim.collision().relaxation_time().f64() - 0.5) / 3.0;
        // A few hundred lid-passage times, and a few viscous times, bound the run.
        let max_steps =
            ((2000.0 * n as f64 / u_lid) as u64).max((20.0 * (n * n) as f64 / nu) as u64);
        let mut drift: Option<f64> = None;
        let steady = match this.steps {
            // A fixed-length run (e.g. lbmpy's entropic cavity test): the residual is that of
            // the last 500 steps, and the flow need not be steady.
            Some(steps) => {
                let before = steps.saturating_sub(500);
                let timed = super::run_checked(&mut sim, before, None);
                sim.sync();
                if let Some(e) = timed.failure {
                    super::Steady {
                        steps: timed.steps,
                        wall_seconds: timed.wall_seconds,
                        residual: f64::NAN,
                        probe: probe(&sim),
                        failure: Some(super::failure_json(&e, sim.collision().name())),
                    }
                } else {
                    let mut rest = run_to_steady(&mut sim, probe, steps - before, 0.0, 1, None);
                    rest.steps += timed.steps;
                    rest.wall_seconds += timed.wall_seconds;
                    rest
                }
            }
            None => {
                let cap = this.max_steps.unwrap_or(max_steps.min(3_000_000));
                let window = drift_window(n, u_lid);
                let mut total = super::Steady {
                    steps: 0,
                    wall_seconds: 0.0,
                    residual: f64::INFINITY,
                    probe: probe(&sim),
                    failure: None,
                };
                // Windows of the 500-step criterion; between windows, the drift.
                while total.steps < cap {
                    let before = std::mem::take(&mut total.probe);
                    let chunk = window.min(cap - total.steps);
                    let part = run_to_steady(&mut sim, probe, 500, STEADY_TOLERANCE, chunk, None);
                    total.steps += part.steps;
                    total.wall_seconds += part.wall_seconds;
                    total.residual = part.residual;
                    total.failure = part.failure;
                    if part.steps == window {
                        drift = Some(relative_change(&before, &part.probe));
                    }
                    total.probe = part.probe;
                    let steady_now = total.residual < STEADY_TOLERANCE
                        || drift.is_some_and(|d| d < DRIFT_TOLERANCE);
                    if total.failure.is_some() || steady_now {
                        break;
                    }
                }
                total
            }
        };
        let steady_reached = steady.failure.is_none()
            && this.steps.is_none()
            && (steady.residual < STEADY_TOLERANCE || drift.is_some_and(|d| d < DRIFT_TOLERANCE));
        let u: Vec<f64> = steady.probe[..n].iter().map(|v| v / u_lid).collect();
        let v: Vec<f64> = steady.probe[n..].iter().map(|v| v / u_lid).collect();
        let mut report = blank_report("cavity", "d2q9", n, REFERENCE);
        report.steps = steady.steps;
        report.wall_seconds = steady.wall_seconds;
        report.mlups = (n * n) as f64 * steady.steps as f64 / steady.wall_seconds.max(1e-12) / 1e6;
        report.stable = steady.failure.is_none();
        report
            .error
            .insert("steady_residual".into(), steady.residual);
        let re_int = this.re.round() as u32;
        let mut details = json!({
            "re": this.re, "u_lid": u_lid, "tau": sim.collision().relaxation_time().f64(),
            "steady_tolerance": STEADY_TOLERANCE, "steady_interval": 500,
            "drift_tolerance": DRIFT_TOLERANCE, "drift_window": drift_window(n, u_lid),
            "drift": drift, "steady": steady_reached, "max_steps": this.max_steps, "health_failure": steady.failure,
            "fixed_steps": this.steps,
        });
        if let Some(stats) = super::entropic_json(&sim, steady.steps, (n * n) as u64) {
            details["entropic"] = stats;
        }
        if (this.re - re_int as f64).abs() < 1e-9
            && this.steps.is_none()
            && let (Some(gu), Some(gv)) = (ghia_table(GHIA_U, re_int), ghia_table(GHIA_V, re_int))
        {
            let largest = |table: Table, entries: &[(f64, f64)], nodes: &[f64], high: f64| {
                entries
                    .iter()
                    .filter(|&&(c, _)| !suspect(table, re_int, c))
                    .map(|&(c, g)| (interpolate(nodes, 0.0, high, c) - g).abs())
                    .fold(0.0, f64::max)
            };
            let du = largest(Table::U, &gu, &u, 1.0);
            let dv = largest(Table::V, &gv, &v, 0.0);
            let points = |table: &[(f64, f64)], nodes: &[f64], high: f64| -> Vec<[f64; 3]> {
                table
                    .iter()
                    .map(|&(s, g)| [s, g, interpolate(nodes, 0.0, high, s)])
                    .collect::<Vec<_>>()
            };
            // Every point as [coordinate, Ghia, ours], so a suspect table entry shows as such.
            details["ghia_u_points"] = json!(points(&gu, &u, 1.0));
            details["ghia_v_points"] = json!(points(&gv, &v, 0.0));
            details["ghia_excluded"] = GHIA_SUSPECT
                .iter()
                .filter(|&&(_, r, _)| r == re_int)
                .map(|&(t, _, at)| json!({"table": t.name(), "at": at}))
                .collect::<Vec<_>>()
                .into();
            let tol = ghia_tolerance(re_int);
            report.error.insert(
                "max_du_ghia".into(),
                if report.stable { du } else { f64::NAN },
            );
            report.error.insert(
                "max_dv_ghia".into(),
                if report.stable { dv } else { f64::NAN },
            );
            report.tolerance.insert("max_du_ghia".into(), tol);
            report.tolerance.insert("max_dv_ghia".into(), tol);
            // Ghia's profiles are of the steady state: a run stopped before it does not pass.
            // At most 1 when steady: the smaller of the two criteria's ratios to their bounds.
            let ratio = (steady.residual / STEADY_TOLERANCE)
                .min(drift.map_or(f64::INFINITY, |d| d / DRIFT_TOLERANCE));
            report.error.insert("steady_ratio".into(), ratio);
            report.tolerance.insert("steady_ratio_max".into(), 1.0);
            details["ghia_points"] = gu.len().into();
        } else {
            details["note"] = if this.steps.is_some() {
                "fixed-length run: stability only, no reference comparison".into()
            } else {
                "Ghia tabulates Re 100, 400, 1000, 3200, 5000, 7500 and 10000 only: no reference comparison".into()
            };
        }
        report.details = details;
        if let Some(dir) = this.out.as_ref().filter(|_| this.ranks.is_root()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            let mut cu = String::from("y,u\n");
            let mut cv = String::from("x,v\n");
            for k in 0..n {
                let s = (k as f64 + 0.5) / n as f64;
                cu.push_str(&format!("{s},{}\n", u[k]));
                cv.push_str(&format!("{s},{}\n", v[k]));
            }
            let write = |name: &str, body: &str| -> Result<()> {
                let path = dir.join(name);
                std::fs::write(&path, body)
                    .with_context(|| format!("cannot write {}", path.display()))
            };
            write("u_vertical_centerline.csv", &cu)?;
            write("v_horizontal_centerline.csv", &cv)?;
            this.draw_centrelines(&dir.join("centrelines.png"), &u, &v, report.stable)?;
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ghia_tables_have_17_points_with_wall_values() {
        for re in GHIA_RE {
            let u = ghia_table(GHIA_U, re).unwrap();
            let v = ghia_table(GHIA_V, re).unwrap();
            assert_eq!(u.len(), 17);
            assert_eq!(v.len(), 17);
            let top = u.iter().find(|(y, _)| *y == 1.0).unwrap();
            assert_eq!(top.1, 1.0);
        }
        assert!(ghia_table(GHIA_U, 123).is_none());
    }

    #[test]
    fn the_limiter_is_on_by_default_only_near_tau_one_half() {
        assert_eq!(
            default_entropy_limit(tau_for(3200.0, 129)),
            CAVITY_ENTROPY_LIMIT
        );
        assert_eq!(
            default_entropy_limit(tau_for(1000.0, 65)),
            CAVITY_ENTROPY_LIMIT
        );
        assert_eq!(default_entropy_limit(tau_for(1000.0, 129)), f64::INFINITY);
        assert_eq!(default_entropy_limit(tau_for(100.0, 33)), f64::INFINITY);
    }

    #[test]
    fn interpolation_hits_nodes_and_walls() {
        let nodes = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(interpolate(&nodes, 0.0, 10.0, 0.125), 1.0);
        assert_eq!(interpolate(&nodes, 0.0, 10.0, 0.25), 1.5);
        assert_eq!(interpolate(&nodes, 0.0, 10.0, 0.0), 0.0);
        assert_eq!(interpolate(&nodes, 0.0, 10.0, 1.0), 10.0);
    }
}

/// Default cells per side.
pub const DEFAULT_N: usize = 129;
/// Default Reynolds number (a Ghia table).
pub const DEFAULT_RE: f64 = 100.0;

/// `validate cavity` options.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Cells per side (odd, so that a node column lies on each centreline).
    #[arg(long, default_value_t = DEFAULT_N, value_parser = super::count, allow_negative_numbers = true)]
    pub n: usize,
    /// Reynolds number U_lid N / nu (Ghia tabulates 100, 400, 1000, 3200, 5000, 7500, 10000).
    #[arg(long, default_value_t = DEFAULT_RE, allow_negative_numbers = true)]
    pub re: f64,
    /// Write u_vertical_centerline.csv and v_horizontal_centerline.csv here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Lid velocity, lattice units (Mach = lid * sqrt(3)).
    #[arg(long, default_value_t = U_LID, allow_negative_numbers = true)]
    pub lid: f64,
    /// Relaxation time; overrides --re (which is then lid * n / nu).
    #[arg(long, allow_negative_numbers = true)]
    pub tau: Option<f64>,
    /// Relaxation rate omega = 1 / tau; overrides --re (lbmpy's parametrisation).
    #[arg(long, conflicts_with = "tau", allow_negative_numbers = true)]
    pub omega: Option<f64>,
    /// Run exactly this many steps (stability test) instead of to a steady state.
    #[arg(long, value_parser = super::steps, allow_negative_numbers = true)]
    pub steps: Option<u64>,
    /// Stop after this many steps if no steady state is reached (the report then fails on
    /// steady_residual); default 2000 lid passages or 20 viscous times, at most 3,000,000.
    #[arg(long, value_parser = super::steps, conflicts_with = "steps", allow_negative_numbers = true)]
    pub max_steps: Option<u64>,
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
            re: DEFAULT_RE,
            out: None,
            lid: U_LID,
            tau: None,
            omega: None,
            steps: None,
            max_steps: None,
            storage: None,
            op: OperatorArgs::default(),
        }
    }
}

/// `conduit validate cavity`.
pub fn execute(a: &Args) -> Result<Report> {
    check_n("--n", a.n, 9, "cells per side")?;
    let storage = StorageArg::resolve(a.storage, a.op.precision)?;
    check_grid_memory_streaming(
        "--n",
        (a.n as u128) * (a.n as u128),
        LatticeArg::D2q9,
        a.op.precision,
        a.op.streaming,
    )?;
    if !(a.re > 0.0 && a.re.is_finite()) {
        anyhow::bail!(
            "--re = {} is out of range: the Reynolds number must be a finite value > 0",
            a.re
        );
    }
    if !(a.lid > 0.0 && a.lid < 0.3) {
        anyhow::bail!(
            "--lid = {} is out of range: 0 < lid < 0.3 (Mach < 0.52)",
            a.lid
        );
    }
    if let Some(omega) = a.omega
        && !(omega > 0.0 && omega < 2.0)
    {
        anyhow::bail!("--omega = {omega} is out of range: 0 < omega < 2 (tau > 1/2)");
    }
    let explicit_tau = a.tau.or(a.omega.map(|w| 1.0 / w));
    let tau = explicit_tau.unwrap_or_else(|| tau_for_lid(a.re, a.n, a.lid));
    let re = match explicit_tau {
        Some(t) => a.lid * a.n as f64 / ((t - 0.5) / 3.0),
        None => a.re,
    };
    let source = match (a.tau, a.omega) {
        (Some(_), _) => "--tau",
        (None, Some(_)) => "--omega",
        // tau = 1/2 + 3 lid n / re cannot fall to 1/2 for a finite --re: this only guards
        // round-off, and the remedy is a finer grid.
        (None, None) => "--re with --n and --lid (refine the grid)",
    };
    let sp =
        a.op.with_entropy_limit_default(default_entropy_limit(tau))
            .spec(tau, source)?;
    let job = Cavity {
        n: a.n,
        re,
        kernel: a.op.kernel.into(),
        streaming: a.op.streaming.into(),
        out: a.out.clone(),
        u_lid: a.lid,
        steps: a.steps,
        max_steps: a.max_steps,
        storage,
        ranks: crate::ranks::Ranks::world(),
    };
    let ranks = job.ranks.count();
    let mut report =
        a.op.finish(dispatch_2d(a.op.precision, sp, job)?, LatticeArg::D2q9)?;
    report.details["storage"] = storage.name().into();
    report.details["ranks"] = ranks.into();
    Ok(report)
}
