//! Reports of the particle cases: sedimentation by grid refinement, drafting-kissing-tumbling.

use std::path::Path;

use anyhow::{Result, bail};
use serde_json::json;

use super::blank_report;
use super::settling::{SettlingCase, terminal_velocity, write_trajectories};
use crate::report::Report;

/// Reference of the sedimentation case.
pub const SEDIMENTATION_REFERENCE: &str = "grid convergence of the terminal velocity (single disk settling in a closed channel, Wan & Turek 2006 style setup, refdata/particle_benchmarks.csv; no published value at hand)";
/// Reference of the DKT case.
pub const DKT_REFERENCE: &str = "drafting, kissing and tumbling of two disks (Fortes, Joseph & Lundgren 1987; Glowinski et al. 2001, J. Comput. Phys. 169:363; setup of OpenLB's dkt2d, refdata/particle_benchmarks.csv)";

/// The particle cases run D2Q9 BGK in f64 on the SIMD path.
fn label_and_judge(report: &mut Report) {
    report.stamp(&crate::report::Provenance::conduit("bgk"));
    report.judge();
}

/// `conduit validate sedimentation`: one run per resolution, terminal velocity and its change.
pub fn sedimentation(ns: &[usize], out: Option<&Path>) -> Result<Report> {
    if ns.len() < 2 || ns.windows(2).any(|w| w[1] <= w[0]) {
        bail!("--n = {ns:?} is out of range: at least two increasing resolutions");
    }
    let case = SettlingCase::sedimentation();
    let mut rows = Vec::new();
    let mut speeds = Vec::new();
    let mut report = blank_report(
        "sedimentation",
        "d2q9",
        *ns.last().unwrap_or(&0),
        SEDIMENTATION_REFERENCE,
    );
    let mut stable = true;
    let mut updates = 0.0;
    for &n in ns {
        let run = case.run(n, 10)?;
        if let Some(dir) = out {
            write_trajectories(&dir.join(format!("trajectories_n{n}.csv")), &run)?;
        }
        stable &= run.failure.is_none();
        let v = terminal_velocity(&run, 0);
        let re = v * case.diameter / case.viscosity;
        report.steps += run.steps;
        report.wall_seconds += run.wall_seconds;
        updates += (run.grid[0] * run.grid[1]) as f64 * run.steps as f64;
        speeds.push(v);
        rows.push(json!({
            "n": n, "grid": run.grid, "steps": run.steps, "dt_s": run.dt,
            "wall_seconds": run.wall_seconds, "terminal_velocity_m_s": v, "particle_reynolds": re,
            "health_failure": run.failure,
        }));
    }
    report.mlups = updates / report.wall_seconds.max(1e-12) / 1e6;
    report.stable = stable;
    let k = speeds.len();
    let change = ((speeds[k - 1] - speeds[k - 2]) / speeds[k - 1]).abs();
    report
        .error
        .insert("terminal_velocity".into(), speeds[k - 1]);
    report.error.insert(
        "particle_reynolds".into(),
        speeds[k - 1] * case.diameter / case.viscosity,
    );
    report
        .error
        .insert("terminal_velocity_change".into(), change);
    report
        .tolerance
        .insert("terminal_velocity_change".into(), 0.02);
    if k >= 3 {
        // Observed order from three grids of constant ratio r: p = ln(|v1 - v2| / |v2 - v3|) / ln r.
        let r = ns[k - 1] as f64 / ns[k - 2] as f64;
        let (d1, d2) = (speeds[k - 2] - speeds[k - 3], speeds[k - 1] - speeds[k - 2]);
        let order = (d1.abs() / d2.abs()).ln() / r.ln();
        report.error.insert("observed_order".into(), order);
    }
    report.details = json!({ "runs": rows, "tau": case.tau, "contact": "e 0.9, mu 0.3" });
    label_and_judge(&mut report);
    Ok(report)
}

/// `conduit validate dkt`: closest approach, the time the pair's order flips, no overlap.
pub fn dkt(n: usize, duration: f64, out: Option<&Path>) -> Result<Report> {
    let case = SettlingCase {
        duration,
        ..SettlingCase::dkt()
    };
    let run = case.run(n, 20)?;
    if let Some(dir) = out {
        write_trajectories(&dir.join("trajectories.csv"), &run)?;
    }
    let mut report = blank_report("dkt", "d2q9", n, DKT_REFERENCE);
    report.steps = run.steps;
    report.wall_seconds = run.wall_seconds;
    report.mlups =
        (run.grid[0] * run.grid[1]) as f64 * run.steps as f64 / run.wall_seconds.max(1e-12) / 1e6;
    report.stable = run.failure.is_none();
    // Pair samples by step: particle 0 starts below, particle 1 above.
    let mut closest = (f64::INFINITY, f64::NAN);
    let mut flip = None;
    let mut pairs = run.samples.chunks_exact(2);
    for pair in pairs.by_ref() {
        let (a, b) = (pair[0], pair[1]);
        let gap =
            (a.position[0] - b.position[0]).hypot(a.position[1] - b.position[1]) - case.diameter;
        if gap < closest.0 {
            closest = (gap, a.time);
        }
        if flip.is_none() && b.position[1] < a.position[1] {
            flip = Some(a.time);
        }
    }
    report.error.insert("min_gap_m".into(), run.min_gap);
    report
        .error
        .insert("closest_approach_time_s".into(), closest.1);
    report
        .error
        .insert("order_flip_time_s".into(), flip.unwrap_or(f64::NAN));
    report
        .error
        .insert("tumbled".into(), if flip.is_some() { 1.0 } else { 0.0 });
    // Drafting then kissing then tumbling: the trailing disk overtakes; the disks never overlap.
    report.tolerance.insert("tumbled_min".into(), 1.0);
    // Touching disks sit at zero gap up to round-off; an overlap is more than 1e-9 of a diameter.
    let overlap = (-run.min_gap).max(0.0) / case.diameter;
    report.error.insert("max_overlap_diameters".into(), overlap);
    report
        .tolerance
        .insert("max_overlap_diameters".into(), 1e-9);
    report.details = json!({
        "grid": run.grid, "dt_s": run.dt, "tau": case.tau, "contacts": run.contacts.len(),
        "first_contact_time_s": run.contacts.first().map(|c| c.0),
        "health_failure": run.failure,
    });
    label_and_judge(&mut report);
    Ok(report)
}

/// `validate sedimentation` options.
#[derive(Debug, Clone, clap::Args)]
pub struct SedimentationArgs {
    /// Cells per diameter of each grid, coarse to fine (comma separated).
    #[arg(long, value_delimiter = ',', default_values_t = [8usize, 12, 18], value_parser = super::count, allow_negative_numbers = true)]
    pub n: Vec<usize>,
    /// Write trajectories_n<N>.csv for each grid here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

/// `validate dkt` options.
#[derive(Debug, Clone, clap::Args)]
pub struct DktArgs {
    /// Cells per diameter.
    #[arg(long, default_value_t = 10, value_parser = super::count, allow_negative_numbers = true)]
    pub n: usize,
    /// Simulated time (s).
    #[arg(long, default_value_t = 6.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Write trajectories.csv here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

/// `conduit validate sedimentation`.
pub fn sedimentation_command(a: &SedimentationArgs) -> Result<Report> {
    sedimentation(&a.n, a.out.as_deref())
}

/// `conduit validate dkt`.
pub fn dkt_command(a: &DktArgs) -> Result<Report> {
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        bail!(
            "--duration = {} is out of range: a finite value > 0 s",
            a.duration
        );
    }
    dkt(a.n, a.duration, a.out.as_deref())
}
