//! Flow past a cylinder in a channel: Schaefer & Turek (1996), cases 2D-1 (steady, Re 20),
//! 2D-2 (periodic, Re 100) and 2D-3 (the inflow one half sine over 8 s from rest, Re 0-100-0).
//!
//! Channel 2.2 x 0.41, cylinder D = 0.1 centred at (0.2, 0.2), D = n cells. The inlet and outlet
//! are wet-node (Zou-He) sides, which hold their value on the boundary node itself, so the nodes
//! x = 0 and x = 22 n are the planes x = 0 and 2.2 m (22 n + 1 columns) and the cylinder's centre
//! lies on the node column 2 n; the halfway bounce-back walls lie half a link outside the first and
//! last rows, so the round(4.1 n) rows span the height (exactly 4.1 n for n a multiple of 10).
//! Measured on 2D-1 at 20 cells, TRT: the cylinder half a cell nearer the inlet (the earlier
//! placement, which took the inlet node's cell face for the inlet) raised cD by 0.022, nearly half
//! its error. The parabolic inlet is ramped over one flow-through of the cylinder region, and the
//! cylinder's links are placed by Bouzidi's interpolation (quadratic by default) with
//! momentum-exchange forces. Lattice peak inlet velocity 0.01 by default (`--u-peak`). The outlet is the
//! do-nothing condition of the paper (zero normal stress, p = p0) imposed as a Zou-He pressure side
//! with rho = 1: a zero-gradient copy (`Side::Outflow`) behind a velocity inlet has no pressure
//! reference and lets the mean density drift (measured: +50% over 40k steps at n = 10).
//! cD = 2 F_x / (rho U_mean^2 D), cL = 2 F_y / (rho U_mean^2 D), dp = p(0.15, 0.2) - p(0.25, 0.2) in
//! the paper's units (rho = 1, U_max = 0.3 or 1.5), with p read at the nearest fluid nodes in front
//! of and behind the cylinder. St = D f / U_mean from the period of the lift.

use anyhow::Result;
use lbm_boundaries::{
    Boundaries, DomainSides, Face, Obstacle, Profile, Shape, Side, Solid, WallRule,
};
use lbm_core::flags::kind;
use lbm_core::{CellFlags, Collision, Grid, Kernel, Lattice, Real, Simulation};
use serde_json::json;

use super::{OperatorArgs, blank_report, check_grid_memory_streaming, check_n, run_to_steady};
use crate::dispatch::{
    Job, LatticeArg, OperatorArg, OperatorSpec, OperatorStats, PrecisionArg, dispatch_2d,
};
use crate::report::Report;

/// Reference cited in the report.
pub const REFERENCE: &str = "Schaefer & Turek (1996), Notes Numer. Fluid Mech. 52:547-566, cases 2D-1 and 2D-2 (bounds as in refdata/schaefer_turek_1996_2d1.csv)";
/// Reference cited by case 2D-3.
pub const REFERENCE_2D3: &str = "Schaefer & Turek (1996), Notes Numer. Fluid Mech. 52:547-566, case 2D-3 (bounds: cD max 2.93-2.97, cL max 0.47-0.49, dp(8 s) -0.12 to -0.11); reference values John (2004), Int. J. Numer. Meth. Fluids 44:777-788: cD max 2.950921575 at t = 3.93625 s, cL max 0.47795 at t = 5.693125 s, dp(8 s) = -0.1116";
/// Schaefer & Turek's bounds of case 2D-1 that a run must meet: cD and cL (dp is reported
/// beside its bounds 0.1172-0.1176).
pub const BOUNDS_2D1: [(&str, f64, f64); 2] = [("cd", 5.57, 5.59), ("cl", 0.0104, 0.0110)];
/// Schaefer & Turek's bounds of case 2D-2: cD max, cL max, Strouhal number.
pub const BOUNDS_2D2: [(&str, f64, f64); 3] = [
    ("cd_max", 3.22, 3.24),
    ("cl_max", 0.99, 1.01),
    ("strouhal", 0.295, 0.305),
];
/// Schaefer & Turek's bounds of case 2D-3: cD max, cL max, dp at t = 8 s.
pub const BOUNDS_2D3: [(&str, f64, f64); 3] = [
    ("cd_max", 2.93, 2.97),
    ("cl_max", 0.47, 0.49),
    ("dp_end", -0.12, -0.11),
];
/// Makes `bounds` (metric, lower, upper) the report's tolerances: it passes inside them.
fn judge_by(report: &mut Report, bounds: &[(&str, f64, f64)]) {
    for &(key, lo, hi) in bounds {
        report.tolerance.insert(format!("{key}_min"), lo);
        report.tolerance.insert(format!("{key}_max"), hi);
    }
}

/// Length of case 2D-3's pulse, and of the run (s).
pub const PULSE_SECONDS: f64 = 8.0;
/// Default peak inlet velocity, lattice units (Ma 0.017). The lattice sound must cross the
/// channel fast against the shedding: the channel is a quarter-wave resonator (velocity held at
/// the inlet, pressure at the outlet) whose lowest frequency c_s / (4 L) the lift's frequency
/// St U_mean / D reaches at the ratio 4 St (L / D) Ma_mean = 26.4 Ma_mean: 0.91 at a peak of
/// 0.03, 0.30 at 0.01. Measured on 2D-2 at 20 cells (quadratic walls): cD max 3.225 / 3.205 /
/// 3.204 at 0.03 / 0.015 / 0.0075, and doubling the channel's length moved it by 0.056 at 0.03
/// but 0.007 at 0.015; at 40 cells 3.260 / 3.242 / 3.239 at 0.03 / 0.015 / 0.01.
pub const U_PEAK: f64 = 0.01;

/// The peak inlet velocity of `conduit study cylinder` (2D-1 only, steady: no acoustics to
/// resonate), where the time per grid is what the study weighs; its compressibility error,
/// about 18 u^2 in cD (0.3%), is part of the study's error.
pub const STUDY_U_PEAK: f64 = 0.03;

/// Reference drag coefficient of case 2D-1 (featflow high-order value, inside Schaefer & Turek's
/// bounds [5.57, 5.59]; refdata/schaefer_turek_1996_2d1.csv).
pub const CD_REFERENCE: f64 = 5.57953523384;

/// Which benchmark case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CylinderCase {
    /// Steady, Re 20 (U_max = 0.3).
    #[value(name = "2d-1")]
    Steady,
    /// Periodic vortex shedding, Re 100 (U_max = 1.5).
    #[value(name = "2d-2")]
    Periodic,
    /// The inflow U_max(t) = 1.5 sin(pi t / 8) over 8 s from rest: Re 0-100-0, shedding from
    /// about t = 4 s.
    #[value(name = "2d-3")]
    Unsteady,
}

impl CylinderCase {
    /// Reynolds number U_mean D / nu.
    pub fn reynolds(self) -> f64 {
        match self {
            CylinderCase::Steady => 20.0,
            CylinderCase::Periodic | CylinderCase::Unsteady => 100.0,
        }
    }
    /// Peak inflow velocity in the paper's units.
    pub fn physical_peak(self) -> f64 {
        match self {
            CylinderCase::Steady => 0.3,
            CylinderCase::Periodic | CylinderCase::Unsteady => 1.5,
        }
    }
    /// The default cells per diameter: 2D-1 and 2D-3, the coarsest grid (in steps of 4 from 20)
    /// at which every published figure of the case lies inside its bounds with the other
    /// defaults; 2D-2, the grid from which cD max and St stay inside and cL max stays within
    /// 0.2% of its band (measured 0.988 at 40 cells and 0.989 at 48 and 56, with either TRT magic
    /// 3/16 or 1/12, against 0.99-1.01).
    pub fn default_n(self) -> usize {
        match self {
            CylinderCase::Steady => 20,
            CylinderCase::Periodic => DEFAULT_N_2D2,
            CylinderCase::Unsteady => 40,
        }
    }
    /// The case's name in reports (`cylinder-2d-1`, ...).
    pub fn case_name(self) -> &'static str {
        match self {
            CylinderCase::Steady => "cylinder-2d-1",
            CylinderCase::Periodic => "cylinder-2d-2",
            CylinderCase::Unsteady => "cylinder-2d-3",
        }
    }
}

/// The relaxation time of `case` at `n` cells per diameter and peak inlet velocity `u_peak`.
pub fn tau_for(case: CylinderCase, n: usize, u_peak: f64) -> f64 {
    let u_mean = 2.0 / 3.0 * u_peak;
    3.0 * u_mean * n as f64 / case.reynolds() + 0.5
}

/// The cylinder job.
pub struct Cylinder {
    /// Case.
    pub case: CylinderCase,
    /// Cells per diameter.
    pub n: usize,
    /// Code path.
    pub kernel: Kernel,
    /// Two-lattice or in-place streaming.
    pub streaming: lbm_core::Streaming,
    /// Bounce-back rule on the cylinder's links.
    pub wall: WallRule,
    /// Peak inlet velocity, lattice units.
    pub u_peak: f64,
    /// Where 2D-2 and 2D-3 write their force history (`force_history.csv`, `forces.png`).
    pub out: Option<std::path::PathBuf>,
}

impl Cylinder {
    /// Runs with the precision and operator chosen at run time, on D2Q9 (a plain function:
    /// its instantiations are compiled once, in this crate).
    pub fn run_with(self, precision: PrecisionArg, spec: OperatorSpec) -> Result<Report> {
        crate::dispatch::dispatch_2d(precision, spec, self)
    }
}

impl Job for Cylinder {
    type Output = Report;

    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats>(
        self,
        collision: C,
    ) -> Result<Report> {
        anyhow::ensure!(L::D == 2, "the cylinder case runs on d2q9");
        let n = self.n;
        let (nx, ny) = (22 * n + 1, (4.1 * n as f64).round() as usize);
        let grid = Grid::new_2d(nx, ny)?;
        // Cell coordinates: node i's centre is at i + 1/2; the inlet node's centre is x = 0 and
        // the bed's wall (half a link below row 0) is y = 0.
        let centre = [2.0 * n as f64 + 0.5, 2.0 * n as f64];
        let mut flags = CellFlags::new(grid);
        let circle = Solid::Circle {
            center: centre,
            radius: 0.5 * n as f64,
        };
        circle.mark(&mut flags, kind::WALL);
        let u_peak = self.u_peak;
        let u_mean = 2.0 / 3.0 * u_peak;
        let flow_through = (4.0 * n as f64 / u_mean) as u64;
        // Physical time T = steps * dt with dt = dx u_peak / U_max, dx = 0.1 / n.
        let steps_per_second = self.case.physical_peak() / u_peak * n as f64 / 0.1;
        let inflow = match self.case {
            // 2D-3 starts from rest: the pulse is its ramp.
            CylinderCase::Unsteady => Profile::new(Shape::Parabolic, u_peak)
                .pulsed((PULSE_SECONDS * steps_per_second).round() as u64),
            _ => Profile::new(Shape::Parabolic, u_peak).ramped(flow_through),
        };
        let sides = DomainSides::periodic()
            .with_wall(Face::YMin, [T::zero(); 3])
            .with_wall(Face::YMax, [T::zero(); 3])
            .with(Face::XMin, Side::Velocity(inflow))
            .with(Face::XMax, Side::Pressure(T::one()));
        let sim = Simulation::new(grid, collision)
            .with_kernel(self.kernel)
            .with_streaming(self.streaming);
        let mut obstacle = Obstacle::from_flags(
            &flags,
            sim.populations(),
            kind::WALL,
            [centre[0], centre[1], 0.0],
        );
        obstacle = obstacle.with_wall_rule(self.wall, &circle, &flags, sim.populations());
        let mut sim = sim.with_halo(Boundaries::new(sides).with_obstacle(obstacle));
        let coefficient = 2.0 / (u_mean * u_mean * n as f64);
        type Sim<L, T, C> = Simulation<L, T, C, lbm_core::NoForce, Boundaries<T>>;
        let coefficients = |sim: &Sim<L, T, C>| -> Vec<f64> {
            let f = sim.halo().obstacles[0].force();
            vec![f[0] * coefficient, f[1] * coefficient]
        };
        // The unsteady cases: `total` steps, a health check every 50, and from step
        // `measure_from` on the drag and lift after each step, labelled by the time they hold
        // at, (step + 1) dt; the history, the health failure if one stopped it, and the
        // stepping time.
        let record = |sim: &mut Sim<L, T, C>, total: u64, measure_from: u64| {
            let mut history: Vec<(u64, f64, f64)> = Vec::new();
            let start = std::time::Instant::now();
            let mut failure = None;
            for step in 0..total {
                sim.step();
                if step % 50 == 0
                    && let Err(e) = sim.health_fluid(lbm_core::health::DEFAULT_MACH_LIMIT, &flags)
                {
                    failure = Some(super::failure_json(&e, sim.collision().name()));
                    break;
                }
                if step >= measure_from {
                    let c = coefficients(sim);
                    history.push((step + 1, c[0], c[1]));
                }
            }
            (history, failure, start.elapsed().as_secs_f64())
        };
        // Pressure difference between the nearest fluid nodes at or outside x = 0.15 and 0.25 m
        // (node x is at x dx: on those points for even n, half a cell out for odd n), averaged
        // over the two rows either side of y = 0.2.
        let front = (1.5 * n as f64).floor() as usize;
        let back = (2.5 * n as f64).ceil() as usize;
        let row = centre[1] as usize;
        anyhow::ensure!(
            [front, back]
                .iter()
                .all(|&x| flags.is_fluid(x, row - 1, 0) && flags.is_fluid(x, row, 0)),
            "the pressure probes at x = 0.15 and 0.25 m are not fluid nodes"
        );
        let dp = |sim: &Sim<L, T, C>| -> f64 {
            let rho = |x: usize| {
                0.5 * (sim.macroscopic(x, row - 1, 0).0.f64() + sim.macroscopic(x, row, 0).0.f64())
            };
            let scale = (self.case.physical_peak() / u_peak).powi(2);
            (rho(front) - rho(back)) / 3.0 * scale
        };
        let mut report = blank_report(
            self.case.case_name(),
            "d2q9",
            n,
            match self.case {
                CylinderCase::Unsteady => REFERENCE_2D3,
                _ => REFERENCE,
            },
        );
        let tau = sim.collision().relaxation_time().f64();
        let mut details = json!({
            "nx": nx, "ny": ny, "tau": tau, "u_peak": u_peak, "links": sim.halo().obstacles[0].link_count(),
            "interpolated_links": sim.halo().obstacles[0].interpolated_link_count(),
            "dp_front_node_x": front, "dp_back_node_x": back,
            "wall": match self.wall { WallRule::Halfway => "halfway", WallRule::Interpolated => "interpolated", WallRule::Quadratic => "quadratic" },
        });
        match self.case {
            CylinderCase::Steady => {
                let steady = run_to_steady(
                    &mut sim,
                    coefficients,
                    500,
                    1e-7,
                    100 * flow_through,
                    Some(&flags),
                );
                let (cd, cl) = (steady.probe[0], steady.probe[1]);
                report.steps = steady.steps;
                report.wall_seconds = steady.wall_seconds;
                report.stable = steady.failure.is_none();
                report.error.insert("cd".into(), cd);
                report.error.insert("cl".into(), cl);
                report.error.insert("dp".into(), dp(&sim));
                report
                    .error
                    .insert("steady_residual".into(), steady.residual);
                // Passing means inside the published bounds (the drag's and the lift's).
                judge_by(&mut report, &BOUNDS_2D1);
                details["published_bounds"] =
                    json!({ "cd": [5.57, 5.59], "cl": [0.0104, 0.0110], "dp": [0.1172, 0.1176] });
                details["health_failure"] = steady.failure.into();
            }
            CylinderCase::Unsteady => {
                // The coefficients are referred to the largest mean inflow, 1 (as u_mean here).
                let total = (PULSE_SECONDS * steps_per_second).round() as u64;
                let (history, failure, wall_seconds) = record(&mut sim, total, 0);
                report.wall_seconds = wall_seconds;
                report.steps = sim.time();
                report.stable = failure.is_none();
                let largest = |k: usize| {
                    history
                        .iter()
                        .map(|h| (if k == 0 { h.1 } else { h.2 }, h.0))
                        .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a })
                };
                let (cd_max, cd_step) = largest(0);
                let (cl_max, cl_step) = largest(1);
                let dp_end = if report.stable { dp(&sim) } else { f64::NAN };
                report.error.insert("cd_max".into(), cd_max);
                report.error.insert("cl_max".into(), cl_max);
                report.error.insert("dp_end".into(), dp_end);
                judge_by(&mut report, &BOUNDS_2D3);
                details["published_bounds"] = json!({ "cd_max": [2.93, 2.97], "cl_max": [0.47, 0.49], "dp_end": [-0.12, -0.11] });
                details["reference_values"] = json!({ "cd_max": 2.950921575, "cd_max_time_s": 3.93625, "cl_max": 0.47795, "cl_max_time_s": 5.693125, "dp_end": -0.1116 });
                details["cd_max_time_s"] = (cd_step as f64 / steps_per_second).into();
                details["cl_max_time_s"] = (cl_step as f64 / steps_per_second).into();
                if let Some(dir) = &self.out {
                    write_history(dir, self.case, &history, steps_per_second, report.stable)?;
                }
                details["health_failure"] = failure.into();
            }
            CylinderCase::Periodic => {
                let total = (16.0 * steps_per_second) as u64;
                let measure_from = (8.0 * steps_per_second) as u64;
                let (history, failure, wall_seconds) = record(&mut sim, total, measure_from);
                report.wall_seconds = wall_seconds;
                report.steps = sim.time();
                report.stable = failure.is_none();
                let cd_max = history
                    .iter()
                    .map(|h| h.1)
                    .fold(f64::NEG_INFINITY, f64::max);
                let cl_max = history
                    .iter()
                    .map(|h| h.2)
                    .fold(f64::NEG_INFINITY, f64::max);
                // Upward zero crossings of the lift give its period.
                let crossings: Vec<f64> = history
                    .windows(2)
                    .filter(|w| w[0].2 < 0.0 && w[1].2 >= 0.0)
                    .map(|w| w[0].0 as f64 + w[0].2 / (w[0].2 - w[1].2))
                    .collect();
                let strouhal = if crossings.len() >= 2 {
                    let period_steps = (crossings[crossings.len() - 1] - crossings[0])
                        / (crossings.len() - 1) as f64;
                    let frequency = steps_per_second / period_steps;
                    0.1 * frequency / (2.0 / 3.0 * self.case.physical_peak())
                } else {
                    f64::NAN
                };
                report.error.insert("cd_max".into(), cd_max);
                report.error.insert("cl_max".into(), cl_max);
                report.error.insert("strouhal".into(), strouhal);
                judge_by(&mut report, &BOUNDS_2D2);
                details["published_bounds"] = json!({ "cd_max": [3.22, 3.24], "cl_max": [0.99, 1.01], "strouhal": [0.295, 0.305] });
                details["lift_periods_measured"] = (crossings.len().saturating_sub(1)).into();
                if let Some(dir) = &self.out {
                    write_history(dir, self.case, &history, steps_per_second, report.stable)?;
                }
                details["health_failure"] = failure.into();
            }
        }
        report.mlups =
            (nx * ny) as f64 * report.steps as f64 / report.wall_seconds.max(1e-12) / 1e6;
        report.details = details;
        Ok(report)
    }
}

/// Bounce-back rule on curved walls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WallArg {
    /// Halfway bounce-back (staircase).
    Halfway,
    /// Linear interpolated bounce-back at the true surface.
    Interpolated,
    /// Quadratic interpolated bounce-back at the true surface (three nodes along each link).
    Quadratic,
}

/// Default cells per cylinder diameter of case 2D-1 (the other cases: [`CylinderCase::default_n`]).
pub const DEFAULT_N: usize = 20;
/// Default cells per cylinder diameter of case 2D-2.
const DEFAULT_N_2D2: usize = 40;

/// `validate cylinder` options.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Benchmark case.
    #[arg(long, value_enum, default_value = "2d-1")]
    pub case: CylinderCase,
    /// Cells per cylinder diameter [default: 20 for 2d-1, 40 for 2d-2 and 2d-3: the coarsest
    /// grids at which the case's published figures lie inside their bounds, but 2d-2's cL max,
    /// 0.2% below its band at 40, 48 and 56 cells].
    #[arg(long, value_parser = super::count, allow_negative_numbers = true)]
    pub n: Option<usize>,
    /// Bounce-back on the cylinder: Bouzidi et al.'s (2001) quadratic or linear interpolation
    /// at the true surface, or halfway (staircase).
    #[arg(long, value_enum, default_value = "quadratic")]
    pub wall: WallArg,
    /// Peak inlet velocity in lattice units (the Mach number: the drag's error grows like its
    /// square, and near 0.03 the lift's frequency reaches the channel's lowest acoustic mode).
    #[arg(long, default_value_t = U_PEAK, allow_negative_numbers = true)]
    pub u_peak: f64,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
    /// 2D-2 and 2D-3: write the drag and lift history (2D-2: over the measured half; 2D-3:
    /// the whole pulse) to `force_history.csv` and its plot against the published bounds to
    /// `forces.png` here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

impl Default for Args {
    fn default() -> Self {
        Self {
            case: CylinderCase::Steady,
            n: None,
            wall: WallArg::Quadratic,
            u_peak: U_PEAK,
            op: OperatorArgs::default(),
            out: None,
        }
    }
}

/// `force_history.csv` (`time_s,cd,cl`, physical time of the benchmark) and `forces.png` with
/// Schaefer & Turek's bounds on the largest drag and lift.
fn write_history(
    dir: &std::path::Path,
    case: CylinderCase,
    history: &[(u64, f64, f64)],
    steps_per_second: f64,
    stable: bool,
) -> Result<()> {
    use super::plot::{Panel, Series};
    use anyhow::Context;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut text = String::from("time_s,cd,cl\n");
    for &(step, cd, cl) in history {
        text.push_str(&format!("{},{cd},{cl}\n", step as f64 / steps_per_second));
    }
    let path = dir.join("force_history.csv");
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    let series = |k: usize| -> Vec<(f64, f64)> {
        history
            .iter()
            .map(|h| {
                (
                    h.0 as f64 / steps_per_second,
                    if k == 0 { h.1 } else { h.2 },
                )
            })
            .collect()
    };
    let (t0, t1) = (
        history
            .first()
            .map_or(0.0, |h| h.0 as f64 / steps_per_second),
        history
            .last()
            .map_or(1.0, |h| h.0 as f64 / steps_per_second),
    );
    let bound = |label: &str, v: f64| {
        Series::new(
            label,
            (0..=12)
                .map(|i| (t0 + (t1 - t0) * i as f64 / 12.0, v))
                .collect(),
        )
    };
    let ours = if stable {
        "lbm-rs"
    } else {
        "lbm-rs (diverged)"
    };
    let (title, cd_bound, cl_bound) = match case {
        CylinderCase::Unsteady => (
            "Schaefer & Turek 2D-3 (Re 0-100-0): drag and lift on the cylinder",
            ("published cD max, 2.93-2.97 (midpoint)", 2.95),
            ("published cL max, 0.47-0.49 (midpoint)", 0.48),
        ),
        _ => (
            "Schaefer & Turek 2D-2 (Re 100): drag and lift on the cylinder",
            ("published cD max, 3.22-3.24 (midpoint)", 3.23),
            ("published cL max, 0.99-1.01 (midpoint)", 1.0),
        ),
    };
    super::plot::draw(
        &dir.join("forces.png"),
        title,
        &[
            Panel {
                title: "drag coefficient".into(),
                x_label: "time (s)".into(),
                y_label: "cD (-)".into(),
                lines: vec![Series::new(ours, series(0))],
                markers: vec![bound(cd_bound.0, cd_bound.1)],
            },
            Panel {
                title: "lift coefficient".into(),
                x_label: "time (s)".into(),
                y_label: "cL (-)".into(),
                lines: vec![Series::new(ours, series(1))],
                markers: vec![bound(cl_bound.0, cl_bound.1)],
            },
        ],
    )
}

/// `conduit validate cylinder`.
pub fn execute(a: &Args) -> Result<Report> {
    let n = a.n.unwrap_or(a.case.default_n());
    check_n("--n", n, 4, "cells per cylinder diameter")?;
    // The channel is 22 n x 4.1 n cells.
    check_grid_memory_streaming(
        "--n",
        (22 * n as u128 + 1) * (5 * n as u128),
        LatticeArg::D2q9,
        a.op.precision,
        a.op.streaming,
    )?;
    if !(a.u_peak > 0.0 && a.u_peak < 0.3) {
        anyhow::bail!(
            "--u-peak = {} is out of range: the lattice inlet velocity must be in (0, 0.3)",
            a.u_peak
        );
    }
    // The default operator is TRT: BGK diverges at the inlet's lower corner in 2D-2 and 2D-3,
    // and in 2D-1 at the default inlet velocity (tau 0.52; see --operator).
    let op = a.op.with_default(OperatorArg::Trt);
    let tau = tau_for(a.case, n, a.u_peak);
    let sp = op.spec(
        tau,
        "--n with --u-peak (the Reynolds number needs more cells per diameter)",
    )?;
    let job = Cylinder {
        case: a.case,
        n,
        kernel: op.kernel.into(),
        streaming: op.streaming.into(),
        wall: match a.wall {
            WallArg::Halfway => lbm_boundaries::WallRule::Halfway,
            WallArg::Interpolated => lbm_boundaries::WallRule::Interpolated,
            WallArg::Quadratic => lbm_boundaries::WallRule::Quadratic,
        },
        u_peak: a.u_peak,
        out: a.out.clone(),
    };
    op.finish(dispatch_2d(op.precision, sp, job)?, LatticeArg::D2q9)
}
