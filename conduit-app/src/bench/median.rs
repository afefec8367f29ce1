//! The median of a sample and a distribution-free confidence interval for it.
//!
//! The interval is the pair of order statistics [x_(k), x_(n+1-k)], which covers the population
//! median with probability 1 - 2 P(B <= k - 1), B ~ Binomial(n, 1/2), whatever the distribution
//! (Conover, *Practical Nonparametric Statistics*, 3rd ed., 1999, section 3.2). Run-to-run timings
//! on a shared machine have heavy tails, so this is safer than a mean with a normal interval.

/// A sample's median with a confidence interval for the population median.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MedianInterval {
    /// Sample median.
    pub median: f64,
    /// Lower end of the interval.
    pub low: f64,
    /// Upper end of the interval.
    pub high: f64,
    /// Coverage the order statistics guarantee (at least the level asked for).
    pub coverage: f64,
}

/// The median of `values` and the narrowest order-statistic interval with coverage at least
/// `level`; `None` when the sample is too small for that level (or empty, or holds a NaN).
pub fn median_interval(values: &[f64], level: f64) -> Option<MedianInterval> {
    let sorted = sorted(values)?;
    let n = sorted.len();
    let median = median_of_sorted(&sorted);
    // The largest k (1-based) whose interval still has the coverage asked for.
    let mut best = None;
    for k in 1..=n / 2 {
        let coverage = 1.0 - 2.0 * binomial_half_cdf(n, k - 1);
        if coverage + 1e-12 < level {
            break;
        }
        best = Some((k, coverage));
    }
    let (k, coverage) = best?;
    Some(MedianInterval {
        median,
        low: sorted[k - 1],
        high: sorted[n - k],
        coverage,
    })
}

/// The median of `values`; `None` when empty or holding a NaN.
pub fn median(values: &[f64]) -> Option<f64> {
    sorted(values).map(|s| median_of_sorted(&s))
}

fn sorted(values: &[f64]) -> Option<Vec<f64>> {
    if values.is_empty() || values.iter().any(|v| v.is_nan()) {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    Some(sorted)
}

fn median_of_sorted(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// P(B <= m) for B ~ Binomial(n, 1/2).
fn binomial_half_cdf(n: usize, m: usize) -> f64 {
    let mut term = 0.5f64.powi(n as i32);
    let mut sum = term;
    for j in 1..=m.min(n) {
        term *= (n + 1 - j) as f64 / j as f64;
        sum += term;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomial_cdf_matches_exact_sums() {
        // P(B <= 5), n = 20: (1 + 20 + 190 + 1140 + 4845 + 15504) / 2^20.
        let exact = 21700.0 / 1_048_576.0;
        assert!((binomial_half_cdf(20, 5) - exact).abs() < 1e-15);
        assert!((binomial_half_cdf(7, 7) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn twenty_values_give_the_sixth_and_fifteenth() {
        // n = 20 at 90%: k = 6 (coverage 1 - 2 * 21700 / 2^20 = 0.9586); k = 7 covers only 0.885.
        let values: Vec<f64> = (1..=20).rev().map(f64::from).collect();
        let m = median_interval(&values, 0.9).unwrap();
        assert_eq!((m.median, m.low, m.high), (10.5, 6.0, 15.0));
        assert!((m.coverage - (1.0 - 2.0 * 21700.0 / 1_048_576.0)).abs() < 1e-12);
    }

    #[test]
    fn too_few_values_have_no_interval() {
        // Four values: even [min, max] covers only 1 - 2/16 = 0.875.
        assert_eq!(median_interval(&[1.0, 2.0, 3.0, 4.0], 0.9), None);
        assert!(median_interval(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.9).is_some());
        assert_eq!(median_interval(&[], 0.9), None);
        assert_eq!(median_interval(&[1.0, f64::NAN, 2.0, 3.0, 4.0], 0.9), None);
        assert_eq!(median(&[3.0]), Some(3.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }
}
