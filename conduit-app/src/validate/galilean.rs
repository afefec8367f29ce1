//! The Galilean pair: one sand disk falling through still water and through a uniform stream.
//!
//! In the disk's frame the two falls are the same flow (Galilean invariance of the
//! Navier-Stokes equations; the walls' boundary layers stay thin over the fall, 5 x / sqrt(Re_x)
//! = 2.9 mm at the release point, under the window's lower end). A resolved coupling that is
//! right makes the carried disk fall as the still one does: the same relative velocity and no
//! turning. Both runs share the default scene's time step (the still water's inlet speed and
//! lattice velocity are scaled together), so their samples fall at the same times.
//!
//! "The stream" is the undisturbed flow where the disk is: each fall has a twin run of the same
//! conduit without the disk, sampled at the disk's centre at each of its samples (the walls'
//! boundary layers displace the core, faster the more viscous the fluid).

use anyhow::{Context, Result, bail};
use serde::Serialize;
use serde_json::json;

use crate::report::{Provenance, Report};
use crate::run::{Options, Outcome, Run, Sample};
use crate::scene::{Scene, SceneCoupling};

/// Reference cited in the report.
pub const REFERENCE: &str = "Galilean invariance of the Navier-Stokes equations: in the disk's frame a fall through a uniform stream is the fall through still water (acceptance of issue 44)";

/// Tolerance: the carried disk's largest turning rate over the fall may exceed the still one's
/// by this much (rad/s).
pub const TURNING_EXCESS_RAD_S: f64 = 2.0;
/// Tolerance: the largest difference of the two disks' velocities relative to their streams,
/// over the still disk's settling speed.
pub const RELATIVE_VELOCITY: f64 = 0.05;
/// Tolerance: the carried disk's largest streamwise speed over the stream's.
pub const STREAM_SPEED_RATIO: f64 = 1.03;

/// Disk radius (m): the default scene's smallest disks (2-2.5 mm).
pub const RADIUS: f64 = 0.002;
/// Release point (m): mid-height, well downstream of the inlet.
pub const START: [f64; 2] = [0.1, 0.025];
/// The fall is judged while the disk's surface is more than this many diameters above the bed.
pub const WINDOW_DIAMETERS: f64 = 2.0;
/// The still water's inlet speed over the stream's: slow enough to be still for a disk that
/// settles at about 0.3 m/s, fast enough for the inlet to stay the same kind of boundary.
pub const STILL_FRACTION: f64 = 0.01;

/// One fall, reduced to what the pair compares.
#[derive(Clone, Debug, Serialize)]
pub struct Fall {
    /// `"still-water"` or `"uniform-stream"`.
    pub stream: &'static str,
    /// The speed the disk was carried with until the release (m/s): the inlet's.
    pub carried_speed_m_s: f64,
    /// The undisturbed stream's mean streamwise speed at the disk's centre over the fall (m/s):
    /// faster than the inlet's where the walls' boundary layers have displaced the core.
    pub stream_speed_m_s: f64,
    /// Time of the window's end (s): the disk's surface two diameters above the bed, its first
    /// contact or the run's end.
    pub window_end_s: f64,
    /// Largest |omega| over the fall (rad/s).
    pub max_turning_rad_s: f64,
    /// Largest settling speed -v_y over the fall (m/s).
    pub settling_speed_m_s: f64,
    /// Largest streamwise speed after the release, the whole run (m/s).
    pub max_streamwise_speed_m_s: f64,
    /// Largest ratio of the disk's streamwise speed to the undisturbed stream's where it is,
    /// over the fall (nearer the bed the undisturbed flow at the centre is the bed's boundary
    /// layer, slower than the fluid above that carries a disk).
    pub max_stream_speed_ratio: f64,
    /// Steps run.
    pub steps: u64,
    /// Stepping time (s), the twin run's included.
    pub wall_seconds: f64,
    /// The health or validity failure that stopped the run, if any.
    pub failure: Option<String>,
    /// The undisturbed stream's velocity (m/s) at the disk's centre at each of its samples.
    #[serde(skip)]
    pub stream_along: Vec<[f64; 2]>,
}

/// A disk's sample with the undisturbed stream's velocity (m/s) at its centre.
pub type Along = (Sample, [f64; 2]);

/// The pair for one coupling.
#[derive(Clone, Debug, Serialize)]
pub struct Pair {
    /// Coupling name (`particles.coupling`).
    pub coupling: &'static str,
    /// The fall through still water.
    pub still: Fall,
    /// The fall through the uniform stream.
    pub uniform: Fall,
    /// max |omega| carried minus max |omega| still (rad/s).
    pub turning_excess_rad_s: f64,
    /// Largest |(v - U) carried - (v - U) still| over the common window, over the still disk's
    /// settling speed.
    pub relative_velocity_difference: f64,
    /// The same difference's streamwise part at its largest (m/s, signed: > 0 the carried disk
    /// runs ahead of its stream).
    pub streamwise_drift_m_s: f64,
    /// The carried disk's largest streamwise speed over the stream's where it is, over the fall.
    pub stream_speed_ratio: f64,
    /// Both falls' samples paired by step (still, uniform), each with the undisturbed stream's
    /// velocity at its centre (m/s): for `--out`.
    #[serde(skip)]
    pub samples: Vec<(Along, Along)>,
}

/// The scene of one fall: the default scene's fluid and lattice, one sand disk of `RADIUS`
/// carried with its stream until the default release, resolved model only.
pub fn scene(n: usize, coupling: SceneCoupling, uniform: bool, duration: f64) -> Result<Scene> {
    scene_from(&Scene::default(), n, coupling, uniform, duration)
}

/// The scene of one fall on `base`'s fluid, lattice, particle material and rules: one disk of
/// `RADIUS` at `START` carried with its stream until `base`'s release, resolved model only,
/// a uniform inlet (`uniform`) or one `STILL_FRACTION` as fast.
pub fn scene_from(
    base: &Scene,
    n: usize,
    coupling: SceneCoupling,
    uniform: bool,
    duration: f64,
) -> Result<Scene> {
    let mut scene = base.clone();
    scene.lattice.cells_across = n;
    scene.run.duration = duration;
    scene.run.field_interval = 0.0;
    scene.run.trajectory_interval = 0.002;
    scene.inlet.profile = crate::scene::InletProfile::Uniform;
    if !uniform {
        // The same dt: the lattice velocity scales with the inlet speed.
        scene.inlet.max_velocity *= STILL_FRACTION;
        scene.lattice.lattice_velocity *= STILL_FRACTION;
    }
    let p = &mut scene.particles;
    p.hold = crate::scene::SceneHold::Carried;
    p.force_models = vec![crate::scene::ForceModel::Resolved];
    p.coupling = coupling;
    p.disk = vec![crate::scene::DiskSpec {
        x: START[0],
        y: START[1],
        radius: RADIUS,
    }];
    scene.derive()?;
    Ok(scene)
}

/// The fall's window: release to the first of contact, the surface `WINDOW_DIAMETERS` above
/// the bed, and the end.
fn window_end(o: &Outcome, release: f64) -> f64 {
    let contact = o
        .collisions
        .iter()
        .map(|c| c.time)
        .filter(|&t| t >= release)
        .fold(f64::INFINITY, f64::min);
    let low = o
        .samples
        .iter()
        .filter(|s| s.time >= release && s.position[1] - RADIUS < WINDOW_DIAMETERS * 2.0 * RADIUS)
        .map(|s| s.time)
        .fold(f64::INFINITY, f64::min);
    let last = o.samples.iter().map(|s| s.time).fold(0.0, f64::max);
    contact.min(low).min(last)
}

/// The undisturbed stream at each of `samples`' centres: the conduit of `scene` without its
/// disk, stepped to each sample's step.
fn undisturbed(scene: &Scene, samples: &[Sample]) -> Result<(Vec<[f64; 2]>, f64)> {
    let mut bare = scene.clone();
    bare.particles.disk.clear();
    let mut twin = Run::new(bare)?;
    let start = std::time::Instant::now();
    let mut stream = Vec::with_capacity(samples.len());
    for s in samples {
        let ahead = s.step.saturating_sub(twin.outcome().steps);
        twin.advance_monitored(ahead)
            .context("the undisturbed twin run")?;
        stream.push(twin.fluid_velocity(0, s.position).unwrap_or([f64::NAN; 2]));
    }
    Ok((stream, start.elapsed().as_secs_f64()))
}

fn fall(stream: &'static str, run: &Run) -> Result<Fall> {
    let o = run.outcome();
    let release = run.scene().particles.release_time;
    let end = window_end(o, release);
    let (along, twin_seconds) = undisturbed(run.scene(), &o.samples)?;
    let at_release = o.samples.iter().rfind(|s| s.time <= release + 1e-12);
    let in_window = || {
        o.samples
            .iter()
            .zip(&along)
            .filter(move |(s, _)| s.time > release && s.time <= end)
    };
    let window_count = in_window().count().max(1) as f64;
    Ok(Fall {
        stream,
        carried_speed_m_s: at_release.map_or(f64::NAN, |s| s.velocity[0]),
        stream_speed_m_s: in_window().map(|(_, u)| u[0]).sum::<f64>() / window_count,
        window_end_s: end,
        max_turning_rad_s: in_window().map(|(s, _)| s.omega.abs()).fold(0.0, f64::max),
        settling_speed_m_s: in_window().map(|(s, _)| -s.velocity[1]).fold(0.0, f64::max),
        max_streamwise_speed_m_s: o
            .samples
            .iter()
            .filter(|s| s.time > release)
            .map(|s| s.velocity[0])
            .fold(f64::NEG_INFINITY, f64::max),
        max_stream_speed_ratio: in_window()
            .map(|(s, u)| s.velocity[0] / u[0])
            .fold(f64::NEG_INFINITY, f64::max),
        steps: o.steps,
        wall_seconds: o.wall_seconds + twin_seconds,
        failure: o.failure.clone(),
        stream_along: along,
    })
}

/// Runs the pair for `coupling` at `n` cells across on the default scene.
pub fn pair(n: usize, coupling: SceneCoupling, duration: f64) -> Result<Pair> {
    pair_from(&Scene::default(), n, coupling, duration)
}

/// Runs the pair for `coupling` at `n` cells across on `base` ([`scene_from`]).
pub fn pair_from(base: &Scene, n: usize, coupling: SceneCoupling, duration: f64) -> Result<Pair> {
    let mut runs = Vec::new();
    for uniform in [false, true] {
        let mut run = Run::new(scene_from(base, n, coupling, uniform, duration)?)?;
        run.run_to_end(&Options::default())?;
        runs.push(run);
    }
    let still = fall("still-water", &runs[0])?;
    let uniform = fall("uniform-stream", &runs[1])?;
    let (still_run, uniform_run) = (&runs[0], &runs[1]);
    let end = still.window_end_s.min(uniform.window_end_s);
    let release = still_run.scene().particles.release_time;
    // Same dt, same sampling: the samples pair up by step.
    let paired = |o: &Outcome, f: &Fall| -> Vec<Along> {
        o.samples
            .iter()
            .cloned()
            .zip(f.stream_along.iter().copied())
            .collect()
    };
    let samples: Vec<_> = paired(still_run.outcome(), &still)
        .into_iter()
        .zip(paired(uniform_run.outcome(), &uniform))
        .filter(|((a, _), (b, _))| a.step == b.step)
        .collect();
    let (mut worst, mut drift) = (0.0f64, 0.0f64);
    for ((a, ua), (b, ub)) in samples
        .iter()
        .filter(|((a, _), _)| a.time > release && a.time <= end)
    {
        // Each disk's velocity relative to the undisturbed stream where it is.
        let dx = (b.velocity[0] - ub[0]) - (a.velocity[0] - ua[0]);
        let dy = (b.velocity[1] - ub[1]) - (a.velocity[1] - ua[1]);
        let d = dx.hypot(dy);
        if d > worst {
            worst = d;
            drift = dx;
        }
    }
    Ok(Pair {
        coupling: coupling_name(coupling),
        turning_excess_rad_s: uniform.max_turning_rad_s - still.max_turning_rad_s,
        relative_velocity_difference: worst / still.settling_speed_m_s.max(1e-30),
        streamwise_drift_m_s: drift,
        stream_speed_ratio: uniform.max_stream_speed_ratio,
        still,
        uniform,
        samples,
    })
}

/// `particles.coupling`'s spelling of `coupling`.
pub fn coupling_name(coupling: SceneCoupling) -> &'static str {
    match coupling {
        SceneCoupling::MomentumExchange => "momentum-exchange",
        SceneCoupling::ImmersedBoundary => "immersed-boundary",
    }
}

/// A coupling named as in `particles.coupling`.
fn parse_coupling(s: &str) -> std::result::Result<SceneCoupling, String> {
    match s.trim() {
        "momentum-exchange" => Ok(SceneCoupling::MomentumExchange),
        "immersed-boundary" => Ok(SceneCoupling::ImmersedBoundary),
        other => Err(format!(
            "{other:?} is not a coupling: \"momentum-exchange\" or \"immersed-boundary\""
        )),
    }
}

/// Default simulated time (s): release at 0.05 s, the fall to the bed by about 0.15 s.
pub const DEFAULT_DURATION: f64 = 0.3;

/// `validate galilean` options.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Cells across the conduit (the disk's radius is n / 25 cells) [default: the scene's, 50
    /// in the default scene].
    #[arg(long, value_parser = super::count, allow_negative_numbers = true)]
    pub n: Option<usize>,
    /// The scene whose fluid, lattice, particle material and rules the two falls use (its
    /// inlet, disks and models are replaced) [default: the default scene].
    #[arg(long)]
    pub scene: Option<std::path::PathBuf>,
    /// Couplings to judge, comma-separated [default: both].
    #[arg(long, value_delimiter = ',', value_parser = parse_coupling,
          default_value = "momentum-exchange,immersed-boundary")]
    pub coupling: Vec<SceneCoupling>,
    /// Simulated time (s).
    #[arg(long, default_value_t = DEFAULT_DURATION, allow_negative_numbers = true)]
    pub duration: f64,
    /// Write galilean.csv (each sample of both falls of each coupling) here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

/// `conduit validate galilean`.
pub fn execute(a: &Args) -> Result<Report> {
    if !(a.duration > 0.1 && a.duration.is_finite()) {
        bail!(
            "--duration = {} is out of range: a finite value > 0.1 s (the release is at 0.05 s)",
            a.duration
        );
    }
    if a.coupling.is_empty() {
        bail!("--coupling is empty: name at least one coupling");
    }
    let base = match &a.scene {
        Some(path) => Scene::from_file(path).context("--scene")?,
        None => Scene::default(),
    };
    let n = a.n.unwrap_or(base.lattice.cells_across);
    // The disk's radius is n / 25 cells; the immersed boundary's markers need 2.
    let least = if a.coupling.contains(&SceneCoupling::ImmersedBoundary) {
        50
    } else {
        25
    };
    super::check_n(
        "--n",
        n,
        least,
        "cells across for the couplings named (the disk's radius is n / 25 cells: 1 for momentum exchange, 2 for the immersed boundary)",
    )?;
    if let Some(dir) = &a.out {
        // Before the runs: an unwritable folder is refused before anything is computed.
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--out: cannot create {}", dir.display()))?;
    }
    let mut pairs = Vec::new();
    for &c in &a.coupling {
        let p = pair_from(&base, n, c, a.duration)?;
        for fall in [&p.still, &p.uniform] {
            if let Some(f) = &fall.failure {
                crate::errln!("galilean: {} in the {}: {f}", p.coupling, fall.stream);
            }
        }
        crate::errln!(
            "galilean: {} at {} cells across: turning excess {:+.2} rad/s, relative velocity {:.1}% of settling, {:.3} x the stream",
            p.coupling,
            n,
            p.turning_excess_rad_s,
            100.0 * p.relative_velocity_difference,
            p.stream_speed_ratio
        );
        pairs.push(p);
    }
    let mut report = super::blank_report("galilean", "d2q9", n, REFERENCE);
    report.stamp(&Provenance::conduit(base.lattice.operator.name()));
    for p in &pairs {
        let key = |m: &str| format!("{}.{m}", p.coupling);
        report
            .error
            .insert(key("turning_excess_rad_s"), p.turning_excess_rad_s);
        report.error.insert(
            key("relative_velocity_difference"),
            p.relative_velocity_difference,
        );
        report
            .error
            .insert(key("stream_speed_ratio"), p.stream_speed_ratio);
        report
            .tolerance
            .insert(key("turning_excess_rad_s"), TURNING_EXCESS_RAD_S);
        report
            .tolerance
            .insert(key("relative_velocity_difference"), RELATIVE_VELOCITY);
        report
            .tolerance
            .insert(key("stream_speed_ratio"), STREAM_SPEED_RATIO);
        report.steps += p.still.steps + p.uniform.steps;
        report.wall_seconds += p.still.wall_seconds + p.uniform.wall_seconds;
        report.stable &= p.still.failure.is_none() && p.uniform.failure.is_none();
    }
    let cells = (n as f64 * base.conduit.length / base.conduit.height).round() * n as f64;
    report.mlups = cells * report.steps as f64 / report.wall_seconds.max(1e-12) / 1e6;
    report.details = json!({
        "radius_m": RADIUS,
        "radius_cells": RADIUS / (base.conduit.height / n as f64),
        "scene": a.scene.as_ref().map(|p| p.display().to_string()),
        "viscosity_m2_s": base.fluid.viscosity,
        "particle_density_kg_m3": base.particles.density,
        "start_m": START,
        "window": format!("from the release to the disk's first contact or its surface {WINDOW_DIAMETERS} diameters above the bed"),
        "pairs": pairs,
    });
    if let Some(dir) = &a.out {
        write_csv(dir, &pairs)?;
        report.details["csv"] = dir.join("galilean.csv").display().to_string().into();
    }
    Ok(report)
}

/// Writes both falls of each coupling, sample by sample, to `dir/galilean.csv`.
fn write_csv(dir: &std::path::Path, pairs: &[Pair]) -> Result<()> {
    use std::fmt::Write as _;
    let mut text = String::from(
        "coupling,step,time_s,still_x_m,still_y_m,still_vx_m_s,still_vy_m_s,still_omega_rad_s,still_stream_ux_m_s,still_stream_uy_m_s,uniform_x_m,uniform_y_m,uniform_vx_m_s,uniform_vy_m_s,uniform_omega_rad_s,uniform_stream_ux_m_s,uniform_stream_uy_m_s\n",
    );
    for p in pairs {
        for ((a, ua), (b, ub)) in &p.samples {
            let _ = writeln!(
                text,
                "{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                p.coupling,
                a.step,
                a.time,
                a.position[0],
                a.position[1],
                a.velocity[0],
                a.velocity[1],
                a.omega,
                ua[0],
                ua[1],
                b.position[0],
                b.position[1],
                b.velocity[0],
                b.velocity[1],
                b.omega,
                ub[0],
                ub[1]
            );
        }
    }
    let path = dir.join("galilean.csv");
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two falls share the time step (so their samples pair up by step), the disk and the
    /// release; only the stream differs, by `STILL_FRACTION`.
    #[test]
    fn the_two_falls_differ_only_in_the_stream() {
        for coupling in [
            SceneCoupling::MomentumExchange,
            SceneCoupling::ImmersedBoundary,
        ] {
            let still = scene(50, coupling, false, 0.3).unwrap();
            let uniform = scene(50, coupling, true, 0.3).unwrap();
            let (a, b) = (still.derive().unwrap(), uniform.derive().unwrap());
            assert!((a.dt - b.dt).abs() <= 1e-15 * b.dt, "{} {}", a.dt, b.dt);
            assert_eq!((a.steps, a.trajectory_every), (b.steps, b.trajectory_every));
            assert_eq!(still.particles, uniform.particles.clone());
            let ratio = still.inlet.max_velocity / uniform.inlet.max_velocity;
            assert!((ratio - STILL_FRACTION).abs() < 1e-15);
        }
    }

    fn refused(args: &[&str], key: &str) {
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            args: Args,
        }
        use clap::Parser as _;
        let mut all = vec!["galilean"];
        all.extend_from_slice(args);
        let e = match Cli::try_parse_from(all) {
            Err(e) => e.to_string(),
            Ok(cli) => execute(&cli.args).expect_err("refused").to_string(),
        };
        assert!(e.contains(key), "{e}");
    }

    /// Bad options are refused by name before anything runs.
    #[test]
    fn bad_options_are_refused_by_name() {
        refused(&["--duration", "0.05"], "--duration");
        refused(&["--duration", "NaN"], "--duration");
        refused(&["--n", "40"], "--n");
        refused(&["--n", "20", "--coupling", "momentum-exchange"], "--n");
        refused(&["--coupling", "ladd"], "coupling");
    }
}
