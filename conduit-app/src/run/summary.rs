//! The end of a conduit run: every output file, `summary.json`, and the `--json` report.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::{Value, json};

use super::output::{
    inside_conduit, trajectory_difference, write_collisions, write_forces, write_trajectories,
};
use super::{Run, plot};
use crate::report::{Provenance, Report};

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
        let layers: Vec<String> = d
            .boundary_layer_cells
            .iter()
            .map(|c| format!("{c:.2}"))
            .collect();
        text.push_str(&format!(
            "cells across each disk's boundary layer (d / sqrt(Re_p)): {}\n",
            layers.join(" ")
        ));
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
    let validity: BTreeMap<&str, Value> = o
        .models
        .iter()
        .zip(&o.validity)
        .map(|(m, v)| (m.as_str(), json!(v)))
        .collect();
    json!({
        "version": env!("CARGO_PKG_VERSION"),
        "git_commit": option_env!("CONDUIT_GIT_COMMIT"),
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
        "interrupted": o.interrupted,
        "run_id": o.run_id,
        "ranks": run.ranks().count(),
        "trajectory_difference": differences,
        "fields": o.fields,
        "validity": validity,
    })
}

/// Writes trajectories.csv, collisions.csv, forces.csv, trajectories.png and summary.json into
/// `out`.
pub fn write_all(run: &mut Run, out: &Path) -> Result<()> {
    let start = Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    // The run loop streams the CSVs; written again here from the outcome, they are complete
    // even where the loop stopped on an output error.
    write_trajectories(&out.join("trajectories.csv"), run.outcome())?;
    write_collisions(&out.join("collisions.csv"), run.outcome())?;
    write_forces(&out.join("forces.csv"), run.outcome())?;
    // A picture is not worth losing the summary over: a plotting failure is reported in it.
    let mut plot_error = None;
    if !run.scene().particles.disk.is_empty()
        && let Err(e) = plot::draw(&out.join("trajectories.png"), run.outcome(), run.scene())
    {
        plot_error = Some(format!("{e:#}"));
    }
    run.add_output_seconds(start.elapsed().as_secs_f64());
    let mut value = summary(run);
    // Only files that exist are listed.
    if let Some(fields) = value["fields"].as_array_mut() {
        fields.retain(|f| f.as_str().is_some_and(|f| out.join(f).exists()));
    }
    if let Some(e) = plot_error {
        value["plot_error"] = e.into();
    }
    let text = serde_json::to_string_pretty(&value)?;
    std::fs::write(out.join("summary.json"), text + "\n")
        .with_context(|| format!("cannot write {}", out.join("summary.json").display()))?;
    Ok(())
}

/// The `--json` report of a run: the summary as details; passed when the run stayed healthy and
/// every disk inside the conduit.
pub fn report(run: &Run) -> Report {
    let s = summary(run);
    let o = run.outcome();
    let mut error = BTreeMap::new();
    if let Some(per) = s["trajectory_difference"]["per_particle"].as_array() {
        // A missing (non-finite, written as null) distance makes the figure NaN, never 0.
        let largest = |key: &str| {
            per.iter()
                .map(|p| p[key].as_f64().unwrap_or(f64::NAN))
                .fold(0.0, |a: f64, b: f64| {
                    if a.is_nan() || b.is_nan() {
                        f64::NAN
                    } else {
                        a.max(b)
                    }
                })
        };
        let mean = largest("mean_distance_m");
        let max = largest("max_distance_m");
        error.insert("trajectory_difference_mean_m".to_string(), mean);
        error.insert("trajectory_difference_max_m".to_string(), max);
    }
    // The worst model bounds the run: these are the fluid's distance from the incompressible
    // range, with the scene's limits as their tolerances.
    let worst = |f: fn(&super::ModelValidity) -> f64| o.validity.iter().map(f).fold(0.0, f64::max);
    error.insert(
        "max_density_deviation".to_string(),
        worst(|v| v.max_density_deviation),
    );
    error.insert("max_mach".to_string(), worst(|v| v.max_mach));
    let limits = &run.scene().validity;
    let mut tolerance = BTreeMap::new();
    tolerance.insert(
        "max_density_deviation".to_string(),
        limits.max_density_deviation,
    );
    tolerance.insert("max_mach".to_string(), limits.max_mach);
    let within = error["max_density_deviation"] <= limits.max_density_deviation
        && error["max_mach"] <= limits.max_mach;
    let stable = o.failure.is_none();
    let mut report = Report {
        case: "conduit".into(),
        lattice: String::new(),
        operator: String::new(),
        precision: String::new(),
        n: run.derived().ny,
        steps: o.steps,
        wall_seconds: o.wall_seconds,
        mlups: s["mlups"].as_f64().unwrap_or(0.0),
        stable,
        error,
        reference: "none: the force models are compared with each other (Dolansky's Fig. 1)".into(),
        tolerance,
        passed: stable
            && within
            && o.interrupted.is_none()
            && s["inside_conduit"].as_bool().unwrap_or(false),
        kernel: String::new(),
        simd_level: String::new(),
        threads: 0,
        streaming: String::new(),
        details: s,
    };
    report.stamp(
        &Provenance::conduit(run.scene().lattice.operator.name())
            .with_streaming(run.scene().lattice.streaming),
    );
    report
}
