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

use crate::lane::Lane;
use crate::real::Real;

/// Most lanes a SIMD vector holds (f32 on AVX-512).
const MAX_LANES: usize = 16;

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
    /// The populations of `V::LANES` consecutive cells of one slot (weight `w`), as lanes
    /// (decoded through a block on the stack, which the compiler keeps in registers).
    #[inline(always)]
    fn load_lanes<V: Lane<Scalar = T>>(token: V::Token, values: &[Self], w: T) -> V {
        let mut lanes = [T::zero(); MAX_LANES];
        Self::decode_run(&values[..V::LANES], w, &mut lanes[..V::LANES]);
        V::load(token, &lanes)
    }
    /// Stores the `V::LANES` populations `x` of one slot (weight `w`) into `values`.
    #[inline(always)]
    fn store_lanes<V: Lane<Scalar = T>>(x: V, values: &mut [Self], w: T) {
        let mut lanes = [T::zero(); MAX_LANES];
        x.store(&mut lanes);
        Self::encode_run(&mut lanes[..V::LANES], w, &mut values[..V::LANES]);
    }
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
            fn load_lanes<V: Lane<Scalar = $t>>(token: V::Token, values: &[Self], _w: $t) -> V {
                V::load(token, values)
            }
            #[inline(always)]
            fn store_lanes<V: Lane<Scalar = $t>>(x: V, values: &mut [Self], _w: $t) {
                x.store(values)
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
}

// Half precision: the stored value is h = f16((f_i - w_i) * 2^15), rounded to nearest even.
// The conversions are written out in integer operations without branches, which the compiler
// vectorises over a block of cells (measured, D2Q9 f32 at 4096^2 on two threads: 259 MLUPS,
// against 242 with F16C's instructions called per block through `core::arch`, which need
// `unsafe`, and 169 with branch-free exact rounding of f16 subnormals). Multiplying the
// deviation by 2^15 * 2^-112 = 2^-97 (exact, one rounding for the fused multiply-add) puts an
// f16's exponent and mantissa at the top of an f32's exponent and mantissa fields, so h is the
// f32's bits shifted right by 13, rounded to nearest even on the bits shifted out; f16
// subnormals land on f32 subnormals, continuously. Where the deviation is that small (below
// 2^-29, 1.9e-9) the multiply rounds first, to 2^-13 of an f16 subnormal's spacing, so a value
// within that of a halfway point may round the other way: an error below 2^-39 (2e-12) in f_i.

/// 2^-97: the FP16S scale 2^15 and the exponent bias shift 2^-112 together.
const F32_TO_HALF: f32 = f32::from_bits((127 - 97) << 23);
/// 2^97, its inverse.
const HALF_TO_F32: f32 = f32::from_bits((127 + 97) << 23);
/// f16 bits of infinity: the exponent field all ones.
const HALF_INFINITY: u32 = 0x7c00;

/// `a` where `condition` holds, else `b`, through a bit mask (which vectorises where a branch
/// does not).
#[inline(always)]
fn choose(condition: bool, a: u32, b: u32) -> u32 {
    let mask = u32::from(condition).wrapping_neg();
    (a & mask) | (b & !mask)
}

/// The population stored as FP16S `h`, computed in f32 (one rounding; infinity and NaN kept).
#[inline(always)]
fn half_to_f32(h: u16, w: f32) -> f32 {
    let h = u32::from(h);
    let sign = (h & 0x8000) << 16;
    let magnitude = h & 0x7fff;
    let finite = magnitude << 13;
    let non_finite = 0x7f80_0000 | ((magnitude & 0x3ff) << 13);
    let bits = choose(magnitude >= HALF_INFINITY, non_finite, finite) | sign;
    // The product by 2^97 is exact (infinity stays infinite): one rounding, in the addition.
    f32::from_bits(bits).mul_add(HALF_TO_F32, w)
}

/// The FP16S bits of population `x` of weight `w`, computed in f32: rounded to nearest even,
/// overflow to infinity, NaN to NaN.
#[inline(always)]
fn f32_to_half(x: f32, w: f32) -> u16 {
    let bits = x.mul_add(F32_TO_HALF, -w * F32_TO_HALF).to_bits();
    let sign = (bits >> 16) & 0x8000;
    let magnitude = bits & 0x7fff_ffff;
    let rounded = (magnitude + 0x0fff + ((magnitude >> 13) & 1)) >> 13;
    let h = choose(magnitude > 0x7f80_0000, 0x7e00, rounded.min(HALF_INFINITY));
    (h | sign) as u16
}

/// f32 populations kept in IEEE half precision, shifted by their weight and scaled by 2^15.
impl Stored<f32> for half::f16 {
    const STORAGE_NAME: &'static str = "f16";
    const EXACT: bool = false;
    #[inline(always)]
    fn decode(self, w: f32) -> f32 {
        half_to_f32(self.to_bits(), w)
    }
    #[inline(always)]
    fn encode(x: f32, w: f32) -> Self {
        half::f16::from_bits(f32_to_half(x, w))
    }
    fn as_compute(_: &[Self]) -> Option<&[f32]> {
        None
    }
}

/// f64 populations kept in IEEE half precision, shifted by their weight and scaled by 2^15:
/// the deviation is taken in f64, rounded to f32 and then stored as f32 populations are (two
/// roundings; the second decides, but at a halfway case the first has just made).
impl Stored<f64> for half::f16 {
    const STORAGE_NAME: &'static str = "f16";
    const EXACT: bool = false;
    #[inline(always)]
    fn decode(self, w: f64) -> f64 {
        f64::from(half_to_f32(self.to_bits(), 0.0)) + w
    }
    #[inline(always)]
    fn encode(x: f64, w: f64) -> Self {
        half::f16::from_bits(f32_to_half((x - w) as f32, 0.0))
    }
    fn as_compute(_: &[Self]) -> Option<&[f64]> {
        None
    }
}

/// A computation generic over how populations of compute precision `T` are stored: the one
/// place a run-time storage choice becomes a type is [`Real::with_storage`].
pub trait StorageJob<T: Real> {
    /// What it returns.
    type Output;
    /// Runs with populations stored as `S`.
    fn run<S: Stored<T>>(self) -> Self::Output;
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

        /// Populations round as IEEE 754 does (`half`'s own conversion, to nearest even) from
        /// their scaled deviation (x - w) 2^15, computed with one rounding, and decode exactly,
        /// wherever that deviation is a normal f16 (the subnormals: the module's note). In f64
        /// the deviation is rounded to f32 first.
        #[test]
        fn half_conversions_round_as_ieee(w in 0.0f64..0.5, d in -1.9f64..1.9, tiny in -28i32..0) {
            for d in [d, d * 2f64.powi(tiny)] {
                let x = w + d;
                let (x32, w32) = (x as f32, w as f32);
                let y32 = x32.mul_add(32768.0, -w32 * 32768.0);
                if y32.abs() < 2f32.powi(-14) {
                    continue;
                }
                let h32 = <half::f16 as Stored<f32>>::encode(x32, w32);
                prop_assert_eq!(h32.to_bits(), half::f16::from_f32(y32).to_bits());
                prop_assert_eq!(Stored::<f32>::decode(h32, w32), h32.to_f32().mul_add(1.0 / 32768.0, w32));
                let y64 = ((x - w) as f32) * 32768.0;
                let h64 = <half::f16 as Stored<f64>>::encode(x, w);
                prop_assert_eq!(h64.to_bits(), half::f16::from_f32(y64).to_bits());
                prop_assert_eq!(Stored::<f64>::decode(h64, w), h64.to_f64() / 32768.0 + w);
            }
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

    /// Every f16 bit pattern decodes to its IEEE value (scaled by 2^-15; infinities and NaN
    /// kept).
    #[test]
    fn every_half_decodes_to_its_value() {
        for bits in 0..=u16::MAX {
            let h = half::f16::from_bits(bits);
            let ours = half_to_f32(bits, 0.0);
            let ieee = h.to_f32() / 32768.0;
            // Equal as numbers: with w = 0 a negative zero comes back as +0 (-0 + 0 = +0).
            assert!(ours == ieee || (ours.is_nan() && ieee.is_nan()), "{h:?}");
        }
    }

    /// Past the range of FP16S (|f - w| >= 2) a population is stored as infinity and decodes as
    /// infinity, NaN as NaN, which the health check reports; zero deviation is exactly w.
    #[test]
    fn half_overflow_and_nan_stay_non_finite() {
        for x in [2.5f64, -3.0, f64::NAN, f64::INFINITY] {
            let h = <half::f16 as Stored<f64>>::encode(x, 0.1);
            assert!(!Stored::<f64>::decode(h, 0.1f64).is_finite(), "{x}");
            let x = x as f32;
            let h = <half::f16 as Stored<f32>>::encode(x, 0.1);
            assert!(!Stored::<f32>::decode(h, 0.1f32).is_finite(), "{x}");
        }
        let h = <half::f16 as Stored<f64>>::encode(0.25, 0.25);
        assert_eq!(Stored::<f64>::decode(h, 0.25f64), 0.25);
    }
}
