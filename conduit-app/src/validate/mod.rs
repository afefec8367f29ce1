//! Validation cases: each compares a run with an analytical solution or published reference.

pub mod cavity;
pub mod couette;
pub mod cylinder;
pub mod galilean;
mod ghia;
pub mod particles;
pub mod plot;
pub mod poiseuille;
pub mod ranked;
pub mod settling;
pub mod shear_layer;
pub mod taylor_green;

use std::time::Instant;

use anyhow::{Result, bail};
use lbm_core::{BodyForce, Collision, HaloRule, HealthError, Lattice, Real, Simulation};

use crate::dispatch::{
    EquilibriumArg, KernelArg, LatticeArg, OperatorArg, OperatorSpec, PrecisionArg, StreamingArg,
};
use crate::report::Provenance;

/// Declares the validation cases: one entry each (its doc line, its options type and its
/// `execute`), from which the `Case` subcommand enum and its router are made.
macro_rules! cases {
    ($( $(#[$doc:meta])* $variant:ident($args:ty => $execute:path), )*) => {
        /// The validation cases, each with its own options (`conduit validate CASE`).
        #[derive(Debug, clap::Subcommand)]
        pub enum Case {
            $( $(#[$doc])* $variant($args), )*
        }

        impl Case {
            /// Runs the case (inside the caller's thread pool) and returns its judged report.
            pub fn execute(&self) -> Result<crate::report::Report> {
                match self {
                    $( Case::$variant(a) => $execute(a), )*
                }
            }
        }
    };
}

// Adding a case: its module above, and one entry here.
cases! {
    /// Decaying Taylor-Green vortex (relative L2 velocity error, observed order).
    TaylorGreen(taylor_green::Args => taylor_green::execute),
    /// Channel flow between halfway bounce-back walls, body-force or pressure driven.
    Poiseuille(poiseuille::Args => poiseuille::execute),
    /// Plane Couette flow: moving top wall, linear profile.
    Couette(couette::Args => couette::execute),
    /// Lid-driven cavity against Ghia, Ghia & Shin (1982).
    Cavity(cavity::Args => cavity::execute),
    /// Flow past a cylinder, Schaefer & Turek (1996) 2D-1 / 2D-2 / 2D-3.
    Cylinder(cylinder::Args => cylinder::execute),
    /// Double periodic shear layer: stability at high Reynolds number.
    ShearLayer(shear_layer::Args => shear_layer::execute),
    /// One disk settling in a closed box of water, by grid refinement.
    Sedimentation(particles::SedimentationArgs => particles::sedimentation_command),
    /// Two disks: drafting, kissing and tumbling.
    Dkt(particles::DktArgs => particles::dkt_command),
    /// One sand disk falling through still water and through a uniform stream: the same fall
    /// in the disk's frame, for each resolved coupling.
    Galilean(galilean::Args => galilean::execute),
}

/// How often (in steps) the validation runs check numerical health.
pub const HEALTH_INTERVAL: u64 = 50;

/// Outcome of a checked run.
pub struct Timed {
    /// Seconds spent stepping.
    pub wall_seconds: f64,
    /// Steps actually run.
    pub steps: u64,
    /// The health failure that stopped the run early, if any.
    pub failure: Option<HealthError>,
}

/// What a validation case steps and checks: a [`Simulation`], or a [`ranked::Ranked`] flow
/// (this rank's slab of a decomposed one).
pub trait Stepper {
    /// Runs `steps` steps.
    fn advance(&mut self, steps: u64);

    /// Makes the whole field readable after a run (a decomposed flow gathers it from the
    /// ranks; every rank must call this at the same point).
    fn sync(&mut self) {}

    /// Checks for NaN, non-positive density and Mach >= `mach_limit` over the fluid cells of
    /// `flags`, or every cell (on every rank: each calls this at the same point).
    fn check_health(
        &mut self,
        mach_limit: f64,
        flags: Option<&lbm_core::CellFlags>,
    ) -> Result<lbm_core::HealthReport, HealthError>;

    /// The collision operator's name.
    fn operator_name(&self) -> &'static str;
}

impl<L, T, C, F, H, S> Stepper for Simulation<L, T, C, F, H, S>
where
    L: Lattice,
    T: Real,
    C: Collision<L, T>,
    F: BodyForce<T>,
    H: HaloRule<L, T, S>,
    S: lbm_core::Stored<T>,
{
    fn advance(&mut self, steps: u64) {
        self.run(steps);
    }

    fn check_health(
        &mut self,
        mach_limit: f64,
        flags: Option<&lbm_core::CellFlags>,
    ) -> Result<lbm_core::HealthReport, HealthError> {
        match flags {
            Some(flags) => self.health_fluid(mach_limit, flags),
            None => self.health(mach_limit),
        }
    }

    fn operator_name(&self) -> &'static str {
        self.collision().name()
    }
}

/// Runs `steps` steps, checking health (over the fluid cells of `flags`, or every cell) every
/// [`HEALTH_INTERVAL`] steps and at the end; stops at the first unhealthy state. Only stepping is
/// timed.
pub fn run_checked(
    sim: &mut impl Stepper,
    steps: u64,
    flags: Option<&lbm_core::CellFlags>,
) -> Timed {
    let mut wall = 0.0;
    let mut done = 0;
    let limit = lbm_core::health::DEFAULT_MACH_LIMIT;
    while done < steps {
        let chunk = HEALTH_INTERVAL.min(steps - done);
        let start = Instant::now();
        sim.advance(chunk);
        wall += start.elapsed().as_secs_f64();
        done += chunk;
        if let Err(e) = sim.check_health(limit, flags) {
            return Timed {
                wall_seconds: wall,
                steps: done,
                failure: Some(e),
            };
        }
    }
    Timed {
        wall_seconds: wall,
        steps: done,
        failure: None,
    }
}

/// What to try after a health failure under `operator` (a collision's `name()`): never the
/// operator that failed.
pub fn health_advice(operator: &str) -> &'static str {
    match operator {
        "bgk" => {
            "try --operator trt, kbc or entropic (the entropic family is the stabilised one), a larger relaxation time, a finer grid or a smaller lattice velocity"
        }
        "trt" => {
            "try --operator kbc or entropic (entropic stabilisation), a larger relaxation time, a finer grid or a smaller lattice velocity"
        }
        "entropic" => {
            "try --operator kbc (the KBC entropic multi-relaxation), a finer grid, a larger relaxation time or a smaller lattice velocity"
        }
        "kbc" => {
            "try a finer grid, a larger relaxation time or a smaller lattice velocity (kbc is the most robust operator here: the alpha entropic operator fails first near walls, see conduit study stability)"
        }
        _ => {
            "try another operator, a finer grid, a larger relaxation time or a smaller lattice velocity"
        }
    }
}

/// The JSON description of a health failure under `operator` (a collision's `name()`).
pub fn failure_json(e: &HealthError, operator: &str) -> serde_json::Value {
    serde_json::json!({
        "step": e.step,
        "cell": e.cell,
        "message": format!("{}; {}", e.finding(), health_advice(operator)),
    })
}

/// Outcome of a run to a steady state.
pub struct Steady {
    /// Steps run.
    pub steps: u64,
    /// Seconds spent stepping.
    pub wall_seconds: f64,
    /// Relative L2 change of the probe over the last interval.
    pub residual: f64,
    /// The probe at the end.
    pub probe: Vec<f64>,
    /// Health failure, if any.
    pub failure: Option<serde_json::Value>,
}

/// Runs until the relative L2 change of `probe` over `interval` steps falls below `tolerance`
/// (or `max_steps`), checking health every [`HEALTH_INTERVAL`] steps over the cells `fluid` holds.
pub fn run_to_steady<Sp: Stepper>(
    sim: &mut Sp,
    probe: impl Fn(&Sp) -> Vec<f64>,
    interval: u64,
    tolerance: f64,
    max_steps: u64,
    flags: Option<&lbm_core::CellFlags>,
) -> Steady {
    let (mut steps, mut wall, mut residual) = (0u64, 0.0, f64::INFINITY);
    sim.sync();
    let mut previous = probe(sim);
    let mut failure = None;
    while steps < max_steps {
        let timed = run_checked(sim, interval, flags);
        steps += timed.steps;
        wall += timed.wall_seconds;
        if let Some(e) = timed.failure {
            failure = Some(failure_json(&e, sim.operator_name()));
            break;
        }
        sim.sync();
        let current = probe(sim);
        let change: f64 = current
            .iter()
            .zip(&previous)
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        let norm: f64 = current.iter().map(|a| a * a).sum();
        residual = (change / norm.max(1e-300)).sqrt();
        previous = current;
        if residual < tolerance {
            break;
        }
    }
    Steady {
        steps,
        wall_seconds: wall,
        residual,
        probe: previous,
        failure,
    }
}

/// The entropic alpha statistics since the operator's last reset, as JSON (None for BGK/TRT):
/// totals, per-step mean of solved nodes and their share of all node updates.
pub fn entropic_json(
    collision: &impl crate::dispatch::OperatorStats,
    steps: u64,
    cells: u64,
) -> Option<serde_json::Value> {
    let s = collision.take_entropic_stats()?;
    let updates = (steps * cells).max(1) as f64;
    Some(serde_json::json!({
        "solved": s.solved,
        "solved_per_step": s.solved as f64 / steps.max(1) as f64,
        "solved_fraction": s.solved as f64 / updates,
        "mean_iterations": s.mean_iterations(),
        "max_iterations": s.max_iterations,
        "failed": s.failed(),
        "fallback_no_descent_bgk": s.no_descent,
        "fallback_positivity_limit": s.positivity_limited,
        "fallback_unconverged": s.unconverged,
        "fallback_non_positive_bgk": s.non_positive,
        "entropy_limited": s.entropy_limited,
        "entropy_limit": collision.entropy_limit().filter(|l| l.is_finite()),
        "alpha_min": if s.solved > 0 { Some(s.alpha_min) } else { None },
        "alpha_max": if s.solved > 0 { Some(s.alpha_max) } else { None },
    }))
}

/// Relative L2 distance between `values` and `reference`.
pub fn relative_l2(values: &[f64], reference: &[f64]) -> f64 {
    let num: f64 = values
        .iter()
        .zip(reference)
        .map(|(a, b)| (a - b).powi(2))
        .sum();
    let den: f64 = reference.iter().map(|b| b * b).sum();
    (num / den).sqrt()
}

/// An empty report for `case`, to be filled by the caller.
pub fn blank_report(case: &str, lattice: &str, n: usize, reference: &str) -> crate::report::Report {
    crate::report::Report {
        case: case.into(),
        lattice: lattice.into(),
        operator: String::new(),
        precision: String::new(),
        n,
        steps: 0,
        wall_seconds: 0.0,
        mlups: 0.0,
        stable: true,
        error: Default::default(),
        reference: reference.into(),
        tolerance: Default::default(),
        passed: false,
        kernel: String::new(),
        simd_level: String::new(),
        threads: 0,
        streaming: String::new(),
        details: serde_json::json!({}),
    }
}

/// Options shared by the operator-level cases (`--operator`, `--precision`, ...).
#[derive(Debug, clap::Args, Clone)]
pub struct OperatorArgs {
    /// Collision operator [default: bgk; for `cylinder`, trt: BGK diverges in 2D-2 within 250
    /// steps at the inlet's lower corner, and in 2D-1 at the default inlet velocity; for `shear-layer`, kbc: the case tests stabilisation, and at its default
    /// Re 30000 BGK and TRT diverge while KBC keeps E/E0 = 0.956].
    #[arg(long, value_enum)]
    pub operator: Option<OperatorArg>,
    /// Floating-point precision.
    #[arg(long, value_enum, default_value = "f64")]
    pub precision: PrecisionArg,
    /// TRT magic parameter Lambda.
    #[arg(long, default_value_t = DEFAULT_MAGIC, allow_negative_numbers = true)]
    pub magic: f64,
    /// Entropic operator: solve alpha where max_i |f^eq_i - f_i| / f_i reaches this (0: everywhere).
    #[arg(long, default_value_t = lbm_entropic::DEFAULT_THRESHOLD, allow_negative_numbers = true)]
    pub entropic_threshold: f64,
    /// Entropic operator: where a node's non-equilibrium entropy per unit density,
    /// sum_i [f_i ln(f_i / f^eq_i) - f_i + f^eq_i] / rho, passes this, its non-equilibrium part is
    /// scaled back to it (Brownlee, Gorban & Levesley 2008; `inf`: no limiter) [default: inf,
    /// except `cavity` at tau below 0.53: 2e-4, which keeps its lid corner finite at high Re;
    /// the limiter also scales physical stress where a coarse or viscous flow's shear passes
    /// the limit].
    #[arg(long, allow_negative_numbers = true)]
    pub entropy_limit: Option<f64>,
    /// Entropic operator: equilibrium relaxed towards.
    #[arg(long, value_enum, default_value = "polynomial")]
    pub equilibrium: EquilibriumArg,
    /// Kernel code path.
    #[arg(long, value_enum, default_value = "simd")]
    pub kernel: KernelArg,
    /// Streaming scheme: two lattices, or one buffer in place (AA pattern; half the memory, the
    /// same results bit for bit).
    #[arg(long, value_enum, default_value_t = StreamingArg::default())]
    pub streaming: StreamingArg,
}

/// Default TRT magic parameter: 3/16, where halfway bounce-back walls are exact for Poiseuille.
pub const DEFAULT_MAGIC: f64 = 3.0 / 16.0;

impl Default for OperatorArgs {
    fn default() -> Self {
        Self {
            operator: None,
            precision: PrecisionArg::F64,
            magic: DEFAULT_MAGIC,
            entropic_threshold: lbm_entropic::DEFAULT_THRESHOLD,
            entropy_limit: None,
            equilibrium: EquilibriumArg::Polynomial,
            kernel: KernelArg::Simd,
            streaming: StreamingArg::default(),
        }
    }
}

impl OperatorArgs {
    /// These options with `operator` and `precision` in place of the defaults.
    pub fn with(operator: OperatorArg, precision: PrecisionArg) -> Self {
        Self {
            operator: Some(operator),
            precision,
            ..Self::default()
        }
    }

    /// These options with `default` as the operator where none was chosen (a case whose
    /// physics needs another operator than BGK).
    pub fn with_default(&self, default: OperatorArg) -> Self {
        Self {
            operator: Some(self.operator.unwrap_or(default)),
            ..self.clone()
        }
    }

    /// These options with `limit` as the entropic limiter's where none was chosen (a case that
    /// needs the limiter).
    pub fn with_entropy_limit_default(&self, limit: f64) -> Self {
        Self {
            entropy_limit: Some(self.entropy_limit.unwrap_or(limit)),
            ..self.clone()
        }
    }

    /// The operator chosen, or BGK where none was.
    pub fn operator(&self) -> OperatorArg {
        self.operator.unwrap_or(OperatorArg::Bgk)
    }

    /// The operator parameters at relaxation time `tau`; refuses values outside their ranges.
    /// `tau_source` names the option responsible for tau (e.g. `--tau`, or `--re` where tau is
    /// derived from the Reynolds number).
    pub fn spec(&self, tau: f64, tau_source: &str) -> Result<OperatorSpec> {
        if !(tau > 0.5 && tau.is_finite()) {
            bail!(
                "{tau_source} gives tau = {tau}, out of range: the relaxation time must be > 0.5 and finite (viscosity nu = (tau - 1/2)/3 > 0)"
            );
        }
        if !(self.magic > 0.0 && self.magic.is_finite()) {
            bail!(
                "--magic = {} is out of range: the TRT magic parameter must be a finite value > 0",
                self.magic
            );
        }
        if !(self.entropic_threshold >= 0.0 && self.entropic_threshold.is_finite()) {
            bail!(
                "--entropic-threshold = {} is out of range: it must be finite and >= 0",
                self.entropic_threshold
            );
        }
        let entropy_limit = self
            .entropy_limit
            .unwrap_or(lbm_entropic::DEFAULT_ENTROPY_LIMIT);
        if entropy_limit.is_nan() || entropy_limit <= 0.0 {
            bail!(
                "--entropy-limit = {entropy_limit} is out of range: it must be > 0 (inf switches the limiter off)"
            );
        }
        Ok(OperatorSpec {
            operator: self.operator(),
            tau,
            magic: self.magic,
            threshold: self.entropic_threshold,
            entropy_limit,
            equilibrium: self.equilibrium,
        })
    }

    /// Records these options on `report` (run on `lattice`) and judges it against its
    /// tolerances: the last step of every operator-level case.
    pub fn finish(
        &self,
        mut report: crate::report::Report,
        lattice: LatticeArg,
    ) -> Result<crate::report::Report> {
        report.stamp(&self.provenance(lattice));
        report.judge();
        Ok(report)
    }

    /// What a report records of these options on `lattice`.
    pub fn provenance(&self, lattice: LatticeArg) -> Provenance {
        Provenance::new(lattice, self.operator(), self.precision, self.kernel)
            .with_streaming(self.streaming)
    }
}

/// `value` of option `key` must be finite and above `min`; `what` names the quantity.
pub fn check_above(key: &str, value: f64, min: f64, what: &str) -> Result<f64> {
    if !(value > min && value.is_finite()) {
        bail!("{key} = {value} is out of range: {what} must be a finite value > {min}");
    }
    Ok(value)
}

/// `--n` must give at least `min` cells along the case's characteristic length.
pub fn check_n(key: &str, n: usize, min: usize, what: &str) -> Result<()> {
    if n < min {
        bail!("{key} = {n} is out of range: at least {min} {what}");
    }
    Ok(())
}

/// Refuses a grid of `cells` nodes on lattice `lattice` in `precision` that does not fit in the
/// available memory with two population lattices (the most either streaming scheme holds), plus
/// flags, naming `key`. The cases check with [`check_grid_memory_streaming`] for the scheme
/// they run.
pub fn check_grid_memory(
    key: &str,
    cells: u128,
    lattice: LatticeArg,
    precision: PrecisionArg,
) -> Result<()> {
    check_grid_memory_streaming(key, cells, lattice, precision, StreamingArg::TwoLattice)
}

/// [`check_grid_memory`] for `streaming`'s number of population buffers.
pub fn check_grid_memory_streaming(
    key: &str,
    cells: u128,
    lattice: LatticeArg,
    precision: PrecisionArg,
    streaming: StreamingArg,
) -> Result<()> {
    let q = match lattice {
        LatticeArg::D2q9 => 9u128,
        LatticeArg::D3q19 => 19,
        LatticeArg::D3q27 => 27,
    };
    let bytes = match precision {
        PrecisionArg::F32 => 4u128,
        PrecisionArg::F64 => 8,
    };
    // One or two lattices of q populations, one flag byte and a little per-cell bookkeeping.
    let buffer = cells.saturating_mul(q * bytes);
    let buffers = lbm_core::Streaming::from(streaming).buffers(buffer) as u128;
    crate::memory::ensure_fits(
        key,
        buffer.saturating_mul(buffers) + cells.saturating_mul(16),
    )
}

/// Parses a count option (cells, steps, rounds): a whole number >= 0. A negative or fractional
/// value gets this range message rather than clap's "unexpected argument".
pub fn count(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i128>() {
        Ok(v) if v < 0 => Err(format!("{v} is out of range: a whole number >= 0")),
        Ok(v) => {
            usize::try_from(v).map_err(|_| format!("{v} is out of range: at most {}", usize::MAX))
        }
        Err(_) => Err(format!("{s:?} is not a whole number")),
    }
}

/// Parses a step-count option: a whole number >= 1.
pub fn steps(s: &str) -> std::result::Result<u64, String> {
    match count(s)? {
        0 => Err("0 is out of range: at least one step".into()),
        v => Ok(v as u64),
    }
}
