//! Floating-point precision of a simulation.

use core::fmt::{Debug, Display};

use crate::lane::{Lane, SimdF32, SimdF64};
use crate::storage::Stored;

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
}
