//! Command-line interface of `conduit` (a public interface: options are added, never renamed).

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use lbm_core::{D2Q9, Lattice};

use crate::bench::{self, Bench};
use crate::dispatch::{
    EquilibriumArg, KernelArg, LatticeArg, OperatorArg, OperatorSpec, PrecisionArg, dispatch,
    lattice_name,
};
use crate::report::Report;
use crate::run::{self, Run as ConduitRun, checkpoint, summary};
use crate::scene::Scene;
use crate::study::{self, cases::StudyCase};
use crate::validate::cavity::{self, Cavity};
use crate::validate::couette::Couette;
use crate::validate::cylinder::{self, Cylinder, CylinderCase};
use crate::validate::poiseuille::{self, Drive, Poiseuille};
use crate::validate::shear_layer::ShearLayer;
use crate::validate::taylor_green::{self, TaylorGreen};

/// lbm-rs conduit: lattice Boltzmann validation cases, kernel benchmarks and the conduit case.
#[derive(Debug, Parser)]
#[command(name = "conduit", version, about)]
pub struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Print exactly one JSON object on the last stdout line.
    #[arg(long, global = true)]
    pub json: bool,
    /// What to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a validation case against its analytical or published reference.
    #[command(subcommand)]
    Validate(Case),
    /// Run the bare stream-collide kernel on a periodic box and report MLUPS.
    Bench(BenchArgs),
    /// Scene files: print the default scene.
    Scene(SceneArgs),
    /// Run a conduit scene (no file: the default scene, the paper's case).
    Run(RunArgs),
    /// Continue a run from a checkpoint written by `run --checkpoint-every`.
    Resume(ResumeArgs),
    /// What accuracy costs in time: a case at every resolution x operator x precision, error
    /// against time (study.csv, study.png, a markdown table); `effects`: the cost of each effect.
    Study(StudyArgs),
}

/// `study` options.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Case: a validation case with a reference, the conduit scene against its finest grid, or
    /// `effects` (the scene with each effect switched off in turn).
    #[arg(value_enum)]
    pub case: StudyCase,
    /// Resolutions, comma separated (each case's own n: cells per side, channel width, cells per
    /// cylinder diameter, the scene's cells_across); default: the case's sweep.
    #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(usize))]
    pub n: Vec<usize>,
    /// Operators, comma separated (default: bgk,trt,entropic, or the case's usual ones).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub operator: Vec<OperatorArg>,
    /// Precisions, comma separated (default: f32,f64 where the case runs both).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub precision: Vec<PrecisionArg>,
    /// Output folder for study.csv and study.png (effects: effects.csv); default study-CASE.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// The CI-sized sweep (each case under 30 s on 2 cores; cylinder at twice the inlet Mach).
    #[arg(long)]
    pub quick: bool,
    /// Relaxation time (taylor-green and poiseuille; default 0.8).
    #[arg(long)]
    pub tau: Option<f64>,
    /// Reynolds number (cavity; default 100, a Ghia table).
    #[arg(long)]
    pub re: Option<f64>,
    /// Scene file (conduit and effects; default: the default scene).
    #[arg(long)]
    pub scene: Option<std::path::PathBuf>,
}

/// `scene` options.
#[derive(Debug, Args)]
pub struct SceneArgs {
    /// Print the default scene, commented, to copy and edit.
    #[arg(long)]
    pub print_default: bool,
    /// Check a scene file and print its derived lattice parameters.
    #[arg(long)]
    pub check: Option<std::path::PathBuf>,
}

/// `run` options.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scene file (TOML); the default scene when left out.
    pub scene: Option<std::path::PathBuf>,
    /// Output folder: trajectories.csv, collisions.csv, fields/, trajectories.png, summary.json.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Validate the scene, print the derived lattice parameters, and stop.
    #[arg(long)]
    pub dry_run: bool,
    /// Write a checkpoint into the output folder every N steps.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
    /// No progress display.
    #[arg(long)]
    pub quiet: bool,
}

/// `resume` options.
#[derive(Debug, Args)]
pub struct ResumeArgs {
    /// Checkpoint file.
    pub checkpoint: std::path::PathBuf,
    /// Output folder (default: the checkpoint's folder).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Write further checkpoints every N steps.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
    /// No progress display.
    #[arg(long)]
    pub quiet: bool,
}

/// Validation cases.
#[derive(Debug, Subcommand)]
pub enum Case {
    /// Decaying Taylor-Green vortex (relative L2 velocity error, observed order).
    TaylorGreen(TaylorGreenArgs),
    /// Channel flow between halfway bounce-back walls, body-force or pressure driven.
    Poiseuille(PoiseuilleArgs),
    /// Plane Couette flow: moving top wall, linear profile.
    Couette(CouetteArgs),
    /// Lid-driven cavity against Ghia, Ghia & Shin (1982).
    Cavity(CavityArgs),
    /// Flow past a cylinder, Schaefer & Turek (1996) 2D-1 / 2D-2.
    Cylinder(CylinderArgs),
    /// Double periodic shear layer: stability at high Reynolds number.
    ShearLayer(ShearLayerArgs),
    /// One disk settling in a closed box of water, by grid refinement.
    Sedimentation(SedimentationArgs),
    /// Two disks: drafting, kissing and tumbling.
    Dkt(DktArgs),
}

/// `validate sedimentation` options.
#[derive(Debug, Args)]
pub struct SedimentationArgs {
    /// Cells per diameter of each grid, coarse to fine (comma separated).
    #[arg(long, value_delimiter = ',', default_values_t = [8usize, 12, 18])]
    pub n: Vec<usize>,
    /// Write trajectories_n<N>.csv for each grid here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

/// `validate dkt` options.
#[derive(Debug, Args)]
pub struct DktArgs {
    /// Cells per diameter.
    #[arg(long, default_value_t = 10)]
    pub n: usize,
    /// Simulated time (s).
    #[arg(long, default_value_t = 6.0)]
    pub duration: f64,
    /// Write trajectories.csv here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

/// `validate shear-layer` options.
#[derive(Debug, Args)]
pub struct ShearLayerArgs {
    /// Cells per side.
    #[arg(long, default_value_t = 64)]
    pub n: usize,
    /// Reynolds number u0 N / nu.
    #[arg(long, default_value_t = 30000.0)]
    pub re: f64,
    /// Run length in convective times N / u0.
    #[arg(long, default_value_t = 4.0)]
    pub periods: f64,
    /// Shear-layer steepness kappa.
    #[arg(long, default_value_t = 80.0)]
    pub kappa: f64,
    /// Transverse perturbation amplitude delta.
    #[arg(long, default_value_t = 0.05)]
    pub delta: f64,
    /// Velocity scale u0, lattice units.
    #[arg(long, default_value_t = 0.04)]
    pub u0: f64,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

/// `validate couette` options.
#[derive(Debug, Args)]
pub struct CouetteArgs {
    /// Channel width in cells.
    #[arg(long, default_value_t = 32)]
    pub n: usize,
    /// Relaxation time (> 0.5).
    #[arg(long, default_value_t = 0.8)]
    pub tau: f64,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

/// `validate cavity` options.
#[derive(Debug, Args)]
pub struct CavityArgs {
    /// Cells per side (odd, so that a node column lies on each centreline).
    #[arg(long, default_value_t = 129)]
    pub n: usize,
    /// Reynolds number U_lid N / nu (Ghia tabulates 100, 400, 1000).
    #[arg(long, default_value_t = 100.0)]
    pub re: f64,
    /// Write u_vertical_centerline.csv and v_horizontal_centerline.csv here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Lid velocity, lattice units (Mach = lid * sqrt(3)).
    #[arg(long, default_value_t = cavity::U_LID)]
    pub lid: f64,
    /// Relaxation time; overrides --re (which is then lid * n / nu).
    #[arg(long)]
    pub tau: Option<f64>,
    /// Relaxation rate omega = 1 / tau; overrides --re (lbmpy's parametrisation).
    #[arg(long, conflicts_with = "tau")]
    pub omega: Option<f64>,
    /// Run exactly this many steps (stability test) instead of to a steady state.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

/// Bounce-back rule on curved walls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WallArg {
    /// Halfway bounce-back (staircase).
    Halfway,
    /// Linear interpolated bounce-back at the true surface.
    Interpolated,
}

/// `validate cylinder` options.
#[derive(Debug, Args)]
pub struct CylinderArgs {
    /// Benchmark case.
    #[arg(long, value_enum, default_value = "2d-1")]
    pub case: CylinderCase,
    /// Cells per cylinder diameter.
    #[arg(long, default_value_t = 20)]
    pub n: usize,
    /// Bounce-back on the cylinder: interpolated (Bouzidi et al. 2001) or halfway (staircase).
    #[arg(long, value_enum, default_value = "interpolated")]
    pub wall: WallArg,
    /// Peak inlet velocity in lattice units (the Mach number; drag error grows like its square).
    #[arg(long, default_value_t = cylinder::U_PEAK)]
    pub u_peak: f64,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

/// Options shared by the operator-level cases.
#[derive(Debug, Args, Clone)]
pub struct OperatorArgs {
    /// Collision operator.
    #[arg(long, value_enum, default_value = "bgk")]
    pub operator: OperatorArg,
    /// Floating-point precision.
    #[arg(long, value_enum, default_value = "f64")]
    pub precision: PrecisionArg,
    /// TRT magic parameter Lambda.
    #[arg(long, default_value_t = 3.0 / 16.0)]
    pub magic: f64,
    /// Entropic operator: solve alpha where max_i |f^eq_i - f_i| / f_i reaches this (0: everywhere).
    #[arg(long, default_value_t = lbm_entropic::DEFAULT_THRESHOLD)]
    pub entropic_threshold: f64,
    /// Entropic operator: equilibrium relaxed towards.
    #[arg(long, value_enum, default_value = "polynomial")]
    pub equilibrium: EquilibriumArg,
    /// Kernel code path.
    #[arg(long, value_enum, default_value = "simd")]
    pub kernel: KernelArg,
}

/// `validate taylor-green` options.
#[derive(Debug, Args)]
pub struct TaylorGreenArgs {
    /// Cells per side.
    #[arg(long, default_value_t = 32)]
    pub n: usize,
    /// Lattice.
    #[arg(long, value_enum, default_value = "d2q9")]
    pub lattice: LatticeArg,
    /// Relaxation time (> 0.5).
    #[arg(long, default_value_t = 0.8)]
    pub tau: f64,
    /// Run N = 16, 32, 64, 128 and report the observed order.
    #[arg(long)]
    pub convergence: bool,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

/// `validate poiseuille` options.
#[derive(Debug, Args)]
pub struct PoiseuilleArgs {
    /// Channel width in cells.
    #[arg(long, default_value_t = 32)]
    pub n: usize,
    /// Relaxation time (> 0.5); default 1/2 + sqrt(3/16), where halfway bounce-back is exact.
    #[arg(long)]
    pub tau: Option<f64>,
    /// Run widths 8, 16, 32, 64 and report the observed order.
    #[arg(long)]
    pub convergence: bool,
    /// What drives the flow.
    #[arg(long, value_enum, default_value = "body")]
    pub drive: Drive,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

/// `bench` options.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Cells per side (the box is N^2 or N^3).
    #[arg(long, default_value_t = 1024)]
    pub n: usize,
    /// Cells along x of a 2D box (d2q9, with --ny; overrides --n), e.g. a conduit scene's grid.
    #[arg(long, requires = "ny")]
    pub nx: Option<usize>,
    /// Cells along y of a 2D box (d2q9, with --nx).
    #[arg(long, requires = "nx")]
    pub ny: Option<usize>,
    /// Lattice.
    #[arg(long, value_enum, default_value = "d2q9")]
    pub lattice: LatticeArg,
    /// Relaxation time (> 0.5).
    #[arg(long, default_value_t = 0.6)]
    pub tau: f64,
    /// Timed steps (default: about 2e8 updates); with --scene, steps per chunk (default: about
    /// 2e7 updates).
    #[arg(long)]
    pub steps: Option<u64>,
    /// A scene file: time its stepping (samples and health checks included, file output not)
    /// against the bare kernel on a periodic box of its grid with its operator and tau,
    /// interleaved in rounds; the grid, operator and precision (f64) come from the scene. The box
    /// holds a vortex flow: an operator whose cost depends on the flow (entropic) is compared on
    /// different flows.
    #[arg(long, conflicts_with_all = ["n", "nx", "ny", "lattice", "tau", "operator", "precision", "magic", "entropic_threshold", "equilibrium", "kernel"])]
    pub scene: Option<std::path::PathBuf>,
    /// With --scene: timed rounds, each a chunk of the kernel and one of the scene (at least 5,
    /// for a 90% interval of the median ratio).
    #[arg(long, default_value_t = 20, requires = "scene")]
    pub rounds: usize,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

fn check_n(n: usize) -> Result<()> {
    if n < 4 {
        bail!("--n = {n} is out of range: the grid needs at least 4 cells per side");
    }
    Ok(())
}

fn spec(op: &OperatorArgs, tau: f64) -> Result<OperatorSpec> {
    if tau <= 0.5 || !tau.is_finite() {
        bail!(
            "--tau = {tau} is out of range: the relaxation time must be > 0.5 (viscosity nu = (tau - 1/2)/3 > 0)"
        );
    }
    if op.magic <= 0.0 || !op.magic.is_finite() {
        bail!(
            "--magic = {} is out of range: the TRT magic parameter must be > 0",
            op.magic
        );
    }
    if !(op.entropic_threshold >= 0.0 && op.entropic_threshold.is_finite()) {
        bail!(
            "--entropic-threshold = {} is out of range: it must be finite and >= 0",
            op.entropic_threshold
        );
    }
    Ok(OperatorSpec {
        operator: op.operator,
        tau,
        magic: op.magic,
        threshold: op.entropic_threshold,
        equilibrium: op.equilibrium,
    })
}

fn label(report: &mut Report, lattice: LatticeArg, op: &OperatorArgs) {
    report.lattice = lattice_name(lattice).into();
    report.operator = op.operator.name().into();
    report.precision = match op.precision {
        PrecisionArg::F32 => "f32",
        PrecisionArg::F64 => "f64",
    }
    .into();
    report.kernel = lbm_core::Kernel::from(op.kernel).name().into();
    report.simd_level = match op.kernel {
        KernelArg::Simd => lbm_core::lane::simd_level_name().into(),
        KernelArg::Scalar => "none".into(),
    };
    report.threads = rayon::current_num_threads();
}

/// Runs the parsed command (inside the thread pool the caller set up) and returns its report.
pub fn execute(cli: &Cli) -> Result<Report> {
    match &cli.command {
        Command::Validate(Case::TaylorGreen(a)) => {
            let sp = spec(&a.op, a.tau)?;
            let ns: Vec<usize> = if a.convergence {
                taylor_green::CONVERGENCE_NS.to_vec()
            } else {
                check_n(a.n)?;
                vec![a.n]
            };
            let mut runs = Vec::new();
            for &n in &ns {
                let job = TaylorGreen {
                    n,
                    kernel: a.op.kernel.into(),
                };
                runs.push(dispatch(a.lattice, a.op.precision, sp, job)?);
            }
            let dim = if a.lattice == LatticeArg::D2q9 { 2 } else { 3 };
            let mut report = taylor_green::report(&runs, a.convergence, |n| (n as f64).powi(dim));
            label(&mut report, a.lattice, &a.op);
            report.details["tau"] = a.tau.into();
            report.judge();
            Ok(report)
        }
        Command::Validate(Case::Poiseuille(a)) => {
            let tau = a.tau.unwrap_or_else(poiseuille::exact_tau);
            let sp = spec(&a.op, tau)?;
            let ns: Vec<usize> = if a.convergence {
                poiseuille::CONVERGENCE_NS.to_vec()
            } else {
                check_n(a.n)?;
                vec![a.n]
            };
            let lambda = match a.op.operator {
                // Entropic is BGK (alpha = 2) wherever no node passes the threshold.
                OperatorArg::Bgk | OperatorArg::Entropic => (tau - 0.5).powi(2),
                OperatorArg::Trt => a.op.magic,
                // KBC's higher moments relax at a rate gamma beta set by the flow: no fixed
                // magic parameter, so no exactness is claimed.
                OperatorArg::Kbc => f64::NAN,
            };
            let exact = (lambda - 3.0 / 16.0).abs() < 1e-12;
            let mut runs = Vec::new();
            for &n in &ns {
                let job = Poiseuille {
                    n,
                    kernel: a.op.kernel.into(),
                    drive: a.drive,
                };
                runs.push(dispatch(LatticeArg::D2q9, a.op.precision, sp, job)?);
            }
            let eps = match a.op.precision {
                PrecisionArg::F32 => f32::EPSILON as f64,
                PrecisionArg::F64 => f64::EPSILON,
            };
            let nx = match a.drive {
                Drive::Body => poiseuille::NX,
                Drive::Pressure => poiseuille::PRESSURE_LENGTH_FACTOR * a.n,
            };
            let exact_scheme = exact && a.drive == Drive::Body;
            let mut report = poiseuille::report(&runs, a.convergence, exact_scheme, eps, |n| {
                (n * if a.drive == Drive::Body {
                    nx
                } else {
                    poiseuille::PRESSURE_LENGTH_FACTOR * n
                }) as f64
            });
            if a.drive == Drive::Pressure && !a.convergence {
                // Against the realised gradient the profile must be exact to the steady residual;
                // the Zou-He pressure loss is bounded separately (measured 6.5e-6 at n = 32), and
                // `l2_velocity` (against the prescribed drop) is reported beside them.
                report
                    .tolerance
                    .insert("l2_velocity_realised_gradient".into(), 1e-6);
                report
                    .tolerance
                    .insert("pressure_gradient_defect".into(), 1e-4);
            }
            label(&mut report, LatticeArg::D2q9, &a.op);
            report.details["tau"] = tau.into();
            report.details["lambda"] = lambda.into();
            report.details["drive"] = format!("{:?}", a.drive).to_lowercase().into();
            report.details["nx"] = nx.into();
            if a.drive == Drive::Pressure {
                report.details["u_max"] = poiseuille::U_MAX_PRESSURE.into();
            }
            report.judge();
            debug_assert_eq!(D2Q9::NAME, report.lattice);
            Ok(report)
        }
        Command::Validate(Case::Couette(a)) => {
            check_n(a.n)?;
            let sp = spec(&a.op, a.tau)?;
            let job = Couette {
                n: a.n,
                kernel: a.op.kernel.into(),
            };
            let mut report = dispatch(LatticeArg::D2q9, a.op.precision, sp, job)?;
            label(&mut report, LatticeArg::D2q9, &a.op);
            report.judge();
            Ok(report)
        }
        Command::Validate(Case::Cavity(a)) => {
            if a.n < 9 {
                bail!(
                    "--n = {} is out of range: the cavity needs at least 9 cells per side",
                    a.n
                );
            }
            if a.re <= 0.0 || !a.re.is_finite() {
                bail!(
                    "--re = {} is out of range: the Reynolds number must be > 0",
                    a.re
                );
            }
            if !(a.lid > 0.0 && a.lid < 0.3) {
                bail!(
                    "--lid = {} is out of range: 0 < lid < 0.3 (Mach < 0.52)",
                    a.lid
                );
            }
            if let Some(omega) = a.omega
                && !(omega > 0.0 && omega < 2.0)
            {
                bail!("--omega = {omega} is out of range: 0 < omega < 2 (tau > 1/2)");
            }
            if a.steps == Some(0) {
                bail!("--steps = 0 is out of range: at least 1 step");
            }
            let explicit_tau = a.tau.or(a.omega.map(|w| 1.0 / w));
            let tau = explicit_tau.unwrap_or_else(|| cavity::tau_for_lid(a.re, a.n, a.lid));
            let re = match explicit_tau {
                Some(t) => a.lid * a.n as f64 / ((t - 0.5) / 3.0),
                None => a.re,
            };
            let sp = spec(&a.op, tau).context("--re too high for this --n: refine the grid")?;
            let job = Cavity {
                n: a.n,
                re,
                kernel: a.op.kernel.into(),
                out: a.out.clone(),
                u_lid: a.lid,
                steps: a.steps,
            };
            let mut report = dispatch(LatticeArg::D2q9, a.op.precision, sp, job)?;
            label(&mut report, LatticeArg::D2q9, &a.op);
            report.judge();
            Ok(report)
        }
        Command::Validate(Case::Sedimentation(a)) => {
            crate::validate::particles::sedimentation(&a.n, a.out.as_deref())
        }
        Command::Validate(Case::Dkt(a)) => {
            if !(a.duration > 0.0 && a.duration.is_finite()) {
                bail!(
                    "--duration = {} is out of range: it must be > 0",
                    a.duration
                );
            }
            crate::validate::particles::dkt(a.n, a.duration, a.out.as_deref())
        }
        Command::Validate(Case::ShearLayer(a)) => {
            check_n(a.n)?;
            let positive = |name: &str, v: f64| -> Result<()> {
                if v > 0.0 && v.is_finite() {
                    Ok(())
                } else {
                    bail!("--{name} = {v} is out of range: it must be > 0")
                }
            };
            positive("re", a.re)?;
            positive("periods", a.periods)?;
            positive("kappa", a.kappa)?;
            if !(a.u0 > 0.0 && a.u0 < 0.3) {
                bail!("--u0 = {} is out of range: 0 < u0 < 0.3 (Mach < 0.5)", a.u0);
            }
            if !(a.delta >= 0.0 && a.delta < 1.0) {
                bail!("--delta = {} is out of range: 0 <= delta < 1", a.delta);
            }
            let job = ShearLayer {
                n: a.n,
                re: a.re,
                kappa: a.kappa,
                delta: a.delta,
                u0: a.u0,
                periods: a.periods,
                kernel: a.op.kernel.into(),
            };
            let sp = spec(&a.op, job.tau())
                .context("--re too high for this --n and --u0: tau must stay above 1/2")?;
            let mut report = dispatch(LatticeArg::D2q9, a.op.precision, sp, job)?;
            label(&mut report, LatticeArg::D2q9, &a.op);
            report.judge();
            Ok(report)
        }
        Command::Validate(Case::Cylinder(a)) => {
            if a.n < 4 {
                bail!(
                    "--n = {} is out of range: at least 4 cells per cylinder diameter",
                    a.n
                );
            }
            if a.u_peak <= 0.0 || a.u_peak >= 0.3 || !a.u_peak.is_finite() {
                bail!(
                    "--u-peak = {} is out of range: the lattice inlet velocity must be in (0, 0.3)",
                    a.u_peak
                );
            }
            let tau = cylinder::tau_for(a.case, a.n, a.u_peak);
            let sp =
                spec(&a.op, tau).context("the Reynolds number needs more cells per diameter")?;
            let job = Cylinder {
                case: a.case,
                n: a.n,
                kernel: a.op.kernel.into(),
                wall: match a.wall {
                    WallArg::Halfway => lbm_boundaries::WallRule::Halfway,
                    WallArg::Interpolated => lbm_boundaries::WallRule::Interpolated,
                },
                u_peak: a.u_peak,
            };
            let mut report = dispatch(LatticeArg::D2q9, a.op.precision, sp, job)?;
            label(&mut report, LatticeArg::D2q9, &a.op);
            report.judge();
            Ok(report)
        }
        Command::Scene(a) => scene_command(a, cli.json),
        Command::Study(a) => study::execute(a, cli.json),
        Command::Run(a) => {
            let scene = match &a.scene {
                Some(path) => Scene::from_file(path)?,
                None => Scene::default(),
            };
            let run = ConduitRun::new(scene)?;
            let options = run_options(a.out.clone(), a.checkpoint_every, a.quiet);
            if a.dry_run {
                let text = summary::describe(&run);
                if cli.json {
                    eprint!("{text}");
                } else {
                    print!("{text}");
                }
                let mut report = summary::report(&run, rayon::current_num_threads());
                report.case = "conduit-dry-run".into();
                report.passed = true;
                return Ok(report);
            }
            finish_run(run, &options, cli.json, false)
        }
        Command::Resume(a) => {
            let run = checkpoint::read(&a.checkpoint)?;
            let out = a.out.clone().or_else(|| {
                a.checkpoint
                    .parent()
                    .map(|p| {
                        if p.as_os_str().is_empty() {
                            std::path::Path::new(".")
                        } else {
                            p
                        }
                    })
                    .map(|p| p.to_path_buf())
            });
            let options = run_options(out, a.checkpoint_every, a.quiet);
            finish_run(run, &options, cli.json, true)
        }
        Command::Bench(a) => match &a.scene {
            Some(path) => bench_scene(path, a),
            None => bench_box(a),
        },
    }
}

/// `bench --scene`: the scene against the bare kernel, interleaved.
fn bench_scene(path: &std::path::Path, a: &BenchArgs) -> Result<Report> {
    if a.rounds < bench::scene::MIN_ROUNDS {
        bail!(
            "--rounds = {} is out of range: at least {} (the fewest that give a 90% interval of the median ratio)",
            a.rounds,
            bench::scene::MIN_ROUNDS
        );
    }
    if a.steps == Some(0) {
        bail!("--steps = 0 is out of range: at least one step per chunk");
    }
    let run = ConduitRun::new(Scene::from_file(path)?)?;
    let steps = bench::scene::chunk_steps(&run, a.rounds, a.steps)?;
    let spec = bench::scene::operator_spec(&run);
    let operator = run.scene().lattice.operator.name();
    let n = run.derived().ny;
    let job = bench::scene::SceneBench {
        run,
        rounds: a.rounds,
        steps,
    };
    let result = dispatch(LatticeArg::D2q9, PrecisionArg::F64, spec, job)?;
    let mut report = bench::scene_report(&result, operator, n);
    report.kernel = lbm_core::Kernel::Simd.name().into();
    report.simd_level = lbm_core::lane::simd_level_name().into();
    report.threads = rayon::current_num_threads();
    if let Some(obj) = report.details.as_object_mut() {
        obj.insert("scene".into(), path.display().to_string().into());
    }
    Ok(report)
}

/// `bench` on a periodic box.
fn bench_box(a: &BenchArgs) -> Result<Report> {
    let shape = a.nx.zip(a.ny);
    let sp = spec(&a.op, a.tau)?;
    let dim = if a.lattice == LatticeArg::D2q9 { 2 } else { 3 };
    let cells = match shape {
        Some((nx, ny)) => {
            if a.lattice != LatticeArg::D2q9 {
                bail!("--nx/--ny give a 2D box: use them with --lattice d2q9");
            }
            check_n(nx.min(ny)).context("--nx/--ny")?;
            nx.checked_mul(ny).context("--nx x --ny too large")?
        }
        None => {
            check_n(a.n)?;
            a.n.checked_pow(dim).context("--n too large")?
        }
    };
    let steps = a.steps.unwrap_or_else(|| bench::default_steps(cells));
    if steps == 0 {
        bail!("--steps = 0 is out of range: at least one step");
    }
    let job = Bench {
        n: a.n,
        shape,
        steps,
        kernel: a.op.kernel.into(),
    };
    let run = dispatch(a.lattice, a.op.precision, sp, job)?;
    let mut report = bench::report(&run, a.n, steps);
    label(&mut report, a.lattice, &a.op);
    Ok(report)
}

/// Case name of the `scene` command's report (its table is not printed: stdout is the scene).
pub const SCENE_CASE: &str = "conduit-scene";

fn scene_command(a: &SceneArgs, json: bool) -> Result<Report> {
    if a.print_default {
        print!("{}", crate::scene::DEFAULT_SCENE);
    }
    let scene = match &a.check {
        Some(path) => Scene::from_file(path)?,
        None if a.print_default => {
            // Printing the default scene is the whole job; report it as a passed dry run.
            Scene::default()
        }
        None => bail!("scene: give --print-default or --check FILE"),
    };
    let run = ConduitRun::new(scene)?;
    if a.check.is_some() {
        let text = summary::describe(&run);
        if json {
            eprint!("{text}");
        } else {
            print!("{text}");
        }
    }
    let mut report = summary::report(&run, rayon::current_num_threads());
    report.case = SCENE_CASE.into();
    report.passed = true;
    Ok(report)
}

fn run_options(
    out: Option<std::path::PathBuf>,
    checkpoint_every: Option<u64>,
    quiet: bool,
) -> run::Options {
    run::Options {
        out,
        checkpoint_every,
        progress_bar: true,
        progress: !quiet,
    }
}

fn finish_run(
    mut run: ConduitRun,
    options: &run::Options,
    json: bool,
    resumed: bool,
) -> Result<Report> {
    if options.checkpoint_every.is_some() && options.out.is_none() {
        bail!("--checkpoint-every needs --out DIR (the checkpoints are written there)");
    }
    let text = summary::describe(&run);
    if resumed {
        eprintln!("resuming at step {}", run.outcome().steps);
    }
    if json || !options.progress {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
    run.run_to_end(options)?;
    if let Some(out) = &options.out {
        summary::write_all(&mut run, out)?;
    }
    if let Some(f) = &run.outcome().failure {
        eprintln!("stopped: {f}");
    }
    Ok(summary::report(&run, rayon::current_num_threads()))
}
