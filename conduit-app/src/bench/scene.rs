//! `conduit bench --scene FILE`: a scene's stepping against the bare kernel on the same grid,
//! operator and relaxation time, interleaved in one process so that both see the same machine.
//!
//! Each round times a chunk of the bare periodic kernel and a chunk of the scene (its samples and
//! health checks included, its file output not), in alternating order (ABBA), so a machine that
//! slows down or speeds up during the run weighs on both alike. The figure of merit is the paired
//! ratio of the two MLUPS per round; its median comes with a distribution-free 90% interval.

use std::time::Instant;

use anyhow::{Result, bail};
use lbm_core::{Collision, Grid, Kernel, Lattice, Real};

use super::median::{MedianInterval, median_interval};
use super::periodic_box;
use crate::dispatch::{Job, OperatorSpec, OperatorStats};
use crate::run::Run;

/// Confidence level of the ratio's interval.
pub const LEVEL: f64 = 0.9;

/// Fewest rounds that give a 90% interval for a median (five: [min, max] covers 1 - 2/32).
pub const MIN_ROUNDS: usize = 5;

/// The interleaved comparison of a scene with the bare kernel.
pub struct SceneBench {
    /// The scene, set up and not yet stepped.
    pub run: Run,
    /// Timed rounds.
    pub rounds: usize,
    /// Steps per chunk (each round steps each side this many times, after one warm-up chunk).
    pub steps: u64,
}

/// Per-round figures of a scene benchmark.
#[derive(Clone, Debug)]
pub struct SceneBenchRun {
    /// Cells of one fluid.
    pub cells: usize,
    /// Fluids the scene steps (one per force model that needs one).
    pub models: usize,
    /// Steps per chunk.
    pub steps: u64,
    /// Bare kernel MLUPS, per round.
    pub kernel_mlups: Vec<f64>,
    /// Scene MLUPS (nodes of every fluid), per round.
    pub scene_mlups: Vec<f64>,
    /// Scene over kernel MLUPS, per round.
    pub ratios: Vec<f64>,
    /// Seconds the scene's timed chunks took.
    pub scene_seconds: f64,
    /// Whether the bare kernel ended healthy.
    pub kernel_stable: bool,
    /// The scene's health failure, which ends the rounds (its health is checked as it runs).
    pub failure: Option<String>,
}

impl SceneBenchRun {
    /// Median ratio and its interval (`None` below [`MIN_ROUNDS`]).
    pub fn ratio(&self) -> Option<MedianInterval> {
        median_interval(&self.ratios, LEVEL)
    }
}

/// The bare kernel's operator: the scene's, with its relaxation time and parameters.
pub fn operator_spec(run: &Run) -> OperatorSpec {
    run.scene().lattice.operator_spec(run.derived().tau)
}

/// Steps per chunk: `asked`, or about 2e7 node updates, but no more than the scene has for a
/// warm-up chunk and `rounds` timed pairs.
pub fn chunk_steps(run: &Run, rounds: usize, asked: Option<u64>) -> Result<u64> {
    let d = run.derived();
    let cells = (d.nx * d.ny * run.outcome().models.len()) as f64;
    let wanted = asked.unwrap_or_else(|| (2e7 / cells).clamp(10.0, 10_000.0) as u64);
    let room = d.steps / (rounds as u64 + 1);
    if room == 0 {
        bail!(
            "--rounds = {rounds} is out of range for this scene: it has {} steps, fewer than a warm-up and {rounds} timed chunks of one step; lower --rounds or lengthen run.duration",
            d.steps
        );
    }
    Ok(wanted.min(room))
}

impl Job for SceneBench {
    type Output = SceneBenchRun;

    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats>(
        mut self,
        collision: C,
    ) -> Result<SceneBenchRun> {
        let d = self.run.derived().clone();
        let models = self.run.outcome().models.len();
        let streaming = self.run.scene().lattice.streaming.into();
        let mut bare = periodic_box::<L, T, C>(Grid::new_2d(d.nx, d.ny)?, collision, Kernel::Simd)?
            .with_streaming(streaming);
        let steps = self.steps;
        let cells = d.nx * d.ny;
        let mut out = SceneBenchRun {
            cells,
            models,
            steps,
            kernel_mlups: Vec::with_capacity(self.rounds),
            scene_mlups: Vec::with_capacity(self.rounds),
            ratios: Vec::with_capacity(self.rounds),
            scene_seconds: 0.0,
            kernel_stable: true,
            failure: None,
        };
        bare.run(steps);
        if let Err(e) = self.run.advance_monitored(steps) {
            out.failure = Some(format!("{e:#}"));
            return Ok(out);
        }
        let updates = (cells as u64 * steps) as f64 / 1e6;
        for round in 0..self.rounds {
            let (kernel, scene) = if round % 2 == 0 {
                let k = time(|| bare.run(steps));
                (k, time_result(|| self.run.advance_monitored(steps)))
            } else {
                let s = time_result(|| self.run.advance_monitored(steps));
                (time(|| bare.run(steps)), s)
            };
            let scene = match scene {
                Ok(seconds) => seconds,
                Err(e) => {
                    out.failure = Some(format!("{e:#}"));
                    break;
                }
            };
            let kernel_mlups = updates / kernel;
            let scene_mlups = updates * models as f64 / scene;
            out.kernel_mlups.push(kernel_mlups);
            out.scene_mlups.push(scene_mlups);
            out.ratios.push(scene_mlups / kernel_mlups);
            out.scene_seconds += scene;
        }
        out.kernel_stable = bare.health(lbm_core::health::DEFAULT_MACH_LIMIT).is_ok();
        Ok(out)
    }
}

fn time(work: impl FnOnce()) -> f64 {
    let start = Instant::now();
    work();
    start.elapsed().as_secs_f64()
}

fn time_result(work: impl FnOnce() -> Result<()>) -> Result<f64> {
    let start = Instant::now();
    work()?;
    Ok(start.elapsed().as_secs_f64())
}
