//! The validation cases of a study: each combination runs through the case's own `execute`, with
//! the options a user would give `conduit validate`, so the study measures exactly what that
//! command reports.

use anyhow::{Context, Result, bail};

use super::Row;
use crate::dispatch::{OperatorArg, PrecisionArg, StorageArg};
use crate::report::Report;
use crate::validate::{OperatorArgs, cavity, cylinder, poiseuille, taylor_green};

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
    /// Where each operator diverges on a hard case (`--case`), resolution against Reynolds
    /// number or tau - 1/2, with the error where it did not.
    Stability,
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
            StudyCase::Stability => "stability",
        }
    }
}

/// Relaxation time of the taylor-green and poiseuille sweeps unless `--tau` is given.
pub const STUDY_TAU: f64 = 0.8;

/// The sweep of one validation case.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Which case.
    pub case: StudyCase,
    /// Resolutions.
    pub ns: Vec<usize>,
    /// Operators.
    pub operators: Vec<OperatorArg>,
    /// Precisions.
    pub precisions: Vec<PrecisionArg>,
    /// Storage precisions run beside each precision's own, where it allows them.
    pub storages: Vec<StorageArg>,
    /// Relaxation time (taylor-green, poiseuille).
    pub tau: Option<f64>,
    /// Reynolds number (cavity).
    pub re: Option<f64>,
    /// The CI-sized sweep (cylinder: twice the inlet Mach number, half the steps).
    pub quick: bool,
}

/// Default resolutions, operators and precisions of a case (`quick`: the CI-sized sweep).
pub fn defaults(case: StudyCase, quick: bool) -> (Vec<usize>, Vec<OperatorArg>, Vec<PrecisionArg>) {
    use OperatorArg::{Bgk, Entropic, Kbc, Trt};
    use PrecisionArg::{F32, F64};
    let all_ops = vec![Bgk, Trt, Entropic];
    let both = vec![F32, F64];
    match (case, quick) {
        (StudyCase::TaylorGreen, false) => (vec![16, 32, 64, 128, 256], all_ops, both),
        (StudyCase::TaylorGreen, true) => (vec![16, 32, 64], all_ops, both),
        (StudyCase::Poiseuille, false) => (vec![8, 16, 32, 64], all_ops, both),
        (StudyCase::Poiseuille, true) => (vec![8, 16, 32], all_ops, vec![F64]),
        (StudyCase::Cavity, false) => (vec![33, 65, 129, 257], vec![Bgk, Trt], vec![F64]),
        (StudyCase::Cavity, true) => (vec![17, 33], vec![Bgk], vec![F64]),
        // Below 20 cells per diameter tau = 0.5 + 0.003 n is too close to 1/2 for BGK here
        // (n = 12 and 16 diverge within 600 steps).
        (StudyCase::Cylinder, false) => (vec![20, 24, 28], vec![Bgk], vec![F64]),
        // Quick: twice the inlet Mach number (tau 0.57 at n = 12), 19 s for both grids.
        (StudyCase::Cylinder, true) => (vec![12, 16], vec![Bgk], vec![F64]),
        // Issue 18: 50, 100 and 200 cells across for each entropic operator (about 9 minutes
        // with kbc on 2 cores, the alpha operator about three times that).
        (StudyCase::Conduit, false) => (vec![50, 100, 200], vec![Kbc, Entropic], vec![F64]),
        (StudyCase::Conduit, true) => (vec![40, 44], vec![], vec![F64]),
        (StudyCase::Effects | StudyCase::Stability, _) => (vec![], vec![], vec![]),
    }
}

/// Runs one combination through the case's own command code, as `conduit validate` would with
/// these options.
fn run_case(
    s: &Sweep,
    n: usize,
    operator: OperatorArg,
    precision: PrecisionArg,
    storage: Option<StorageArg>,
) -> Result<Report> {
    let op = OperatorArgs::with(operator, precision);
    match s.case {
        StudyCase::TaylorGreen => taylor_green::execute(&taylor_green::Args {
            n,
            tau: s.tau.unwrap_or(STUDY_TAU),
            storage,
            op,
            ..Default::default()
        }),
        StudyCase::Poiseuille => poiseuille::execute(&poiseuille::Args {
            n,
            tau: Some(s.tau.unwrap_or(STUDY_TAU)),
            op,
            ..Default::default()
        }),
        StudyCase::Cavity => cavity::execute(&cavity::Args {
            n,
            re: s.re.unwrap_or(cavity::DEFAULT_RE),
            storage,
            op,
            ..Default::default()
        }),
        StudyCase::Cylinder => cylinder::execute(&cylinder::Args {
            case: cylinder::CylinderCase::Steady,
            n: Some(n),
            u_peak: if s.quick {
                2.0 * cylinder::STUDY_U_PEAK
            } else {
                cylinder::STUDY_U_PEAK
            },
            op,
            ..Default::default()
        }),
        StudyCase::Conduit | StudyCase::Effects | StudyCase::Stability => {
            bail!("{} is not a validation case", s.case.name())
        }
    }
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
        StudyCase::Conduit | StudyCase::Effects | StudyCase::Stability => {
            bail!("{} is not a validation case", case.name())
        }
    })
}

/// Runs every combination of `sweep`, printing one progress line per run on stderr.
pub fn run(sweep: &Sweep) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let stores = matches!(sweep.case, StudyCase::TaylorGreen | StudyCase::Cavity);
    if !stores && !sweep.storages.is_empty() {
        bail!(
            "--storage: study {} stores its populations in the precision they are computed in (a storage list runs with taylor-green and cavity)",
            sweep.case.name()
        );
    }
    for &operator in &sweep.operators {
        for &precision in &sweep.precisions {
            // The precision's own storage, then each listed one it allows.
            let mut storages = vec![None];
            storages.extend(
                sweep
                    .storages
                    .iter()
                    .filter(|&&st| {
                        StorageArg::resolve(Some(st), precision).is_ok()
                            && st.name() != precision.name()
                    })
                    .map(|&st| Some(st)),
            );
            for (&n, storage) in sweep
                .ns
                .iter()
                .flat_map(|n| storages.iter().map(move |st| (n, *st)))
            {
                let (op, p) = (operator.name(), precision.name());
                let stored = storage.map_or(p, StorageArg::name);
                let report = run_case(sweep, n, operator, precision, storage).with_context(|| {
                    format!(
                        "study {}: validate {} --n {n} --operator {op} --precision {p} --storage {stored}",
                        sweep.case.name(),
                        sweep.case.name()
                    )
                })?;
                let (metric, error) = error_of(sweep.case, &report)?;
                let error = if report.stable { error } else { f64::NAN };
                crate::io::err(&format!(
                    "{}: {op} {p} (stored {stored}) n = {n}: {:.3} s, {metric} = {error:.3e}{}\n",
                    sweep.case.name(),
                    report.wall_seconds,
                    if report.stable { "" } else { " (diverged)" }
                ));
                rows.push(Row {
                    case: sweep.case.name().into(),
                    lattice: report.lattice.clone(),
                    operator: op.into(),
                    precision: p.into(),
                    storage: stored.into(),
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
