//! The `conduit scene`, `run` and `resume` commands: their options and what they run.

use std::path::PathBuf;

use anyhow::{Result, bail};

use super::{Options, Run, checkpoint, folder, summary};
use crate::dispatch::OperatorArg;
use crate::ranks::Ranks;
use crate::report::Report;
use crate::scene::Scene;

/// Case name of the `scene` command's report (its table is not printed: stdout is the scene).
pub const SCENE_CASE: &str = "conduit-scene";

/// `scene` options.
#[derive(Debug, Clone, clap::Args)]
pub struct SceneArgs {
    /// Print the default scene, commented, to copy and edit.
    #[arg(long)]
    pub print_default: bool,
    /// Check a scene file and print its derived lattice parameters.
    #[arg(long)]
    pub check: Option<PathBuf>,
}

/// `run` options.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Scene file (TOML); the default scene when left out.
    pub scene: Option<PathBuf>,
    /// Output folder: trajectories.csv, collisions.csv, fields/, trajectories.png, summary.json.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Validate the scene, print the derived lattice parameters, and stop.
    #[arg(long)]
    pub dry_run: bool,
    /// Checkpoints, display, folder and length options.
    #[command(flatten)]
    pub run: RunOptions,
}

/// Options `run` and `resume` share.
#[derive(Debug, Clone, clap::Args)]
pub struct RunOptions {
    /// Write a checkpoint into the output folder every N steps.
    #[arg(long, value_parser = crate::validate::steps, allow_negative_numbers = true)]
    pub checkpoint_every: Option<u64>,
    /// No progress display.
    #[arg(long)]
    pub quiet: bool,
    /// Replace another run's outputs in the output folder (they are removed first; without it
    /// such a folder is refused).
    #[arg(long)]
    pub overwrite: bool,
    /// Checkpoints kept in the output folder: older ones are removed after each new one (0: keep
    /// all).
    #[arg(long, default_value_t = DEFAULT_KEEP_CHECKPOINTS, value_parser = crate::validate::count, allow_negative_numbers = true)]
    pub keep_checkpoints: usize,
    /// Start (or continue) a run estimated to take more than 24 hours.
    #[arg(long)]
    pub allow_long: bool,
}

/// Checkpoints kept by default.
pub const DEFAULT_KEEP_CHECKPOINTS: usize = 2;

/// Estimated wall time above which a run needs `--allow-long` (s).
pub const LONG_RUN_SECONDS: f64 = 24.0 * 3600.0;

/// `resume` options.
#[derive(Debug, Clone, clap::Args)]
pub struct ResumeArgs {
    /// Checkpoint file.
    pub checkpoint: PathBuf,
    /// Output folder (default: the checkpoint's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Checkpoints, display, folder and length options.
    #[command(flatten)]
    pub run: RunOptions,
}

/// Text for the user: on stdout, or on stderr where stdout carries the JSON report.
fn say(text: &str, json: bool) {
    if json {
        crate::io::err(text);
    } else {
        crate::io::out(text);
    }
}

/// `conduit scene`.
pub fn scene(a: &SceneArgs, json: bool) -> Result<Report> {
    let ranks = Ranks::world();
    if a.print_default && ranks.is_root() {
        crate::io::out(crate::scene::DEFAULT_SCENE);
    }
    let scene = match &a.check {
        Some(path) => ranks.agree(Scene::from_file(path))?,
        // Printing the default scene is the whole job; report it as a passed dry run.
        None if a.print_default => Scene::default(),
        None => bail!("scene: give --print-default or --check FILE"),
    };
    let run = ranks.agree(Run::new(scene))?;
    if a.check.is_some() && ranks.is_root() {
        say(&summary::describe(&run), json);
    }
    let mut report = summary::report(&run);
    report.case = SCENE_CASE.into();
    report.passed = true;
    Ok(report)
}

/// `conduit run`.
pub fn run(a: &RunArgs, json: bool) -> Result<Report> {
    run_on(a, json, Ranks::world())
}

/// `conduit run` on `ranks`: a scene or set-up failure any one rank meets stops every rank
/// before the first step, with that rank's reason ([`Ranks::agree`]).
pub fn run_on(a: &RunArgs, json: bool, ranks: Ranks) -> Result<Report> {
    let scene = ranks.agree(match &a.scene {
        Some(path) => Scene::from_file(path),
        None => Ok(Scene::default()),
    })?;
    let run = ranks.agree(Run::on(scene, ranks.clone()))?;
    if a.dry_run {
        if run.ranks().is_root() {
            say(&summary::describe(&run), json);
            say(&estimate(&run).0, json);
        }
        let mut report = summary::report(&run);
        report.case = "conduit-dry-run".into();
        report.passed = true;
        return Ok(report);
    }
    let plan = Plan {
        out: a.out.clone(),
        options: a.run.clone(),
        resumed_from: None,
    };
    finish(run, &plan, json)
}

/// `conduit resume`.
pub fn resume(a: &ResumeArgs, json: bool) -> Result<Report> {
    resume_on(a, json, Ranks::world())
}

/// `conduit resume` on `ranks`: a checkpoint any one rank cannot read stops every rank with
/// that rank's reason.
pub fn resume_on(a: &ResumeArgs, json: bool, ranks: Ranks) -> Result<Report> {
    let run = checkpoint::read_on(&a.checkpoint, ranks)?;
    let out = a.out.clone().or_else(|| {
        a.checkpoint.parent().map(|p| {
            if p.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                p.to_path_buf()
            }
        })
    });
    let plan = Plan {
        out,
        options: a.run.clone(),
        resumed_from: Some(a.checkpoint.clone()),
    };
    finish(run, &plan, json)
}

/// What a run or a resume was asked to do with its outputs.
struct Plan {
    out: Option<PathBuf>,
    options: RunOptions,
    resumed_from: Option<PathBuf>,
}

/// Nominal node updates per second and thread of each operator on the conduit grid (measured on
/// the default scene, 2 threads: BGK/TRT about 150, KBC 90, entropic 22 MLUPS): the basis of
/// the wall-time estimate, not a promise.
fn nominal_mlups_per_thread(operator: OperatorArg) -> f64 {
    match operator {
        OperatorArg::Bgk | OperatorArg::Trt => 75.0,
        OperatorArg::Kbc => 45.0,
        OperatorArg::Entropic => 11.0,
    }
}

/// The run's remaining steps and estimated wall time, as a line, and the seconds.
fn estimate(run: &Run) -> (String, f64) {
    let d = run.derived();
    let left = d.steps.saturating_sub(run.outcome().steps);
    let updates = (d.nx * d.ny) as f64 * left as f64 * run.outcome().models.len() as f64;
    let threads = rayon::current_num_threads() as f64;
    let ranks = run.ranks().count();
    let rate =
        nominal_mlups_per_thread(run.scene().lattice.operator) * threads * ranks as f64 * 1e6;
    let seconds = updates / rate;
    let line = format!(
        "{left} steps to run, estimated wall time {} ({} model(s), {}{} threads, at a nominal {:.0} MLUPS)\n",
        human_duration(seconds),
        run.outcome().models.len(),
        if ranks > 1 {
            format!("{ranks} ranks x ")
        } else {
            String::new()
        },
        threads,
        rate / 1e6
    );
    (line, seconds)
}

/// A duration in the largest unit that fits.
pub fn human_duration(seconds: f64) -> String {
    if seconds < 120.0 {
        format!("{seconds:.1} s")
    } else if seconds < 7200.0 {
        format!("{:.1} min", seconds / 60.0)
    } else if seconds < 2.0 * 86400.0 {
        format!("{:.1} h", seconds / 3600.0)
    } else {
        format!("{:.1} days", seconds / 86400.0)
    }
}

fn finish(mut run: Run, plan: &Plan, json: bool) -> Result<Report> {
    if plan.options.checkpoint_every.is_some() && plan.out.is_none() {
        bail!("--checkpoint-every needs --out DIR (the checkpoints are written there)");
    }
    let (line, seconds) = estimate(&run);
    if seconds > LONG_RUN_SECONDS && !plan.options.allow_long {
        bail!(
            "{}this is more than 24 h: pass --allow-long to start it, or shorten run.duration / lower lattice.cells_across",
            line
        );
    }
    // On several ranks only the first prepares the folder, prints and writes; the others learn
    // whether it could.
    let root = run.ranks().is_root();
    let prepared = match &plan.out {
        Some(out) if root => folder::prepare(
            out,
            &run,
            plan.options.overwrite,
            plan.resumed_from.as_deref(),
        ),
        Some(_) => Ok(()),
        None => {
            if root {
                crate::io::err(
                    "no --out: nothing is written (give --out DIR for trajectories.csv, collisions.csv, fields, trajectories.png and summary.json)\n",
                );
            }
            Ok(())
        }
    };
    run.ranks().agree(prepared)?;
    let progress = !plan.options.quiet && root;
    if root {
        if plan.resumed_from.is_some() {
            crate::io::err(&format!("resuming at step {}\n", run.outcome().steps));
        }
        say(&summary::describe(&run), json || !progress);
        crate::io::err(&line);
    }
    let options = Options {
        out: plan.out.clone(),
        checkpoint_every: plan.options.checkpoint_every,
        progress_bar: true,
        progress,
        keep_checkpoints: plan.options.keep_checkpoints,
        handle_signals: true,
    };
    let stepped = run.run_to_end(&options);
    // Whatever stopped the loop, what was computed is written.
    let written = match &plan.out {
        Some(out) if root => summary::write_all(&mut run, out),
        _ => Ok(()),
    };
    if !root {
        stepped?;
        return Ok(summary::report(&run));
    }
    if let Some(f) = &run.outcome().failure {
        crate::io::err(&format!("stopped: {f}\n"));
    }
    if let Some(signal) = &run.outcome().interrupted {
        crate::io::err(&format!(
            "interrupted by {signal} at step {}: outputs so far written{}\n",
            run.outcome().steps,
            if plan.options.checkpoint_every.is_some() {
                ", with a last checkpoint (continue with `conduit resume`)"
            } else {
                ""
            }
        ));
    }
    stepped?;
    written?;
    Ok(summary::report(&run))
}
