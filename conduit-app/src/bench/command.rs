//! The `conduit bench` command: its options and what it runs.

use std::path::Path;

use anyhow::{Context, Result, bail};

use super::{Bench, default_steps, report, scaling, scene_report};
use crate::dispatch::{LatticeArg, PrecisionArg, StorageArg, dispatch, dispatch_2d};
use crate::report::{Provenance, Report};
use crate::run::Run;
use crate::scene::Scene;
use crate::validate::{OperatorArgs, check_grid_memory_streaming, check_n, count, steps};

/// Default cells per side of the benchmark box.
pub const DEFAULT_N: usize = 1024;
/// Default relaxation time of the benchmark box.
pub const DEFAULT_TAU: f64 = 0.6;
/// Default rounds of `bench --scene`.
pub const DEFAULT_ROUNDS: usize = 20;

/// `bench` options.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Cells per side (the box is N^2 or N^3).
    #[arg(long, default_value_t = DEFAULT_N, value_parser = count, allow_negative_numbers = true)]
    pub n: usize,
    /// Cells along x of a 2D box (d2q9, with --ny; overrides --n), e.g. a conduit scene's grid.
    #[arg(long, requires = "ny", value_parser = count, allow_negative_numbers = true)]
    pub nx: Option<usize>,
    /// Cells along y of a 2D box (d2q9, with --nx).
    #[arg(long, requires = "nx", value_parser = count, allow_negative_numbers = true)]
    pub ny: Option<usize>,
    /// Lattice.
    #[arg(long, value_enum, default_value = "d2q9")]
    pub lattice: LatticeArg,
    /// Relaxation time (> 0.5).
    #[arg(long, default_value_t = DEFAULT_TAU, allow_negative_numbers = true)]
    pub tau: f64,
    /// Timed steps (default: about 2e8 updates); with --scene, steps per chunk (default: about
    /// 2e7 updates).
    #[arg(long, value_parser = steps, allow_negative_numbers = true)]
    pub steps: Option<u64>,
    /// A scene file: time its stepping (samples and health checks included, file output not)
    /// against the bare kernel on a periodic box of its grid with its operator and tau,
    /// interleaved in rounds; the grid, operator and precision (f64) come from the scene. The box
    /// holds a vortex flow: an operator whose cost depends on the flow (entropic) is compared on
    /// different flows.
    #[arg(long, conflicts_with_all = ["n", "nx", "ny", "lattice", "tau", "operator", "precision", "magic", "entropic_threshold", "entropy_limit", "equilibrium", "kernel", "storage"])]
    pub scene: Option<std::path::PathBuf>,
    /// With --scene: timed rounds, each a chunk of the kernel and one of the scene (at least 5,
    /// for a 90% interval of the median ratio).
    #[arg(long, default_value_t = DEFAULT_ROUNDS, requires = "scene", value_parser = count, allow_negative_numbers = true)]
    pub rounds: usize,
    /// What the populations are kept in between steps [default: the --precision]: f32 under
    /// f64 compute, f16 under f32 compute (IEEE half, scaled by 2^15: FP16S), each stored
    /// shifted by the lattice weights and computed in the --precision.
    #[arg(long, value_enum)]
    pub storage: Option<StorageArg>,
    /// Also run the box on 1, 2, 4, ... threads up to --threads, each count in a pool of its
    /// own, three rounds alternating the counts: `details.scaling` holds per count the median
    /// MLUPS, the speedup over one thread and the parallel efficiency (speedup / threads).
    #[arg(long, conflicts_with = "scene")]
    pub scaling: bool,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

/// `conduit bench`.
pub fn execute(a: &Args) -> Result<Report> {
    match &a.scene {
        Some(path) => bench_scene(path, a),
        None => bench_box(a),
    }
}

/// `bench --scene`: the scene against the bare kernel, interleaved.
fn bench_scene(path: &Path, a: &Args) -> Result<Report> {
    if a.rounds < super::scene::MIN_ROUNDS {
        bail!(
            "--rounds = {} is out of range: at least {} (the fewest that give a 90% interval of the median ratio)",
            a.rounds,
            super::scene::MIN_ROUNDS
        );
    }
    let run = Run::new(Scene::from_file(path)?)?;
    let steps = super::scene::chunk_steps(&run, a.rounds, a.steps)?;
    let spec = super::scene::operator_spec(&run);
    let operator = run.scene().lattice.operator;
    let streaming = run.scene().lattice.streaming;
    let n = run.derived().ny;
    let job = super::scene::SceneBench {
        run,
        rounds: a.rounds,
        steps,
    };
    let result = dispatch_2d(PrecisionArg::F64, spec, job)?;
    let mut report = scene_report(&result, operator.name(), n);
    report.stamp(&Provenance::conduit(operator.name()).with_streaming(streaming));
    if let Some(obj) = report.details.as_object_mut() {
        obj.insert("scene".into(), path.display().to_string().into());
    }
    Ok(report)
}

/// `bench` on a periodic box.
fn bench_box(a: &Args) -> Result<Report> {
    let shape = a.nx.zip(a.ny);
    let sp = a.op.spec(a.tau, "--tau")?;
    let dim = if a.lattice == LatticeArg::D2q9 { 2 } else { 3 };
    let cells: u128 = match shape {
        Some((nx, ny)) => {
            if a.lattice != LatticeArg::D2q9 {
                bail!("--nx/--ny give a 2D box: use them with --lattice d2q9");
            }
            check_n("--nx", nx, 4, "cells")?;
            check_n("--ny", ny, 4, "cells")?;
            nx as u128 * ny as u128
        }
        None => {
            check_n("--n", a.n, 4, "cells per side")?;
            (a.n as u128).pow(dim)
        }
    };
    let key = if shape.is_some() {
        "--nx x --ny"
    } else {
        "--n"
    };
    let storage = StorageArg::resolve(a.storage, a.op.precision)?;
    check_grid_memory_streaming(key, cells, a.lattice, a.op.precision, a.op.streaming)?;
    let cells =
        usize::try_from(cells).context("the box has more cells than this machine can address")?;
    let steps = a.steps.unwrap_or_else(|| default_steps(cells));
    if a.scaling && crate::ranks::count() > 1 {
        bail!(
            "--scaling measures threads within one rank, and this runs on {} MPI ranks: run it without mpirun (or with mpirun -n 1)",
            crate::ranks::count()
        );
    }
    let job = Bench {
        n: a.n,
        shape,
        steps,
        kernel: a.op.kernel.into(),
        streaming: a.op.streaming.into(),
        storage,
    };
    let run = dispatch(a.lattice, a.op.precision, sp, job.clone())?;
    let mut report = report(&run, a.n, steps);
    report.stamp(&a.op.provenance(a.lattice));
    if a.scaling {
        let threads = rayon::current_num_threads();
        let points = scaling::measure(threads, || {
            Ok(dispatch(a.lattice, a.op.precision, sp, job.clone())?.mlups)
        })?;
        if let Some(details) = report.details.as_object_mut() {
            details.insert("scaling".into(), scaling::details(&points));
        }
    }
    Ok(report)
}
