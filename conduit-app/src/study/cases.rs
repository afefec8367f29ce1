//! The validation cases of a study: each combination runs as the `conduit validate` command a user
//! would type, so the study measures exactly what that command reports.

use anyhow::{Context, Result, bail};
use clap::Parser;

use super::Row;
use crate::cli::{Cli, execute};
use crate::report::Report;
use crate::validate::cylinder;

/// Cases with a reference that `conduit study` sweeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StudyCase {
    /// Decaying Taylor-Green vortex: relative L2 velocity error against the analytical solution.
    TaylorGreen,
    /// Body-force Poiseuille channel: relative L2 velocity error against the parabola.
    Poiseuille,
    /// Lid-driven cavity: largest centreline velocity difference from Ghia et al. (1982), per lid
    /// velocity.
    Cavity,
    /// Schaefer & Turek 2D-1 cylinder: relative drag-coefficient error.
    Cylinder,
    /// The conduit scene: trajectory difference from its own finest grid.
    Conduit,
    /// The default scene with each effect switched off in turn: time per phase.
    Effects,
}

impl StudyCase {
    /// Lower-case name, as in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            StudyCase::TaylorGreen => "taylor-green",
            StudyCase::Poiseuille => "poiseuille",
            StudyCase::Cavity => "cavity",
            StudyCase::Cylinder => "cylinder",
            StudyCase::Conduit => "conduit",
            StudyCase::Effects => "effects",
        }
    }
}

/// The sweep of one validation case.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Which case.
    pub case: StudyCase,
    /// Resolutions.
    pub ns: Vec<usize>,
    /// Operators (`bgk`, `trt`, `entropic`, `kbc`).
    pub operators: Vec<String>,
    /// Precisions (`f32`, `f64`).
    pub precisions: Vec<String>,
    /// Relaxation time (taylor-green, poiseuille).
    pub tau: Option<f64>,
    /// Reynolds number (cavity).
    pub re: Option<f64>,
    /// The CI-sized sweep (cylinder: twice the inlet Mach number, half the steps).
    pub quick: bool,
}

/// Default resolutions, operators and precisions of a case (`quick`: the CI-sized sweep).
pub fn defaults(
    case: StudyCase,
    quick: bool,
) -> (Vec<usize>, Vec<&'static str>, Vec<&'static str>) {
    let all_ops = vec!["bgk", "trt", "entropic"];
    let both = vec!["f32", "f64"];
    match (case, quick) {
        (StudyCase::TaylorGreen, false) => (vec![16, 32, 64, 128, 256], all_ops, both),
        (StudyCase::TaylorGreen, true) => (vec![16, 32, 64], all_ops, both),
        (StudyCase::Poiseuille, false) => (vec![8, 16, 32, 64], all_ops, both),
        (StudyCase::Poiseuille, true) => (vec![8, 16, 32], all_ops, vec!["f64"]),
        (StudyCase::Cavity, false) => (vec![33, 65, 129, 257], vec!["bgk", "trt"], vec!["f64"]),
        (StudyCase::Cavity, true) => (vec![17, 33], vec!["bgk"], vec!["f64"]),
        // Below 20 cells per diameter tau = 0.5 + 0.003 n is too close to 1/2 for BGK here
        // (n = 12 and 16 diverge within 600 steps).
        (StudyCase::Cylinder, false) => (vec![20, 24, 28], vec!["bgk"], vec!["f64"]),
        // Quick: twice the inlet Mach number (tau 0.57 at n = 12), 19 s for both grids.
        (StudyCase::Cylinder, true) => (vec![12, 16], vec!["bgk"], vec!["f64"]),
        (StudyCase::Conduit, false) => (vec![40, 44, 47, 50], vec![], vec!["f64"]),
        (StudyCase::Conduit, true) => (vec![40, 44], vec![], vec!["f64"]),
        (StudyCase::Effects, _) => (vec![], vec![], vec![]),
    }
}

/// The command line of one combination, as a user would type it.
fn command(s: &Sweep, n: usize, operator: &str, precision: &str) -> Vec<String> {
    let mut args: Vec<String> = ["conduit", "validate", s.case.name()]
        .iter()
        .map(|a| a.to_string())
        .collect();
    let mut push = |k: &str, v: String| {
        args.push(format!("--{k}"));
        args.push(v);
    };
    push("n", n.to_string());
    push("operator", operator.into());
    push("precision", precision.into());
    match s.case {
        StudyCase::TaylorGreen | StudyCase::Poiseuille => {
            push("tau", s.tau.unwrap_or(0.8).to_string())
        }
        StudyCase::Cavity => push("re", s.re.unwrap_or(100.0).to_string()),
        StudyCase::Cylinder => {
            push("case", "2d-1".into());
            if s.quick {
                push("u-peak", (2.0 * cylinder::U_PEAK).to_string());
            }
        }
        StudyCase::Conduit | StudyCase::Effects => {}
    }
    args
}

/// The case's error metric from its report.
fn error_of(case: StudyCase, report: &Report) -> Result<(String, f64)> {
    let get = |k: &str| {
        report
            .error
            .get(k)
            .copied()
            .with_context(|| format!("the {} report has no metric {k}", case.name()))
    };
    Ok(match case {
        StudyCase::TaylorGreen | StudyCase::Poiseuille => {
            ("l2_velocity".into(), get("l2_velocity")?)
        }
        StudyCase::Cavity => (
            "max_centreline_error_ghia".into(),
            get("max_du_ghia")?.max(get("max_dv_ghia")?),
        ),
        StudyCase::Cylinder => (
            "cd_relative_error".into(),
            (get("cd")? - cylinder::CD_REFERENCE).abs() / cylinder::CD_REFERENCE,
        ),
        StudyCase::Conduit | StudyCase::Effects => {
            bail!("{} is not a validation case", case.name())
        }
    })
}

/// Runs every combination of `sweep`, printing one progress line per run on stderr.
pub fn run(sweep: &Sweep) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for operator in &sweep.operators {
        for precision in &sweep.precisions {
            for &n in &sweep.ns {
                // The caller's thread pool is already in place: no --threads here.
                let args = command(sweep, n, operator, precision);
                let cli = Cli::try_parse_from(&args)
                    .with_context(|| format!("study {}: {}", sweep.case.name(), args.join(" ")))?;
                let report = execute(&cli).with_context(|| {
                    format!("study {}: {}", sweep.case.name(), args[1..].join(" "))
                })?;
                let (metric, error) = error_of(sweep.case, &report)?;
                let error = if report.stable { error } else { f64::NAN };
                eprintln!(
                    "{}: {operator} {precision} n = {n}: {:.3} s, {metric} = {error:.3e}{}",
                    sweep.case.name(),
                    report.wall_seconds,
                    if report.stable { "" } else { " (diverged)" }
                );
                rows.push(Row {
                    case: sweep.case.name().into(),
                    lattice: report.lattice.clone(),
                    operator: operator.clone(),
                    precision: precision.clone(),
                    n,
                    steps: report.steps,
                    wall_seconds: report.wall_seconds,
                    mlups: report.mlups,
                    error_metric: metric,
                    error,
                    stable: report.stable,
                });
            }
        }
    }
    Ok(rows)
}
