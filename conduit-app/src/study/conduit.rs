//! The conduit scene's convergence: the same scene at several resolutions, each disk's
//! trajectory compared with the finest grid's.

use anyhow::{Result, ensure};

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

/// Runs `base` with `cells_across` = each of `ns` (with `operator` if given) and compares each
/// with the finest. Returns the rows (the finest has no error) and the largest distances (m).
pub fn run(
    base: &Scene,
    ns: &[usize],
    operator: Option<OperatorArg>,
) -> Result<(Vec<Row>, Vec<f64>)> {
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
    for (n, run) in &runs {
        let o = run.outcome();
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
            n: *n,
            steps: o.steps,
            wall_seconds: o.wall_seconds,
            mlups: updates / o.wall_seconds.max(1e-12) / 1e6,
            error_metric: METRIC.into(),
            error: mean / height,
            stable,
        });
    }
    Ok((rows, max_distances))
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
