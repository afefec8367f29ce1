//! The over-relaxation alpha: the non-trivial root of H(f + alpha (f^eq - f)) = H(f).
//!
//! Along the line f + alpha delta, delta = f^eq - f, H is convex, equal to H(f) at alpha = 0 and
//! (for an equilibrium of lower entropy) below it at alpha = 1; the other crossing lies in
//! (1, alpha_max], alpha_max = min over delta_i < 0 of -f_i / delta_i, where a population would
//! reach zero. The solve starts from the root of the series of H along the line in alpha (its
//! terms are moments of x_i = delta_i / f_i, no logarithm), which near equilibrium is certified by
//! the series' remainder bound and returned without evaluating H on the line. Otherwise H is
//! evaluated there: from the right of the root Newton-Raphson converges monotonically; from the
//! left one probe at the tangent's root brackets it (H convex); failing that, the bracket is
//! widened towards the positivity limit and narrowed by bisection. Newton-Raphson finishes inside
//! the bracket, any step leaving it replaced by bisection. Every outcome keeps the post-collision
//! populations positive; the ones that are not a converged root say so.

use lbm_core::{Lane, Real};

/// Tolerances and iteration limits of the alpha solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaSolver {
    /// Stop when the Newton step is below this fraction of alpha (the error left is about its
    /// square, Newton converging quadratically).
    pub alpha_tolerance: f64,
    /// Stop when |H(f + alpha delta) - H(f)| is below this times sum_i f_i.
    pub entropy_tolerance: f64,
    /// Bisection steps before Newton starts, if the bracket is wider than 0.1.
    pub bisection_steps: u32,
    /// Most iterations (bisection and Newton together) before giving up.
    pub max_iterations: u32,
}

impl Default for AlphaSolver {
    fn default() -> Self {
        Self {
            alpha_tolerance: 1e-7,
            entropy_tolerance: 1e-15,
            bisection_steps: 3,
            max_iterations: 60,
        }
    }
}

/// How an alpha was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AlphaStatus {
    /// A root of the entropy equality within tolerance.
    Converged,
    /// H does not decrease towards f^eq (H(f^eq) >= H(f)): alpha = 2 (BGK) or the positivity limit
    /// if that is smaller.
    NoDescent,
    /// H stays below H(f) up to the positivity limit (or f^eq is not positive and H has not grown
    /// there): alpha = alpha_max.
    PositivityLimited,
    /// The iteration limit was reached: alpha = the bracket end where H has not grown.
    Unconverged,
    /// Some population of f was not positive and finite, H is undefined: the solver returns
    /// alpha = 2 (BGK); the [`crate::Entropic`] operator instead relaxes such a node fully to
    /// f^eq (the positivity rule of Brownlee, Gorban & Levesley 2007).
    NonPositive,
}

/// The alpha found for one node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaOutcome {
    /// Over-relaxation parameter (2 is BGK).
    pub alpha: f64,
    /// Evaluations of H along the line (bracketing, bisection and Newton); 0 where the series
    /// certified the root.
    pub iterations: u32,
    /// Whether it is a converged root or which fallback gave it.
    pub status: AlphaStatus,
}

/// H(f + alpha delta) - H(f) along one node's relaxation line, with ln(f_i / w_i) computed once.
struct Line<'a> {
    f: &'a [f64],
    delta: &'a [f64],
    log_f: [f64; 27],
}

impl Line<'_> {
    /// The entropy change and its slope at `alpha`, one `ln_1p` per direction:
    /// ln((f + alpha delta) / w) = ln(f / w) + ln_1p(alpha delta / f).
    fn change_and_slope(&self, alpha: f64) -> (f64, f64) {
        let (mut change, mut slope) = (0.0, 0.0);
        for (i, (&fi, &di)) in self.f.iter().zip(self.delta).enumerate() {
            let step = alpha * di;
            let moved = fi + step;
            let log_ratio = (step / fi).ln_1p();
            // At the positivity limit moved = 0 and moved ln(moved) -> 0.
            if moved > 0.0 {
                change += moved * log_ratio;
            }
            change += step * self.log_f[i];
            slope += di * (self.log_f[i] + log_ratio + 1.0);
        }
        (change, slope)
    }

    fn change(&self, alpha: f64) -> f64 {
        self.change_and_slope(alpha).0
    }
}

impl AlphaSolver {
    /// Solves for alpha given the populations `f`, their equilibrium `feq` and the weights.
    ///
    /// g(alpha) = H(f + alpha delta) - H(f) is convex. When g(2) >= 0 the root lies in (1, 2] and
    /// Newton from 2 approaches it monotonically from the right, so no bisection is needed; when the
    /// root lies beyond 2 the bracket is widened up to the positivity limit, narrowed by bisection,
    /// and Newton steps that would leave it are replaced by bisection.
    pub fn solve(&self, f: &[f64], feq: &[f64], weights: &[f64]) -> AlphaOutcome {
        let fallback = |status, alpha| AlphaOutcome {
            alpha,
            iterations: 0,
            status,
        };
        if f.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
            return fallback(AlphaStatus::NonPositive, 2.0);
        }
        let mut delta = [0.0f64; 27];
        let delta = &mut delta[..f.len()];
        for ((d, &a), &b) in delta.iter_mut().zip(f).zip(feq) {
            *d = b - a;
        }
        let mut log_f = [0.0f64; 27];
        for ((l, &fi), &wi) in log_f.iter_mut().zip(f).zip(weights) {
            *l = (fi / wi).ln();
        }
        let line = Line { f, delta, log_f };
        let limit = f
            .iter()
            .zip(delta.iter())
            .filter(|&(_, &d)| d < 0.0)
            .map(|(&fi, &d)| -fi / d)
            .fold(f64::INFINITY, f64::min);
        if feq.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
            // A polynomial equilibrium at large velocity can be negative: H(f^eq) is undefined and
            // the line leaves the positive cone before alpha = 1. Stop at the positivity limit,
            // which keeps f + alpha beta delta > 0 for beta < 1.
            let alpha = limit.min(2.0);
            let status = if alpha.is_finite() && line.change(alpha) <= 0.0 {
                AlphaStatus::PositivityLimited
            } else {
                AlphaStatus::NoDescent
            };
            return fallback(status, if alpha.is_finite() { alpha } else { 2.0 });
        }
        let x_max = f
            .iter()
            .zip(delta.iter())
            .map(|(&fi, &di)| (di / fi).abs())
            .fold(0.0, f64::max);
        if x_max <= AT_EQUILIBRIUM {
            return at_equilibrium(limit);
        }
        let h_tol = self.entropy_tolerance * f.iter().sum::<f64>();
        // g(alpha) = alpha b + sum_i f_i (1 + alpha x_i) ln(1 + alpha x_i), x_i = delta_i / f_i,
        // b = g'(0) = sum_i delta_i ln(f_i / w_i) (sum_i delta_i = 0: moments are conserved).
        let b: f64 = delta.iter().zip(&line.log_f).map(|(d, l)| d * l).sum();
        // Fallbacks never cross the positivity limit: BGK's alpha = 2 is capped there.
        let bgk = 2.0f64.min(limit);
        if b >= 0.0 {
            return fallback(AlphaStatus::NoDescent, bgk);
        }
        // Bracket [lo, hi] with g(lo) < 0 <= g(hi).
        let mut lo = 1.0;
        let mut iterations = 0;
        let ceiling = limit.min(1e6);
        let mut moments = [0.0; SERIES_TERMS];
        for (&fi, &di) in f.iter().zip(delta.iter()) {
            let x = di / fi;
            let mut power = di * x;
            for m in moments.iter_mut() {
                *m += power;
                power *= x;
            }
        }
        // The series' constant term is g'(0) = b + sum_i delta_i: the mass defect of f^eq is
        // round-off, but times a large alpha it is not below the tolerance.
        let slope_at_0 = b + delta.iter().sum::<f64>();
        let mut hi = series_start(slope_at_0, &moments, ceiling);
        if series_bound(slope_at_0, &moments, hi, x_max) <= h_tol {
            return root_found(hi, 0, bgk);
        }
        let at_start = line.change_and_slope(hi);
        let mut newton_from_right = at_start.0 >= 0.0;
        let mut first = at_start;
        let mut right_lo = 0.0;
        if !newton_from_right {
            // The start's evaluation counts: every evaluation of g is an iteration.
            iterations += 1;
            lo = hi;
            match LeftStart::new(self, hi, at_start.0, at_start.1, ceiling, bgk, h_tol) {
                LeftStart::Done(outcome) => return outcome,
                LeftStart::Probe(probe) => {
                    let at_probe = line.change_and_slope(probe);
                    if LeftStart::brackets(at_probe.0, h_tol) {
                        right_lo = hi;
                        hi = probe;
                        first = at_probe;
                        newton_from_right = true;
                    } else {
                        iterations += 1;
                        lo = probe;
                        hi = probe;
                    }
                }
                LeftStart::Widen => {}
            }
        }
        if !newton_from_right {
            loop {
                lo = hi;
                if hi >= ceiling || iterations >= self.max_iterations {
                    let status = if hi >= limit {
                        AlphaStatus::PositivityLimited
                    } else {
                        AlphaStatus::Unconverged
                    };
                    return AlphaOutcome {
                        alpha: hi,
                        iterations,
                        status,
                    };
                }
                iterations += 1;
                // Small steps first: the start is usually just left of the root.
                hi = (hi + (hi - 1.0).max(0.05) * 0.25).min(ceiling);
                if line.change(hi) >= 0.0 {
                    break;
                }
            }
            for _ in 0..self.bisection_steps {
                if hi - lo <= 0.1 {
                    break;
                }
                iterations += 1;
                let mid = 0.5 * (lo + hi);
                if line.change(mid) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
        }
        // From the right, any point of (0, root) has g < 0 (g convex, g(0) = 0, g'(0) = b < 0), so
        // 0 is a valid left end unless a probe found a tighter one.
        let mut newton = if newton_from_right {
            Newton::new(right_lo, hi, hi, iterations, bgk, h_tol)
        } else {
            Newton::new(lo, hi, lo, iterations, bgk, h_tol)
        };
        // From the right the first Newton point is the start or the probe, whose g and g' are
        // known.
        let mut known = newton_from_right.then_some(first);
        loop {
            if let Some(outcome) = newton.exhausted(self) {
                return outcome;
            }
            let (value, slope) = known
                .take()
                .unwrap_or_else(|| line.change_and_slope(newton.alpha));
            if let Some(outcome) = newton.step(self, value, slope) {
                return outcome;
            }
        }
    }
}

/// Moments sum_i f_i x_i^k, k = 2 ..= SERIES_TERMS + 1, of the start's series.
pub(crate) const SERIES_TERMS: usize = 7;

/// Start of the Newton iteration on g: the root of the series of g / alpha in alpha,
///
/// g / alpha = b + sum_{k >= 2} (-1)^k alpha^(k-1) M_k / (k (k-1)),  M_k = sum_i f_i x_i^k,
///
/// ((1 + y) ln(1 + y) = y + sum_{k >= 2} (-1)^k y^k / (k (k-1)); b = g'(0) = sum_i delta_i
/// (ln(f_i / w_i) + 1), the mass defect sum_i delta_i = sum_i f_i x_i being round-off), truncated
/// after M_8 (`moments[k - 2]` = M_k). Three Newton steps on the truncation start from the root of
/// its first two terms' quadratic (the cubic truncation of g); the truncation error is
/// O((alpha x)^9), so near equilibrium the first evaluation of g already meets the tolerance. The
/// quadratic's root where a Newton step leaves (1, inf); 2 where that root is not real or not
/// above 1; at most `ceiling`. Lane-wise, so that the scalar and the batched solves share it.
/// Where the start lies left of g's root (g < 0) the caller probes further ([`LeftStart`]).
#[inline(always)]
pub(crate) fn series_start<V: Lane>(b: V, moments: &[V; SERIES_TERMS], ceiling: V) -> V {
    let token = b.token();
    let k = |x: f64| V::splat(token, V::Scalar::c(x));
    let (zero, one, two, infinity) = (k(0.0), k(1.0), k(2.0), k(f64::INFINITY));
    /// 1 where 1 < x < inf (NaN fails both), 0 elsewhere.
    #[inline(always)]
    fn above_one<V: Lane>(x: V, zero: V, one: V, infinity: V) -> V {
        one.lt_select(x, x.lt_select(infinity, one, zero), zero)
    }
    let a2 = moments[0] * V::Scalar::c(0.5);
    let a3 = moments[1] * V::Scalar::c(1.0 / 6.0);
    let disc = a2 * a2 + a3 * b * V::Scalar::c(4.0);
    let root = (a2 - disc.max(zero).sqrt()) / (a3 * V::Scalar::c(2.0));
    // A negligible cubic term leaves the linear root; a negative discriminant, no root.
    let quadratic = (a2 * V::Scalar::c(1e-12)).lt_select(a3.abs(), root, -b / a2);
    let quadratic = disc.lt_select(zero, k(f64::NAN), quadratic);
    let cubic_ok = above_one(quadratic, zero, one, infinity);
    let cubic = cubic_ok.lt_select(one, two, quadratic);
    let mut alpha = cubic;
    let mut stayed = one;
    for _ in 0..3 {
        let (p, dp) = truncated_series(b, moments, alpha);
        alpha -= p / dp;
        stayed = stayed.min(above_one(alpha, zero, one, infinity));
    }
    let start = stayed.lt_select(one, cubic, alpha);
    cubic_ok.lt_select(one, two, start).min(ceiling)
}

/// P(alpha) = b + sum_{k=2..=8} c_k alpha^(k-1), the truncated series of g / alpha, and P'(alpha);
/// c_k = (-1)^k M_k / (k (k - 1)).
#[inline(always)]
fn truncated_series<V: Lane>(b: V, moments: &[V; SERIES_TERMS], alpha: V) -> (V, V) {
    const SERIES: [f64; SERIES_TERMS] = [
        1.0 / 2.0,
        -1.0 / 6.0,
        1.0 / 12.0,
        -1.0 / 20.0,
        1.0 / 30.0,
        -1.0 / 42.0,
        1.0 / 56.0,
    ];
    let zero = V::splat(b.token(), V::Scalar::c(0.0));
    // value = sum_j c_(j+2) alpha^j: P = b + alpha value, P' = value + alpha value'.
    let (mut value, mut slope) = (zero, zero);
    for j in (0..SERIES_TERMS).rev() {
        slope = slope * alpha + value;
        value = value * alpha + moments[j] * V::Scalar::c(SERIES[j]);
    }
    (b + alpha * value, value + alpha * slope)
}

/// A bound on |g(alpha)| from the series alone: alpha (|P(alpha)| + R), with the truncation's
/// remainder R = sum_i f_i sum_{k >= 9} |alpha x_i|^k / (k (k - 1)) <= y alpha^8 M_8 / (72 (1 - y)),
/// y = alpha max_i |x_i| (each |alpha x_i|^9 <= y (alpha x_i)^8); infinite unless y < 1/2. Where it
/// is within the tolerance on g, the series' root is g's root to that tolerance and no logarithm
/// of the line is needed.
#[inline(always)]
pub(crate) fn series_bound<V: Lane>(b: V, moments: &[V; SERIES_TERMS], alpha: V, x_max: V) -> V {
    let token = b.token();
    let (one, half) = (
        V::splat(token, V::Scalar::c(1.0)),
        V::splat(token, V::Scalar::c(0.5)),
    );
    let (p, _) = truncated_series(b, moments, alpha);
    let y = alpha * x_max;
    let alpha2 = alpha * alpha;
    let alpha4 = alpha2 * alpha2;
    let remainder =
        y * alpha4 * alpha4 * moments[SERIES_TERMS - 1] / ((one - y) * V::Scalar::c(72.0));
    let bound = alpha * (p.abs() + remainder);
    y.lt_select(half, bound, V::splat(token, V::Scalar::c(f64::INFINITY)))
}

/// Largest max_i |f^eq_i - f_i| / f_i at which a node counts as at equilibrium: f^eq's round-off.
/// There delta is round-off, mostly of one sign (a mass defect), and H along the line has no
/// second crossing to find (the solve would run to its ceiling and scale the round-off by it).
pub(crate) const AT_EQUILIBRIUM: f64 = 1e-12;

/// The outcome at equilibrium: the root's limit there, alpha = 2 (below the positivity limit).
pub(crate) fn at_equilibrium(limit: f64) -> AlphaOutcome {
    AlphaOutcome {
        alpha: 2.0f64.min(limit),
        iterations: 0,
        status: AlphaStatus::Converged,
    }
}

/// A root of g within tolerance: converged, unless at or below 1, which means H(f^eq) >= H(f)
/// (no descent) and gives `bgk`.
pub(crate) fn root_found(root: f64, iterations: u32, bgk: f64) -> AlphaOutcome {
    if root <= 1.0 {
        AlphaOutcome {
            alpha: bgk,
            iterations,
            status: AlphaStatus::NoDescent,
        }
    } else {
        AlphaOutcome {
            alpha: root,
            iterations,
            status: AlphaStatus::Converged,
        }
    }
}

/// Where the start lies left of the root (g < 0), what its evaluation (the first iteration)
/// settles.
#[derive(Clone, Copy, Debug)]
pub(crate) enum LeftStart {
    /// Within tolerance already (the start or its Newton point).
    Done(AlphaOutcome),
    /// g rises there: by convexity the tangent's root lies at or right of the root; evaluate g at
    /// it, which brackets the root unless round-off or the ceiling say otherwise.
    Probe(f64),
    /// g falls there: the bracket is to be widened step by step.
    Widen,
}

impl LeftStart {
    /// From g and g' at the start, with Newton's tolerances.
    pub fn new(
        solver: &AlphaSolver,
        start: f64,
        value: f64,
        slope: f64,
        ceiling: f64,
        bgk: f64,
        h_tol: f64,
    ) -> Self {
        if value.abs() <= h_tol {
            return Self::Done(root_found(start, 1, bgk));
        }
        let probe = (start - value / slope).min(ceiling);
        // Only where g rises and the tangent leads right (a NaN fails both).
        let leads_right = slope > 0.0 && probe > start;
        if !leads_right {
            return Self::Widen;
        }
        // As in Newton: a step below the tolerance leaves an error of its square.
        if probe - start <= solver.alpha_tolerance * start && value.abs() <= 1e4 * h_tol {
            return Self::Done(root_found(probe, 1, bgk));
        }
        Self::Probe(probe)
    }

    /// Whether g at the probe closes the bracket [start, probe] (g within tolerance of >= 0).
    pub fn brackets(value_at_probe: f64, h_tol: f64) -> bool {
        value_at_probe >= -h_tol
    }
}

/// The safeguarded Newton-Raphson iteration on g inside the bracket [lo, hi], g(lo) < 0 <= g(hi),
/// one evaluation of g and g' per [`Newton::step`]; shared by the scalar and the lane-batched
/// solves, so that both take the same decisions.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Newton {
    lo: f64,
    hi: f64,
    /// Where g and g' are to be evaluated next.
    pub alpha: f64,
    iterations: u32,
    bgk: f64,
    h_tol: f64,
}

impl Newton {
    /// Inside the bracket [lo, hi], first evaluated at `alpha`, with `iterations` already spent;
    /// `bgk` is the fallback for no descent, `h_tol` the tolerance on g.
    pub fn new(lo: f64, hi: f64, alpha: f64, iterations: u32, bgk: f64, h_tol: f64) -> Self {
        Self {
            lo,
            hi,
            alpha,
            iterations,
            bgk,
            h_tol,
        }
    }

    /// The iteration limit is reached: the left end, where H has not grown.
    pub fn exhausted(&self, solver: &AlphaSolver) -> Option<AlphaOutcome> {
        (self.iterations >= solver.max_iterations).then_some(AlphaOutcome {
            alpha: self.lo,
            iterations: self.iterations,
            status: AlphaStatus::Unconverged,
        })
    }

    /// One iteration from g and g' at `self.alpha`: the outcome once converged, else moves
    /// `self.alpha` to the Newton point, or to the bracket's midpoint if that leaves the bracket.
    pub fn step(&mut self, solver: &AlphaSolver, value: f64, slope: f64) -> Option<AlphaOutcome> {
        self.iterations += 1;
        let alpha = self.alpha;
        // A root at or below 1 means H(f^eq) >= H(f) (no descent).
        let bgk = self.bgk;
        let done = |root: f64, iterations| Some(root_found(root, iterations, bgk));
        if value.abs() <= self.h_tol {
            return done(alpha, self.iterations);
        }
        if value < 0.0 {
            self.lo = alpha;
        } else {
            self.hi = alpha;
        }
        let newton = alpha - value / slope;
        let next = if newton > self.lo && newton < self.hi {
            newton
        } else {
            0.5 * (self.lo + self.hi)
        };
        // Newton converges quadratically: a step below the tolerance leaves an error of its
        // square, so the new point is accepted without another evaluation.
        // (Unless the slope is so small that a tiny step still leaves a visible H error.)
        if (next - alpha).abs() <= solver.alpha_tolerance * alpha && value.abs() <= 1e4 * self.h_tol
        {
            return done(next, self.iterations);
        }
        self.alpha = next;
        None
    }
}
