//! The end of a conduit run: every output file, `summary.json`, and the `--json` report.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::{Value, json};

use super::output::{inside_conduit, trajectory_difference, write_collisions, write_trajectories};
use super::{Run, plot};
use crate::report::Report;

/// The lattice parameters a user checks before a run, one line each.
pub fn describe(run: &Run) -> String {
    let d = run.derived();
    let s = run.scene();
    let mut text = format!(
        "grid {} x {} cells, dx {:.4e} m, dt {:.4e} s, {} steps ({} s)\n\
         tau {:.6} (lattice viscosity {:.3e}), Mach {:.4}, Re {:.0} (u_max H / nu)\n\
         operator {}, force models {}\n",
        d.nx,
        d.ny,
        d.dx,
        d.dt,
        d.steps,
        s.run.duration,
        d.tau,
        d.lattice_viscosity,
        d.mach,
        d.reynolds,
        s.lattice.operator.name(),
        run.outcome().models.join(", "),
    );
    if !d.cells_per_radius.is_empty() {
        let cells: Vec<String> = d
            .cells_per_radius
            .iter()
            .map(|c| format!("{c:.2}"))
            .collect();
        text.push_str(&format!("cells per radius: {}\n", cells.join(" ")));
    }
    for w in &d.warnings {
        text.push_str(&format!("warning: {w}\n"));
    }
    text
}

fn effects_json(run: &Run) -> Value {
    let e = run.scene().effects;
    let has_disks = !run.scene().particles.disk.is_empty();
    let explicit = run.outcome().models.iter().any(|m| m == "explicit");
    json!({
        "particles": has_disks,
        "rotation": has_disks && e.rotation,
        "collisions": has_disks && e.collisions,
        "gravity": has_disks && e.gravity,
        "lift": explicit && e.lift,
        "added_mass": explicit && e.added_mass,
    })
}

/// `summary.json`: scene echo, derived lattice, timing, phases, alpha statistics, effects, and
/// the difference between the force models' trajectories.
pub fn summary(run: &Run) -> Value {
    let o = run.outcome();
    let d = run.derived();
    let updates = (d.nx * d.ny) as f64 * o.steps as f64 * o.models.len() as f64;
    let mut differences = Value::Null;
    if o.models.len() == 2 {
        differences = json!({
            "models": [o.models[0], o.models[1]],
            "per_particle": trajectory_difference(o, 0, 1),
        });
    }
    let alpha: BTreeMap<&str, Value> = o
        .models
        .iter()
        .zip(&o.entropic)
        .filter_map(|(m, s)| {
            s.map(|s| {
                (
                    m.as_str(),
                    json!({
                        "solved": s.solved,
                        "solved_fraction": s.solved as f64 / ((d.nx * d.ny) as f64 * o.steps.max(1) as f64),
                        "mean_iterations": s.mean_iterations(),
                        "max_iterations": s.max_iterations,
                        "failed": s.failed,
                        "alpha_min": s.alpha_min,
                        "alpha_max": s.alpha_max,
                    }),
                )
            })
        })
        .collect();
    json!({
        "scene": run.scene(),
        "lattice": d,
        "models": o.models,
        "steps": o.steps,
        "simulated_seconds": o.steps as f64 * d.dt,
        "wall_seconds": o.wall_seconds,
        "mlups": if o.wall_seconds > 0.0 { updates / o.wall_seconds / 1e6 } else { 0.0 },
        "phase_seconds": o.phases,
        "effects": effects_json(run),
        "alpha": alpha,
        "collisions": o.collisions.len(),
        "impulses": o.impulses,
        "inside_conduit": inside_conduit(o, run.scene()),
        "stable": o.failure.is_none(),
        "failure": o.failure,
        "trajectory_difference": differences,
        "fields": o.fields,
    })
}

/// Writes trajectories.csv, collisions.csv, trajectories.png and summary.json into `out`.
pub fn write_all(run: &mut Run, out: &Path) -> Result<()> {
    let start = Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    write_trajectories(&out.join("trajectories.csv"), run.outcome())?;
    write_collisions(&out.join("collisions.csv"), run.outcome())?;
    if !run.scene().particles.disk.is_empty() {
        plot::draw(&out.join("trajectories.png"), run.outcome(), run.scene())?;
    }
    run.add_output_seconds(start.elapsed().as_secs_f64());
    let text = serde_json::to_string_pretty(&summary(run))?;
    std::fs::write(out.join("summary.json"), text + "\n")
        .with_context(|| format!("cannot write {}", out.join("summary.json").display()))?;
    Ok(())
}

/// The `--json` report of a run: the summary as details; passed when the run stayed healthy and
/// every disk inside the conduit.
pub fn report(run: &Run, threads: usize) -> Report {
    let s = summary(run);
    let o = run.outcome();
    let mut error = BTreeMap::new();
    if let Some(per) = s["trajectory_difference"]["per_particle"].as_array() {
        let mean = per
            .iter()
            .filter_map(|p| p["mean_distance_m"].as_f64())
            .fold(0.0, f64::max);
        let max = per
            .iter()
            .filter_map(|p| p["max_distance_m"].as_f64())
            .fold(0.0, f64::max);
        error.insert("trajectory_difference_mean_m".to_string(), mean);
        error.insert("trajectory_difference_max_m".to_string(), max);
    }
    let stable = o.failure.is_none();
    Report {
        case: "conduit".into(),
        lattice: "d2q9".into(),
        operator: run.scene().lattice.operator.name().into(),
        precision: "f64".into(),
        n: run.derived().ny,
        steps: o.steps,
        wall_seconds: o.wall_seconds,
        mlups: s["mlups"].as_f64().unwrap_or(0.0),
        stable,
        error,
        reference: "none: the force models are compared with each other (Dolansky's Fig. 1)".into(),
        tolerance: BTreeMap::new(),
        passed: stable && s["inside_conduit"].as_bool().unwrap_or(false),
        kernel: "simd".into(),
        simd_level: lbm_core::lane::simd_level_name().into(),
        threads,
        details: s,
    }
}
