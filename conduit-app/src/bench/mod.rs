//! `conduit bench`: the bare kernel on a periodic N^D box, in MLUPS; with `--scene`, a scene's
//! stepping against that kernel on the scene's grid.

pub mod command;
pub mod decomposed;
pub mod median;
pub mod scaling;
pub mod scene;

use std::time::Instant;

use anyhow::Result;
use lbm_core::{Collision, Grid, Kernel, Lattice, Real, Simulation};
use serde_json::json;

use crate::dispatch::{Job, OperatorStats};
use crate::report::Report;

/// A periodic `n`^D box holding a smooth vortex flow (so the collision does real work).
pub fn periodic_case<L: Lattice, T: Real, C: Collision<L, T>>(
    n: usize,
    collision: C,
    kernel: Kernel,
) -> Result<Simulation<L, T, C>> {
    periodic_box(Grid::cube(L::D, n)?, collision, kernel)
}

/// The same vortex flow (one period along x and y) on any periodic `grid`.
pub fn periodic_box<L: Lattice, T: Real, C: Collision<L, T>>(
    grid: Grid,
    collision: C,
    kernel: Kernel,
) -> Result<Simulation<L, T, C>> {
    let mut sim = Simulation::new(grid, collision).with_kernel(kernel);
    fill_vortex(sim.populations_mut(), grid, [0; 3]);
    Ok(sim)
}

/// Fills `f`, the part of periodic box `global` from cell `offset` on, with the vortex flow.
pub fn fill_vortex<L: Lattice, T: Real>(
    f: &mut lbm_core::Populations<L, T>,
    global: Grid,
    offset: [usize; 3],
) {
    let (kx, ky) = (
        2.0 * std::f64::consts::PI / global.nx() as f64,
        2.0 * std::f64::consts::PI / global.ny() as f64,
    );
    f.fill_equilibrium(|x, y, _| {
        let (x, y) = ((x + offset[0]) as f64 * kx, (y + offset[1]) as f64 * ky);
        (
            T::one(),
            [
                T::c(-0.05 * x.cos() * y.sin()),
                T::c(0.05 * x.sin() * y.cos()),
                T::zero(),
            ],
        )
    });
}

/// Default number of timed steps: about 2e8 updates, at least 10.
pub fn default_steps(cells: usize) -> u64 {
    (2e8 / cells as f64).clamp(10.0, 10_000.0) as u64
}

/// The kernel benchmark job.
#[derive(Clone, Debug)]
pub struct Bench {
    /// Cells per axis.
    pub n: usize,
    /// A 2D `nx` x `ny` box instead of `n`^D (d2q9).
    pub shape: Option<(usize, usize)>,
    /// Timed steps (after a short warm-up).
    pub steps: u64,
    /// Code path.
    pub kernel: Kernel,
    /// Two-lattice or in-place streaming.
    pub streaming: lbm_core::Streaming,
    /// What the populations are stored in.
    pub storage: crate::dispatch::StorageArg,
}

/// Raw outcome of a benchmark.
pub struct BenchRun {
    /// Interior cells.
    pub cells: usize,
    /// Seconds for the timed steps.
    pub wall_seconds: f64,
    /// Million lattice-node updates per second.
    pub mlups: f64,
    /// Bytes an update must move: read and write Q stored populations (the two-lattice scheme
    /// also reads each written line first, write-allocate, which this leaves out).
    pub bytes_per_update: usize,
    /// What the populations were stored in.
    pub storage: &'static str,
    /// Whether the final state is healthy.
    pub stable: bool,
    /// The streaming scheme that ran (`auto` decided).
    pub streaming: &'static str,
    /// MPI ranks the box was cut across (1: not decomposed).
    pub ranks: usize,
    /// Seconds per step the slowest rank spent exchanging halo faces (decomposed runs only).
    pub exchange_seconds_per_step: Option<f64>,
    /// Blocks along x, y and z the box was cut into (decomposed runs only).
    pub blocks: Option<[usize; 3]>,
}

impl Job for Bench {
    type Output = BenchRun;

    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats>(
        self,
        collision: C,
    ) -> Result<BenchRun> {
        let grid = match self.shape {
            Some((nx, ny)) => Grid::new_2d(nx, ny)?,
            None => Grid::cube(L::D, self.n)?,
        };
        if let Some(world) = crate::ranks::world() {
            return decomposed::run(&self, grid, collision, world);
        }
        let sim =
            periodic_box::<L, T, C>(grid, collision, self.kernel)?.with_streaming(self.streaming);
        let steps = self.steps;
        self.storage.run(TimedSteps { sim, steps })
    }
}

/// The timed part of a benchmark, for populations in any storage.
struct TimedSteps<L: Lattice, T: Real, C> {
    sim: Simulation<L, T, C>,
    steps: u64,
}

impl<L: Lattice, T: Real, C: Collision<L, T>> lbm_core::StorageJob<T> for TimedSteps<L, T, C> {
    type Output = BenchRun;

    fn run<S: lbm_core::Stored<T>>(self) -> BenchRun {
        let mut sim = self.sim.with_storage::<S>();
        sim.run(3.min(self.steps));
        let start = Instant::now();
        sim.run(self.steps);
        let wall = start.elapsed().as_secs_f64();
        let cells = sim.grid().cells();
        BenchRun {
            cells,
            wall_seconds: wall,
            mlups: cells as f64 * self.steps as f64 / wall / 1e6,
            bytes_per_update: 2 * L::Q * std::mem::size_of::<S>(),
            storage: S::STORAGE_NAME,
            stable: sim.health(lbm_core::health::DEFAULT_MACH_LIMIT).is_ok(),
            streaming: sim.streaming().name(),
            ranks: 1,
            exchange_seconds_per_step: None,
            blocks: None,
        }
    }
}

/// The report of a benchmark run.
pub fn report(run: &BenchRun, n: usize, steps: u64) -> Report {
    let gbs = run.mlups * run.bytes_per_update as f64 / 1e3;
    let mut report = crate::validate::blank_report("bench", "", n, "none: throughput measurement");
    report.steps = steps;
    report.wall_seconds = run.wall_seconds;
    report.mlups = run.mlups;
    report.stable = run.stable;
    report.passed = run.stable;
    report.details = json!({
        "cells": run.cells,
        "bytes_per_update": run.bytes_per_update,
        "effective_bandwidth_gb_s": gbs,
        "streaming_used": run.streaming,
        "storage": run.storage,
        "ranks": run.ranks,
    });
    if let (Some(seconds), Some(details)) = (
        run.exchange_seconds_per_step,
        report.details.as_object_mut(),
    ) {
        details.insert("exchange_seconds_per_step".into(), seconds.into());
    }
    if let (Some(blocks), Some(details)) = (run.blocks, report.details.as_object_mut()) {
        details.insert("blocks".into(), json!(blocks));
    }
    report
}

/// The report of a scene benchmark: medians over the rounds, and the ratio's interval.
pub fn scene_report(run: &scene::SceneBenchRun, operator: &str, n: usize) -> Report {
    let mut report = crate::validate::blank_report(
        "bench-scene",
        "d2q9",
        n,
        "none: throughput measurement (the scene against the bare periodic kernel, interleaved)",
    );
    let median = |v: &[f64]| median::median(v).unwrap_or(f64::NAN);
    report.operator = operator.into();
    report.precision = "f64".into();
    report.steps = run.steps * run.ratios.len() as u64;
    report.wall_seconds = run.scene_seconds;
    report.mlups = median(&run.scene_mlups);
    report.stable = run.kernel_stable && run.failure.is_none();
    report.passed = report.stable;
    report
        .error
        .insert("kernel_mlups".into(), median(&run.kernel_mlups));
    report
        .error
        .insert("scene_mlups".into(), median(&run.scene_mlups));
    let ratio = run.ratio();
    if let Some(r) = ratio {
        report.error.insert("mlups_ratio".into(), r.median);
        report.error.insert("mlups_ratio_low".into(), r.low);
        report.error.insert("mlups_ratio_high".into(), r.high);
    }
    report.details = json!({
        "cells": run.cells,
        "models": run.models,
        "rounds": run.ratios.len(),
        "steps_per_round": run.steps,
        "ratio_coverage": ratio.map(|r| r.coverage),
        "kernel_mlups": run.kernel_mlups,
        "scene_mlups": run.scene_mlups,
        "ratios": run.ratios,
    });
    if let (Some(failure), Some(details)) = (&run.failure, report.details.as_object_mut()) {
        details.insert("health_failure".into(), json!({ "message": failure }));
    }
    report
}
