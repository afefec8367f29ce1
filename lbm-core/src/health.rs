//! Run-time numerical health: NaN, non-positive density, too high a Mach number.

use rayon::prelude::*;

use crate::lattice::Lattice;
use crate::moments::density_momentum;
use crate::populations::Populations;
use crate::real::Real;

/// What went wrong in a cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HealthIssue {
    /// A population is NaN or infinite.
    NotFinite,
    /// The density is zero or negative.
    NonPositiveDensity {
        /// The density found.
        density: f64,
    },
    /// The local Mach number |u| / cs reached the limit.
    Mach {
        /// The Mach number found.
        mach: f64,
        /// The limit checked against.
        limit: f64,
    },
}

/// An unhealthy cell: where and when, and what was found.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("{}", describe(self))]
pub struct HealthError {
    /// Time step at which the check ran.
    pub step: u64,
    /// Interior cell coordinates (x, y, z).
    pub cell: [usize; 3],
    /// The problem found.
    pub issue: HealthIssue,
}

fn describe(e: &HealthError) -> String {
    let [x, y, z] = e.cell;
    let what = match e.issue {
        HealthIssue::NotFinite => "a population is NaN or infinite".to_string(),
        HealthIssue::NonPositiveDensity { density } => format!("density {density:.4e} <= 0"),
        HealthIssue::Mach { mach, limit } => format!("local Mach number {mach:.3} >= {limit}"),
    };
    format!(
        "simulation unhealthy at step {}, cell ({x}, {y}, {z}): {what}; try the entropic operator, \
         a larger relaxation time, a finer grid or a smaller lattice velocity",
        e.step
    )
}

/// Extremes found by a healthy check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HealthReport {
    /// Smallest density.
    pub min_density: f64,
    /// Largest density.
    pub max_density: f64,
    /// Largest local Mach number |u| / cs.
    pub max_mach: f64,
}

/// Default Mach limit of the run-time check (the lattice Mach number must stay well below 1).
pub const DEFAULT_MACH_LIMIT: f64 = 0.5;

/// Scans every interior cell; returns the first unhealthy cell in storage order, or the extremes.
pub fn check<L: Lattice, T: Real>(
    f: &Populations<L, T>,
    step: u64,
    mach_limit: f64,
) -> Result<HealthReport, HealthError> {
    check_where(f, step, mach_limit, |_, _, _| true)
}

/// Like [`check`], over the cells where `include(x, y, z)` holds.
pub fn check_where<L: Lattice, T: Real>(
    f: &Populations<L, T>,
    step: u64,
    mach_limit: f64,
    include: impl Fn(usize, usize, usize) -> bool + Sync,
) -> Result<HealthReport, HealthError> {
    let g = *f.grid();
    let lines: Vec<usize> = (0..g.lines()).filter(|&r| g.is_interior_line(r)).collect();
    let cs = L::CS2.sqrt();
    let per_line: Vec<Result<HealthReport, HealthError>> = lines
        .par_iter()
        .map(|&r| {
            let (y, z) = g.line_coords(r);
            let mut rep = HealthReport {
                min_density: f64::INFINITY,
                max_density: f64::NEG_INFINITY,
                max_mach: 0.0,
            };
            for x in 0..g.nx() {
                if !include(x, y, z) {
                    continue;
                }
                let cell = f.cell(x, y, z);
                let fail = |issue| HealthError {
                    step,
                    cell: [x, y, z],
                    issue,
                };
                if cell.as_ref().iter().any(|v| !v.is_finite()) {
                    return Err(fail(HealthIssue::NotFinite));
                }
                let (rho, j) = density_momentum::<L, T>(&cell);
                let rho = rho.f64();
                if rho <= 0.0 {
                    return Err(fail(HealthIssue::NonPositiveDensity { density: rho }));
                }
                let speed = (j.iter().map(|c| c.f64() * c.f64()).sum::<f64>()).sqrt() / rho;
                let mach = speed / cs;
                if mach >= mach_limit {
                    return Err(fail(HealthIssue::Mach {
                        mach,
                        limit: mach_limit,
                    }));
                }
                rep.min_density = rep.min_density.min(rho);
                rep.max_density = rep.max_density.max(rho);
                rep.max_mach = rep.max_mach.max(mach);
            }
            Ok(rep)
        })
        .collect();
    let mut total = HealthReport {
        min_density: f64::INFINITY,
        max_density: f64::NEG_INFINITY,
        max_mach: 0.0,
    };
    for rep in per_line {
        let rep = rep?;
        total.min_density = total.min_density.min(rep.min_density);
        total.max_density = total.max_density.max(rep.max_density);
        total.max_mach = total.max_mach.max(rep.max_mach);
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Bgk, D2Q9, Grid, Simulation};

    #[test]
    fn healthy_state_reports_extremes() {
        let mut sim =
            Simulation::<D2Q9, f64, _>::new(Grid::new_2d(8, 6).unwrap(), Bgk::new(0.8).unwrap());
        sim.populations_mut()
            .fill_equilibrium(|x, _, _| (1.0 + 0.01 * x as f64, [0.05, 0.0, 0.0]));
        let rep = check(sim.populations(), 0, DEFAULT_MACH_LIMIT).unwrap();
        assert!((rep.min_density - 1.0).abs() < 1e-12);
        assert!((rep.max_density - 1.07).abs() < 1e-12);
        assert!(rep.max_mach > 0.05 * 3f64.sqrt() * 0.9);
    }

    #[test]
    fn reports_the_first_bad_cell_and_the_step() {
        let mut sim =
            Simulation::<D2Q9, f64, _>::new(Grid::new_2d(8, 6).unwrap(), Bgk::new(0.8).unwrap());
        sim.populations_mut().set(3, 5, 4, 0, f64::NAN);
        sim.populations_mut().set(3, 6, 4, 0, f64::NAN);
        let err = check(sim.populations(), 17, DEFAULT_MACH_LIMIT).unwrap_err();
        assert_eq!(err.cell, [5, 4, 0]);
        assert_eq!(err.step, 17);
        assert_eq!(err.issue, HealthIssue::NotFinite);
        let msg = err.to_string();
        assert!(msg.contains("step 17") && msg.contains("(5, 4, 0)") && msg.contains("entropic"));

        let mut sim =
            Simulation::<D2Q9, f64, _>::new(Grid::new_2d(4, 4).unwrap(), Bgk::new(0.8).unwrap());
        for i in 0..9 {
            sim.populations_mut().set(i, 1, 2, 0, -0.1);
        }
        let err = sim.health(DEFAULT_MACH_LIMIT).unwrap_err();
        assert!(matches!(err.issue, HealthIssue::NonPositiveDensity { .. }));
        assert_eq!(err.cell, [1, 2, 0]);

        let mut sim =
            Simulation::<D2Q9, f64, _>::new(Grid::new_2d(4, 4).unwrap(), Bgk::new(0.8).unwrap());
        sim.populations_mut()
            .fill_equilibrium(|_, _, _| (1.0, [0.4, 0.0, 0.0]));
        let err = sim.health(DEFAULT_MACH_LIMIT).unwrap_err();
        assert!(matches!(err.issue, HealthIssue::Mach { .. }));
    }
}
