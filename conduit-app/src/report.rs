//! The result of a validation case or benchmark: one JSON object, or a short table.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::dispatch::{KernelArg, LatticeArg, OperatorArg, PrecisionArg, StreamingArg};

/// What every `conduit` subcommand reports (the `--json` contract: keys are never renamed).
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Case name, e.g. `"taylor-green"`.
    pub case: String,
    /// Lattice, e.g. `"d2q9"`.
    pub lattice: String,
    /// Collision operator, e.g. `"bgk"`.
    pub operator: String,
    /// Floating-point precision, `"f32"` or `"f64"`.
    pub precision: String,
    /// Resolution (cells along the characteristic length).
    pub n: usize,
    /// Time steps run (summed over all runs of a convergence study).
    pub steps: u64,
    /// Wall-clock seconds of the time stepping (setup and error evaluation excluded).
    pub wall_seconds: f64,
    /// Million lattice-node updates per second of the time stepping.
    pub mlups: f64,
    /// Whether the run stayed healthy (no NaN, positive density, Mach below the limit).
    pub stable: bool,
    /// Named error metrics, e.g. `l2_velocity`, `order`.
    pub error: BTreeMap<String, f64>,
    /// The reference the errors are measured against, cited.
    pub reference: String,
    /// Named tolerances, with the same keys as the metrics they bound.
    pub tolerance: BTreeMap<String, f64>,
    /// Whether every metric lies within its tolerance and the run was stable.
    pub passed: bool,
    /// Code path, `"scalar"` or `"simd"`.
    pub kernel: String,
    /// Instruction set the SIMD path dispatched to on this machine (e.g. `"avx512"`).
    pub simd_level: String,
    /// Worker threads.
    pub threads: usize,
    /// Streaming scheme, `"two-lattice"` or `"in-place"`.
    pub streaming: String,
    /// Case-specific details (per-resolution tables, health failure, parameters).
    pub details: serde_json::Value,
}

/// Where a report's numbers come from: the lattice, operator, precision and code path it ran,
/// the instruction set the SIMD path dispatched to and the worker threads. Built once, here.
#[derive(Clone, Debug, PartialEq)]
pub struct Provenance {
    /// Lattice name, e.g. `"d2q9"`.
    pub lattice: &'static str,
    /// Operator name, e.g. `"kbc"`.
    pub operator: String,
    /// Precision name, `"f32"` or `"f64"`.
    pub precision: &'static str,
    /// Code path, `"scalar"` or `"simd"`.
    pub kernel: &'static str,
    /// Instruction set of the SIMD path (`"none"` on the scalar path).
    pub simd_level: &'static str,
    /// Worker threads of the pool the report was computed in.
    pub threads: usize,
    /// Streaming scheme name.
    pub streaming: &'static str,
}

impl Provenance {
    /// The provenance of a run with these choices, in the current thread pool.
    pub fn new(
        lattice: LatticeArg,
        operator: OperatorArg,
        precision: PrecisionArg,
        kernel: KernelArg,
    ) -> Self {
        Self {
            lattice: lattice.name(),
            operator: operator.name().into(),
            precision: precision.name(),
            kernel: lbm_core::Kernel::from(kernel).name(),
            simd_level: match kernel {
                KernelArg::Simd => lbm_core::lane::simd_level_name(),
                KernelArg::Scalar => "none",
            },
            threads: rayon::current_num_threads(),
            streaming: lbm_core::Streaming::default().name(),
        }
    }

    /// The same provenance with `streaming` as the streaming scheme.
    pub fn with_streaming(mut self, streaming: StreamingArg) -> Self {
        self.streaming = lbm_core::Streaming::from(streaming).name();
        self
    }

    /// The conduit app's own runs: D2Q9, f64, SIMD path, with `operator` (a name, or a list of
    /// names for a study).
    pub fn conduit(operator: &str) -> Self {
        Self {
            operator: operator.into(),
            ..Self::new(
                LatticeArg::D2q9,
                OperatorArg::Bgk,
                PrecisionArg::F64,
                KernelArg::Simd,
            )
        }
    }
}

impl Report {
    /// Records where the numbers come from.
    pub fn stamp(&mut self, p: &Provenance) {
        self.lattice = p.lattice.into();
        self.operator = p.operator.clone();
        self.precision = p.precision.into();
        self.kernel = p.kernel.into();
        self.simd_level = p.simd_level.into();
        self.threads = p.threads;
        self.streaming = p.streaming.into();
    }

    /// The exit status of a run stopped by a signal (130 for SIGINT, 143 for SIGTERM), recorded
    /// as `details.interrupted`.
    pub fn interrupted_exit_code(&self) -> Option<u8> {
        match self.details.get("interrupted").and_then(|v| v.as_str()) {
            Some("SIGINT") => Some(130),
            Some("SIGTERM") => Some(143),
            _ => None,
        }
    }

    /// Sets `passed` from the tolerances: every tolerance key must name a metric that satisfies
    /// it. A key ending in `_min` is a lower bound on the metric without the suffix, `_max` an upper
    /// bound; any other key is an upper bound on the absolute value of the metric of the same name.
    pub fn judge(&mut self) {
        let within = |key: &str, bound: f64| -> bool {
            if let Some(metric) = key.strip_suffix("_min") {
                self.error.get(metric).is_some_and(|v| *v >= bound)
            } else if let Some(metric) = key.strip_suffix("_max") {
                self.error.get(metric).is_some_and(|v| *v <= bound)
            } else {
                self.error.get(key).is_some_and(|v| v.abs() <= bound)
            }
        };
        self.passed = self.stable && self.tolerance.iter().all(|(k, b)| within(k, *b));
    }

    /// A short human-readable table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!(
            "case {}  lattice {}  operator {}  precision {}  n {}  kernel {} ({})  threads {}\n",
            self.case,
            self.lattice,
            self.operator,
            self.precision,
            self.n,
            self.kernel,
            self.simd_level,
            self.threads
        ));
        s.push_str(&format!(
            "steps {}  wall {:.3} s  {:.1} MLUPS  stable {}\n",
            self.steps, self.wall_seconds, self.mlups, self.stable
        ));
        if !self.error.is_empty() {
            s.push_str(&format!(
                "{:<28} {:>14}  {:>14}\n",
                "metric", "value", "tolerance"
            ));
            for (k, v) in &self.error {
                let tol = self
                    .tolerance
                    .get(k)
                    .map(|t| format!("<= {t:.3e}"))
                    .or_else(|| {
                        let lo = self.tolerance.get(&format!("{k}_min"));
                        let hi = self.tolerance.get(&format!("{k}_max"));
                        match (lo, hi) {
                            (Some(lo), Some(hi)) => Some(format!("[{lo}, {hi}]")),
                            (Some(lo), None) => Some(format!(">= {lo}")),
                            (None, Some(hi)) => Some(format!("<= {hi}")),
                            _ => None,
                        }
                    })
                    .unwrap_or_default();
                s.push_str(&format!("{k:<28} {v:>14.6e}  {tol:>14}\n"));
            }
        }
        if let Some(rows) = self.details.get("runs").and_then(|r| r.as_array()) {
            s.push_str("per resolution:\n");
            for row in rows {
                s.push_str(&format!("  {row}\n"));
            }
        }
        if let Some(scaling) = self.details.get("scaling") {
            let column = |key: &str| -> Vec<f64> {
                scaling[key]
                    .as_array()
                    .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
                    .unwrap_or_default()
            };
            let (threads, mlups) = (column("threads"), column("mlups"));
            let (speedup, efficiency) = (column("speedup"), column("efficiency"));
            s.push_str(&format!(
                "scaling (medians of {} rounds):\n  threads      MLUPS  speedup  efficiency\n",
                scaling["rounds"]
            ));
            for k in 0..threads
                .len()
                .min(mlups.len())
                .min(speedup.len())
                .min(efficiency.len())
            {
                s.push_str(&format!(
                    "  {:>7} {:>10.1} {:>8.2} {:>11.2}\n",
                    threads[k], mlups[k], speedup[k], efficiency[k]
                ));
            }
        }
        if let Some(h) = self.details.get("health_failure") {
            s.push_str(&format!("health: {h}\n"));
        }
        s.push_str(&format!("reference: {}\n", self.reference));
        s.push_str(&format!("passed {}\n", self.passed));
        s
    }
}

/// Adds the observed order of the `(n, error)` series as metric `order`, bounded to [1.9, 2.1]:
/// the second order every scheme here should show.
pub fn expect_second_order(report: &mut Report, series: &[(usize, f64)]) {
    let (ns, errs): (Vec<usize>, Vec<f64>) = series.iter().copied().unzip();
    report
        .error
        .insert("order".into(), observed_order(&ns, &errs));
    report.tolerance.insert("order_min".into(), 1.9);
    report.tolerance.insert("order_max".into(), 2.1);
}

/// Least-squares slope of log(error) against log(n), negated: the observed order of convergence.
pub fn observed_order(ns: &[usize], errors: &[f64]) -> f64 {
    let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
    let m = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / m, ys.iter().sum::<f64>() / m);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    -sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_of_exact_power_law() {
        let ns = [16, 32, 64];
        let errs: Vec<f64> = ns.iter().map(|&n| 3.0 * (n as f64).powf(-2.0)).collect();
        assert!((observed_order(&ns, &errs) - 2.0).abs() < 1e-12);
    }
}
