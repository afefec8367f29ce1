//! Transcendental functions over native SIMD vectors, for [`crate::Lane::ln`].
//!
//! ln x = e ln 2 + ln m with x = 2^e m and m in [sqrt(1/2), sqrt(2)), read from the bits; then
//! ln m = 2 atanh(s), s = (m - 1) / (m + 1), |s| <= 0.1716, as the odd series
//! 2 s (1 + s^2/3 + s^4/5 + ...), truncated where the next term is below half an ulp.
//! ln 2 is split into a high part with trailing zero bits (so e ln2_hi is exact) and the rest
//! (Cody & Waite; the f64 split is fdlibm's `e_log.c`, the f32 one `e_logf.c`, given by their bits).

use fearless_simd::{Select, Simd, SimdBase, SimdFloat};

macro_rules! ln_impl {
    (
        $fn_name:ident, $t:ty, $vec:ident, $bits:ty,
        mantissa_bits: $mantissa_bits:expr,
        exponent_bias: $bias:expr,
        subnormal_shift: $shift:expr,
        ln2_hi: $ln2_hi:expr, ln2_lo: $ln2_lo:expr,
        series: [$($coefficient:expr),+ $(,)?]
    ) => {
        /// Lane-wise natural logarithm (see the module doc); -inf at 0, NaN below 0 and at NaN.
        #[inline(always)]
        pub(crate) fn $fn_name<S: Simd>(x: S::$vec) -> S::$vec {
            let token = fearless_simd::ExtractToken::token(&x);
            #[inline(always)]
            fn splat_in<S: Simd>(token: S, v: $t) -> S::$vec {
                <S::$vec as SimdBase<S>>::splat(token, v)
            }
            const ONE_BITS: $bits = (1.0 as $t).to_bits();
            const MANTISSA_MASK: $bits = ((1 as $bits) << $mantissa_bits) - 1;
            // 2^mantissa_bits as a float: OR-ing a small integer into its mantissa gives
            // 2^mantissa_bits + that integer exactly, read back by one subtraction.
            const MAGIC_BITS: $bits = ((($bias + $mantissa_bits) as $bits) << $mantissa_bits);
            const MAGIC: $t = (1u64 << $mantissa_bits) as $t;
            // Subnormals are scaled into the normal range first.
            let tiny = x.simd_lt(splat_in(token, <$t>::MIN_POSITIVE));
            let scale = (1u64 << $shift) as $t;
            let scaled = tiny.select(x * splat_in(token, scale), x);
            let bits = scaled.to_bits();
            let field = <S::$vec as SimdFloat<S>>::from_bits((bits >> $mantissa_bits) | MAGIC_BITS);
            let mut exponent = field - splat_in(token, MAGIC + $bias as $t);
            exponent = tiny.select(exponent - splat_in(token, $shift as $t), exponent);
            let mut m = <S::$vec as SimdFloat<S>>::from_bits((bits & MANTISSA_MASK) | ONE_BITS);
            let above = m.simd_gt(splat_in(token, core::f64::consts::SQRT_2 as $t));
            m = above.select(m * splat_in(token, 0.5), m);
            exponent = above.select(exponent + splat_in(token, 1.0), exponent);
            // s = (m - 1) / (m + 1) without a division (the slowest vector instruction): the
            // hardware reciprocal estimate refined by two Newton steps, r <- r (2 - d r), each
            // doubling its bits (14 -> 28 -> 56 on AVX-512).
            let d = m + splat_in(token, 1.0);
            let mut r = d.approximate_recip();
            r = r * (splat_in(token, 2.0) - d * r);
            r = r * (splat_in(token, 2.0) - d * r);
            // One residual step, t - s d with a fused multiply-add where the hardware has one,
            // takes the quotient from about 2 ulp to about half an ulp.
            let t = m - splat_in(token, 1.0);
            let s0 = t * r;
            let s = s0 + (-s0).mul_add(d, t) * r;
            let z = s * s;
            const SERIES: &[$t] = &[$($coefficient),+];
            let mut tail = splat_in(token, SERIES[SERIES.len() - 1]);
            for &c in SERIES.iter().rev().skip(1) {
                tail = tail * z + splat_in(token, c);
            }
            let two_s = s + s;
            let ln_m = two_s + two_s * z * tail;
            let result = exponent * splat_in(token, $ln2_hi) + (ln_m + exponent * splat_in(token, $ln2_lo));
            // Special values: +inf stays, 0 gives -inf, negative and NaN give NaN.
            let result = x.simd_eq(splat_in(token, <$t>::INFINITY)).select(splat_in(token, <$t>::INFINITY), result);
            let result = x.simd_eq(splat_in(token, 0.0)).select(splat_in(token, <$t>::NEG_INFINITY), result);
            x.simd_ge(splat_in(token, 0.0)).select(result, splat_in(token, <$t>::NAN))
        }
    };
}

ln_impl!(
    ln_f64, f64, f64s, u64,
    mantissa_bits: 52,
    exponent_bias: 1023,
    subnormal_shift: 54,
    ln2_hi: f64::from_bits(0x3FE6_2E42_FEE0_0000),
    ln2_lo: f64::from_bits(0x3DEA_39EF_3579_3C76),
    // 1/3, 1/5, ..., 1/21: the next term, z^11 / 23 with z <= 0.0295, is below 1e-18.
    series: [
        1.0 / 3.0, 1.0 / 5.0, 1.0 / 7.0, 1.0 / 9.0, 1.0 / 11.0, 1.0 / 13.0, 1.0 / 15.0,
        1.0 / 17.0, 1.0 / 19.0, 1.0 / 21.0,
    ]
);

ln_impl!(
    ln_f32, f32, f32s, u32,
    mantissa_bits: 23,
    exponent_bias: 127,
    subnormal_shift: 24,
    ln2_hi: f32::from_bits(0x3F31_7200),
    ln2_lo: f32::from_bits(0x35BF_BE8E),
    // 1/3 ... 1/11: the next term, z^6 / 13 with z <= 0.0295, is below 1e-10.
    series: [1.0 / 3.0, 1.0 / 5.0, 1.0 / 7.0, 1.0 / 9.0, 1.0 / 11.0]
);

#[cfg(test)]
mod tests {
    use crate::lane::{Lane, SimdF32, SimdF64};
    use fearless_simd::{Level, Simd, dispatch};

    /// Arguments spanning the range: subnormals, values near 1 on both sides, powers of two
    /// either side of sqrt(2), large values, and the specials.
    fn arguments() -> Vec<f64> {
        let mut xs = vec![
            5e-324,
            1e-310,
            f64::MIN_POSITIVE,
            1e-200,
            1e-5,
            0.25,
            0.5,
            core::f64::consts::FRAC_1_SQRT_2,
            1.0 - 1e-12,
            1.0,
            1.0 + 1e-12,
            core::f64::consts::SQRT_2,
            1.5,
            2.0,
            3.0,
            10.0,
            1e300,
            f64::MAX,
        ];
        // A dense scan of the reduced interval and a geometric scan of the range.
        xs.extend((0..2000).map(|k| 0.5 + k as f64 / 1000.0));
        xs.extend((-300..300).map(|k| 1.37f64.powi(k)));
        xs
    }

    fn ulps_f64(a: f64, b: f64) -> f64 {
        ((a - b) / (b.abs() * f64::EPSILON).max(f64::MIN_POSITIVE)).abs()
    }

    fn check<S: Simd>(simd: S) {
        let xs = arguments();
        let lanes = <SimdF64<S> as Lane>::LANES;
        for chunk in xs.chunks(lanes) {
            let mut block = vec![1.0; lanes];
            block[..chunk.len()].copy_from_slice(chunk);
            let got = SimdF64::<S>::load(simd, &block).ln();
            for (k, &x) in chunk.iter().enumerate() {
                let want = x.ln();
                let err = if want == 0.0 {
                    got.lane(k).abs() / f64::EPSILON
                } else {
                    ulps_f64(got.lane(k), want)
                };
                assert!(
                    err <= 2.0,
                    "f64 ln({x:e}) = {} vs {want} ({err} ulp)",
                    got.lane(k)
                );
            }
        }
        let lanes32 = <SimdF32<S> as Lane>::LANES;
        let xs32: Vec<f32> = xs
            .iter()
            .map(|&x| x as f32)
            .filter(|&x| x > 0.0 && x.is_finite())
            .collect();
        for chunk in xs32.chunks(lanes32) {
            let mut block = vec![1.0f32; lanes32];
            block[..chunk.len()].copy_from_slice(chunk);
            let got = SimdF32::<S>::load(simd, &block).ln();
            for (k, &x) in chunk.iter().enumerate() {
                let want = (x as f64).ln();
                let err = (got.lane(k) as f64 - want).abs() / (want.abs().max(1e-30) * 6e-8);
                assert!(
                    err <= 3.0,
                    "f32 ln({x:e}) = {} vs {want} ({err} ulp)",
                    got.lane(k)
                );
            }
        }
        let specials = [0.0, -1.0, f64::NAN, f64::INFINITY, -0.0, f64::NEG_INFINITY];
        // Whole SIMD blocks: 4 lanes on AVX2 need two blocks for the six specials.
        let mut block = vec![1.0; specials.len().div_ceil(lanes) * lanes];
        block[..specials.len()].copy_from_slice(&specials);
        for start in (0..block.len()).step_by(lanes) {
            let got = SimdF64::<S>::load(simd, &block[start..]).ln();
            for k in 0..lanes.min(block.len() - start) {
                let x = block[start + k];
                let want = x.ln();
                let same = got.lane(k) == want || (got.lane(k).is_nan() && want.is_nan());
                assert!(same, "ln({x}) = {} vs {want}", got.lane(k));
            }
        }
        // ln_1p keeps its digits where x is tiny next to 1 and where 1 + x rounds.
        for x in [
            1e-300, 1e-17, -1e-17, 3e-9, -0.3, 0.7, 1e-3, -0.999_999, 5.0,
        ] {
            let got = SimdF64::<S>::splat(simd, x).ln_1p().lane(0);
            let err = ulps_f64(got, x.ln_1p());
            assert!(
                err <= 4.0,
                "ln_1p({x:e}) = {got} vs {} ({err} ulp)",
                x.ln_1p()
            );
        }
        assert_eq!(
            SimdF64::<S>::splat(simd, -1.0).ln_1p().lane(0),
            f64::NEG_INFINITY
        );
    }

    #[test]
    fn simd_ln_matches_std_within_two_ulp_on_this_machine() {
        let level = Level::new();
        dispatch!(level, simd => check(simd));
    }

    #[test]
    fn simd_ln_matches_std_at_the_baseline_level() {
        let level = Level::baseline();
        dispatch!(level, simd => check(simd));
    }
}
