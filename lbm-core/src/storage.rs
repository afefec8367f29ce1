//! Storage precision apart from compute precision: what a population is kept in between steps.
//!
//! A lattice computes in `T` ([`Real`]: `f32` or `f64`) and keeps its populations in `S:
//! Stored<T>`. Kept in their own precision (`S = T`) they are stored as they are, and the
//! kernels run on them directly. Kept in less precision they are stored shifted by their
//! lattice weight, f_i - w_i, the deviation from rest at density 1, which is small next to
//! f_i: the digits a narrow format has go to the flow, not to the constant w_i (Lehmann,
//! Krause, Amati, Sega, Harting & Gekle 2022, Phys. Rev. E 106:015308, "FP16S"). In IEEE half
//! precision the shifted value is also scaled by 2^15, as there, so that deviations down to
//! about 2e-9 stay normal numbers (and |f_i - w_i| must stay below 2).
//!
//! The kernels decode a line's rows into compute precision, relax them there with the same
//! code as full-precision storage, and encode what they wrote back
//! ([`crate::stream`]): only the memory traffic shrinks. Opposite directions share a weight,
//! so a storage slot's weight is that of its slot index in every layout
//! ([`crate::populations::Layout`]).

use half::slice::HalfFloatSliceExt;

use crate::real::Real;

/// How a population of compute precision `T` is stored.
pub trait Stored<T: Real>: Copy + Send + Sync + Default + core::fmt::Debug + 'static {
    /// Short name, `"f64"`, `"f32"` or `"f16"`.
    const STORAGE_NAME: &'static str;
    /// Whether the stored value is the population itself (`S = T`): no shift, no rounding.
    const EXACT: bool;
    /// The population whose stored value is `self`, for a slot of lattice weight `w`.
    fn decode(self, w: T) -> T;
    /// The stored value of population `x` in a slot of lattice weight `w` (rounded to nearest).
    fn encode(x: T, w: T) -> Self;
    /// The values themselves, where they are stored as they are.
    fn as_compute(values: &[Self]) -> Option<&[T]>;
    /// The values themselves, mutable, where they are stored as they are.
    fn as_compute_mut(values: &mut [Self]) -> Option<&mut [T]>;
    /// Decodes a run of values of one slot (weight `w`) into `out` (the same length).
    #[inline(always)]
    fn decode_run(values: &[Self], w: T, out: &mut [T]) {
        for (o, &v) in out.iter_mut().zip(values) {
            *o = v.decode(w);
        }
    }
    /// Encodes a run of populations of one slot (weight `w`) into `out`; `x` may be overwritten.
    #[inline(always)]
    fn encode_run(x: &mut [T], w: T, out: &mut [Self]) {
        for (o, &v) in out.iter_mut().zip(x.iter()) {
            *o = Self::encode(v, w);
        }
    }
}

macro_rules! exact {
    ($t:ty) => {
        impl Stored<$t> for $t {
            const STORAGE_NAME: &'static str = <$t as Real>::NAME;
            const EXACT: bool = true;
            #[inline(always)]
            fn decode(self, _w: $t) -> $t {
                self
            }
            #[inline(always)]
            fn encode(x: $t, _w: $t) -> Self {
                x
            }
            #[inline(always)]
            fn as_compute(values: &[Self]) -> Option<&[$t]> {
                Some(values)
            }
            #[inline(always)]
            fn as_compute_mut(values: &mut [Self]) -> Option<&mut [$t]> {
                Some(values)
            }
        }
    };
}
exact!(f64);
exact!(f32);

/// f64 populations kept in f32, shifted by their weight.
impl Stored<f64> for f32 {
    const STORAGE_NAME: &'static str = "f32";
    const EXACT: bool = false;
    #[inline(always)]
    fn decode(self, w: f64) -> f64 {
        self as f64 + w
    }
    #[inline(always)]
    fn encode(x: f64, w: f64) -> Self {
        (x - w) as f32
    }
    fn as_compute(_: &[Self]) -> Option<&[f64]> {
        None
    }
    fn as_compute_mut(_: &mut [Self]) -> Option<&mut [f64]> {
        None
    }
}

/// Scale of the shifted value in half precision (FP16S): 2^15.
const HALF_SCALE: f32 = 32768.0;
/// Its inverse, 2^-15 (exact).
const HALF_UNSCALE: f32 = 1.0 / 32768.0;

/// f32 populations kept in IEEE half precision, shifted by their weight and scaled by 2^15.
impl Stored<f32> for half::f16 {
    const STORAGE_NAME: &'static str = "f16";
    const EXACT: bool = false;
    #[inline(always)]
    fn decode(self, w: f32) -> f32 {
        self.to_f32() * HALF_UNSCALE + w
    }
    #[inline(always)]
    fn encode(x: f32, w: f32) -> Self {
        half::f16::from_f32((x - w) * HALF_SCALE)
    }
    fn as_compute(_: &[Self]) -> Option<&[f32]> {
        None
    }
    fn as_compute_mut(_: &mut [Self]) -> Option<&mut [f32]> {
        None
    }
    #[inline(always)]
    fn decode_run(values: &[Self], w: f32, out: &mut [f32]) {
        // `half` converts runs with F16C where the CPU has it (detected at run time).
        values.convert_to_f32_slice(out);
        for o in out.iter_mut() {
            *o = *o * HALF_UNSCALE + w;
        }
    }
    #[inline(always)]
    fn encode_run(x: &mut [f32], w: f32, out: &mut [Self]) {
        for v in x.iter_mut() {
            *v = (*v - w) * HALF_SCALE;
        }
        out.convert_from_f32_slice(x);
    }
}

/// f64 populations kept in IEEE half precision, shifted by their weight and scaled by 2^15.
impl Stored<f64> for half::f16 {
    const STORAGE_NAME: &'static str = "f16";
    const EXACT: bool = false;
    #[inline(always)]
    fn decode(self, w: f64) -> f64 {
        self.to_f64() * HALF_UNSCALE as f64 + w
    }
    #[inline(always)]
    fn encode(x: f64, w: f64) -> Self {
        half::f16::from_f64((x - w) * HALF_SCALE as f64)
    }
    fn as_compute(_: &[Self]) -> Option<&[f64]> {
        None
    }
    fn as_compute_mut(_: &mut [Self]) -> Option<&mut [f64]> {
        None
    }
    #[inline(always)]
    fn decode_run(values: &[Self], w: f64, out: &mut [f64]) {
        values.convert_to_f64_slice(out);
        for o in out.iter_mut() {
            *o = *o * HALF_UNSCALE as f64 + w;
        }
    }
    #[inline(always)]
    fn encode_run(x: &mut [f64], w: f64, out: &mut [Self]) {
        for v in x.iter_mut() {
            *v = (*v - w) * HALF_SCALE as f64;
        }
        out.convert_from_f64_slice(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Kept in their own precision, populations come back bit for bit.
        #[test]
        fn exact_storage_is_the_identity(x in -2.0f64..2.0, w in 0.0f64..0.5) {
            prop_assert_eq!(<f64 as Stored<f64>>::encode(x, w).decode(w).to_bits(), x.to_bits());
            let x32 = x as f32;
            prop_assert_eq!(<f32 as Stored<f32>>::encode(x32, w as f32).decode(w as f32).to_bits(), x32.to_bits());
        }

        /// In f32 a population comes back within half an f32 ulp of its deviation from w, and
        /// the round-off of adding w back.
        #[test]
        fn f32_storage_keeps_the_deviations_digits(w in 0.0f64..0.5, d in -0.2f64..0.2) {
            let x = w + d;
            let back = <f32 as Stored<f64>>::encode(x, w).decode(w);
            let bound = 0.5 * f32::EPSILON as f64 * d.abs() + 2.0 * f64::EPSILON;
            prop_assert!((back - x).abs() <= bound, "x {x}, w {w}: back {back}");
        }

        /// In half precision a population comes back within half a half-precision ulp of its
        /// deviation from w (2^-11 relative) where the scaled deviation is a normal number, and
        /// within the subnormal spacing 2^-24 / 2^15 below.
        #[test]
        fn f16_storage_keeps_the_deviations_digits(w in 0.0f64..0.5, d in -1.0f64..1.0) {
            let x = w + d;
            let back64 = <half::f16 as Stored<f64>>::encode(x, w).decode(w);
            let bound = 2f64.powi(-11) * d.abs() + 2f64.powi(-25) / 32768.0 + 4.0 * f64::EPSILON;
            prop_assert!((back64 - x).abs() <= bound, "x {x}, w {w}: back {back64}");
            let (x32, w32) = (x as f32, w as f32);
            let back32 = <half::f16 as Stored<f32>>::encode(x32, w32).decode(w32);
            let bound32 = bound + 4.0 * f32::EPSILON as f64;
            prop_assert!(((back32 - x32) as f64).abs() <= bound32, "x {x32}, w {w32}: back {back32}");
        }

        /// A run decodes and encodes as its values one by one.
        #[test]
        fn runs_convert_as_single_values(values in proptest::collection::vec(-0.4f64..0.9, 1..40), w in 0.0f64..0.5) {
            fn check<T: Real, S: Stored<T>>(values: &[f64], w: f64) -> Result<(), TestCaseError> {
                let x: Vec<T> = values.iter().map(|&v| T::c(v)).collect();
                let w = T::c(w);
                let mut scratch = x.clone();
                let mut stored = vec![S::default(); x.len()];
                S::encode_run(&mut scratch, w, &mut stored);
                for (s, &v) in stored.iter().zip(&x) {
                    prop_assert_eq!(s.decode(w).f64(), S::encode(v, w).decode(w).f64());
                }
                let mut back = vec![T::zero(); x.len()];
                S::decode_run(&stored, w, &mut back);
                for (b, s) in back.iter().zip(&stored) {
                    prop_assert_eq!(b.f64(), s.decode(w).f64());
                }
                Ok(())
            }
            check::<f64, f32>(&values, w)?;
            check::<f64, half::f16>(&values, w)?;
            check::<f32, half::f16>(&values, w)?;
            check::<f64, f64>(&values, w)?;
        }
    }
}
