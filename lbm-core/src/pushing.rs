//! The rows each line of cells owns in the pushing step of in-place streaming, handed out to
//! the lines in parallel.
//!
//! In the pushing step line r reads and writes row j of line r + c_j, for every direction j
//! ([`crate::stream`]). Those rows are disjoint between lines: row j of storage line l belongs
//! to line l - c_j alone. The borrow checker cannot see a disjointness that follows from
//! arithmetic, and the safe way round it, listing a mutable handle for every storage row and
//! taking each line's out of the list, cost 8-9 ms of a 50 ms step of D3Q19 at 128^3 (one
//! thread, listed in cache-sized batches or all at once alike; docs/performance.md, "Short
//! rows"). Here each line's rows are made from the buffer's address where the line runs.

use core::marker::PhantomData;

use rayon::prelude::*;

use crate::grid::Grid;
use crate::lattice::Lattice;
use crate::stream::MAX_Q;

/// The population buffer of one pushing step, borrowed whole, that hands each interior line its
/// rows once.
pub(crate) struct OwnedRows<'a, S> {
    base: *mut S,
    len: usize,
    stride: usize,
    _buffer: PhantomData<&'a mut [S]>,
}

// SAFETY: an `OwnedRows` is the exclusive borrow of a `[S]` (it holds `&'a mut [S]`'s pointer
// and lifetime), which may be sent and shared wherever `S` may be sent: through a shared
// `OwnedRows` the only access is `for_each_line`, which hands disjoint rows to the threads.
#[allow(unsafe_code)]
unsafe impl<S: Send> Send for OwnedRows<'_, S> {}
// SAFETY: as for `Send` above.
#[allow(unsafe_code)]
unsafe impl<S: Send> Sync for OwnedRows<'_, S> {}

impl<'a, S: Send> OwnedRows<'a, S> {
    /// Borrows `data`, lines of Q rows of `stride` values each, for one pushing step.
    pub(crate) fn new(data: &'a mut [S], stride: usize) -> Self {
        Self {
            base: data.as_mut_ptr(),
            len: data.len(),
            stride,
            _buffer: PhantomData,
        }
    }

    /// Storage row (its first value's index) that line `r` owns for direction `j`: row j of
    /// line r + c_j.
    #[inline(always)]
    fn row_start<L: Lattice>(&self, grid: &Grid, r: usize, j: usize) -> usize {
        let line = r as isize + grid.line_shift(L::C[j]);
        let line = usize::try_from(line).expect("an interior line's neighbours are storage lines");
        (line * L::Q + j) * self.stride
    }

    /// Calls `work(r, rows)` once for every interior line `r` of `grid`, in parallel (tasks of at
    /// least `min_lines` lines), with row j of line r + c_j in `rows[opp(j)]`.
    pub(crate) fn for_each_line<L, W>(self, grid: &Grid, min_lines: usize, work: W)
    where
        L: Lattice,
        W: Fn(usize, &mut [&mut [S]; MAX_Q]) + Sync + Send,
    {
        assert_eq!(
            self.len,
            grid.lines() * L::Q * self.stride,
            "a buffer of the grid's lines of Q rows"
        );
        (0..grid.lines())
            .into_par_iter()
            .with_min_len(min_lines)
            .filter(|&r| grid.is_interior_line(r))
            .for_each(|r| {
                let mut rows: [&mut [S]; MAX_Q] = Default::default();
                for j in 0..L::Q {
                    let start = self.row_start::<L>(grid, r, j);
                    assert!(start + self.stride <= self.len, "row inside the buffer");
                    #[allow(unsafe_code)]
                    // SAFETY: the row lies inside the borrowed buffer (asserted) and is handed out
                    // once in the whole step: `r` visits every line once, and row j of line l goes
                    // only to line l - c_j (for fixed j, r -> r + c_j is one-to-one; the Q rows
                    // of one line differ in j), so no two live `&mut` rows overlap. Each lives
                    // at most for the borrow `'a` of the buffer that `self` holds.
                    let row = unsafe {
                        core::slice::from_raw_parts_mut(self.base.add(start), self.stride)
                    };
                    rows[L::OPPOSITE[j]] = row;
                }
                work(r, &mut rows);
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::{D2Q9, D3Q19, D3Q27};
    use proptest::prelude::*;

    /// Every row every interior line is handed, as (start index), for the disjointness check.
    fn handed_rows<L: Lattice>(grid: &Grid, stride: usize) -> Vec<usize> {
        let mut data = vec![0u8; grid.lines() * L::Q * stride];
        let rows = OwnedRows::new(&mut data, stride);
        (0..grid.lines())
            .filter(|&r| grid.is_interior_line(r))
            .flat_map(|r| (0..L::Q).map(move |j| (r, j)))
            .map(|(r, j)| rows.row_start::<L>(grid, r, j))
            .collect()
    }

    fn disjoint_and_inside<L: Lattice>(grid: &Grid, stride: usize) {
        let mut starts = handed_rows::<L>(grid, stride);
        let handed = starts.len();
        starts.sort_unstable();
        starts.dedup();
        assert_eq!(starts.len(), handed, "no row handed to two lines");
        assert!(
            starts
                .iter()
                .all(|&s| s + stride <= grid.lines() * L::Q * stride)
        );
    }

    proptest! {
        #[test]
        fn each_row_goes_to_one_line_in_2d(nx in 1usize..9, ny in 1usize..9) {
            disjoint_and_inside::<D2Q9>(&Grid::new_2d(nx, ny).unwrap(), nx + 2);
        }

        #[test]
        fn each_row_goes_to_one_line_in_3d(nx in 1usize..6, ny in 1usize..6, nz in 1usize..6) {
            let grid = Grid::new_3d(nx, ny, nz).unwrap();
            disjoint_and_inside::<D3Q19>(&grid, nx + 2);
            disjoint_and_inside::<D3Q27>(&grid, nx + 2);
        }
    }

    #[test]
    fn every_interior_line_gets_its_neighbours_rows_in_the_opposite_slots() {
        let grid = Grid::new_3d(3, 4, 2).unwrap();
        let stride = 5;
        let mut data: Vec<usize> = (0..grid.lines() * D3Q19::Q * stride).collect();
        let seen = std::sync::Mutex::new(Vec::new());
        OwnedRows::new(&mut data, stride).for_each_line::<D3Q19, _>(&grid, 1, |r, rows| {
            for j in 0..D3Q19::Q {
                let line = (r as isize + grid.line_shift(D3Q19::C[j])) as usize;
                assert_eq!(rows[D3Q19::OPPOSITE[j]][0], (line * D3Q19::Q + j) * stride);
                assert_eq!(rows[D3Q19::OPPOSITE[j]].len(), stride);
            }
            seen.lock().unwrap().push(r);
        });
        let mut seen = seen.into_inner().unwrap();
        seen.sort_unstable();
        let interior: Vec<usize> = (0..grid.lines())
            .filter(|&r| grid.is_interior_line(r))
            .collect();
        assert_eq!(seen, interior, "each interior line once");
    }
}
