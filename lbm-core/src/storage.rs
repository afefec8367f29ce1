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

// Half precision: the stored value is h = f16(y), y = (f_i - w_i) 2^15 computed in f32 with one
// rounding (a fused multiply-add; the scale is a power of two, so y is the f32 deviation scaled
// exactly), then rounded to the nearest f16, ties to even, as IEEE 754 converts (F16C's
// `vcvtps2ph`). SIMD blocks on x86-64 convert with F16C's instructions, chosen by the lanes' own
// instruction-set token (AVX2 blocks of 8 f32, AVX-512 blocks of 16; a token exists only where
// the CPU has been checked to have them, so there is no check per block). Everywhere else (a row's
// scalar tail, the scalar kernel, other CPUs) the same rounding is written out in integer
// operations without branches, which the compiler vectorises; both give the same bits (tested on
// a stride through every f32 binade and on the halfway cases), so a run does not depend on where
// a row's blocks end. Measured (docs/performance.md, storage section): D2Q9 BGK f32 / f16 in
// place at 4096^2 on two threads, 1027 MLUPS against 617 with f32 storage; the integer
// conversions in every block ran 1.7-1.8x slower than the instructions. Decoding is exact
// either way: h as f32, then h 2^-15 + w_i with one rounding.

/// 2^15, the FP16S scale.
const HALF_SCALE: f32 = 32768.0;
/// 2^-15, its inverse.
const HALF_SCALE_INV: f32 = 1.0 / 32768.0;
/// 2^97: an f16's bits shifted left by 13 read as an f32 are its value times 2^-112; times
/// 2^97 they are the value times 2^-15 (exact, infinity stays infinite).
const HALF_TO_F32: f32 = f32::from_bits((127 + 97) << 23);
/// f16 bits of infinity: the exponent field all ones.
const HALF_INFINITY: u32 = 0x7c00;
/// f32 bits below which an f32 is an f16 subnormal: 2^-14, the smallest normal f16.
const SMALLEST_NORMAL_HALF: u32 = 113 << 23;
/// 0.5: added to a magnitude below 2^-14 it leaves the f16 subnormal's bits, rounded to nearest
/// even by the addition itself, in the low mantissa bits (its ulp is 2^-24, the f16 subnormal
/// spacing).
const SUBNORMAL_MAGIC: u32 = 126 << 23;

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
    f32::from_bits(bits).mul_add(HALF_TO_F32, w)
}

/// The FP16S-scaled deviation (x - w) 2^15 of population `x` of weight `w`, in f32.
#[inline(always)]
fn scaled_deviation(x: f32, w: f32) -> f32 {
    x.mul_add(HALF_SCALE, -w * HALF_SCALE)
}

/// The f16 bits of `y`, rounded to nearest even (f16 subnormals included), overflow to
/// infinity, NaN to a NaN: IEEE 754's conversion, in integer and one f32 addition.
#[inline(always)]
fn f32_to_half_bits(y: f32) -> u16 {
    let bits = y.to_bits();
    let sign = (bits >> 16) & 0x8000;
    let magnitude = bits & 0x7fff_ffff;
    // A normal f16: the exponent rebiased (127 -> 15), the 13 bits shifted out rounded to even;
    // a carry out of the mantissa moves to the next binade, and past the largest to infinity.
    let rebiased = magnitude.wrapping_sub((127 - 15) << 23);
    let normal = (rebiased.wrapping_add(0x0fff + ((magnitude >> 13) & 1)) >> 13).min(HALF_INFINITY);
    let subnormal = (f32::from_bits(magnitude) + f32::from_bits(SUBNORMAL_MAGIC))
        .to_bits()
        .wrapping_sub(SUBNORMAL_MAGIC);
    let finite = choose(magnitude < SMALLEST_NORMAL_HALF, subnormal, normal);
    let h = choose(magnitude > 0x7f80_0000, 0x7e00, finite);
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
        half::f16::from_bits(f32_to_half_bits(scaled_deviation(x, w)))
    }
    fn as_compute(_: &[Self]) -> Option<&[f32]> {
        None
    }
    #[inline(always)]
    fn load_lanes<V: Lane<Scalar = f32>>(token: V::Token, values: &[Self], w: f32) -> V {
        use half::slice::HalfFloatSliceExt;
        let mut lanes = [0.0f32; MAX_LANES];
        let (values, block) = (&values[..V::LANES], &mut lanes[..V::LANES]);
        if f16c::widen(V::level(token), values.reinterpret_cast(), block) {
            for x in block.iter_mut() {
                *x = x.mul_add(HALF_SCALE_INV, w);
            }
        } else {
            Self::decode_run(values, w, block);
        }
        V::load(token, &lanes)
    }
    #[inline(always)]
    fn store_lanes<V: Lane<Scalar = f32>>(x: V, values: &mut [Self], w: f32) {
        use half::slice::HalfFloatSliceExt;
        let mut lanes = [0.0f32; MAX_LANES];
        x.store(&mut lanes);
        let block = &mut lanes[..V::LANES];
        for y in block.iter_mut() {
            *y = scaled_deviation(*y, w);
        }
        let out: &mut [u16] = values[..V::LANES].reinterpret_cast_mut();
        if !f16c::narrow(V::level(x.token()), block, out) {
            for (o, &y) in out.iter_mut().zip(block.iter()) {
                *o = f32_to_half_bits(y);
            }
        }
    }
}

/// F16C's conversions for whole SIMD blocks; each returns false (and does nothing) where the
/// block's length and instruction set have none.
#[cfg(target_arch = "x86_64")]
mod f16c {
    use core::arch::x86_64::{
        _MM_FROUND_NO_EXC, _MM_FROUND_TO_NEAREST_INT, _mm256_cvtph_ps, _mm256_cvtps_ph,
        _mm512_cvtph_ps, _mm512_cvtps_ph,
    };
    use fearless_simd::{Level, SimdBase, SimdFrom, f32x8, f32x16, u16x8, u16x16};

    /// The f16 values of the bits `h` as f32 (exact) into `out`, of the same length.
    #[inline(always)]
    pub(super) fn widen(level: Option<Level>, h: &[u16], out: &mut [f32]) -> bool {
        match (h.len(), level) {
            (16, Some(level)) => {
                let Some(avx512) = level.as_avx512() else {
                    return false;
                };
                let bits = u16x16::from_slice(avx512, h).into();
                // SAFETY: the Avx512 token exists only where the CPU has AVX-512F (checked at
                // run time by fearless_simd), which `vcvtph2ps` on 512 bits needs.
                #[allow(unsafe_code)]
                let wide = unsafe { _mm512_cvtph_ps(bits) };
                f32x16::simd_from(avx512, wide).store_slice(out);
                true
            }
            (8, Some(level)) => {
                let Some(avx2) = level.as_avx2() else {
                    return false;
                };
                let bits = u16x8::from_slice(avx2, h).into();
                // SAFETY: the Avx2 token exists only where the CPU has AVX2 and F16C (checked at
                // run time by fearless_simd), which `vcvtph2ps` on 256 bits needs.
                #[allow(unsafe_code)]
                let wide = unsafe { _mm256_cvtph_ps(bits) };
                f32x8::simd_from(avx2, wide).store_slice(out);
                true
            }
            _ => false,
        }
    }

    /// The f16 bits of `y` (rounded to nearest even, IEEE 754) into `out`, of the same length.
    #[inline(always)]
    pub(super) fn narrow(level: Option<Level>, y: &[f32], out: &mut [u16]) -> bool {
        match (y.len(), level) {
            (16, Some(level)) => {
                let Some(avx512) = level.as_avx512() else {
                    return false;
                };
                let wide = f32x16::from_slice(avx512, y).into();
                // SAFETY: as in `widen`, the token proves AVX-512F.
                #[allow(unsafe_code)]
                let bits = unsafe {
                    _mm512_cvtps_ph::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(wide)
                };
                u16x16::simd_from(avx512, bits).store_slice(out);
                true
            }
            (8, Some(level)) => {
                let Some(avx2) = level.as_avx2() else {
                    return false;
                };
                let wide = f32x8::from_slice(avx2, y).into();
                // SAFETY: as in `widen`, the token proves F16C.
                #[allow(unsafe_code)]
                let bits = unsafe { _mm256_cvtps_ph::<_MM_FROUND_TO_NEAREST_INT>(wide) };
                u16x8::simd_from(avx2, bits).store_slice(out);
                true
            }
            _ => false,
        }
    }
}

/// Other CPUs: the integer conversions for every block.
#[cfg(not(target_arch = "x86_64"))]
mod f16c {
    use fearless_simd::Level;

    /// Never converts here.
    #[inline(always)]
    pub(super) fn widen(_: Option<Level>, _: &[u16], _: &mut [f32]) -> bool {
        false
    }

    /// Never converts here.
    #[inline(always)]
    pub(super) fn narrow(_: Option<Level>, _: &[f32], _: &mut [u16]) -> bool {
        false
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
        half::f16::from_bits(f32_to_half_bits(((x - w) as f32) * HALF_SCALE))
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
        /// f16 subnormals included (`tiny` reaches deviations of 2^-45, below the smallest
        /// f16 subnormal's 2^-39). In f64 the deviation is rounded to f32 first.
        #[test]
        fn half_conversions_round_as_ieee(w in 0.0f64..0.5, d in -1.9f64..1.9, tiny in -45i32..0) {
            for d in [d, d * 2f64.powi(tiny)] {
                let x = w + d;
                let (x32, w32) = (x as f32, w as f32);
                let y32 = x32.mul_add(32768.0, -w32 * 32768.0);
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

    /// f32 values spread over every binade (every 4093rd bit pattern, both signs, and the
    /// ties between neighbouring f16 in every binade, and the largest f16): the integer conversion
    /// is IEEE 754's (`half::f16::from_f32`), NaN to a NaN.
    #[test]
    fn f32s_convert_to_half_as_ieee() {
        for y in conversion_samples() {
            let (ours, ieee) = (f32_to_half_bits(y), half::f16::from_f32(y));
            if y.is_nan() {
                assert!(half::f16::from_bits(ours).is_nan(), "{y:e}");
            } else {
                assert_eq!(ours, ieee.to_bits(), "{y:e}");
            }
        }
    }

    /// f32 values for the conversion tests: a stride through all bit patterns and the halfway
    /// cases where f16 rounding turns (subnormal spacing 2^-24, normal spacing, overflow).
    fn conversion_samples() -> Vec<f32> {
        let mut samples: Vec<f32> = (0..=u32::MAX).step_by(4093).map(f32::from_bits).collect();
        // Ties between neighbouring subnormals (and in the lowest normal binade, same spacing).
        for k in 0..2048u32 {
            let half_step = (k as f32 + 0.5) * 2f32.powi(-24);
            samples.extend([half_step, -half_step]);
        }
        // Ties between neighbouring normal f16 in every binade, 2^-14 to 2^15.
        for exponent in -14..=15 {
            for k in (0..1024u32).step_by(7) {
                let tie = ((1024 + k) as f32 + 0.5) * 2f32.powi(exponent - 10);
                samples.extend([tie, -tie]);
            }
        }
        samples.extend([
            65504.0,
            65519.99,
            65520.0,
            65536.0,
            f32::INFINITY,
            f32::NAN,
            0.0,
            -0.0,
        ]);
        let blocks = samples.len().div_ceil(16) * 16;
        samples.resize(blocks, 1.0);
        samples
    }

    /// F16C's instructions, where this CPU has them, give the integer conversions' bits in
    /// both directions, for every f16 and the f32 samples above, in blocks of 16 (AVX-512) and
    /// of 8 (AVX2).
    #[test]
    fn f16c_blocks_match_the_integer_conversions() {
        let level = fearless_simd::Level::new();
        let every_half: Vec<u16> = (0..=u16::MAX).collect();
        let samples = conversion_samples();
        for width in [16, 8] {
            let mut wide = [0.0f32; 16];
            let mut converted = 0;
            for h in every_half.chunks(width) {
                if !f16c::widen(Some(level), h, &mut wide[..width]) {
                    continue;
                }
                converted += 1;
                for (&bits, &x) in h.iter().zip(&wide[..width]) {
                    let ours = half_to_f32(bits, 0.0);
                    let f16c = x * HALF_SCALE_INV;
                    assert!(
                        ours == f16c || (ours.is_nan() && f16c.is_nan()),
                        "{bits:#06x}"
                    );
                }
            }
            let mut narrow = [0u16; 16];
            for y in samples.chunks(width) {
                if !f16c::narrow(Some(level), y, &mut narrow[..width]) {
                    continue;
                }
                converted += 1;
                for (&y, &bits) in y.iter().zip(&narrow[..width]) {
                    if y.is_nan() {
                        assert!(half::f16::from_bits(bits).is_nan(), "{y:e}");
                    } else {
                        assert_eq!(bits, f32_to_half_bits(y), "{y:e}");
                    }
                }
            }
            let expected = cfg!(target_arch = "x86_64")
                && match width {
                    16 => level.as_avx512().is_some(),
                    _ => level.as_avx2().is_some(),
                };
            assert_eq!(converted > 0, expected, "width {width}");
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
