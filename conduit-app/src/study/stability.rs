//! `conduit study stability`: where each collision operator stays healthy, and how accurate it is
//! there.
//!
//! One hard case (the lid-driven cavity, the double shear layer, or the Taylor-Green vortex close
//! to tau = 1/2) runs for every operator on a grid of resolution against Reynolds number
//! (tau - 1/2 for Taylor-Green), each point through the case's own `validate` code. Each point
//! records whether the run stayed healthy (the step it stopped at if not), its error against the
//! case's reference where it did, and its stepping time: `stability.csv`, and `stability.png` with
//! one panel per operator.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::Serialize;

use crate::dispatch::OperatorArg;
use crate::report::Report;
use crate::validate::{OperatorArgs, cavity, shear_layer, taylor_green};

/// The hard cases the stability study sweeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StabilityCase {
    /// Lid-driven cavity, Re = U N / nu: largest centreline difference from Ghia et al. (1982)
    /// at a steady state (Re 100, 400, 1000, 3200, 5000, 7500, 10000).
    Cavity,
    /// Doubly periodic shear layer (kappa 80, delta 0.05, u0 0.04) over 4 convective times, Re =
    /// u0 N / nu: the kinetic energy lost (1 - E/E0; no published reference).
    ShearLayer,
    /// Taylor-Green vortex at tau - 1/2 down to 1e-5 (u0 = 1.28 / N) over at most 5 convective
    /// times: relative L2 velocity error against the analytical decay.
    TaylorGreen,
}

impl StabilityCase {
    /// Lower-case name, as in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            StabilityCase::Cavity => "cavity",
            StabilityCase::ShearLayer => "shear-layer",
            StabilityCase::TaylorGreen => "taylor-green",
        }
    }

    /// The swept parameter: its CSV name and its axis label.
    pub fn parameter(self) -> (&'static str, &'static str) {
        match self {
            StabilityCase::Cavity => ("re", "Reynolds number U N / nu"),
            StabilityCase::ShearLayer => ("re", "Reynolds number u0 N / nu"),
            StabilityCase::TaylorGreen => ("tau_minus_half", "tau - 1/2"),
        }
    }

    /// The error each point reports.
    pub fn metric(self) -> &'static str {
        match self {
            StabilityCase::Cavity => "max_centreline_error_ghia",
            StabilityCase::ShearLayer => "kinetic_energy_lost",
            StabilityCase::TaylorGreen => "l2_velocity",
        }
    }
}

/// The default sweep of a case: resolutions and parameter values.
pub fn defaults(case: StabilityCase, quick: bool) -> (Vec<usize>, Vec<f64>) {
    match (case, quick) {
        (StabilityCase::Cavity, false) => (vec![33, 65, 129], vec![100.0, 1000.0, 3200.0, 10000.0]),
        (StabilityCase::Cavity, true) => (vec![17, 33], vec![100.0, 1000.0]),
        (StabilityCase::ShearLayer, false) => (vec![32, 64, 128], vec![1e4, 1e5, 1e6]),
        (StabilityCase::ShearLayer, true) => (vec![32], vec![1e4, 1e6]),
        (StabilityCase::TaylorGreen, false) => {
            (vec![16, 32, 64], vec![1e-1, 1e-2, 1e-3, 1e-4, 1e-5])
        }
        (StabilityCase::TaylorGreen, true) => (vec![16, 32], vec![1e-2, 1e-5]),
    }
}

/// Operators the map compares unless `--operator` is given.
pub const DEFAULT_OPERATORS: [OperatorArg; 4] = [
    OperatorArg::Bgk,
    OperatorArg::Trt,
    OperatorArg::Kbc,
    OperatorArg::Entropic,
];

/// Cavity runs stop after this many lid passages N / U if not steady.
pub const CAVITY_PASSAGES: f64 = 300.0;

/// One point of the map: a row of `stability.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StabilityRow {
    /// Case name.
    pub case: String,
    /// Collision operator.
    pub operator: String,
    /// Cells per side.
    pub n: usize,
    /// What `value` is (`re` or `tau_minus_half`).
    pub parameter: String,
    /// The swept parameter's value.
    pub value: f64,
    /// Relaxation time of the run.
    pub tau: f64,
    /// Steps run.
    pub steps: u64,
    /// Stepping wall time (s).
    pub wall_seconds: f64,
    /// Whether the run stayed healthy to its end.
    pub stable: bool,
    /// The step at which the health check stopped it.
    pub diverged_at_step: Option<u64>,
    /// What `error` measures.
    pub error_metric: String,
    /// Error against the reference (NaN where the run diverged or no reference exists).
    pub error: f64,
    /// Whether the case's own judgement passed (a steady state within tolerance for the cavity).
    pub passed: bool,
}

/// Header of `stability.csv`.
pub const CSV_HEADER: &str = "case,operator,n,parameter,value,tau,steps,wall_seconds,stable,diverged_at_step,error_metric,error,passed";

/// Runs one point through the case's own command code.
fn run_point(case: StabilityCase, operator: OperatorArg, n: usize, value: f64) -> Result<Report> {
    let op = OperatorArgs::with(operator, crate::dispatch::PrecisionArg::F64);
    match case {
        StabilityCase::Cavity => cavity::execute(&cavity::Args {
            n,
            re: value,
            max_steps: Some((CAVITY_PASSAGES * n as f64 / cavity::U_LID) as u64),
            op,
            ..Default::default()
        }),
        StabilityCase::ShearLayer => shear_layer::execute(&shear_layer::Args {
            n,
            re: value,
            op,
            ..Default::default()
        }),
        StabilityCase::TaylorGreen => {
            let tau = 0.5 + value;
            let (nu, k) = (value / 3.0, 2.0 * std::f64::consts::PI / n as f64);
            let u0 = 0.04 * 32.0 / n as f64;
            let e_folding = 1.0 / (2.0 * nu * k * k);
            let steps = e_folding.min(5.0 * n as f64 / u0).round().max(1.0) as u64;
            taylor_green::execute(&taylor_green::Args {
                n,
                tau,
                steps: Some(steps),
                op,
                ..Default::default()
            })
        }
    }
}

/// The point's error from its report.
fn error_of(case: StabilityCase, report: &Report) -> f64 {
    let get = |k: &str| report.error.get(k).copied().unwrap_or(f64::NAN);
    if !report.stable {
        return f64::NAN;
    }
    match case {
        StabilityCase::Cavity => get("max_du_ghia").max(get("max_dv_ghia")),
        StabilityCase::ShearLayer => 1.0 - get("kinetic_energy_ratio"),
        StabilityCase::TaylorGreen => get("l2_velocity"),
    }
}

/// The diverging step a report records, wherever its case keeps it.
fn diverged_at(report: &Report) -> Option<u64> {
    let d = &report.details;
    d["health_failure"]["step"]
        .as_u64()
        .or_else(|| d["diverged_at_step"].as_u64())
        .or_else(|| (!report.stable).then_some(report.steps))
}

/// Runs every point, printing one progress line per run on stderr.
pub fn run(
    case: StabilityCase,
    ns: &[usize],
    values: &[f64],
    operators: &[OperatorArg],
) -> Result<Vec<StabilityRow>> {
    let (parameter, _) = case.parameter();
    let mut rows = Vec::new();
    for &operator in operators {
        for &n in ns {
            for &value in values {
                let report = run_point(case, operator, n, value).with_context(|| {
                    format!(
                        "study stability --case {}: {} n = {n}, {parameter} = {value}",
                        case.name(),
                        operator.name()
                    )
                })?;
                let error = error_of(case, &report);
                let diverged = (!report.stable).then(|| diverged_at(&report)).flatten();
                crate::io::err(&format!(
                    "stability {}: {} n = {n} {parameter} = {value:e}: {:.2} s, {}\n",
                    case.name(),
                    operator.name(),
                    report.wall_seconds,
                    match diverged {
                        Some(step) => format!("diverged at step {step}"),
                        None => format!("{} = {error:.3e}", case.metric()),
                    }
                ));
                rows.push(StabilityRow {
                    case: case.name().into(),
                    operator: report.operator.clone(),
                    n,
                    parameter: parameter.into(),
                    value,
                    tau: report.details["tau"].as_f64().unwrap_or(f64::NAN),
                    steps: report.steps,
                    wall_seconds: report.wall_seconds,
                    stable: report.stable,
                    diverged_at_step: diverged,
                    error_metric: case.metric().into(),
                    error,
                    passed: report.passed,
                });
            }
        }
    }
    Ok(rows)
}

/// Writes `rows` as CSV.
pub fn write_csv(path: &Path, rows: &[StabilityRow]) -> Result<()> {
    let mut text = String::from(CSV_HEADER);
    text.push('\n');
    for r in rows {
        writeln!(
            text,
            "{},{},{},{},{:e},{:.8},{},{:.6},{},{},{},{:.6e},{}",
            r.case,
            r.operator,
            r.n,
            r.parameter,
            r.value,
            r.tau,
            r.steps,
            r.wall_seconds,
            r.stable,
            r.diverged_at_step
                .map(|s| s.to_string())
                .unwrap_or_default(),
            r.error_metric,
            r.error,
            r.passed
        )
        .expect("writing to a String");
    }
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// The rows of a `stability.csv` written by [`write_csv`]; errors name the file and line.
pub fn read_csv(path: &Path) -> Result<Vec<StabilityRow>> {
    use super::{field, read_rows};
    read_rows(path, CSV_HEADER, 13..=13)?
        .into_iter()
        .map(|(line, f)| {
            let get = |k: usize, column: &str| field::<f64>(path, line, &f, k, column);
            Ok(StabilityRow {
                case: f[0].clone(),
                operator: f[1].clone(),
                n: field(path, line, &f, 2, "n")?,
                parameter: f[3].clone(),
                value: get(4, "value")?,
                tau: get(5, "tau")?,
                steps: field(path, line, &f, 6, "steps")?,
                wall_seconds: get(7, "wall_seconds")?,
                stable: field(path, line, &f, 8, "stable")?,
                diverged_at_step: match f[9].as_str() {
                    "" => None,
                    _ => Some(field(path, line, &f, 9, "diverged_at_step")?),
                },
                error_metric: f[10].clone(),
                error: get(11, "error")?,
                passed: field(path, line, &f, 12, "passed")?,
            })
        })
        .collect()
}

/// The map's axes: the distinct resolutions and swept values, ascending.
fn axes(rows: &[StabilityRow]) -> (Vec<usize>, Vec<f64>) {
    let mut ns: Vec<usize> = rows.iter().map(|r| r.n).collect();
    ns.sort_unstable();
    ns.dedup();
    let mut values: Vec<f64> = rows.iter().map(|r| r.value).collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    (ns, values)
}

/// The markdown map: one table per operator, resolutions down, parameter values across.
pub fn markdown(case: StabilityCase, rows: &[StabilityRow]) -> String {
    let (parameter, label) = case.parameter();
    let mut s = format!(
        "## Stability map: {} ({label} across, cells per side down; {} where healthy)\n",
        case.name(),
        case.metric()
    );
    let mut operators: Vec<&str> = rows.iter().map(|r| r.operator.as_str()).collect();
    operators.dedup();
    let (ns, values) = axes(rows);
    for op in operators {
        let _ = write!(s, "\n### {op}\n\n| n \\ {parameter} |");
        for v in &values {
            let _ = write!(s, " {v:e} |");
        }
        s.push_str("\n|---|");
        s.push_str(&"---|".repeat(values.len()));
        s.push('\n');
        for &n in &ns {
            let _ = write!(s, "| {n} |");
            for &v in &values {
                let cell = rows
                    .iter()
                    .find(|r| r.operator == op && r.n == n && r.value == v)
                    .map(cell_text)
                    .unwrap_or_else(|| "-".into());
                let _ = write!(s, " {cell} |");
            }
            s.push('\n');
        }
    }
    s
}

/// What a map cell says: the error and time, or where the run stopped.
fn cell_text(r: &StabilityRow) -> String {
    match (r.stable, r.diverged_at_step) {
        (false, Some(step)) => format!("diverged at step {step}"),
        (false, None) => "diverged".into(),
        (true, _) if r.error.is_finite() => {
            let failed = if r.passed { "" } else { " (not passed)" };
            format!("{:.2e}{failed}, {:.1} s", r.error, r.wall_seconds)
        }
        (true, _) => format!("stable, {:.1} s", r.wall_seconds),
    }
}

/// Checks the swept values of `case`.
pub fn check_values(case: StabilityCase, values: &[f64]) -> Result<()> {
    for &v in values {
        if !(v > 0.0 && v.is_finite()) {
            let (parameter, _) = case.parameter();
            bail!(
                "--{} = {v} is out of range: each value must be finite and > 0",
                if parameter == "re" {
                    "re"
                } else {
                    "tau-excess"
                }
            );
        }
    }
    Ok(())
}

/// Draws the map into `path`: one panel per operator, the swept parameter across (log), the
/// resolution up (log); a filled disc where the run stayed healthy, labelled with its error, a
/// hollow one where it stayed healthy but failed its case's check, a cross where it diverged,
/// labelled with the step.
pub fn draw(path: &Path, case: StabilityCase, rows: &[StabilityRow]) -> Result<()> {
    use plotters::prelude::*;
    crate::canvas::register_font();
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot draw {}: {e}", path.display());
    let mut operators: Vec<&str> = rows.iter().map(|r| r.operator.as_str()).collect();
    operators.dedup();
    let columns = operators.len().clamp(1, 2);
    let lines = operators.len().div_ceil(columns).max(1);
    let size = ((560 * columns as u32).max(1120), 420 * lines as u32 + 84);
    let root = crate::canvas::Canvas::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (_, label) = case.parameter();
    let title = format!(
        "Stability map, {}: filled disc = healthy, hollow = healthy but failed its check, x = diverged",
        case.name()
    );
    let legend = format!(
        "labels: the error where healthy, {}; the step where diverged",
        super::plot::metric_label(case.metric())
    );
    let root = root
        .titled(&title, ("sans-serif", 16))
        .map_err(|e| err(&e))?
        .titled(&legend, ("sans-serif", 14))
        .map_err(|e| err(&e))?;
    if rows.is_empty() {
        root.present().map_err(|e| err(&e))?;
        return Ok(());
    }
    let (ns, values) = axes(rows);
    // Categorical axes: one column per swept value, one line per resolution, evenly spaced.
    let column = |v: f64| values.iter().position(|&w| w == v).unwrap_or(0);
    let line = |n: usize| ns.iter().position(|&m| m == n).unwrap_or(0);
    let panels = root.split_evenly((lines, columns));
    for (panel, op) in panels.iter().zip(&operators) {
        let mut chart = ChartBuilder::on(panel)
            .caption(*op, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..values.len() as f64 - 0.5, -0.5..ns.len() as f64 - 0.5)
            .map_err(|e| err(&e))?;
        // Labels only at the whole positions, where the points sit.
        let at_whole = |v: f64| (v - v.round()).abs() < 1e-9 && v >= -1e-9;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(format!("{label} (-)"))
            .y_desc("cells per side n")
            .x_labels(values.len())
            .y_labels(ns.len())
            .x_label_formatter(&|&v| {
                values
                    .get(v.round() as usize)
                    .filter(|_| at_whole(v))
                    .map(|w| format!("{w:e}"))
                    .unwrap_or_default()
            })
            .y_label_formatter(&|&v| {
                ns.get(v.round() as usize)
                    .filter(|_| at_whole(v))
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            })
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        let ok = RGBColor(30, 130, 60);
        let bad = RGBColor(200, 30, 30);
        let font = ("sans-serif", 12).into_font();
        for r in rows.iter().filter(|r| r.operator == *op) {
            let at = (column(r.value) as f64, line(r.n) as f64);
            let text = match (r.stable, r.diverged_at_step) {
                (false, Some(step)) => format!("step {step}"),
                (false, None) => "diverged".into(),
                (true, _) if r.error.is_finite() => format!("{:.1e}", r.error),
                (true, _) => "healthy".into(),
            };
            if r.stable {
                let style = if r.passed {
                    ok.filled()
                } else {
                    ok.stroke_width(2)
                };
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(at)
                            + Circle::new((0, 0), 6, style)
                            + Text::new(text, (-22, 10), font.clone().color(&ok)),
                    ))
                    .map_err(|e| err(&e))?;
            } else {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(at)
                            + Cross::new((0, 0), 6, bad.stroke_width(2))
                            + Text::new(text, (-24, 10), font.clone().color(&bad)),
                    ))
                    .map_err(|e| err(&e))?;
            }
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(operator: &str, n: usize, value: f64, diverged: Option<u64>) -> StabilityRow {
        StabilityRow {
            case: "cavity".into(),
            operator: operator.into(),
            n,
            parameter: "re".into(),
            value,
            tau: 0.51,
            steps: diverged.unwrap_or(1000),
            wall_seconds: 1.5,
            stable: diverged.is_none(),
            diverged_at_step: diverged,
            error_metric: StabilityCase::Cavity.metric().into(),
            error: if diverged.is_none() { 0.012 } else { f64::NAN },
            passed: diverged.is_none(),
        }
    }

    #[test]
    fn the_markdown_map_has_a_cell_per_point_and_names_the_diverging_step() {
        let rows = vec![
            row("bgk", 33, 100.0, None),
            row("bgk", 33, 1000.0, Some(300)),
            row("kbc", 33, 100.0, None),
            row("kbc", 33, 1000.0, None),
        ];
        let text = markdown(StabilityCase::Cavity, &rows);
        assert!(text.contains("### bgk") && text.contains("### kbc"));
        assert!(text.contains("| 33 | 1.20e-2, 1.5 s | diverged at step 300 |"));
        assert!(text.contains("| 33 | 1.20e-2, 1.5 s | 1.20e-2, 1.5 s |"));
    }

    #[test]
    fn swept_values_must_be_positive_and_finite() {
        assert!(check_values(StabilityCase::Cavity, &[100.0, 1e4]).is_ok());
        let e = check_values(StabilityCase::TaylorGreen, &[1e-3, f64::NAN]).unwrap_err();
        assert!(e.to_string().contains("--tau-excess"), "{e}");
        let e = check_values(StabilityCase::Cavity, &[-1.0]).unwrap_err();
        assert!(e.to_string().contains("--re = -1"), "{e}");
    }
}
