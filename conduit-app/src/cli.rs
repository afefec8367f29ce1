//! Command-line interface of `conduit` (a public interface: options are added, never renamed).
//! This module only routes: each command's options and code live with the command.

use anyhow::Result;
use clap::{Parser, Subcommand};

use crate::report::Report;
use crate::{bench, run, study, validate};

pub use crate::run::command::SCENE_CASE;

/// lbm-rs conduit: lattice Boltzmann validation cases, kernel benchmarks and the conduit case.
#[derive(Debug, Parser)]
#[command(name = "conduit", version, about)]
pub struct Cli {
    /// Worker threads (1 to 1024; default: all cores).
    #[arg(long, global = true, value_parser = clap::value_parser!(i64).range(1..=1024), allow_negative_numbers = true)]
    pub threads: Option<i64>,
    /// Print exactly one JSON object on the last stdout line (also for a refused input).
    #[arg(long, global = true)]
    pub json: bool,
    /// What to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a validation case against its analytical or published reference (under `mpirun -n
    /// K`, built with MPI (`--features mpi`, or `conduit-mpi`), `taylor-green`, `cavity`,
    /// `couette` and `shear-layer` cut into K blocks, with the same report as on one rank).
    #[command(subcommand)]
    Validate(validate::Case),
    /// Run the bare stream-collide kernel on a periodic box and report MLUPS (under `mpirun -n K`,
    /// built with MPI: the box in K blocks, one per rank).
    Bench(bench::command::Args),
    /// Scene files: print the default scene.
    Scene(run::command::SceneArgs),
    /// Run a conduit scene (no file: the default scene, the paper's case).
    Run(run::command::RunArgs),
    /// Continue a run from a checkpoint written by `run --checkpoint-every`.
    Resume(run::command::ResumeArgs),
    /// What accuracy costs in time: a case at every resolution x operator x precision, error
    /// against time (study.csv, study.png, a markdown table); `effects`: the cost of each effect.
    Study(study::StudyArgs),
}

/// Runs the parsed command (inside the thread pool the caller set up) and returns its report.
pub fn execute(cli: &Cli) -> Result<Report> {
    let decomposed = match &cli.command {
        Command::Bench(a) => a.scene.is_none(),
        Command::Run(_) | Command::Resume(_) => true,
        Command::Validate(case) => matches!(
            case,
            validate::Case::TaylorGreen(_)
                | validate::Case::Cavity(_)
                | validate::Case::Couette(_)
                | validate::Case::ShearLayer(_)
        ),
        _ => false,
    };
    let ranks = crate::ranks::count();
    if ranks > 1 && !decomposed {
        anyhow::bail!(
            "{ranks} ranks: only `run`, `resume`, `bench` on a box and `validate taylor-green`, `cavity`, `couette` and `shear-layer` run on several MPI ranks yet (run this with mpirun -n 1, or without mpirun)"
        );
    }
    match &cli.command {
        Command::Validate(case) => case.execute(),
        Command::Bench(a) => bench::command::execute(a),
        Command::Scene(a) => run::command::scene(a, cli.json),
        Command::Run(a) => run::command::run(a, cli.json),
        Command::Resume(a) => run::command::resume(a, cli.json),
        Command::Study(a) => study::execute(a, cli.json),
    }
}
