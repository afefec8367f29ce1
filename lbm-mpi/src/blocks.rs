//! Block decomposition of a grid along one or more axes, one block per rank.

use core::ops::Range;

use lbm_core::{Grid, Lattice, Populations, Real, Stored};

use crate::transport::Transport;

/// Why a decomposition was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecompositionError {
    /// More ranks than layers along the cut axis.
    #[error(
        "ranks = {ranks} is out of range: 1 to {layers} (each rank needs at least one of the {layers} layers along axis {axis})"
    )]
    TooManyRanks {
        /// Ranks asked for.
        ranks: usize,
        /// Layers along the axis.
        layers: usize,
        /// The cut axis.
        axis: usize,
    },
    /// An axis that the domain cannot be cut across.
    #[error("axis = {axis} is out of range: 0 to {max} (x, y, or z in 3D)")]
    Axis {
        /// Axis asked for.
        axis: usize,
        /// The largest allowed.
        max: usize,
    },
    /// Zero ranks.
    #[error("ranks = 0 is out of range: at least 1")]
    NoRanks,
    /// A rank count that no counts along the axes give, each within its axis's layers (a prime
    /// larger than every extent, say); the nearest counts that do are named.
    #[error(
        "ranks = {ranks} cannot cut the {extents} grid into blocks of at least one cell (the counts along the axes multiply to the rank count, each at most its axis's cells); nearest that can: {nearest}"
    )]
    NoBlocks {
        /// Ranks asked for.
        ranks: usize,
        /// The grid's cells along each axis, as `nx x ny (x nz)`.
        extents: String,
        /// The nearest rank counts below and above that can, as `a or b` (or `a`).
        nearest: String,
    },
    /// A side whose rule depends on the coordinate along the cut (an inlet profile across it),
    /// or that writes halo values by location rather than by the node that pulls them.
    #[error(
        "the {face} side ({side}) is not supported across a cut along axis {axis}: sides normal to another axis must be periodic or walls"
    )]
    Side {
        /// The face, as named in `lbm_boundaries::Face`.
        face: String,
        /// The side's rule.
        side: String,
        /// The cut axis.
        axis: usize,
    },
    /// A transport of another size than the slabs.
    #[error("the transport has {transport} ranks where the domain is cut into {slabs} blocks")]
    Ranks {
        /// Ranks of the transport.
        transport: usize,
        /// Blocks of the decomposition.
        slabs: usize,
    },
    /// Two subdomains whose halo data do not fit (different cross-sections or layouts).
    #[error("a neighbour sent {got} values where this subdomain's face holds {expected}")]
    Face {
        /// Values received.
        got: usize,
        /// Values expected.
        expected: usize,
    },
}

/// A global grid cut into blocks, `counts()[a]` along each axis a, one block per rank: rank
/// k holds the block at [`Blocks::coords`]`(k)` (x counted fastest), the global layers
/// [`Blocks::range`]`(k, a)` along each axis, the first `n % counts[a]` of an axis one layer
/// thicker than the others. Slabs are blocks cut along one axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Blocks {
    global: Grid,
    counts: [usize; 3],
}

impl Blocks {
    /// Blocks with the least halo per rank: of every way to write `ranks` as a product of the
    /// counts along the axes, the one whose largest block has the smallest cut faces, counted
    /// in cells. Among equals fewer cut axes come first (one cut axis: slabs), then cuts that
    /// leave x whole (its faces are strided in memory, one value per line), then z whole: slabs
    /// of a square or cube are cut across y.
    pub fn new(global: Grid, ranks: usize) -> Result<Self, DecompositionError> {
        if ranks == 0 {
            return Err(DecompositionError::NoRanks);
        }
        let dim = global.dim();
        let n = extents(&global);
        // Halo cells of the largest block, then cut axes, then x and z cut (fewer is better).
        let cost = |counts: &[usize; 3]| {
            let block: [usize; 3] = core::array::from_fn(|a| n[a].div_ceil(counts[a]));
            let face_cells: usize = (0..dim)
                .filter(|&a| counts[a] > 1)
                .map(|a| {
                    2 * (0..dim)
                        .filter(|&b| b != a)
                        .map(|b| block[b])
                        .product::<usize>()
                })
                .sum();
            let cuts = counts.iter().filter(|&&c| c > 1).count();
            (face_cells, cuts, counts[0], counts[2])
        };
        match fitting_counts(&global, ranks).min_by_key(cost) {
            Some(counts) => Self::with_counts(global, counts),
            None => Err(no_blocks(&global, ranks)),
        }
    }

    /// Slabs across `axis` (0: x, 1: y, 2: z in 3D), one per rank.
    pub fn along(global: Grid, axis: usize, ranks: usize) -> Result<Self, DecompositionError> {
        let max = global.dim() - 1;
        if axis > max {
            return Err(DecompositionError::Axis { axis, max });
        }
        let mut counts = [1; 3];
        counts[axis] = ranks;
        Self::with_counts(global, counts)
    }

    /// `counts[a]` blocks along each axis a (1 along z in 2D): `counts` multiplied is the
    /// number of ranks.
    pub fn with_counts(global: Grid, counts: [usize; 3]) -> Result<Self, DecompositionError> {
        let n = extents(&global);
        let max = global.dim() - 1;
        for (axis, &count) in counts.iter().enumerate() {
            if count == 0 {
                return Err(DecompositionError::NoRanks);
            }
            if axis > max && count > 1 {
                return Err(DecompositionError::Axis { axis, max });
            }
            if count > n[axis] {
                return Err(DecompositionError::TooManyRanks {
                    ranks: count,
                    layers: n[axis],
                    axis,
                });
            }
        }
        Ok(Self { global, counts })
    }

    /// The whole domain.
    pub fn global(&self) -> Grid {
        self.global
    }

    /// Blocks along x, y and z.
    pub fn counts(&self) -> [usize; 3] {
        self.counts
    }

    /// Whether the domain is cut across `axis` (more than one block along it).
    pub fn is_cut(&self, axis: usize) -> bool {
        self.counts[axis] > 1
    }

    /// Number of blocks (ranks).
    pub fn ranks(&self) -> usize {
        self.counts.iter().product()
    }

    /// Where rank `rank`'s block sits among the blocks, (x, y, z): rank = x + cx (y + cy z).
    pub fn coords(&self, rank: usize) -> [usize; 3] {
        assert!(rank < self.ranks(), "rank {rank} of {}", self.ranks());
        let [cx, cy, _] = self.counts;
        [rank % cx, rank / cx % cy, rank / (cx * cy)]
    }

    /// The rank of the block at `coords`.
    pub fn rank_at(&self, coords: [usize; 3]) -> usize {
        let [cx, cy, _] = self.counts;
        coords[0] + cx * (coords[1] + cy * coords[2])
    }

    /// The ranks of the blocks before and after rank `rank`'s along `axis`, [low, high],
    /// counted around (the first block's low neighbour is the last): where a periodic domain
    /// continues, and whom a block at a closed side exchanges nothing with.
    pub fn neighbours(&self, rank: usize, axis: usize) -> [usize; 2] {
        let coords = self.coords(rank);
        let count = self.counts[axis];
        let at = |c: usize| {
            let mut moved = coords;
            moved[axis] = c;
            self.rank_at(moved)
        };
        [
            at((coords[axis] + count - 1) % count),
            at((coords[axis] + 1) % count),
        ]
    }

    /// The global layers along `axis` that rank `rank` holds.
    pub fn range(&self, rank: usize, axis: usize) -> Range<usize> {
        let n = extents(&self.global)[axis];
        let (count, k) = (self.counts[axis], self.coords(rank)[axis]);
        let (base, extra) = (n / count, n % count);
        let start = k * base + k.min(extra);
        start..start + base + usize::from(k < extra)
    }

    /// Offset of rank `rank`'s first cell in the global grid, (x, y, z).
    pub fn offset(&self, rank: usize) -> [usize; 3] {
        core::array::from_fn(|a| self.range(rank, a).start)
    }

    /// The grid of rank `rank`'s block.
    pub fn local_grid(&self, rank: usize) -> Grid {
        let n: [usize; 3] = core::array::from_fn(|a| self.range(rank, a).len());
        let grid = if self.global.dim() == 2 {
            Grid::new_2d(n[0], n[1])
        } else {
            Grid::new_3d(n[0], n[1], n[2])
        };
        grid.expect("a block of a valid grid is a valid grid")
    }

    /// Rank `rank`'s part of the interior of `global`, logical values in every layout: for
    /// starting every rank from the same global state.
    pub fn scatter<L: Lattice, T: Real, S: Stored<T>>(
        &self,
        global: &Populations<L, T, S>,
        rank: usize,
    ) -> Populations<L, T> {
        assert_eq!(*global.grid(), self.global, "the global grid differs");
        let grid = self.local_grid(rank);
        let [ox, oy, oz] = self.offset(rank);
        let mut local = Populations::<L, T>::new(grid);
        for z in 0..grid.nz() {
            for y in 0..grid.ny() {
                for x in 0..grid.nx() {
                    local.set_cell(x, y, z, &global.cell(x + ox, y + oy, z + oz));
                }
            }
        }
        local
    }

    /// The interior of the global grid from each rank's [`interior_values`], in rank order, in
    /// the order [`interior_values`] gives for the global grid.
    pub fn assemble(&self, parts: &[Vec<f64>], q: usize) -> Vec<f64> {
        assert_eq!(parts.len(), self.ranks(), "one part per rank");
        let g = self.global;
        let mut all = vec![0.0; g.cells() * q];
        for (rank, part) in parts.iter().enumerate() {
            let grid = self.local_grid(rank);
            assert_eq!(part.len(), grid.cells() * q, "rank {rank}'s part");
            let [ox, oy, oz] = self.offset(rank);
            let len = grid.nx() * q;
            for (k, row) in part.chunks_exact(len).enumerate() {
                let (y, z) = (k % grid.ny(), k / grid.ny());
                let at = (((z + oz) * g.ny() + y + oy) * g.nx() + ox) * q;
                all[at..at + len].copy_from_slice(row);
            }
        }
        all
    }

    /// The whole domain's interior on every rank: each rank's block `local` (this rank's, as
    /// [`interior_values`] gives it) gathered on rank 0 in rank order, assembled, and sent back
    /// to every rank, in the order [`interior_values`] gives for the global grid. For
    /// diagnostics that need the whole field (errors against a reference, a steady-state test):
    /// every rank then takes the same decisions from the same values.
    pub fn gather_whole(&self, local: Vec<f64>, transport: &mut impl Transport) -> Vec<f64> {
        let whole = transport
            .gather(local)
            .map(|parts| self.assemble(&parts, values_per_cell(&parts, self)))
            .unwrap_or_default();
        transport.broadcast(whole)
    }
}

/// Values per cell of rank-ordered `parts` of `blocks` (their total over the global cells).
fn values_per_cell(parts: &[Vec<f64>], blocks: &Blocks) -> usize {
    parts.iter().map(Vec::len).sum::<usize>() / blocks.global.cells()
}

/// Sets every interior cell's populations from `values` in the order [`interior_values`] gives
/// (the inverse of it: exact for values that came from the same storage).
///
/// # Panics
/// If `values` does not hold Q values per interior cell of `f`'s grid.
pub fn load_interior_values<L: Lattice, T: Real, S: Stored<T>>(
    f: &mut Populations<L, T, S>,
    values: &[f64],
) {
    let g = *f.grid();
    assert_eq!(values.len(), g.cells() * L::Q, "values for the interior");
    let mut next = values.iter();
    for z in 0..g.nz() {
        for y in 0..g.ny() {
            for x in 0..g.nx() {
                for i in 0..L::Q {
                    let value = *next.next().expect("length checked");
                    f.set(i, x, y, z, T::c(value));
                }
            }
        }
    }
}

/// Every interior cell's populations, logical values whatever the layout, as f64 (exact for
/// f32 and f64): cells in (z, y, x) order, each cell's Q populations in lattice order.
pub fn interior_values<L: Lattice, T: Real, S: Stored<T>>(f: &Populations<L, T, S>) -> Vec<f64> {
    let g = *f.grid();
    let mut values = Vec::with_capacity(g.cells() * L::Q);
    for z in 0..g.nz() {
        for y in 0..g.ny() {
            for x in 0..g.nx() {
                values.extend((0..L::Q).map(|i| f.get(i, x, y, z).f64()));
            }
        }
    }
    values
}

/// Every way to write `ranks` as counts along the axes whose product it is, each count within
/// its axis's cells (1 along z in 2D).
fn fitting_counts(global: &Grid, ranks: usize) -> impl Iterator<Item = [usize; 3]> {
    let (n, dim) = (extents(global), global.dim());
    let divisors = |k: usize| (1..=k).filter(move |&d| k.is_multiple_of(d));
    divisors(ranks)
        .flat_map(move |px| divisors(ranks / px).map(move |py| [px, py, ranks / px / py]))
        .filter(move |counts| (0..3).all(|a| counts[a] <= n[a] && (a < dim || counts[a] == 1)))
}

/// The refusal of `ranks` on `global`, naming the nearest rank counts that fit.
fn no_blocks(global: &Grid, ranks: usize) -> DecompositionError {
    let n = &extents(global)[..global.dim()];
    let cells: usize = n.iter().product();
    let fits = |k: usize| fitting_counts(global, k).next().is_some();
    // Every cell a block of its own always fits: no search goes past it.
    let below = (1..ranks.min(cells + 1)).rev().find(|&k| fits(k));
    let above = (ranks + 1..=cells).find(|&k| fits(k));
    let nearest = match (below, above) {
        (Some(b), Some(a)) => format!("{b} or {a}"),
        (Some(k), None) | (None, Some(k)) => k.to_string(),
        (None, None) => "1".to_string(),
    };
    DecompositionError::NoBlocks {
        ranks,
        extents: n
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(" x "),
        nearest,
    }
}

fn extents(grid: &Grid) -> [usize; 3] {
    [grid.nx(), grid.ny(), grid.nz()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The slabs tile the cut axis in rank order, without gap or overlap, and differ in
        /// thickness by one layer at most.
        #[test]
        fn slabs_tile_the_axis(n in 1usize..200, ranks in 1usize..17) {
            let grid = Grid::new_2d(5, n).unwrap();
            match Blocks::along(grid, 1, ranks) {
                Ok(slabs) => {
                    let mut next = 0;
                    let sizes: Vec<usize> = (0..ranks).map(|k| {
                        let r = slabs.range(k, 1);
                        prop_assert_eq!(r.start, next);
                        next = r.end;
                        Ok(r.len())
                    }).collect::<Result<_, _>>()?;
                    prop_assert_eq!(next, n);
                    let (min, max) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                    prop_assert!(max - min <= 1 && *min >= 1);
                }
                Err(e) => prop_assert!(ranks > n, "{e}"),
            }
        }
    }

    proptest! {
        /// Blocks tile every axis in the order of their coordinates, rank and coordinates are
        /// inverse, each block is the high neighbour of its low neighbour along every axis, and
        /// the chosen blocks number the ranks asked for.
        #[test]
        fn blocks_tile_the_grid(
            nx in 1usize..40, ny in 1usize..40, nz in 1usize..12,
            cx in 1usize..5, cy in 1usize..5, cz in 1usize..4,
        ) {
            let grid = Grid::new_3d(nx, ny, nz).unwrap();
            let n = [nx, ny, nz];
            let Ok(blocks) = Blocks::with_counts(grid, [cx, cy, cz]) else {
                prop_assert!(cx > nx || cy > ny || cz > nz);
                return Ok(());
            };
            prop_assert_eq!(blocks.ranks(), cx * cy * cz);
            let mut cells = 0;
            for rank in 0..blocks.ranks() {
                let coords = blocks.coords(rank);
                prop_assert_eq!(blocks.rank_at(coords), rank);
                for axis in 0..3 {
                    let range = blocks.range(rank, axis);
                    let mut before = coords;
                    if coords[axis] == 0 {
                        prop_assert_eq!(range.start, 0);
                    } else {
                        before[axis] -= 1;
                        prop_assert_eq!(blocks.range(blocks.rank_at(before), axis).end, range.start);
                    }
                    if coords[axis] + 1 == blocks.counts()[axis] {
                        prop_assert_eq!(range.end, n[axis]);
                    }
                    let [low, high] = blocks.neighbours(rank, axis);
                    prop_assert_eq!(blocks.neighbours(low, axis)[1], rank);
                    prop_assert_eq!(blocks.neighbours(high, axis)[0], rank);
                }
                cells += blocks.local_grid(rank).cells();
            }
            prop_assert_eq!(cells, grid.cells());
            let ranks = cx * cy * cz;
            if let Ok(chosen) = Blocks::new(grid, ranks) {
                prop_assert_eq!(chosen.ranks(), ranks);
            }
        }
    }

    /// Every rank gets the whole interior back from the blocks it was cut into (slabs of 1 to
    /// 4 ranks, and 2 x 2 blocks), in every storage layout's logical order, and loading it into
    /// a fresh field restores the field exactly.
    #[test]
    fn gathered_blocks_are_the_whole_field_on_every_rank() {
        use crate::transport::Threads;
        use lbm_core::D2Q9;
        let grid = Grid::new_2d(7, 11).unwrap();
        let whole = crate::check::structured_state::<D2Q9>(grid);
        let expected = interior_values(&whole);
        let mut decompositions: Vec<Blocks> = (1..=4)
            .map(|ranks| Blocks::new(grid, ranks).unwrap())
            .collect();
        decompositions.push(Blocks::with_counts(grid, [2, 2, 1]).unwrap());
        for blocks in decompositions {
            let ranks = blocks.ranks();
            let got: Vec<Vec<f64>> = std::thread::scope(|s| {
                let handles: Vec<_> = Threads::world(ranks)
                    .into_iter()
                    .map(|mut t| {
                        let part = interior_values(&blocks.scatter(&whole, t.rank()));
                        s.spawn(move || blocks.gather_whole(part, &mut t))
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            for values in got {
                assert_eq!(values, expected, "{:?}", blocks.counts());
                let mut restored = Populations::<D2Q9, f64>::new(grid);
                load_interior_values(&mut restored, &values);
                assert_eq!(interior_values(&restored), expected);
            }
        }
    }

    /// The least halo: slabs across the longest axis (y, then z, then x among equals), blocks
    /// where they have smaller faces; bad counts refused, the axis and its range named.
    #[test]
    fn the_smallest_faces_are_cut_and_bad_input_is_refused() {
        let counts = |grid: Grid, ranks: usize| Blocks::new(grid, ranks).unwrap().counts();
        assert_eq!(counts(Grid::new_3d(8, 4, 9).unwrap(), 2), [1, 1, 2]);
        assert_eq!(counts(Grid::new_3d(8, 9, 4).unwrap(), 2), [1, 2, 1]);
        assert_eq!(counts(Grid::new_3d(8, 8, 8).unwrap(), 2), [1, 2, 1]);
        assert_eq!(counts(Grid::new_2d(1000, 50).unwrap(), 2), [2, 1, 1]);
        assert_eq!(counts(Grid::new_2d(64, 64).unwrap(), 2), [1, 2, 1]);
        // Four square blocks have the faces of four slabs (4 x 2048 cells per rank): slabs.
        assert_eq!(counts(Grid::new_2d(4096, 4096).unwrap(), 4), [1, 4, 1]);
        assert_eq!(counts(Grid::new_2d(1000, 50).unwrap(), 4), [4, 1, 1]);
        // 16 square blocks: 4 x 1024 cells per rank against 2 x 4096 for slabs.
        assert_eq!(counts(Grid::new_2d(4096, 4096).unwrap(), 16), [4, 4, 1]);
        // Eight blocks of a cube: 1 x 4 x 2 has the faces of 2 x 2 x 2 (4 x 128 x 32 + 2 x 64^2
        // cells against 6 x 64^2 per rank, both smaller than 2 x 128^2 for slabs) with x
        // whole and fewer neighbours; 3 x 3 x 3 blocks for 27 ranks.
        assert_eq!(counts(Grid::new_3d(128, 128, 128).unwrap(), 8), [1, 4, 2]);
        assert_eq!(counts(Grid::new_3d(96, 96, 96).unwrap(), 27), [3, 3, 3]);
        let err = Blocks::along(Grid::new_2d(8, 4).unwrap(), 2, 2).unwrap_err();
        assert!(
            err.to_string().contains("axis = 2 is out of range: 0 to 1"),
            "{err}"
        );
        let err = Blocks::with_counts(Grid::new_2d(8, 4).unwrap(), [2, 1, 2]).unwrap_err();
        assert!(
            err.to_string().contains("axis = 2 is out of range: 0 to 1"),
            "{err}"
        );
        let err = Blocks::along(Grid::new_2d(8, 4).unwrap(), 1, 5).unwrap_err();
        assert!(
            err.to_string()
                .contains("ranks = 5 is out of range: 1 to 4"),
            "{err}"
        );
        // Seven ranks fit neither 5 columns nor 3 rows, but 6 (2 x 3) and 8 (4 x 2) do.
        let err = Blocks::new(Grid::new_2d(5, 3).unwrap(), 7).unwrap_err();
        assert!(
            err.to_string()
                .contains("ranks = 7 cannot cut the 5 x 3 grid")
                && err.to_string().ends_with("nearest that can: 6 or 8"),
            "{err}"
        );
        let err = Blocks::new(Grid::new_2d(2, 2).unwrap(), 3).unwrap_err();
        assert_eq!(
            err.to_string(),
            "ranks = 3 cannot cut the 2 x 2 grid into blocks of at least one cell (the counts along the axes multiply to the rank count, each at most its axis's cells); nearest that can: 2 or 4"
        );
        // Past every cell: the largest count that fits.
        let err = Blocks::new(Grid::new_3d(2, 2, 2).unwrap(), 9).unwrap_err();
        assert!(err.to_string().ends_with("nearest that can: 8"), "{err}");
        assert_eq!(
            Blocks::new(Grid::new_2d(8, 4).unwrap(), 0),
            Err(DecompositionError::NoRanks)
        );
        assert_eq!(
            Blocks::with_counts(Grid::new_2d(8, 4).unwrap(), [2, 0, 1]),
            Err(DecompositionError::NoRanks)
        );
    }
}
