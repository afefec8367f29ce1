//! Lanes: one kernel source for a scalar cell and a SIMD block of cells.
//!
//! A collision operator is written once over `V: Lane`; with `V = f64` it relaxes one cell, with
//! `V = SimdF64<Avx512>` it relaxes eight neighbouring cells of a row at once.

use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

use fearless_simd::{Simd, SimdBase};

use crate::real::Real;

/// A value holding one or more cells' worth of one floating-point quantity.
pub trait Lane:
    Copy
    + Send
    + Sync
    + core::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Add<<Self as Lane>::Scalar, Output = Self>
    + Sub<<Self as Lane>::Scalar, Output = Self>
    + Mul<<Self as Lane>::Scalar, Output = Self>
{
    /// The element type of each lane.
    type Scalar: Real;
    /// What it takes to build a value (the instruction-set token for SIMD, `()` for scalars).
    type Token: Copy + Send + Sync;
    /// Number of cells held.
    const LANES: usize;
    /// All lanes set to `x`.
    fn splat(token: Self::Token, x: Self::Scalar) -> Self;
    /// The token this value was built with.
    fn token(self) -> Self::Token;
    /// Loads `LANES` consecutive values from the start of `src`.
    fn load(token: Self::Token, src: &[Self::Scalar]) -> Self;
    /// Stores `LANES` consecutive values at the start of `dst`.
    fn store(self, dst: &mut [Self::Scalar]);
    /// Value of lane `i`.
    fn lane(self, i: usize) -> Self::Scalar;
    /// Lane-wise maximum.
    fn max(self, other: Self) -> Self;
    /// Lane-wise minimum.
    fn min(self, other: Self) -> Self;
    /// Lane-wise square root.
    fn sqrt(self) -> Self;
    /// Lane-wise `self * a + b` rounded once (a fused multiply-add), on every instruction set
    /// and for one cell alike, so that a SIMD block and a row's scalar tail give the same bits.
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// Lane-wise absolute value.
    #[inline(always)]
    fn abs(self) -> Self {
        self.max(-self)
    }
    /// Lane-wise natural logarithm: within 2 ulp of libm in f64 (3 in f32) for positive finite
    /// inputs (subnormals included), -inf at 0, NaN below 0 or at NaN, +inf at +inf.
    fn ln(self) -> Self;
    /// Lane-wise `ln(1 + x)`, accurate also where x is small next to 1.
    fn ln_1p(self) -> Self;
    /// Lane-wise choice: `if_true` where `self < rhs`, `if_false` elsewhere (NaN compares false).
    fn lt_select(self, rhs: Self, if_true: Self, if_false: Self) -> Self;
    /// Bit i set where lane i of `self` is below lane i of `rhs` (NaN compares false).
    fn lt_mask(self, rhs: Self) -> u64;
    /// The instruction set these lanes run on (`None` for one cell), for conversions that have
    /// their own instructions there (F16C's half precision).
    fn level(token: Self::Token) -> Option<fearless_simd::Level>;
}

macro_rules! scalar_lane {
    ($t:ty) => {
        impl Lane for $t {
            type Scalar = $t;
            type Token = ();
            const LANES: usize = 1;
            #[inline(always)]
            fn splat(_: (), x: $t) -> Self {
                x
            }
            #[inline(always)]
            fn token(self) {}
            #[inline(always)]
            fn load(_: (), src: &[$t]) -> Self {
                src[0]
            }
            #[inline(always)]
            fn store(self, dst: &mut [$t]) {
                dst[0] = self;
            }
            #[inline(always)]
            fn lane(self, _: usize) -> $t {
                self
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                <$t>::min(self, other)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn mul_add(self, a: Self, b: Self) -> Self {
                <$t>::mul_add(self, a, b)
            }
            #[inline(always)]
            fn ln(self) -> Self {
                <$t>::ln(self)
            }
            #[inline(always)]
            fn ln_1p(self) -> Self {
                <$t>::ln_1p(self)
            }
            #[inline(always)]
            fn lt_select(self, rhs: Self, if_true: Self, if_false: Self) -> Self {
                if self < rhs { if_true } else { if_false }
            }
            #[inline(always)]
            fn lt_mask(self, rhs: Self) -> u64 {
                u64::from(self < rhs)
            }
            #[inline(always)]
            fn level(_: ()) -> Option<fearless_simd::Level> {
                None
            }
        }
    };
}
scalar_lane!(f32);
scalar_lane!(f64);

macro_rules! simd_lane {
    ($name:ident, $t:ty, $vec:ident, $log:ident, $doc:literal) => {
        #[doc = $doc]
        #[derive(Clone, Copy, Debug)]
        pub struct $name<S: Simd>(pub S::$vec);

        impl<S: Simd> Lane for $name<S> {
            type Scalar = $t;
            type Token = S;
            const LANES: usize = <S::$vec as SimdBase<S>>::LEN;
            #[inline(always)]
            fn splat(token: S, x: $t) -> Self {
                Self(<S::$vec as SimdBase<S>>::splat(token, x))
            }
            #[inline(always)]
            fn token(self) -> S {
                fearless_simd::ExtractToken::token(&self.0)
            }
            #[inline(always)]
            fn load(token: S, src: &[$t]) -> Self {
                Self(<S::$vec as SimdBase<S>>::from_slice(
                    token,
                    &src[..Self::LANES],
                ))
            }
            #[inline(always)]
            fn store(self, dst: &mut [$t]) {
                self.0.store_slice(&mut dst[..Self::LANES]);
            }
            #[inline(always)]
            fn lane(self, i: usize) -> $t {
                self.0[i]
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                Self(self.0.max(other.0))
            }
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                Self(self.0.min(other.0))
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                Self(fearless_simd::SimdFloat::sqrt(self.0))
            }
            #[inline(always)]
            fn mul_add(self, a: Self, b: Self) -> Self {
                // The precise form: one rounding also where the CPU has no FMA (emulated there).
                Self(fearless_simd::SimdFloat::mul_add_precise(self.0, a.0, b.0))
            }
            #[inline(always)]
            fn ln(self) -> Self {
                Self(crate::lane_math::$log::<S>(self.0))
            }
            #[inline(always)]
            fn ln_1p(self) -> Self {
                // Goldberg's correction: u = 1 + x rounds, (u - 1) - x is that rounding, and
                // ln(1 + x) = ln(u) - ((u - 1) - x) / u to first order.
                let token = self.token();
                let x = self;
                let u = x + 1.0;
                // Where u rounds to 1 the correction is all of the result: it needs a true quotient.
                let correction = ((u - 1.0) - x) / u;
                let infinity = Self::splat(token, <$t>::INFINITY);
                let zero = Self::splat(token, 0.0);
                // At u = 0 or u = inf the correction is 0 / 0 or inf / inf: ln(u) alone is right.
                let correction = correction.abs().lt_select(infinity, correction, zero);
                u.ln() - correction
            }
            #[inline(always)]
            fn lt_select(self, rhs: Self, if_true: Self, if_false: Self) -> Self {
                use fearless_simd::{Select, SimdBase};
                Self(self.0.simd_lt(rhs.0).select(if_true.0, if_false.0))
            }
            #[inline(always)]
            fn lt_mask(self, rhs: Self) -> u64 {
                use fearless_simd::{SimdBase, SimdMask};
                self.0.simd_lt(rhs.0).to_bitmask()
            }
            #[inline(always)]
            fn level(token: S) -> Option<fearless_simd::Level> {
                Some(token.level())
            }
        }

        impl<S: Simd> Add for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                Self(self.0 + o.0)
            }
        }
        impl<S: Simd> Sub for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                Self(self.0 - o.0)
            }
        }
        impl<S: Simd> Mul for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                Self(self.0 * o.0)
            }
        }
        impl<S: Simd> Div for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                Self(self.0 / o.0)
            }
        }
        impl<S: Simd> Neg for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                Self(-self.0)
            }
        }
        impl<S: Simd> Add<$t> for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: $t) -> Self {
                Self(self.0 + o)
            }
        }
        impl<S: Simd> Sub<$t> for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: $t) -> Self {
                Self(self.0 - o)
            }
        }
        impl<S: Simd> Mul<$t> for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: $t) -> Self {
                Self(self.0 * o)
            }
        }
        impl<S: Simd> AddAssign for $name<S> {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                self.0 = self.0 + o.0;
            }
        }
        impl<S: Simd> SubAssign for $name<S> {
            #[inline(always)]
            fn sub_assign(&mut self, o: Self) {
                self.0 = self.0 - o.0;
            }
        }
        impl<S: Simd> MulAssign for $name<S> {
            #[inline(always)]
            fn mul_assign(&mut self, o: Self) {
                self.0 = self.0 * o.0;
            }
        }
    };
}

simd_lane!(
    SimdF64,
    f64,
    f64s,
    ln_f64,
    "Native-width SIMD vector of `f64` for instruction set `S` (8 lanes on AVX-512, 4 on AVX2)."
);
simd_lane!(
    SimdF32,
    f32,
    f32s,
    ln_f32,
    "Native-width SIMD vector of `f32` for instruction set `S` (16 lanes on AVX-512, 8 on AVX2)."
);

pub use crate::dispatch::simd_level_name;

/// Sum of a scalar over all lanes, lane 0 first (a fixed order, so the result is deterministic).
#[inline]
pub fn lane_sum<V: Lane>(v: V) -> V::Scalar {
    let mut s = v.lane(0);
    for i in 1..V::LANES {
        s += v.lane(i);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::{Lane, SimdF32, SimdF64};
    use fearless_simd::{Level, Simd, dispatch};

    /// Triples where a * b + c rounded once differs from the product rounded first (products
    /// with low bits that the sum cancels), plus ordinary ones and signed zeros.
    fn triples() -> Vec<[f64; 3]> {
        let mut t = vec![[0.0, 5.0, -0.0], [-0.0, 1.0, 0.0], [1.5, -2.0, 3.0]];
        for k in 1..200 {
            let a = 1.0 + k as f64 * f64::EPSILON * 3.0;
            let b = 1.0 - k as f64 * f64::EPSILON * 5.0;
            // c = -(a b rounded): the fused result is the product's rounding error.
            t.push([a, b, -(a * b)]);
            t.push([a * 0.37, -b * 1e-3, 0.25 / k as f64]);
        }
        t
    }

    fn check<S: Simd>(simd: S) {
        let t = triples();
        let lanes = <SimdF64<S> as Lane>::LANES;
        for chunk in t.chunks(lanes) {
            let column = |j: usize| -> Vec<f64> {
                let mut v = vec![0.0; lanes];
                for (k, x) in chunk.iter().enumerate() {
                    v[k] = x[j];
                }
                v
            };
            let (a, b, c) = (column(0), column(1), column(2));
            let got = SimdF64::<S>::load(simd, &a)
                .mul_add(SimdF64::load(simd, &b), SimdF64::load(simd, &c));
            for k in 0..chunk.len() {
                let want = a[k].mul_add(b[k], c[k]);
                assert_eq!(got.lane(k).to_bits(), want.to_bits(), "f64 {:?}", chunk[k]);
                assert_eq!(Lane::mul_add(a[k], b[k], c[k]).to_bits(), want.to_bits());
            }
        }
        let lanes32 = <SimdF32<S> as Lane>::LANES;
        let t32: Vec<[f32; 3]> = t
            .iter()
            .map(|x| {
                let (a, b) = (x[0] as f32, x[1] as f32);
                [
                    a,
                    b,
                    if x[2] == -(x[0] * x[1]) {
                        -(a * b)
                    } else {
                        x[2] as f32
                    },
                ]
            })
            .collect();
        for chunk in t32.chunks(lanes32) {
            let column = |j: usize| -> Vec<f32> {
                let mut v = vec![0.0; lanes32];
                for (k, x) in chunk.iter().enumerate() {
                    v[k] = x[j];
                }
                v
            };
            let (a, b, c) = (column(0), column(1), column(2));
            let got = SimdF32::<S>::load(simd, &a)
                .mul_add(SimdF32::load(simd, &b), SimdF32::load(simd, &c));
            for k in 0..chunk.len() {
                let want = a[k].mul_add(b[k], c[k]);
                assert_eq!(got.lane(k).to_bits(), want.to_bits(), "f32 {:?}", chunk[k]);
            }
        }
        // The cancelling triples do tell a fused result from an unfused one.
        let [a, b, c] = t[3];
        assert_ne!(a.mul_add(b, c), a * b + c);
    }

    #[test]
    fn simd_mul_add_rounds_once_as_the_scalar_does_on_this_machine() {
        let level = Level::new();
        dispatch!(level, simd => check(simd));
    }

    #[test]
    fn simd_mul_add_rounds_once_at_the_baseline_level() {
        let level = Level::baseline();
        dispatch!(level, simd => check(simd));
    }
}
