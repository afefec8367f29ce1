//! The conduit scene's convergence: the same scene at several resolutions, each disk's
//! trajectory compared with the finest grid's.

use anyhow::{Result, ensure};
use serde::Serialize;

use super::Row;
use crate::dispatch::OperatorArg;
use crate::run::{Options, Outcome, Run};
use crate::scene::Scene;

/// Error metric name: mean distance from the finest grid's trajectory, over the conduit height.
pub const METRIC: &str = "trajectory_distance_over_height";

/// The position of `particle` of `model` at `time`, linear between samples (None outside them).
fn position_at(o: &Outcome, model: usize, particle: usize, time: f64) -> Option<[f64; 2]> {
    let path: Vec<_> = o
        .samples
        .iter()
        .filter(|s| s.model == model && s.particle == particle)
        .collect();
    let after = path.iter().position(|s| s.time >= time)?;
    if after == 0 {
        return ((path[0].time - time).abs() < 1e-12).then_some(path[0].position);
    }
    let (a, b) = (path[after - 1], path[after]);
    let w = (time - a.time) / (b.time - a.time);
    Some([0, 1].map(|k| a.position[k] + w * (b.position[k] - a.position[k])))
}

/// Mean and largest distance between the coarse run's samples and the fine run at the same
/// times, over every model and disk (NaN when no time overlaps).
pub fn distance(coarse: &Outcome, fine: &Outcome) -> (f64, f64) {
    let (mut sum, mut max, mut count) = (0.0, 0.0f64, 0usize);
    for s in &coarse.samples {
        if let Some(p) = position_at(fine, s.model, s.particle, s.time) {
            let d = ((p[0] - s.position[0]).powi(2) + (p[1] - s.position[1]).powi(2)).sqrt();
            sum += d;
            max = max.max(d);
            count += 1;
        }
    }
    if count == 0 {
        return (f64::NAN, f64::NAN);
    }
    (sum / count as f64, max)
}

/// The order p of e(n) = C (n^-p - finest^-p), the distance from the finest grid a p-th order
/// scheme shows (a plain log-log slope would be biased high as n nears the finest). Fitted in
/// log space by a scan over p in (0, 8]; NaN with fewer than two coarse points, and NaN when the
/// best p lies on the scan's edge: the differences then shrink slower (or faster) than any order
/// predicts, i.e. the grids are not in the asymptotic range.
pub fn fitted_order(points: &[(usize, f64)], finest: usize) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(n, e)| *n < finest && e.is_finite() && *e > 0.0)
        .map(|&(n, e)| (n as f64, e))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let nf = finest as f64;
    let misfit = |p: f64| {
        let g: Vec<f64> = pts.iter().map(|(n, _)| n.powf(-p) - nf.powf(-p)).collect();
        // Best ln C for this p, then the squared log residual.
        let ln_c = pts
            .iter()
            .zip(&g)
            .map(|((_, e), g)| e.ln() - g.ln())
            .sum::<f64>()
            / pts.len() as f64;
        pts.iter()
            .zip(&g)
            .map(|((_, e), g)| (e.ln() - ln_c - g.ln()).powi(2))
            .sum::<f64>()
    };
    let mut best = (f64::INFINITY, f64::NAN);
    for k in 1..=800 {
        let p = k as f64 * 0.01;
        let m = misfit(p);
        if m < best.0 {
            best = (m, p);
        }
    }
    if best.1 <= 0.01 || best.1 >= 8.0 {
        return f64::NAN;
    }
    best.1
}

/// One disk of one model between two consecutive grids: the two measures of the paper's case's
/// acceptance (issue 18). Before the first contact the paths are deterministic and should
/// converge; after it the flow's sensitivity takes over, so the mean streamwise speed over the
/// second half of the run is compared instead.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Convergence {
    /// Operator of the series.
    pub operator: String,
    /// Force model.
    pub model: String,
    /// Disk index.
    pub particle: usize,
    /// The coarser grid's cells across.
    pub coarse: usize,
    /// The finer grid's cells across.
    pub fine: usize,
    /// Time (s) until which the paths are compared: the earlier first contact (of either grid)
    /// after the release, or the end of the run.
    pub until_s: f64,
    /// Mean distance (m) between the two paths from the release to `until_s`.
    pub mean_distance_to_contact_m: f64,
    /// Mean streamwise speed (m/s) over the second half of the run, coarse grid.
    pub coarse_speed_m_s: f64,
    /// The same, fine grid.
    pub fine_speed_m_s: f64,
    /// |fine - coarse| / |fine|.
    pub speed_change: f64,
}

/// One model of one grid: the fluid's validity over the run (issue 18 holds every grid of the
/// sweep to `max_density_deviation <= 0.05` and `max_mach < 0.3`) and the fastest disk.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridValidity {
    /// Operator of the series.
    pub operator: String,
    /// Cells across.
    pub n: usize,
    /// Force model.
    pub model: String,
    /// Largest |rho/rho0 - 1| over the fluid cells outside unresolved gaps.
    pub max_density_deviation: f64,
    /// The same in the gaps under the lubrication cut-off (reported, not held to the limit).
    pub max_gap_density_deviation: f64,
    /// Largest local Mach number.
    pub max_mach: f64,
    /// Largest fluid speed (m/s).
    pub max_fluid_speed_m_s: f64,
    /// Largest streamwise disk speed (m/s).
    pub max_particle_streamwise_speed_m_s: f64,
    /// The run's wall time (s), every model together.
    pub wall_seconds: f64,
    /// Why the run stopped early, if it did.
    pub stopped: Option<String>,
}

/// Header of `validity.csv`.
pub const VALIDITY_HEADER: &str = "operator,n,model,max_density_deviation,max_gap_density_deviation,max_mach,max_fluid_speed_m_s,max_particle_streamwise_speed_m_s,wall_seconds,stopped";

/// The validity rows of one finished run.
fn grid_validity(operator: &str, n: usize, o: &Outcome) -> Vec<GridValidity> {
    o.models
        .iter()
        .zip(&o.validity)
        .map(|(model, v)| GridValidity {
            operator: operator.to_string(),
            n,
            model: model.clone(),
            max_density_deviation: v.max_density_deviation,
            max_gap_density_deviation: v.max_gap_density_deviation,
            max_mach: v.max_mach,
            max_fluid_speed_m_s: v.max_fluid_speed_m_s,
            max_particle_streamwise_speed_m_s: v.max_particle_streamwise_speed_m_s,
            wall_seconds: o.wall_seconds,
            stopped: o.failure.clone(),
        })
        .collect()
}

/// Writes `validity.csv`.
pub fn write_validity(path: &std::path::Path, rows: &[GridValidity]) -> Result<()> {
    write_csv(path, VALIDITY_HEADER, rows, |r| {
        format!(
            "{},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.3},{}",
            r.operator,
            r.n,
            r.model,
            r.max_density_deviation,
            r.max_gap_density_deviation,
            r.max_mach,
            r.max_fluid_speed_m_s,
            r.max_particle_streamwise_speed_m_s,
            r.wall_seconds,
            r.stopped.as_deref().unwrap_or("").replace(',', ";")
        )
    })
}

/// Writes `header` and one line per row of `rows` to `path`.
fn write_csv<R>(
    path: &std::path::Path,
    header: &str,
    rows: &[R],
    line: impl Fn(&R) -> String,
) -> Result<()> {
    let mut text = String::from(header);
    text.push('\n');
    for r in rows {
        text.push_str(&line(r));
        text.push('\n');
    }
    std::fs::write(path, text).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))
}

/// Markdown lines: each grid's fluid validity per model, and its wall time.
pub fn validity_markdown(rows: &[GridValidity]) -> String {
    use std::fmt::Write as _;
    let mut text = String::from(
        "\n| operator | n | model | max \\|rho/rho0 - 1\\| (in unresolved gaps) | max Mach | fastest fluid (m/s) | fastest disk along x (m/s) | wall (s) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            text,
            "| {} | {} | {} | {:.4} ({:.4}) | {:.3} | {:.3} | {:.3} | {:.1}{} |",
            r.operator,
            r.n,
            r.model,
            r.max_density_deviation,
            r.max_gap_density_deviation,
            r.max_mach,
            r.max_fluid_speed_m_s,
            r.max_particle_streamwise_speed_m_s,
            r.wall_seconds,
            r.stopped
                .as_deref()
                .map(|f| format!(" (stopped: {f})"))
                .unwrap_or_default()
        );
    }
    text
}

/// Header of `convergence.csv`.
pub const CONVERGENCE_HEADER: &str = "operator,model,particle,coarse,fine,until_s,mean_distance_to_contact_m,coarse_speed_m_s,fine_speed_m_s,speed_change";

/// Time of the first contact of `particle` of `model` at or after `from` (None: none).
fn first_contact(o: &Outcome, model: usize, particle: usize, from: f64) -> Option<f64> {
    o.collisions
        .iter()
        .filter(|c| c.model == model && c.time >= from)
        .filter(|c| c.particle == particle || c.other.parse::<usize>() == Ok(particle))
        .map(|c| c.time)
        .reduce(f64::min)
}

/// Mean streamwise speed of `particle` of `model` between the first sample at or after `from`
/// and the last sample (NaN with fewer than two).
fn mean_speed(o: &Outcome, model: usize, particle: usize, from: f64) -> f64 {
    let path: Vec<_> = o
        .samples
        .iter()
        .filter(|s| s.model == model && s.particle == particle && s.time >= from)
        .collect();
    match (path.first(), path.last()) {
        (Some(a), Some(b)) if b.time > a.time => {
            (b.position[0] - a.position[0]) / (b.time - a.time)
        }
        _ => f64::NAN,
    }
}

/// The convergence measures of each model and disk between consecutive grids of `runs` (sorted
/// by cells across; all healthy), for a scene released at `release` and run to `duration`.
pub fn convergence(
    operator: &str,
    runs: &[(usize, &Outcome)],
    release: f64,
    duration: f64,
) -> Vec<Convergence> {
    let mut out = Vec::new();
    for pair in runs.windows(2) {
        let ((nc, c), (nf, f)) = (pair[0], pair[1]);
        for (model, name) in c.models.iter().enumerate() {
            let particles = c
                .samples
                .iter()
                .filter(|s| s.model == model)
                .map(|s| s.particle + 1)
                .max()
                .unwrap_or(0);
            for particle in 0..particles {
                let until = [
                    first_contact(c, model, particle, release),
                    first_contact(f, model, particle, release),
                ]
                .into_iter()
                .flatten()
                .fold(duration, f64::min);
                let (mut sum, mut count) = (0.0, 0usize);
                for s in c.samples.iter().filter(|s| {
                    s.model == model
                        && s.particle == particle
                        && s.time >= release
                        && s.time <= until
                }) {
                    if let Some(p) = position_at(f, model, particle, s.time) {
                        sum += ((p[0] - s.position[0]).powi(2) + (p[1] - s.position[1]).powi(2))
                            .sqrt();
                        count += 1;
                    }
                }
                let half = 0.5 * duration;
                let (vc, vf) = (
                    mean_speed(c, model, particle, half),
                    mean_speed(f, model, particle, half),
                );
                out.push(Convergence {
                    operator: operator.into(),
                    model: name.clone(),
                    particle,
                    coarse: nc,
                    fine: nf,
                    until_s: until,
                    mean_distance_to_contact_m: if count > 0 {
                        sum / count as f64
                    } else {
                        f64::NAN
                    },
                    coarse_speed_m_s: vc,
                    fine_speed_m_s: vf,
                    speed_change: (vf - vc).abs() / vf.abs(),
                });
            }
        }
    }
    out
}

/// Writes `rows` as `convergence.csv`.
pub fn write_convergence(path: &std::path::Path, rows: &[Convergence]) -> Result<()> {
    write_csv(path, CONVERGENCE_HEADER, rows, |r| {
        format!(
            "{},{},{},{},{},{:.6},{:.6e},{:.6e},{:.6e},{:.6e}",
            r.operator,
            r.model,
            r.particle,
            r.coarse,
            r.fine,
            r.until_s,
            r.mean_distance_to_contact_m,
            r.coarse_speed_m_s,
            r.fine_speed_m_s,
            r.speed_change
        )
    })
}

/// Markdown lines: for each model and disk, the mean distance to first contact between each pair
/// of consecutive grids and its ratio to the coarser pair's (under 1/2: converging), and the change
/// of the second-half speed between the two finest grids (issue 18 asks for under 5%).
pub fn convergence_markdown(rows: &[Convergence]) -> String {
    use std::fmt::Write as _;
    let mut text = String::from(
        "\n| operator | model | disk | grids | mean distance to first contact (m) | ratio to the coarser pair | second-half speed (m/s) | change |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let coarser = rows.iter().find(|c| {
            c.operator == r.operator
                && c.model == r.model
                && c.particle == r.particle
                && c.fine == r.coarse
        });
        let ratio = coarser
            .map(|c| {
                format!(
                    "{:.2}",
                    r.mean_distance_to_contact_m / c.mean_distance_to_contact_m
                )
            })
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            text,
            "| {} | {} | {} | {}-{} | {:.3e} | {} | {:.4} -> {:.4} | {:.1}% |",
            r.operator,
            r.model,
            r.particle,
            r.coarse,
            r.fine,
            r.mean_distance_to_contact_m,
            ratio,
            r.coarse_speed_m_s,
            r.fine_speed_m_s,
            100.0 * r.speed_change
        );
    }
    text
}

/// What one series of `study conduit` measured.
pub struct Series {
    /// One row per grid (the finest has no error).
    pub rows: Vec<Row>,
    /// The largest distance (m) of each grid from the finest.
    pub max_distances: Vec<f64>,
    /// The convergence measures between consecutive grids (empty when a run stopped).
    pub convergence: Vec<Convergence>,
    /// Each grid's fluid validity per model.
    pub validity: Vec<GridValidity>,
}

/// Runs `base` with `cells_across` = each of `ns` (with `operator` if given) and compares each
/// with the finest.
pub fn run(base: &Scene, ns: &[usize], operator: Option<OperatorArg>) -> Result<Series> {
    ensure!(
        !base.particles.disk.is_empty(),
        "study conduit: the scene has no disks, so there is no trajectory to converge"
    );
    let mut runs = Vec::new();
    for &n in ns {
        let mut scene = base.clone();
        scene.lattice.cells_across = n;
        scene.run.field_interval = 0.0;
        if let Some(op) = operator {
            scene.lattice.operator = op;
        }
        let mut run = Run::new(scene)?;
        run.run_to_end(&Options::default())?;
        let o = run.outcome();
        crate::errln!(
            "conduit: cells_across = {n}: {} steps, {:.3} s{}",
            o.steps,
            o.wall_seconds,
            o.failure
                .as_deref()
                .map(|f| format!(" (stopped: {f})"))
                .unwrap_or_default()
        );
        runs.push((n, run));
    }
    let finest = ns.iter().copied().max().unwrap_or(0);
    let height = base.conduit.height;
    let fine = runs
        .iter()
        .find(|(n, _)| *n == finest)
        .map(|(_, r)| r.outcome().clone());
    let mut rows = Vec::new();
    let mut max_distances = Vec::new();
    let mut validity = Vec::new();
    for (n, run) in &runs {
        let o = run.outcome();
        validity.extend(grid_validity(run.scene().lattice.operator.name(), *n, o));
        let d = run.derived();
        let stable = o.failure.is_none();
        let fine_ok = fine.as_ref().is_some_and(|f| f.failure.is_none());
        let (mean, max) = match &fine {
            Some(f) if *n != finest && stable && fine_ok => distance(o, f),
            _ => (f64::NAN, f64::NAN),
        };
        max_distances.push(max);
        let updates = (d.nx * d.ny) as f64 * o.steps as f64 * o.models.len() as f64;
        rows.push(Row {
            case: "conduit".into(),
            lattice: "d2q9".into(),
            operator: run.scene().lattice.operator.name().into(),
            precision: "f64".into(),
            storage: "f64".into(),
            n: *n,
            steps: o.steps,
            wall_seconds: o.wall_seconds,
            mlups: updates / o.wall_seconds.max(1e-12) / 1e6,
            error_metric: METRIC.into(),
            error: mean / height,
            stable,
        });
    }
    let mut sorted: Vec<(usize, &Outcome)> = runs.iter().map(|(n, r)| (*n, r.outcome())).collect();
    sorted.sort_by_key(|(n, _)| *n);
    let measures = if sorted.iter().all(|(_, o)| o.failure.is_none()) {
        let name = runs
            .first()
            .map(|(_, r)| r.scene().lattice.operator.name())
            .unwrap_or_default();
        convergence(
            name,
            &sorted,
            base.particles.release_time,
            base.run.duration,
        )
    } else {
        Vec::new()
    };
    Ok(Series {
        rows,
        max_distances,
        convergence: measures,
        validity,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::Sample;

    fn outcome(samples: &[(f64, f64)]) -> Outcome {
        Outcome {
            models: vec!["m".into()],
            steps: 0,
            samples: samples
                .iter()
                .map(|&(t, x)| Sample {
                    model: 0,
                    particle: 0,
                    step: 0,
                    time: t,
                    position: [x, 0.0],
                    velocity: [0.0; 2],
                    omega: 0.0,
                    ..Sample::default()
                })
                .collect(),
            collisions: vec![],
            impulses: 0,
            wall_seconds: 0.0,
            phases: Default::default(),
            entropic: vec![None],
            validity: vec![],
            failure: None,
            fields: vec![],
            interrupted: None,
            run_id: String::new(),
        }
    }

    #[test]
    fn fitted_order_recovers_a_known_order_against_the_finest_grid() {
        let finest = 50;
        let pts: Vec<(usize, f64)> = [30, 36, 42]
            .iter()
            .map(|&n| {
                (
                    n,
                    3.0 * ((n as f64).powf(-2.0) - (finest as f64).powf(-2.0)),
                )
            })
            .collect();
        assert!((fitted_order(&pts, finest) - 2.0).abs() < 0.011);
        assert!(fitted_order(&pts[..1], finest).is_nan());
        // Differences that barely shrink fit no order.
        assert!(fitted_order(&[(30, 1.0), (42, 0.99)], finest).is_nan());
    }

    #[test]
    fn convergence_compares_paths_until_the_first_contact_and_speeds_over_the_second_half() {
        // Coarse: x = 0.01 + 0.5 t; fine: x = 0.5 t, so 0.01 apart until the contact at t = 0.4;
        // then the coarse disk keeps 0.5 m/s and the fine one slows to 0.4 m/s.
        let times: Vec<f64> = (0..=20).map(|k| k as f64 * 0.05).collect();
        let coarse = outcome(
            &times
                .iter()
                .map(|&t| (t, 0.01 + 0.5 * t))
                .collect::<Vec<_>>(),
        );
        let mut fine = outcome(
            &times
                .iter()
                .map(|&t| {
                    (
                        t,
                        if t <= 0.5 {
                            0.5 * t
                        } else {
                            0.25 + 0.4 * (t - 0.5)
                        },
                    )
                })
                .collect::<Vec<_>>(),
        );
        fine.collisions.push(crate::run::Contact {
            model: 0,
            time: 0.4,
            kind: "particle-wall".into(),
            particle: 0,
            other: "bed".into(),
            point: [0.2, 0.0],
            normal_impulse: 1.0,
        });
        let rows = convergence("kbc", &[(50, &coarse), (100, &fine)], 0.1, 1.0);
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert_eq!((r.coarse, r.fine, r.particle), (50, 100, 0));
        assert!((r.until_s - 0.4).abs() < 1e-12, "{r:?}");
        assert!((r.mean_distance_to_contact_m - 0.01).abs() < 1e-12, "{r:?}");
        assert!((r.coarse_speed_m_s - 0.5).abs() < 1e-12, "{r:?}");
        assert!((r.fine_speed_m_s - 0.4).abs() < 1e-12, "{r:?}");
        assert!((r.speed_change - 0.25).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn distance_interpolates_the_fine_run_in_time() {
        // The fine disk moves at x = t; the coarse one at x = t + 0.1, sampled at other times.
        let fine = outcome(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]);
        let coarse = outcome(&[(0.5, 0.6), (1.5, 1.6)]);
        let (mean, max) = distance(&coarse, &fine);
        assert!((mean - 0.1).abs() < 1e-12 && (max - 0.1).abs() < 1e-12);
        // A coarse sample past the fine run's end is not compared.
        let late = outcome(&[(3.0, 0.0)]);
        assert!(distance(&late, &fine).0.is_nan());
    }
}
