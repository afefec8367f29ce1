//! From command-line choices to monomorphised code: one small `match` at start, none per cell.

use anyhow::Result;
use clap::ValueEnum;
use lbm_core::{Bgk, Collision, D2Q9, D3Q19, D3Q27, Lattice, Real, Trt};
use lbm_entropic::{Entropic, EntropicStats, EquilibriumForm, Kbc, Polynomial, ProductForm};
use serde::{Deserialize, Serialize};

/// Lattice choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LatticeArg {
    /// Two-dimensional, nine velocities.
    D2q9,
    /// Three-dimensional, nineteen velocities.
    D3q19,
    /// Three-dimensional, twenty-seven velocities.
    D3q27,
}

/// Collision operator choice: the one type for the `--operator` option and the scene's
/// `lattice.operator` key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OperatorArg {
    /// Single relaxation time.
    Bgk,
    /// Two relaxation times.
    Trt,
    /// Entropic (alpha from the entropy equality at nodes past the threshold, BGK elsewhere).
    Entropic,
    /// KBC entropic multi-relaxation (d2q9): closed-form entropic rate for the higher moments.
    Kbc,
}

impl OperatorArg {
    /// Lower-case name, as in the reports.
    pub fn name(self) -> &'static str {
        match self {
            OperatorArg::Bgk => "bgk",
            OperatorArg::Trt => "trt",
            OperatorArg::Entropic => "entropic",
            OperatorArg::Kbc => "kbc",
        }
    }
}

impl LatticeArg {
    /// Lower-case name, as in the reports.
    pub fn name(self) -> &'static str {
        match self {
            LatticeArg::D2q9 => D2Q9::NAME,
            LatticeArg::D3q19 => D3Q19::NAME,
            LatticeArg::D3q27 => D3Q27::NAME,
        }
    }
}

/// Equilibrium of the entropic operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EquilibriumArg {
    /// Second-order polynomial (the BGK one).
    Polynomial,
    /// Product-form entropic equilibrium (d2q9, d3q27).
    Product,
}

/// Precision choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PrecisionArg {
    /// Single precision.
    F32,
    /// Double precision.
    F64,
}

impl PrecisionArg {
    /// Lower-case name, as in the reports.
    pub fn name(self) -> &'static str {
        match self {
            PrecisionArg::F32 => "f32",
            PrecisionArg::F64 => "f64",
        }
    }

    /// Machine epsilon of the precision.
    pub fn epsilon(self) -> f64 {
        match self {
            PrecisionArg::F32 => f32::EPSILON as f64,
            PrecisionArg::F64 => f64::EPSILON,
        }
    }
}

/// Storage precision choice: what the populations are kept in between steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StorageArg {
    /// Double precision, as computed in f64.
    F64,
    /// Single precision (shifted by the lattice weights below f64 compute).
    F32,
    /// IEEE half precision, shifted by the lattice weights and scaled by 2^15 (FP16S, Lehmann
    /// et al. 2022).
    F16,
}

impl StorageArg {
    /// Lower-case name, as in the reports.
    pub fn name(self) -> &'static str {
        match self {
            StorageArg::F64 => "f64",
            StorageArg::F32 => "f32",
            StorageArg::F16 => "f16",
        }
    }

    /// Bytes of one stored population.
    pub fn bytes(self) -> usize {
        match self {
            StorageArg::F64 => 8,
            StorageArg::F32 => 4,
            StorageArg::F16 => 2,
        }
    }

    /// The storage of a computation in `precision`: `storage`, or the precision itself where
    /// none is given; refused where it would hold more digits than the computation has, and
    /// for f16 under f64 compute (the f16 rounding sets the accuracy there, as under f32 compute
    /// at twice the cost).
    pub fn resolve(storage: Option<StorageArg>, precision: PrecisionArg) -> Result<StorageArg> {
        let (own, allowed) = match precision {
            PrecisionArg::F32 => (StorageArg::F32, "f32, f16"),
            PrecisionArg::F64 => (StorageArg::F64, "f64, f32; f16 with --precision f32"),
        };
        let storage = storage.unwrap_or(own);
        let refused = storage.bytes() > own.bytes()
            || (precision == PrecisionArg::F64 && storage == StorageArg::F16);
        if refused {
            anyhow::bail!(
                "--storage = {} is out of range for --precision {}: populations are stored in at most the precision they are computed in, and f16 under f32 compute (allowed: {})",
                storage.name(),
                precision.name(),
                allowed
            );
        }
        Ok(storage)
    }

    /// Runs `job` with populations of compute precision `T` stored as this choice says.
    pub fn run<T: Real, J: lbm_core::StorageJob<T>>(self, job: J) -> Result<J::Output> {
        T::with_storage(self.bytes(), job).ok_or_else(|| {
            anyhow::anyhow!(
                "--storage = {}: populations computed in {} cannot be stored so",
                self.name(),
                T::NAME
            )
        })
    }
}

/// Kernel code path choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KernelArg {
    /// One cell at a time.
    Scalar,
    /// SIMD blocks, instruction set picked at run time.
    Simd,
}

/// Streaming scheme choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StreamingArg {
    /// In place where two lattices would take 1 MiB or more (8 MiB in 3D), two lattices below:
    /// the faster one at each size, measured (docs/performance.md).
    #[default]
    Auto,
    /// Pull from one buffer into another: twice the memory.
    TwoLattice,
    /// One buffer (AA pattern): half the memory and bytes moved; the same results bit for bit.
    InPlace,
}

impl From<StreamingArg> for lbm_core::Streaming {
    fn from(s: StreamingArg) -> Self {
        match s {
            StreamingArg::Auto => lbm_core::Streaming::Auto,
            StreamingArg::TwoLattice => lbm_core::Streaming::TwoLattice,
            StreamingArg::InPlace => lbm_core::Streaming::InPlace,
        }
    }
}

impl From<KernelArg> for lbm_core::Kernel {
    fn from(k: KernelArg) -> Self {
        match k {
            KernelArg::Scalar => lbm_core::Kernel::Scalar,
            KernelArg::Simd => lbm_core::Kernel::Simd,
        }
    }
}

/// The operator parameters common to every case.
#[derive(Clone, Copy, Debug)]
pub struct OperatorSpec {
    /// Which operator.
    pub operator: OperatorArg,
    /// Shear relaxation time.
    pub tau: f64,
    /// TRT magic parameter.
    pub magic: f64,
    /// Entropic selectivity threshold on max |f^eq - f| / f (0: solve everywhere).
    pub threshold: f64,
    /// Entropic limit on the non-equilibrium entropy per unit density (infinity: no limiter).
    pub entropy_limit: f64,
    /// Entropic equilibrium.
    pub equilibrium: EquilibriumArg,
}

impl OperatorSpec {
    /// BGK or TRT (magic 3/16) or entropic (threshold 1e-2, polynomial) with relaxation time `tau`.
    pub fn new(operator: OperatorArg, tau: f64) -> Self {
        Self {
            operator,
            tau,
            magic: 3.0 / 16.0,
            threshold: lbm_entropic::DEFAULT_THRESHOLD,
            entropy_limit: lbm_entropic::DEFAULT_ENTROPY_LIMIT,
            equilibrium: EquilibriumArg::Polynomial,
        }
    }
}

/// Per-run statistics an operator may keep (the entropic alpha solve); none for BGK and TRT.
pub trait OperatorStats {
    /// Statistics since the last call, if the operator keeps any.
    fn take_entropic_stats(&self) -> Option<EntropicStats> {
        None
    }

    /// The entropic limiter's limit on Delta S / rho, if the operator has one.
    fn entropy_limit(&self) -> Option<f64> {
        None
    }
}

impl<T: Real> OperatorStats for Bgk<T> {}
impl<T: Real> OperatorStats for Trt<T> {}
impl<T: Real> OperatorStats for Kbc<T> {}
impl<T: Real, E: EquilibriumForm> OperatorStats for Entropic<T, E> {
    fn take_entropic_stats(&self) -> Option<EntropicStats> {
        Some(self.take_stats())
    }

    fn entropy_limit(&self) -> Option<f64> {
        Some(Entropic::entropy_limit(self))
    }
}

/// A computation generic over lattice, precision and operator.
pub trait Job {
    /// What it returns.
    type Output;
    /// Runs with the chosen, monomorphised types.
    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone + OperatorStats>(
        self,
        collision: C,
    ) -> Result<Self::Output>;
}

/// Runs `job` with the types chosen on the command line.
pub fn dispatch<J: Job>(
    lattice: LatticeArg,
    precision: PrecisionArg,
    spec: OperatorSpec,
    job: J,
) -> Result<J::Output> {
    match lattice {
        LatticeArg::D2q9 => by_precision::<D2Q9, J>(precision, spec, job),
        LatticeArg::D3q19 => by_precision::<D3Q19, J>(precision, spec, job),
        LatticeArg::D3q27 => by_precision::<D3Q27, J>(precision, spec, job),
    }
}

/// Runs a two-dimensional `job` (a D2Q9 case) with the precision and operator chosen. Unlike
/// [`dispatch`] it instantiates the job for D2Q9 alone: a 2D case compiled for the 3D lattices is
/// dead code that only costs build time.
pub fn dispatch_2d<J: Job>(
    precision: PrecisionArg,
    spec: OperatorSpec,
    job: J,
) -> Result<J::Output> {
    by_precision::<D2Q9, J>(precision, spec, job)
}

fn by_precision<L: Lattice, J: Job>(
    precision: PrecisionArg,
    spec: OperatorSpec,
    job: J,
) -> Result<J::Output> {
    match precision {
        PrecisionArg::F32 => by_operator::<L, f32, J>(spec, job),
        PrecisionArg::F64 => by_operator::<L, f64, J>(spec, job),
    }
}

/// A computation on one lattice and precision, generic over the operator only (the conduit's
/// D2Q9 f64 channel is one).
pub trait OperatorJob<L: Lattice, T: Real> {
    /// What it returns.
    type Output;
    /// Runs with the chosen, monomorphised operator.
    fn run<C: Collision<L, T> + Clone + OperatorStats + Send + Sync + 'static>(
        self,
        collision: C,
    ) -> Result<Self::Output>;
}

/// A [`Job`] seen as an [`OperatorJob`] on `L` and `T`.
struct AtLattice<J>(J);

impl<L: Lattice, T: Real, J: Job> OperatorJob<L, T> for AtLattice<J> {
    type Output = J::Output;
    fn run<C: Collision<L, T> + Clone + OperatorStats + Send + Sync + 'static>(
        self,
        collision: C,
    ) -> Result<J::Output> {
        self.0.run::<L, T, C>(collision)
    }
}

fn by_operator<L: Lattice, T: Real, J: Job>(spec: OperatorSpec, job: J) -> Result<J::Output> {
    with_operator::<L, T, _>(spec, AtLattice(job))
}

/// Runs `job` with the operator `spec` chooses: the one place an operator choice becomes a type.
pub fn with_operator<L: Lattice, T: Real, J: OperatorJob<L, T>>(
    spec: OperatorSpec,
    job: J,
) -> Result<J::Output> {
    // KBC and the product-form equilibrium exist on some lattices only; their constructors
    // refuse the others. The runs are behind branches on the lattice's constants as well, so
    // that the job is not compiled for lattices that refuse them (rustc does not collect the
    // code of a branch whose constant condition is false): 12 of the 70 kernel combinations
    // the command line reached, each two streaming schemes x three code paths, that were
    // optimised and then dropped by the linker (docs/performance.md, "What the build compiles").
    match spec.operator {
        OperatorArg::Bgk => job.run(Bgk::<T>::new(spec.tau)?),
        OperatorArg::Trt => job.run(Trt::<T>::with_magic(spec.tau, spec.magic)?),
        OperatorArg::Kbc => {
            let kbc = Kbc::<T>::new::<L>(spec.tau)?;
            if const { L::D == 2 && L::Q == 9 } {
                job.run(kbc)
            } else {
                not_built::<L, _>("kbc")
            }
        }
        OperatorArg::Entropic => match spec.equilibrium {
            EquilibriumArg::Polynomial => job.run(
                Entropic::<T, Polynomial>::with_equilibrium::<L>(spec.tau)?
                    .with_threshold(spec.threshold)?
                    .with_entropy_limit(spec.entropy_limit)?,
            ),
            EquilibriumArg::Product => {
                let entropic = Entropic::<T, ProductForm>::with_equilibrium::<L>(spec.tau)?
                    .with_threshold(spec.threshold)?
                    .with_entropy_limit(spec.entropy_limit)?;
                // Product-form lattices are tensor products of D1Q3 (D2Q9, D3Q27).
                if const { L::Q == 3usize.pow(L::D as u32) } {
                    job.run(entropic)
                } else {
                    not_built::<L, _>("the product-form equilibrium")
                }
            }
        },
    }
}

/// The refusal of an operator on a lattice whose constructor accepted it but for which this
/// program compiles no run (unreachable while the constructors refuse what the branches leave
/// out; an error, not a panic, should the two ever disagree).
fn not_built<L: Lattice, R>(what: &str) -> Result<R> {
    anyhow::bail!(
        "{what} on {}: this program is built without it on this lattice",
        L::NAME
    )
}

/// Lower-case name of a lattice choice.
pub fn lattice_name(l: LatticeArg) -> &'static str {
    l.name()
}
