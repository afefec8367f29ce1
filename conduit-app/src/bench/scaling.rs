//! `bench --scaling`: the same box on 1, 2, 4, ... threads up to the command's own, in
//! alternating rounds, so that every thread count sees the same machine state; medians.

use anyhow::{Context, Result};
use serde_json::{Value, json};

use super::median::median;

/// Rounds of a scaling measurement: each round runs every thread count once.
pub const ROUNDS: usize = 3;

/// The thread counts a measurement up to `threads` visits: 1, the powers of two below
/// `threads`, and `threads` itself.
pub fn thread_counts(threads: usize) -> Vec<usize> {
    let mut counts: Vec<usize> = std::iter::successors(Some(1usize), |&t| t.checked_mul(2))
        .take_while(|&t| t < threads)
        .collect();
    counts.push(threads.max(1));
    counts.dedup();
    counts
}

/// One thread count's runs (MLUPS, in round order).
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Worker threads.
    pub threads: usize,
    /// MLUPS of each round.
    pub mlups: Vec<f64>,
}

/// Runs `bench` (returning MLUPS) on every thread count up to `threads`, each in a pool of its
/// own, [`ROUNDS`] rounds alternating the counts.
pub fn measure(
    threads: usize,
    mut bench: impl FnMut() -> Result<f64> + Send,
) -> Result<Vec<Point>> {
    let counts = thread_counts(threads);
    let pools = counts
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .with_context(|| format!("--scaling: cannot start {t} worker threads"))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut points: Vec<Point> = counts
        .iter()
        .map(|&threads| Point {
            threads,
            mlups: Vec::new(),
        })
        .collect();
    for _ in 0..ROUNDS {
        for (point, pool) in points.iter_mut().zip(&pools) {
            point.mlups.push(pool.install(&mut bench)?);
        }
    }
    Ok(points)
}

/// `details.scaling` of the report: per thread count the median MLUPS, the speedup over one
/// thread and the parallel efficiency (speedup / threads), with every round's MLUPS.
pub fn details(points: &[Point]) -> Value {
    let medians: Vec<f64> = points
        .iter()
        .map(|p| median(&p.mlups).unwrap_or(f64::NAN))
        .collect();
    let one = medians.first().copied().unwrap_or(f64::NAN);
    let speedup: Vec<f64> = medians.iter().map(|m| m / one).collect();
    json!({
        "rounds": ROUNDS,
        "threads": points.iter().map(|p| p.threads).collect::<Vec<_>>(),
        "mlups": medians,
        "speedup": speedup,
        "efficiency": speedup
            .iter()
            .zip(points)
            .map(|(s, p)| s / p.threads as f64)
            .collect::<Vec<_>>(),
        "runs": points.iter().map(|p| p.mlups.clone()).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_double_up_to_the_pool() {
        assert_eq!(thread_counts(1), [1]);
        assert_eq!(thread_counts(2), [1, 2]);
        assert_eq!(thread_counts(6), [1, 2, 4, 6]);
        assert_eq!(thread_counts(8), [1, 2, 4, 8]);
    }

    #[test]
    fn each_count_runs_in_its_own_pool_every_round() {
        let points = measure(2, || Ok(rayon::current_num_threads() as f64)).unwrap();
        assert_eq!(
            points,
            [
                Point {
                    threads: 1,
                    mlups: vec![1.0; ROUNDS]
                },
                Point {
                    threads: 2,
                    mlups: vec![2.0; ROUNDS]
                },
            ]
        );
        let d = details(&points);
        assert_eq!(d["speedup"], json!([1.0, 2.0]));
        assert_eq!(d["efficiency"], json!([1.0, 1.0]));
        assert_eq!(d["threads"], json!([1, 2]));
    }

    #[test]
    fn a_failing_run_is_reported() {
        let err = measure(2, || anyhow::bail!("the box went unstable")).unwrap_err();
        assert!(err.to_string().contains("unstable"));
    }
}
