//! The over-relaxation alpha: the non-trivial root of H(f + alpha (f^eq - f)) = H(f).
//!
//! Along the line f + alpha delta, delta = f^eq - f, H is convex, equal to H(f) at alpha = 0 and
//! (for an equilibrium of lower entropy) below it at alpha = 1; the other crossing lies in
//! (1, alpha_max], alpha_max = min over delta_i < 0 of -f_i / delta_i, where a population would
//! reach zero. The solve brackets that root, narrows the bracket by bisection, then finishes with
//! Newton-Raphson, any step leaving the bracket replaced by bisection. Every outcome keeps the
//! post-collision populations positive; the ones that are not a converged root say so.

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
    /// Bisection plus Newton iterations spent.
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
        // Start from the root of the cubic truncation b + alpha A2 - alpha^2 A3 = 0 of g / alpha
        // (A2 = sum f x^2 / 2, A3 = sum f x^3 / 6), accurate to O(x^2) near equilibrium, so that
        // Newton needs two or three steps; when it lies on the far side of the root (g < 0) the
        // bracket is widened to the right as below.
        let (mut a2, mut a3) = (0.0, 0.0);
        for (&fi, &di) in f.iter().zip(delta.iter()) {
            let x = di / fi;
            a2 += 0.5 * di * x;
            a3 += di * x * x / 6.0;
        }
        let quadratic = if a3.abs() > 1e-12 * a2 {
            let disc = a2 * a2 + 4.0 * a3 * b;
            (disc >= 0.0).then(|| (a2 - disc.sqrt()) / (2.0 * a3))
        } else {
            Some(-b / a2)
        };
        let start = quadratic
            .filter(|a| a.is_finite() && *a > 1.0)
            .unwrap_or(2.0)
            .min(ceiling);
        let mut hi = start;
        let newton_from_right = line.change(hi) >= 0.0;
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
        // 0 is a valid left end; a root at or below 1 means H(f^eq) >= H(f) (no descent).
        if newton_from_right {
            lo = 0.0;
        }
        let no_descent = |_root: f64, iterations| AlphaOutcome {
            alpha: bgk,
            iterations,
            status: AlphaStatus::NoDescent,
        };
        let mut alpha = if newton_from_right { hi } else { lo };
        while iterations < self.max_iterations {
            iterations += 1;
            let (value, slope) = line.change_and_slope(alpha);
            if value.abs() <= h_tol {
                if alpha <= 1.0 {
                    return no_descent(alpha, iterations);
                }
                return AlphaOutcome {
                    alpha,
                    iterations,
                    status: AlphaStatus::Converged,
                };
            }
            if value < 0.0 {
                lo = alpha;
            } else {
                hi = alpha;
            }
            let newton = alpha - value / slope;
            let next = if newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            // Newton converges quadratically: a step below the tolerance leaves an error of its
            // square, so the new point is accepted without another evaluation.
            // (Unless the slope is so small that a tiny step still leaves a visible H error.)
            if (next - alpha).abs() <= self.alpha_tolerance * alpha && value.abs() <= 1e4 * h_tol {
                if next <= 1.0 {
                    return no_descent(next, iterations);
                }
                return AlphaOutcome {
                    alpha: next,
                    iterations,
                    status: AlphaStatus::Converged,
                };
            }
            alpha = next;
        }
        AlphaOutcome {
            alpha: lo,
            iterations,
            status: AlphaStatus::Unconverged,
        }
    }
}
