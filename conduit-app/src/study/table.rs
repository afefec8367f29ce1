//! The study's table: one row per run (error and stepping time), its CSV, the fitted order and
//! cost of each series, the Pareto front, and the markdown summary.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::report::observed_order;

/// Observed order a second-order case must show in each series (issue: slope -2 +- 0.15).
pub const ORDER_BAND: (f64, f64) = (1.85, 2.15);

/// Target errors of the markdown table.
pub const TARGETS: [f64; 4] = [1e-2, 1e-3, 1e-4, 1e-5];

/// One configuration's outcome: a row of `study.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// Case name.
    pub case: String,
    /// Lattice.
    pub lattice: String,
    /// Collision operator.
    pub operator: String,
    /// Precision.
    pub precision: String,
    /// What the populations were stored in (the precision itself unless a study asked for less).
    pub storage: String,
    /// Resolution (the case's characteristic cells).
    pub n: usize,
    /// Steps run.
    pub steps: u64,
    /// Stepping wall time (s).
    pub wall_seconds: f64,
    /// Million lattice-node updates per second.
    pub mlups: f64,
    /// What `error` measures.
    pub error_metric: String,
    /// Error against the reference (NaN where the run diverged or is the reference itself).
    pub error: f64,
    /// Whether the run stayed healthy.
    pub stable: bool,
}

impl Row {
    /// Operator and precision (and storage, where less than the precision), the series this
    /// row belongs to.
    pub fn series(&self) -> String {
        if self.storage == self.precision {
            format!("{}/{}", self.operator, self.precision)
        } else {
            format!("{}/{}/{}", self.operator, self.precision, self.storage)
        }
    }

    /// The precision column of the tables: the precision, and its storage where less.
    pub fn precision_label(&self) -> String {
        if self.storage == self.precision {
            self.precision.clone()
        } else {
            format!("{} ({} storage)", self.precision, self.storage)
        }
    }

    /// Whether the row has a usable error (healthy run, finite error).
    pub fn measured(&self) -> bool {
        self.stable && self.error.is_finite() && self.error > 0.0
    }
}

/// Header of `study.csv`.
pub const CSV_HEADER: &str =
    "case,lattice,operator,precision,n,steps,wall_seconds,mlups,error_metric,error,stable,storage";

/// Header of a `study.csv` written before the storage column (read back with the storage
/// equal to the precision).
pub const CSV_HEADER_BEFORE_STORAGE: &str =
    "case,lattice,operator,precision,n,steps,wall_seconds,mlups,error_metric,error,stable";

/// Writes `rows` as CSV.
pub fn write_csv(path: &Path, rows: &[Row]) -> Result<()> {
    let mut text = String::from(CSV_HEADER);
    text.push('\n');
    for r in rows {
        writeln!(
            text,
            "{},{},{},{},{},{},{:.6},{:.3},{},{:.6e},{},{}",
            r.case,
            r.lattice,
            r.operator,
            r.precision,
            r.n,
            r.steps,
            r.wall_seconds,
            r.mlups,
            r.error_metric,
            r.error,
            r.stable,
            r.storage
        )
        .expect("writing to a String");
    }
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// What one operator/precision series shows: its observed order and, in single precision or
/// reduced storage, where round-off takes over.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SeriesFit {
    /// `operator/precision`.
    pub series: String,
    /// Negated least-squares slope of log(error) against log(n), over the points before the
    /// floor.
    pub order: f64,
    /// Points fitted.
    pub points: usize,
    /// f32 compute or reduced storage only: the resolution past which round-off shows in the
    /// error, where refining improves it by less than 2x or by more than second order allows
    /// (a step's local order above [`ORDER_BAND`]: round-off of the right sign cancelling part
    /// of the discretisation error): the round-off floor. None if every step kept to second
    /// order, and for f64.
    pub floor_n: Option<usize>,
    /// The error at `floor_n`.
    pub floor_error: Option<f64>,
}

/// Fits every series of `rows` (healthy points only, sorted by n).
pub fn fit_series(rows: &[Row]) -> Vec<SeriesFit> {
    let mut groups: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.measured()) {
        groups.entry(r.series()).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|(series, mut pts)| {
            pts.sort_by_key(|r| r.n);
            let mut last = pts.len();
            let mut floor = None;
            // Only single precision is searched for a round-off floor; an f64 series that stops
            // converging (a case's modelling error, or exactness to round-off) is fitted as it is.
            let single = pts
                .first()
                .is_some_and(|r| r.precision == "f32" || r.storage != r.precision);
            for k in 1..pts.len() {
                let (coarse, fine) = (pts[k - 1], pts[k]);
                let local_order =
                    (coarse.error / fine.error).ln() / (fine.n as f64 / coarse.n as f64).ln();
                if single && (fine.error > 0.5 * coarse.error || local_order > ORDER_BAND.1) {
                    floor = Some(pts[k - 1]);
                    last = k;
                    break;
                }
            }
            let ns: Vec<usize> = pts[..last].iter().map(|r| r.n).collect();
            let errs: Vec<f64> = pts[..last].iter().map(|r| r.error).collect();
            let order = if ns.len() >= 2 {
                observed_order(&ns, &errs)
            } else {
                f64::NAN
            };
            SeriesFit {
                series,
                order,
                points: ns.len(),
                floor_n: floor.map(|r| r.n),
                floor_error: floor.map(|r| r.error),
            }
        })
        .collect()
}

/// The rows no faster row beats in error, fastest first.
pub fn pareto(rows: &[Row]) -> Vec<&Row> {
    let mut pts: Vec<&Row> = rows.iter().filter(|r| r.measured()).collect();
    pts.sort_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds));
    let mut best = f64::INFINITY;
    pts.into_iter()
        .filter(|r| {
            let keep = r.error < best;
            best = best.min(r.error);
            keep
        })
        .collect()
}

/// The cheapest healthy row whose error reaches `target`.
pub fn cheapest(rows: &[Row], target: f64) -> Option<&Row> {
    rows.iter()
        .filter(|r| r.measured() && r.error <= target)
        .min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds))
}

/// The markdown shown on stdout: every row, each series' fit, the cheapest per target.
pub fn markdown(title: &str, rows: &[Row], fits: &[SeriesFit]) -> String {
    let mut s = format!("## {title}\n\n");
    let metric = rows.first().map(|r| r.error_metric.as_str()).unwrap_or("");
    s.push_str(&format!(
        "| operator | precision | n | steps | wall (s) | MLUPS | {metric} |\n|---|---|---|---|---|---|---|\n"
    ));
    for r in rows {
        let err = if r.stable {
            format!("{:.3e}", r.error)
        } else {
            "diverged".into()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.4} | {:.1} | {} |\n",
            r.operator,
            r.precision_label(),
            r.n,
            r.steps,
            r.wall_seconds,
            r.mlups,
            err
        ));
    }
    if !fits.is_empty() {
        s.push_str(
            "\n| series | observed order | points | round-off floor from n |\n|---|---|---|---|\n",
        );
        for f in fits {
            let floor = match (f.floor_n, f.floor_error) {
                (Some(n), Some(e)) => format!("{n} (error {e:.2e})"),
                _ => "-".into(),
            };
            let order = if f.order.is_finite() {
                format!("{:.3}", f.order)
            } else {
                "none fits".into()
            };
            s.push_str(&format!(
                "| {} | {order} | {} | {floor} |\n",
                f.series, f.points
            ));
        }
    }
    s.push_str(
        "\n| target error | cheapest configuration | wall (s) | error |\n|---|---|---|---|\n",
    );
    for t in TARGETS {
        match cheapest(rows, t) {
            Some(r) => s.push_str(&format!(
                "| {t:.0e} | {} {} n = {} | {:.4} | {:.2e} |\n",
                r.operator, r.precision, r.n, r.wall_seconds, r.error
            )),
            None => s.push_str(&format!("| {t:.0e} | not reached | - | - |\n")),
        }
    }
    s
}

/// The data lines of the CSV at `path` whose first line is `header`, each split into its
/// `fields` comma-separated fields, with its line number; errors name the file and line.
pub(crate) fn read_rows(
    path: &Path,
    header: &str,
    fields: std::ops::RangeInclusive<usize>,
) -> Result<Vec<(usize, Vec<String>)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == header => {}
        _ => anyhow::bail!(
            "{}: line 1: not the expected CSV (its header must be {header})",
            path.display()
        ),
    }
    let mut rows = Vec::new();
    for (i, line) in lines.filter(|(_, l)| !l.trim().is_empty()) {
        let f: Vec<String> = line.split(',').map(String::from).collect();
        if !fields.contains(&f.len()) {
            anyhow::bail!(
                "{}: line {}: {} fields where {}-{} are expected, in `{line}`",
                path.display(),
                i + 1,
                f.len(),
                fields.start(),
                fields.end()
            );
        }
        rows.push((i + 1, f));
    }
    Ok(rows)
}

/// A field of line `line` of `path` parsed as `T`; the error names the file, line and column.
pub(crate) fn field<T: std::str::FromStr>(
    path: &Path,
    line: usize,
    fields: &[String],
    k: usize,
    column: &str,
) -> Result<T> {
    fields[k].parse().map_err(|_| {
        anyhow::anyhow!(
            "{}: line {line}: column {column} = `{}` is not a valid value",
            path.display(),
            fields[k]
        )
    })
}

/// The rows of a `study.csv` written by [`write_csv`]; errors name the file and line.
pub fn read_csv(path: &Path) -> Result<Vec<Row>> {
    let before_storage = std::fs::read_to_string(path)
        .map(|t| t.lines().next().map(str::trim) == Some(CSV_HEADER_BEFORE_STORAGE))
        .unwrap_or(false);
    let (header, fields) = if before_storage {
        (CSV_HEADER_BEFORE_STORAGE, 11..=11)
    } else {
        (CSV_HEADER, 12..=12)
    };
    read_rows(path, header, fields)?
        .into_iter()
        .map(|(line, f)| {
            let get = |k: usize, column: &str| field::<f64>(path, line, &f, k, column);
            Ok(Row {
                case: f[0].clone(),
                lattice: f[1].clone(),
                operator: f[2].clone(),
                precision: f[3].clone(),
                storage: f.get(11).unwrap_or(&f[3]).clone(),
                n: field(path, line, &f, 4, "n")?,
                steps: field(path, line, &f, 5, "steps")?,
                wall_seconds: get(6, "wall_seconds")?,
                mlups: get(7, "mlups")?,
                error_metric: f[8].clone(),
                error: get(9, "error")?,
                stable: field(path, line, &f, 10, "stable")?,
            })
        })
        .collect()
}
