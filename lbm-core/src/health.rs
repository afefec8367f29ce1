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
    let per_line: Vec<Result<HealthReport, HealthError>> = lines
        .par_iter()
        .map(|&r| {
            // Row-wise moments first (contiguous, vectorisable); only a line with a failing cell
            // is scanned again cell by cell, which names the first failure exactly.
            scan_line_rows(f, r, mach_limit, &include)
                .ok_or(())
                .or_else(|()| scan_line_cells(f, r, step, mach_limit, &include))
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

/// The health of line `r` from its rows of populations, or `None` if some included cell fails.
fn scan_line_rows<L: Lattice, T: Real>(
    f: &Populations<L, T>,
    r: usize,
    mach_limit: f64,
    include: &(impl Fn(usize, usize, usize) -> bool + Sync),
) -> Option<HealthReport> {
    let g = *f.grid();
    let (y, z) = g.line_coords(r);
    let nx = g.nx();
    let data = f.data();
    let cs = L::CS2.sqrt();
    let mut rep = HealthReport {
        min_density: f64::INFINITY,
        max_density: f64::NEG_INFINITY,
        max_mach: 0.0,
    };
    // Chunks of cells on the stack: no allocation, and the sums stay in cache.
    const CHUNK: usize = 64;
    for x0 in (0..nx).step_by(CHUNK) {
        let n = CHUNK.min(nx - x0);
        let mut rho = [T::zero(); CHUNK];
        let mut j = [[T::zero(); CHUNK]; 3];
        // The same order of additions as `density_momentum`, so the figures are identical.
        let mut started = [false; 3];
        for i in 0..L::Q {
            let start = f.index(i, 1 + x0, r);
            let row = &data[start..start + n];
            if i == 0 {
                rho[..n].copy_from_slice(row);
            } else {
                rho[..n].iter_mut().zip(row).for_each(|(s, &v)| *s += v);
            }
            for (a, ja) in j.iter_mut().enumerate().take(L::D) {
                let ja = &mut ja[..n];
                match (L::C[i][a], started[a]) {
                    (1, false) => ja.copy_from_slice(row),
                    (1, true) => ja.iter_mut().zip(row).for_each(|(s, &v)| *s += v),
                    (-1, false) => ja.iter_mut().zip(row).for_each(|(s, &v)| *s = -v),
                    (-1, true) => ja.iter_mut().zip(row).for_each(|(s, &v)| *s -= v),
                    _ => continue,
                }
                started[a] = true;
            }
        }
        // Branch-free over the chunk (squared Mach, no square root per cell); a line that may
        // fail is left to the cell-by-cell scan, which decides exactly.
        let limit2 = (mach_limit * cs).powi(2) * (1.0 - 1e-12);
        let mut bad = false;
        let mut max_ratio = 0.0f64;
        for k in 0..n {
            if !include(x0 + k, y, z) {
                continue;
            }
            let density = rho[k].f64();
            let m2 = j[0][k].f64().powi(2) + j[1][k].f64().powi(2) + j[2][k].f64().powi(2);
            let ok = density > 0.0
                && density.is_finite()
                && m2.is_finite()
                && m2 < limit2 * density * density;
            bad |= !ok;
            rep.min_density = rep.min_density.min(density);
            rep.max_density = rep.max_density.max(density);
            max_ratio = max_ratio.max(m2 / (density * density));
        }
        if bad {
            return None;
        }
        rep.max_mach = rep.max_mach.max(max_ratio.sqrt() / cs);
    }
    Some(rep)
}

/// The health of line `r` cell by cell, with the first failing cell and what failed.
fn scan_line_cells<L: Lattice, T: Real>(
    f: &Populations<L, T>,
    r: usize,
    step: u64,
    mach_limit: f64,
    include: &(impl Fn(usize, usize, usize) -> bool + Sync),
) -> Result<HealthReport, HealthError> {
    let g = *f.grid();
    let cs = L::CS2.sqrt();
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

    #[test]
    fn rows_wider_than_a_chunk_give_the_cell_by_cell_answer() {
        // 150 cells per line: three chunks of the row scan, the last one partial.
        let mut sim =
            Simulation::<D2Q9, f64, _>::new(Grid::new_2d(150, 3).unwrap(), Bgk::new(0.8).unwrap());
        sim.populations_mut()
            .fill_equilibrium(|x, y, _| (1.0 + 1e-3 * y as f64, [1e-3 * x as f64, 0.0, 0.0]));
        let rep = check(sim.populations(), 0, DEFAULT_MACH_LIMIT).unwrap();
        let want = 1e-3 * 149.0 / 1.0 / (1.0f64 / 3.0).sqrt();
        assert!(
            (rep.max_mach - want).abs() < 1e-12,
            "{} vs {want}",
            rep.max_mach
        );
        assert!((rep.max_density - 1.002).abs() < 1e-12);
        sim.populations_mut().set(0, 130, 1, 0, -5.0);
        let err = check(sim.populations(), 3, DEFAULT_MACH_LIMIT).unwrap_err();
        assert_eq!(err.cell, [130, 1, 0]);
        assert!(matches!(err.issue, HealthIssue::NonPositiveDensity { .. }));
    }
}
