//! `conduit study`: what accuracy costs in time.
//!
//! Each case runs every combination of resolution, operator and precision through exactly the
//! code its `validate` (or `run`) command runs, and records the error against the case's reference
//! beside the stepping time. The outputs are `study.csv`, `study.png` (error against wall time,
//! log-log, one series per operator/precision, the Pareto front) and a markdown table of the
//! cheapest configuration reaching each target error. `study effects` times the default scene with
//! each effect switched off in turn.

pub mod cases;
pub mod conduit;
pub mod effects;
pub mod plot;
pub mod stability;
mod table;

use std::path::Path;

use anyhow::{Context, Result};

use crate::dispatch::{OperatorArg, PrecisionArg, StorageArg};
use crate::report::{Provenance, Report};
use crate::scene::Scene;
use cases::{StudyCase, Sweep};
pub use table::{
    CSV_HEADER, CSV_HEADER_BEFORE_STORAGE, ORDER_BAND, Row, SeriesFit, TARGETS, cheapest,
    fit_series, markdown, pareto, read_csv, write_csv,
};
pub(crate) use table::{field, read_rows};

/// `study` options.
#[derive(Debug, Clone, clap::Args)]
pub struct StudyArgs {
    /// Case: a validation case with a reference, the conduit scene against its finest grid, or
    /// `effects` (the scene with each effect switched off in turn).
    #[arg(value_enum)]
    pub case: StudyCase,
    /// Resolutions, comma separated (each case's own n: cells per side, channel width, cells per
    /// cylinder diameter, the scene's cells_across); default: the case's sweep.
    #[arg(long, value_delimiter = ',', value_parser = crate::validate::count, allow_negative_numbers = true)]
    pub n: Vec<usize>,
    /// Operators, comma separated (default: bgk,trt,entropic, or the case's usual ones).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub operator: Vec<OperatorArg>,
    /// Precisions, comma separated (default: f32,f64 where the case runs both).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub precision: Vec<PrecisionArg>,
    /// Storage precisions, comma separated (taylor-green, cavity): beside each precision's own series,
    /// one stored in each of these that it allows (f32 under f64, f16 under f32).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub storage: Vec<StorageArg>,
    /// Output folder for study.csv and study.png (effects: effects.csv); default study-CASE.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// The CI-sized sweep (each case under 30 s on 2 cores; cylinder at twice the inlet Mach).
    #[arg(long)]
    pub quick: bool,
    /// Relaxation time (taylor-green and poiseuille; default 0.8).
    #[arg(long, allow_negative_numbers = true)]
    pub tau: Option<f64>,
    /// Reynolds number (cavity; default 100, a Ghia table); stability: the values swept,
    /// comma separated.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub re: Vec<f64>,
    /// Stability study: the hard case swept (default cavity).
    #[arg(long = "case", value_enum)]
    pub stability_case: Option<stability::StabilityCase>,
    /// Stability study of taylor-green: the values of tau - 1/2 swept, comma separated.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub tau_excess: Vec<f64>,
    /// Scene file (conduit and effects; default: the default scene).
    #[arg(long)]
    pub scene: Option<std::path::PathBuf>,
    /// Redraw study.png (stability: stability.png, effects: effects.png) from the CSV already
    /// in --out, running nothing: the figures in `docs/study` are regenerated this way.
    #[arg(long)]
    pub replot: bool,
}

/// The plot title of a study of `case` (the cavity names its Reynolds number).
fn title_of(case: StudyCase, re: Option<f64>) -> String {
    match case {
        StudyCase::Cavity => format!(
            "cavity Re {}: error against Ghia et al. (1982) vs time",
            re.unwrap_or(crate::validate::cavity::DEFAULT_RE)
        ),
        StudyCase::Conduit => "conduit scene: distance from the finest grid vs time".to_string(),
        c => format!("{}: error vs time", c.name()),
    }
}

/// `--replot`: the study's picture drawn again from its CSV in `out`.
fn replot(a: &StudyArgs, out: &Path) -> Result<Report> {
    let mut report = crate::validate::blank_report(&format!("study-{}", a.case.name()), "", 0, "");
    match a.case {
        StudyCase::Effects => {
            let rows = effects::read_csv(&out.join("effects.csv"))?;
            effects::draw(&out.join("effects.png"), &rows)?;
        }
        StudyCase::Stability => {
            let case = a.stability_case.unwrap_or(stability::StabilityCase::Cavity);
            let rows = stability::read_csv(&out.join("stability.csv"))?;
            stability::draw(&out.join("stability.png"), case, &rows)?;
            report.n = rows.iter().map(|r| r.n).max().unwrap_or(0);
        }
        case => {
            let rows = read_csv(&out.join("study.csv"))?;
            plot::draw(
                &out.join("study.png"),
                &title_of(case, a.re.first().copied()),
                &rows,
            )?;
            report.n = rows.iter().map(|r| r.n).max().unwrap_or(0);
        }
    }
    report.passed = true;
    report.details = serde_json::json!({ "replotted": out.display().to_string() });
    Ok(report)
}

/// Writes study.csv and study.png into `out` (created if needed).
pub fn write_outputs(out: &Path, title: &str, rows: &[Row]) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    write_csv(&out.join("study.csv"), rows)?;
    plot::draw(&out.join("study.png"), title, rows)
}

fn scene_of(a: &StudyArgs) -> Result<Scene> {
    match &a.scene {
        Some(path) => Scene::from_file(path),
        None => Ok(Scene::default()),
    }
}

fn print_markdown(text: &str, json: bool) {
    if json {
        crate::io::err(text);
    } else {
        crate::io::out(text);
    }
}

/// Runs `conduit study` and returns its report (the markdown goes to stdout, or to stderr with
/// `--json`).
pub fn execute(a: &StudyArgs, json: bool) -> Result<Report> {
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| format!("study-{}", a.case.name()).into());
    if a.replot {
        return replot(a, &out);
    }
    if a.case == StudyCase::Effects {
        return effects_report(a, &out, json);
    }
    if a.case == StudyCase::Stability {
        return stability_report(a, &out, json);
    }
    if a.stability_case.is_some() || !a.tau_excess.is_empty() {
        anyhow::bail!("--case and --tau-excess belong to study stability");
    }
    if a.re.len() > 1 {
        anyhow::bail!(
            "--re takes one value for study {} (a list only for study stability)",
            a.case.name()
        );
    }
    let (default_ns, default_ops, default_precisions) = cases::defaults(a.case, a.quick);
    let ns = if a.n.is_empty() {
        default_ns
    } else {
        a.n.clone()
    };
    let mut convergence = Vec::new();
    let mut validity = Vec::new();
    let mut rows = match a.case {
        StudyCase::Conduit => {
            if a.precision.contains(&PrecisionArg::F32) {
                anyhow::bail!("--precision f32: the conduit app runs in f64 only");
            }
            if !a.storage.is_empty() {
                anyhow::bail!(
                    "--storage: the conduit app stores its populations in f64 (a storage list runs with taylor-green and cavity)"
                );
            }
            let mut base = scene_of(a)?;
            if a.quick {
                base.run.duration = base.run.duration.min(0.1);
            }
            let chosen = if a.operator.is_empty() {
                &default_ops
            } else {
                &a.operator
            };
            // No operator named anywhere (the quick sweep): the scene's own.
            let operators: Vec<Option<OperatorArg>> = if chosen.is_empty() {
                vec![None]
            } else {
                chosen.iter().map(|o| Some(*o)).collect()
            };
            let mut rows = Vec::new();
            for op in operators {
                let series = conduit::run(&base, &ns, op)?;
                rows.extend(series.rows);
                convergence.extend(series.convergence);
                validity.extend(series.validity);
            }
            rows
        }
        _ => {
            let sweep = Sweep {
                case: a.case,
                ns,
                operators: if a.operator.is_empty() {
                    default_ops
                } else {
                    a.operator.clone()
                },
                precisions: if a.precision.is_empty() {
                    default_precisions
                } else {
                    a.precision.clone()
                },
                storages: a.storage.clone(),
                tau: a.tau,
                re: a.re.first().copied(),
                quick: a.quick,
            };
            cases::run(&sweep)?
        }
    };
    rows.sort_by_key(|r| (r.series(), r.n));
    let title = title_of(a.case, a.re.first().copied());
    let mut fits = fit_series(&rows);
    if a.case == StudyCase::Conduit {
        // Against its own finest grid the error is C (n^-p - finest^-p), not a power law.
        for f in &mut fits {
            let pts: Vec<(usize, f64)> = rows
                .iter()
                .filter(|r| r.series() == f.series)
                .map(|r| (r.n, r.error))
                .collect();
            let finest = rows.iter().map(|r| r.n).max().unwrap_or(0);
            f.order = conduit::fitted_order(&pts, finest);
            f.points = pts
                .iter()
                .filter(|(n, e)| *n < finest && e.is_finite())
                .count();
            f.floor_n = None;
            f.floor_error = None;
        }
    }
    let mut text = markdown(&title, &rows, &fits);
    if a.case == StudyCase::Conduit {
        text.push_str(&conduit::validity_markdown(&validity));
        text.push_str(&conduit::convergence_markdown(&convergence));
    }
    print_markdown(&text, json);
    write_outputs(&out, &title, &rows)?;
    if a.case == StudyCase::Conduit {
        conduit::write_convergence(&out.join("convergence.csv"), &convergence)?;
        conduit::write_validity(&out.join("validity.csv"), &validity)?;
    }
    let mut report = crate::validate::blank_report(
        &format!("study-{}", a.case.name()),
        "",
        rows.iter().map(|r| r.n).max().unwrap_or(0),
        reference(a.case),
    );
    let distinct = |f: fn(&Row) -> &str| {
        let mut v: Vec<&str> = rows.iter().map(f).collect();
        v.sort_unstable();
        v.dedup();
        v.join(",")
    };
    report.stamp(&Provenance::conduit(&distinct(|r| &r.operator)));
    report.lattice = rows
        .first()
        .map(|r| r.lattice.as_str())
        .unwrap_or("d2q9")
        .into();
    report.precision = distinct(|r| &r.precision);
    report.steps = rows.iter().map(|r| r.steps).sum();
    report.wall_seconds = rows.iter().map(|r| r.wall_seconds).sum();
    report.mlups =
        rows.iter().map(|r| r.mlups * r.wall_seconds).sum::<f64>() / report.wall_seconds.max(1e-12);
    report.stable = rows.iter().all(|r| r.stable);
    for f in &fits {
        let key = f.series.replace('/', "_");
        report.error.insert(format!("order_{key}"), f.order);
        if let Some(n) = f.floor_n {
            report.error.insert(format!("floor_n_{key}"), n as f64);
        }
        if a.case == StudyCase::TaylorGreen {
            report
                .tolerance
                .insert(format!("order_{key}_min"), ORDER_BAND.0);
            report
                .tolerance
                .insert(format!("order_{key}_max"), ORDER_BAND.1);
        }
    }
    report.details = serde_json::json!({
        "convergence": convergence,
        "validity": validity,
        "rows": rows,
        "series": fits,
        "pareto": pareto(&rows),
        "targets": TARGETS.iter().map(|&t| serde_json::json!({
            "target": t,
            "cheapest": cheapest(&rows, t),
        })).collect::<Vec<_>>(),
        "out": out,
        "markdown": text,
    });
    report.judge();
    Ok(report)
}

fn reference(case: StudyCase) -> &'static str {
    match case {
        StudyCase::TaylorGreen => crate::validate::taylor_green::REFERENCE,
        StudyCase::Poiseuille => crate::validate::poiseuille::REFERENCE,
        StudyCase::Cavity => crate::validate::cavity::REFERENCE,
        StudyCase::Cylinder => crate::validate::cylinder::REFERENCE,
        StudyCase::Conduit => "the same scene on its finest grid (no published reference)",
        StudyCase::Effects => "none: times only",
        StudyCase::Stability => {
            "each case's own reference (cavity: Ghia et al. 1982; taylor-green: analytical; shear-layer: none, energy only)"
        }
    }
}

fn stability_report(a: &StudyArgs, out: &Path, json: bool) -> Result<Report> {
    use stability::StabilityCase;
    if !a.precision.is_empty() || !a.storage.is_empty() || a.tau.is_some() || a.scene.is_some() {
        anyhow::bail!(
            "study stability takes no --precision, --storage, --tau or --scene: it runs f64, sweeping --re (or --tau-excess for taylor-green)"
        );
    }
    let case = a.stability_case.unwrap_or(StabilityCase::Cavity);
    let (default_ns, default_values) = stability::defaults(case, a.quick);
    let given = if case == StabilityCase::TaylorGreen {
        if !a.re.is_empty() {
            anyhow::bail!("--re: study stability --case taylor-green sweeps --tau-excess instead");
        }
        &a.tau_excess
    } else {
        if !a.tau_excess.is_empty() {
            anyhow::bail!(
                "--tau-excess: study stability --case {} sweeps --re instead",
                case.name()
            );
        }
        &a.re
    };
    let values = if given.is_empty() {
        default_values
    } else {
        given.clone()
    };
    stability::check_values(case, &values)?;
    let ns = if a.n.is_empty() {
        default_ns
    } else {
        a.n.clone()
    };
    let operators = if a.operator.is_empty() {
        stability::DEFAULT_OPERATORS.to_vec()
    } else {
        a.operator.clone()
    };
    let rows = stability::run(case, &ns, &values, &operators)?;
    let text = stability::markdown(case, &rows);
    print_markdown(&text, json);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    stability::write_csv(&out.join("stability.csv"), &rows)?;
    stability::draw(&out.join("stability.png"), case, &rows)?;
    let mut report = crate::validate::blank_report(
        "study-stability",
        "d2q9",
        ns.iter().copied().max().unwrap_or(0),
        reference(StudyCase::Stability),
    );
    let mut names: Vec<&str> = rows.iter().map(|r| r.operator.as_str()).collect();
    names.dedup();
    report.stamp(&Provenance::conduit(&names.join(",")));
    report.steps = rows.iter().map(|r| r.steps).sum();
    report.wall_seconds = rows.iter().map(|r| r.wall_seconds).sum();
    let updates: f64 = rows
        .iter()
        .map(|r| (r.n * r.n) as f64 * r.steps as f64)
        .sum();
    report.mlups = updates / report.wall_seconds.max(1e-12) / 1e6;
    // Divergence is what the map records, not a failure of the study.
    report.stable = true;
    for op in &names {
        let healthy = rows
            .iter()
            .filter(|r| r.operator == *op && r.stable)
            .count();
        report
            .error
            .insert(format!("healthy_points_{op}"), healthy as f64);
    }
    report.details = serde_json::json!({
        "case": case.name(), "rows": rows, "out": out, "markdown": text,
    });
    report.judge();
    Ok(report)
}

fn effects_report(a: &StudyArgs, out: &Path, json: bool) -> Result<Report> {
    if !a.n.is_empty() || !a.operator.is_empty() || !a.precision.is_empty() || !a.storage.is_empty()
    {
        anyhow::bail!(
            "study effects takes no --n, --operator, --precision or --storage: it runs the scene as given with each effect switched off"
        );
    }
    let base = scene_of(a)?;
    // Quick: 0.02 s past the release, so that every phase runs.
    let rows = effects::run(&base, a.quick.then_some(base.particles.release_time + 0.02))?;
    let text = effects::markdown(&rows);
    print_markdown(&text, json);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    effects::write_csv(&out.join("effects.csv"), &rows)?;
    effects::draw(&out.join("effects.png"), &rows)?;
    let mut report = crate::validate::blank_report(
        "study-effects",
        "d2q9",
        base.lattice.cells_across,
        reference(StudyCase::Effects),
    );
    report.stamp(&Provenance::conduit(base.lattice.operator.name()));
    report.steps = rows.iter().map(|r| r.steps).sum();
    report.wall_seconds = rows.iter().map(|r| r.wall_seconds).sum();
    // Every variant must complete but those that say why they may not.
    report.stable = rows
        .iter()
        .filter(|r| r.may_stop.is_empty())
        .all(|r| r.stable);
    let phase = |name: &str, f: fn(&crate::run::Phases) -> f64| {
        rows.iter()
            .find(|r| r.variant == name)
            .map(|r| f(&r.phases))
    };
    for (key, value) in [
        (
            "collisions_s_without_collisions",
            phase("no-collisions", |p| p.collisions),
        ),
        (
            "particles_s_without_particles",
            phase("fluid-only", |p| p.particles),
        ),
        (
            "collisions_s_without_particles",
            phase("fluid-only", |p| p.collisions),
        ),
    ] {
        if let Some(v) = value {
            report.error.insert(key.into(), v);
            report.tolerance.insert(format!("{key}_max"), 0.0);
        }
    }
    report.details = serde_json::json!({ "rows": rows, "out": out, "markdown": text });
    report.judge();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(op: &str, p: &str, n: usize, wall: f64, error: f64) -> Row {
        Row {
            case: "t".into(),
            lattice: "d2q9".into(),
            operator: op.into(),
            precision: p.into(),
            storage: p.into(),
            n,
            steps: 1,
            wall_seconds: wall,
            mlups: 1.0,
            error_metric: "e".into(),
            error,
            stable: true,
        }
    }

    /// `--replot` reads back what the study wrote: the same rows (values chosen exact in the
    /// CSV's precision), and a damaged line is named with its number and column.
    #[test]
    fn study_csv_reads_back_and_names_a_bad_line() {
        let dir = std::env::temp_dir().join(format!("conduit-readback-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("study.csv");
        let mut rows = vec![
            row("bgk", "f64", 16, 1.5, 0.0125),
            row("trt", "f32", 32, 0.25, f64::NAN),
        ];
        rows[1].stable = false;
        write_csv(&path, &rows).unwrap();
        let back = read_csv(&path).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], rows[0]);
        assert!(back[1].error.is_nan() && !back[1].stable && back[1].n == 32);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, text.replacen(",16,", ",sixteen,", 1)).unwrap();
        let e = read_csv(&path).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("column n"), "{e}");
        // A row stored in less precision keeps its storage and series.
        let mut stored = row("bgk", "f32", 16, 1.0, 0.5);
        stored.storage = "f16".into();
        write_csv(&path, std::slice::from_ref(&stored)).unwrap();
        let back = read_csv(&path).unwrap();
        assert_eq!(back, vec![stored]);
        assert_eq!(back[0].series(), "bgk/f32/f16");
        assert_eq!(back[0].precision_label(), "f32 (f16 storage)");
        // A study.csv written before the storage column (docs/study) reads as stored in its
        // precision.
        let old =
            format!("{CSV_HEADER_BEFORE_STORAGE}\nt,d2q9,bgk,f64,16,1,1.5,1.0,e,1.25e-2,true\n");
        std::fs::write(&path, old).unwrap();
        let back = read_csv(&path).unwrap();
        assert_eq!(back, vec![row("bgk", "f64", 16, 1.5, 0.0125)]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn second_order_series_has_order_two_and_no_floor() {
        let rows: Vec<Row> = [16, 32, 64]
            .iter()
            .map(|&n| row("bgk", "f64", n, n as f64, 5.0 / (n * n) as f64))
            .collect();
        let fits = fit_series(&rows);
        assert_eq!(fits.len(), 1);
        assert!((fits[0].order - 2.0).abs() < 1e-12);
        assert_eq!(fits[0].floor_n, None);
    }

    /// An f32 step that gains more than second order allows is round-off too (measured:
    /// Taylor-Green BGK f32 1.21e-3 at n = 64, 2.10e-4 at 128, 4.66e-4 at 256): the floor is
    /// where it starts, and the fit stops there.
    #[test]
    fn a_step_beyond_second_order_marks_the_floor() {
        let errs = [1.964e-2, 4.847e-3, 1.209e-3, 2.100e-4, 4.664e-4];
        let rows: Vec<Row> = [16, 32, 64, 128, 256]
            .iter()
            .zip(errs)
            .map(|(&n, e)| row("bgk", "f32", n, n as f64, e))
            .collect();
        let fits = fit_series(&rows);
        assert_eq!(fits[0].floor_n, Some(64));
        assert_eq!(fits[0].points, 3);
        assert!((fits[0].order - 2.01).abs() < 0.01, "{}", fits[0].order);
    }

    #[test]
    fn a_floor_is_found_where_refining_stops_paying() {
        let errs = [4e-2, 1e-2, 2.5e-3, 2e-3];
        let rows: Vec<Row> = [16, 32, 64, 128]
            .iter()
            .zip(errs)
            .map(|(&n, e)| row("bgk", "f32", n, n as f64, e))
            .collect();
        let fits = fit_series(&rows);
        assert_eq!(fits[0].floor_n, Some(64));
        assert_eq!(fits[0].points, 3);
        assert!((fits[0].order - 2.0).abs() < 1e-12);
    }

    #[test]
    fn pareto_keeps_only_rows_no_faster_row_beats() {
        let rows = vec![
            row("a", "f64", 1, 1.0, 1e-2),
            row("b", "f64", 1, 2.0, 2e-2),
            row("c", "f64", 1, 3.0, 1e-3),
        ];
        let front: Vec<&str> = pareto(&rows).iter().map(|r| r.operator.as_str()).collect();
        assert_eq!(front, ["a", "c"]);
        assert_eq!(
            cheapest(&rows, 1.5e-2).map(|r| r.operator.as_str()),
            Some("a")
        );
        assert_eq!(
            cheapest(&rows, 5e-3).map(|r| r.operator.as_str()),
            Some("c")
        );
        assert!(cheapest(&rows, 1e-4).is_none());
    }
}
