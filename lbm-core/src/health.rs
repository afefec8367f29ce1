//! Run-time numerical health: NaN, non-positive density, too high a Mach number.

use rayon::prelude::*;

use crate::flags::CellFlags;
use crate::lane::Lane;
use crate::lattice::Lattice;
use crate::moments::density_momentum;
use crate::populations::Populations;
use crate::real::Real;
use crate::storage::Stored;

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

impl HealthError {
    /// Where and what, without the generic advice: "simulation unhealthy at step S, cell (x, y,
    /// z): local Mach number ... >= ...", for callers that know a better remedy.
    pub fn finding(&self) -> String {
        let [x, y, z] = self.cell;
        let what = match self.issue {
            HealthIssue::NotFinite => "a population is NaN or infinite".to_string(),
            HealthIssue::NonPositiveDensity { density } => format!("density {density:.4e} <= 0"),
            HealthIssue::Mach { mach, limit } => format!("local Mach number {mach:.3} >= {limit}"),
        };
        format!(
            "simulation unhealthy at step {}, cell ({x}, {y}, {z}): {what}",
            self.step
        )
    }
}

fn describe(e: &HealthError) -> String {
    format!(
        "{}; try a stabilised operator (TRT, or an entropic one if this is not already), a \
         larger relaxation time, a finer grid or a smaller lattice velocity",
        e.finding()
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
pub fn check<L: Lattice, T: Real, S: Stored<T>>(
    f: &Populations<L, T, S>,
    step: u64,
    mach_limit: f64,
) -> Result<HealthReport, HealthError> {
    check_where(f, step, mach_limit, |_, _, _| true)
}

/// Like [`check`], over the fluid cells of `flags` (solid cells hold boundary ghosts).
///
/// One scan per lattice, precision and storage, whatever holds the populations: callers that
/// pass their own closure to [`check_where`] compile the SIMD scan again for each closure type.
pub fn check_fluid<L: Lattice, T: Real, S: Stored<T>>(
    f: &Populations<L, T, S>,
    step: u64,
    mach_limit: f64,
    flags: &CellFlags,
) -> Result<HealthReport, HealthError> {
    check_where(f, step, mach_limit, |x, y, z| flags.is_fluid(x, y, z))
}

/// Like [`check`], over the cells where `include(x, y, z)` holds.
pub fn check_where<L: Lattice, T: Real, S: Stored<T>>(
    f: &Populations<L, T, S>,
    step: u64,
    mach_limit: f64,
    include: impl Fn(usize, usize, usize) -> bool + Sync,
) -> Result<HealthReport, HealthError> {
    let g = *f.grid();
    let lines: Vec<usize> = (0..g.lines()).filter(|&r| g.is_interior_line(r)).collect();
    let level = fearless_simd::Level::new();
    let per_line: Vec<Result<HealthReport, HealthError>> = lines
        .par_iter()
        .map(|&r| {
            // Row-wise moments first (contiguous, SIMD); only a line with a failing cell is
            // scanned again cell by cell, which names the first failure exactly.
            scan_line_rows(level, f, r, mach_limit, &include)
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

/// Extremes over the included cells of part of a line, in f64; `finite` is false if one of
/// their populations was not finite.
#[derive(Clone, Copy)]
struct Partial {
    min_rho: f64,
    max_rho: f64,
    max_ratio: f64,
    finite: bool,
}

impl Partial {
    const EMPTY: Self = Self {
        min_rho: f64::INFINITY,
        max_rho: f64::NEG_INFINITY,
        max_ratio: 0.0,
        finite: true,
    };

    fn merge(self, o: Self) -> Self {
        Self {
            min_rho: self.min_rho.min(o.min_rho),
            max_rho: self.max_rho.max(o.max_rho),
            max_ratio: self.max_ratio.max(o.max_ratio),
            finite: self.finite && o.finite,
        }
    }
}

/// Cells `k0..` of a line (its population rows `rows`) in blocks of `V::LANES`: lane-wise
/// density extremes, largest |j|^2 / rho^2, and a probe (the sum of rho + |j|^2) that is finite
/// only if every population was. A block holding an excluded cell goes cell by cell. Returns the
/// extremes and the first cell not done.
#[inline(always)]
fn scan_blocks<L: Lattice, T: Real, V: Lane<Scalar = T>>(
    token: V::Token,
    rows: &L::Pops<&[T]>,
    k0: usize,
    keep: &impl Fn(usize) -> bool,
) -> (Partial, usize) {
    let nx = rows[0].len();
    let lanes = V::LANES;
    let mut min_rho = V::splat(token, T::c(f64::INFINITY));
    let mut max_rho = V::splat(token, T::c(f64::NEG_INFINITY));
    let mut max_ratio = V::splat(token, T::zero());
    let mut probe = V::splat(token, T::zero());
    let mut out = Partial::EMPTY;
    let mut k = k0;
    while k + lanes <= nx {
        if (k..k + lanes).all(keep) {
            let pops: L::Pops<V> = L::pops_from_fn(|i| V::load(token, &rows[i][k..]));
            // The moments of `density_momentum`, as in the cell-by-cell scan.
            let (rho, j) = density_momentum::<L, V>(&pops);
            let m2 = j[0] * j[0] + j[1] * j[1] + j[2] * j[2];
            min_rho = min_rho.min(rho);
            max_rho = max_rho.max(rho);
            max_ratio = max_ratio.max(m2 / (rho * rho));
            probe = probe + rho + m2;
        } else {
            for x in (k..k + lanes).filter(|&x| keep(x)) {
                out = out.merge(scan_cell::<L, T>(rows, x));
            }
        }
        k += lanes;
    }
    for l in 0..lanes {
        out = out.merge(Partial {
            min_rho: min_rho.lane(l).f64(),
            max_rho: max_rho.lane(l).f64(),
            max_ratio: max_ratio.lane(l).f64(),
            finite: probe.lane(l).is_finite(),
        });
    }
    (out, k)
}

/// The extremes of cell `x` alone, the same arithmetic as one lane of [`scan_blocks`].
fn scan_cell<L: Lattice, T: Real>(rows: &L::Pops<&[T]>, x: usize) -> Partial {
    let pops: L::Pops<T> = L::pops_from_fn(|i| rows[i][x]);
    let (rho, j) = density_momentum::<L, T>(&pops);
    let m2 = j[0] * j[0] + j[1] * j[1] + j[2] * j[2];
    Partial {
        min_rho: rho.f64(),
        max_rho: rho.f64(),
        max_ratio: (m2 / (rho * rho)).f64(),
        finite: (rho + m2).is_finite(),
    }
}

/// The health of line `r` from its rows of populations (SIMD over cells), or `None` if some
/// included cell may fail: that line is then decided cell by cell.
fn scan_line_rows<L: Lattice, T: Real, S: Stored<T>>(
    level: fearless_simd::Level,
    f: &Populations<L, T, S>,
    r: usize,
    mach_limit: f64,
    include: &(impl Fn(usize, usize, usize) -> bool + Sync),
) -> Option<HealthReport> {
    let g = *f.grid();
    let (y, z) = g.line_coords(r);
    let nx = g.nx();
    let data = f.data();
    let stored = |i: usize| {
        let start = f.index(i, 1, r);
        &data[start..start + nx]
    };
    // Populations stored in less precision are decoded (a check is rare next to a step).
    let mut decoded = Vec::new();
    if !S::EXACT {
        decoded.resize(L::Q * nx, T::zero());
        for (i, chunk) in decoded.chunks_exact_mut(nx).enumerate() {
            S::decode_run(stored(i), T::c(L::W[i]), chunk);
        }
    }
    let rows: L::Pops<&[T]> = L::pops_from_fn(|i| match S::as_compute(stored(i)) {
        Some(values) => values,
        None => &decoded[i * nx..(i + 1) * nx],
    });
    let keep = |x: usize| include(x, y, z);
    let (blocks, next) = crate::dispatch::simd_or_scalar!(
        level,
        simd => scan_blocks::<L, T, T::Simd<_>>(simd, &rows, 0, &keep),
        scan_blocks::<L, T, T>((), &rows, 0, &keep)
    );
    let mut p = blocks;
    for x in (next..nx).filter(|&x| keep(x)) {
        p = p.merge(scan_cell::<L, T>(&rows, x));
    }
    // Squared Mach against a limit lowered by a few roundings of the ratio: a line that passes
    // here passes the exact cell-by-cell test, and one that may not is left to it.
    let cs = L::CS2.sqrt();
    let limit2 = (mach_limit * cs).powi(2) * (1.0 - (64.0 * T::EPSILON_F64).max(1e-12));
    let empty = p.min_rho == f64::INFINITY;
    if !p.finite || !(empty || p.min_rho > 0.0) || p.max_ratio >= limit2 || p.max_ratio.is_nan() {
        return None;
    }
    Some(HealthReport {
        min_density: p.min_rho,
        max_density: p.max_rho,
        max_mach: p.max_ratio.sqrt() / cs,
    })
}

/// The health of line `r` cell by cell, with the first failing cell and what failed.
fn scan_line_cells<L: Lattice, T: Real, S: Stored<T>>(
    f: &Populations<L, T, S>,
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
        // The finding alone: where and what, the message without its advice.
        let finding = err.finding();
        assert!(finding.contains("step 17") && finding.contains("(5, 4, 0)"));
        assert!(finding.contains("NaN") && !finding.contains("entropic"));
        assert!(msg.starts_with(&format!("{finding}; try ")));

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

    /// The SIMD row scan, with a ragged tail and excluded cells, against the cell-by-cell scan.
    fn simd_rows_match_cells<T: Real>() {
        let mut sim =
            Simulation::<D2Q9, T, _>::new(Grid::new_2d(37, 5).unwrap(), Bgk::new(0.8).unwrap());
        sim.populations_mut().fill_equilibrium(|x, y, _| {
            let s = ((x * 7 + y * 13) % 11) as f64;
            (
                T::c(1.0 + 1e-3 * s),
                [T::c(0.01 * s), T::c(-0.004 * s), T::zero()],
            )
        });
        let include = |x: usize, y: usize, _: usize| !(x + 2 * y).is_multiple_of(5);
        let f = sim.populations();
        let fast = check_where(f, 0, DEFAULT_MACH_LIMIT, include).unwrap();
        let g = *f.grid();
        let mut slow = HealthReport {
            min_density: f64::INFINITY,
            max_density: f64::NEG_INFINITY,
            max_mach: 0.0,
        };
        for r in (0..g.lines()).filter(|&r| g.is_interior_line(r)) {
            let rep = scan_line_cells(f, r, 0, DEFAULT_MACH_LIMIT, &include).unwrap();
            slow.min_density = slow.min_density.min(rep.min_density);
            slow.max_density = slow.max_density.max(rep.max_density);
            slow.max_mach = slow.max_mach.max(rep.max_mach);
        }
        assert_eq!(fast.min_density, slow.min_density);
        assert_eq!(fast.max_density, slow.max_density);
        let tol = 8.0 * T::EPSILON_F64 * slow.max_mach;
        assert!(
            (fast.max_mach - slow.max_mach).abs() <= tol,
            "{} vs {}",
            fast.max_mach,
            slow.max_mach
        );
        // A NaN in an excluded cell is ignored; in an included one it is found, exactly there.
        sim.populations_mut().set(2, 5, 0, 0, T::c(f64::NAN));
        assert!(check_where(sim.populations(), 0, DEFAULT_MACH_LIMIT, include).is_ok());
        sim.populations_mut().set(2, 33, 3, 0, T::c(f64::NAN));
        let err = check_where(sim.populations(), 0, DEFAULT_MACH_LIMIT, include).unwrap_err();
        assert_eq!((err.cell, err.issue), ([33, 3, 0], HealthIssue::NotFinite));
    }

    #[test]
    fn simd_row_scan_gives_the_cell_by_cell_answer_in_both_precisions() {
        simd_rows_match_cells::<f64>();
        simd_rows_match_cells::<f32>();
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
