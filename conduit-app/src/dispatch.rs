//! From command-line choices to monomorphised code: one small `match` at start, none per cell.

use anyhow::Result;
use clap::ValueEnum;
use lbm_core::{Bgk, Collision, D2Q9, D3Q19, D3Q27, Lattice, Real, Trt};

/// Lattice choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LatticeArg {
    /// Two-dimensional, nine velocities.
    D2q9,
    /// Three-dimensional, nineteen velocities.
    D3q19,
    /// Three-dimensional, twenty-seven velocities.
    D3q27,
}

/// Collision operator choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OperatorArg {
    /// Single relaxation time.
    Bgk,
    /// Two relaxation times.
    Trt,
}

/// Precision choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PrecisionArg {
    /// Single precision.
    F32,
    /// Double precision.
    F64,
}

/// Kernel code path choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum KernelArg {
    /// One cell at a time.
    Scalar,
    /// SIMD blocks, instruction set picked at run time.
    Simd,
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
}

/// A computation generic over lattice, precision and operator.
pub trait Job {
    /// What it returns.
    type Output;
    /// Runs with the chosen, monomorphised types.
    fn run<L: Lattice, T: Real, C: Collision<L, T> + Clone>(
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

fn by_operator<L: Lattice, T: Real, J: Job>(spec: OperatorSpec, job: J) -> Result<J::Output> {
    match spec.operator {
        OperatorArg::Bgk => job.run::<L, T, _>(Bgk::<T>::new(spec.tau)?),
        OperatorArg::Trt => job.run::<L, T, _>(Trt::<T>::with_magic(spec.tau, spec.magic)?),
    }
}

/// Lower-case name of a lattice choice.
pub fn lattice_name(l: LatticeArg) -> &'static str {
    match l {
        LatticeArg::D2q9 => D2Q9::NAME,
        LatticeArg::D3q19 => D3Q19::NAME,
        LatticeArg::D3q27 => D3Q27::NAME,
    }
}
