//! Floating-point precision of a simulation.

use core::fmt::{Debug, Display};

use crate::lane::{Lane, SimdF32, SimdF64};
use crate::storage::{StorageJob, Stored};

/// A floating-point type a lattice computes in (`f32` or `f64`), and can be stored in as it is.
///
/// Besides [`num_traits::Float`] it names its native-width SIMD lane type for every
/// instruction set `S`, so a kernel written over [`Lane`] runs scalar or vectorised.
pub trait Real:
    num_traits::Float
    + Lane<Scalar = Self, Token = ()>
    + Stored<Self>
    + Debug
    + Display
    + Default
    + Send
    + Sync
    + 'static
{
    /// The native-width SIMD vector of this precision for instruction set `S`.
    type Simd<S: fearless_simd::Simd>: Lane<Scalar = Self, Token = S>;
    /// Short name, `"f32"` or `"f64"`.
    const NAME: &'static str;
    /// Machine epsilon as f64, to scale round-off tolerances.
    const EPSILON_F64: f64;
    /// Conversion from an `f64` constant (rounds to nearest for `f32`).
    fn c(x: f64) -> Self;
    /// Widening conversion to `f64`.
    fn f64(self) -> f64;
    /// Runs `job` with populations stored in `bytes` bytes each, shifted by their weights below
    /// the compute precision: f64 in 8 or 4, f32 in 4 or 2 (IEEE half); `None` otherwise.
    fn with_storage<J: StorageJob<Self>>(bytes: usize, job: J) -> Option<J::Output>;
}

impl Real for f64 {
    type Simd<S: fearless_simd::Simd> = SimdF64<S>;
    const NAME: &'static str = "f64";
    const EPSILON_F64: f64 = f64::EPSILON;
    #[inline(always)]
    fn c(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self
    }
    fn with_storage<J: StorageJob<Self>>(bytes: usize, job: J) -> Option<J::Output> {
        // f64 in half precision (`half::f16: Stored<f64>`) is left to callers that name it: the
        // f16 rounding sets the accuracy there, as it does under f32 compute at twice the cost.
        match bytes {
            8 => Some(job.run::<f64>()),
            4 => Some(job.run::<f32>()),
            _ => None,
        }
    }
}

impl Real for f32 {
    type Simd<S: fearless_simd::Simd> = SimdF32<S>;
    const NAME: &'static str = "f32";
    const EPSILON_F64: f64 = f32::EPSILON as f64;
    #[inline(always)]
    fn c(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self as f64
    }
    fn with_storage<J: StorageJob<Self>>(bytes: usize, job: J) -> Option<J::Output> {
        match bytes {
            4 => Some(job.run::<f32>()),
            2 => Some(job.run::<half::f16>()),
            _ => None,
        }
    }
}
