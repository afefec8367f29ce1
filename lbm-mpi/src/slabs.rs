//! Block decomposition of a grid into slabs along one axis, one slab per rank.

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
    /// An axis that slabs cannot be cut across.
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
    #[error("the transport has {transport} ranks where the domain is cut into {slabs} slabs")]
    Ranks {
        /// Ranks of the transport.
        transport: usize,
        /// Slabs of the decomposition.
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

/// `ranks` slabs of a global grid cut across `axis`: rank k holds the layers
/// [`Slabs::layers`]`(k)`, the first `n % ranks` ranks one layer more than the others.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slabs {
    global: Grid,
    axis: usize,
    ranks: usize,
}

impl Slabs {
    /// Slabs across the axis with the most layers: the smallest face, so the least halo data per
    /// rank. Among equals y comes first, then z, then x (whose faces are strided in memory).
    pub fn new(global: Grid, ranks: usize) -> Result<Self, DecompositionError> {
        let mut axis = 1;
        for a in [2, 0] {
            if a < global.dim() && extent(&global, a) > extent(&global, axis) {
                axis = a;
            }
        }
        Self::along(global, axis, ranks)
    }

    /// Slabs across `axis` (0: x, 1: y, 2: z in 3D).
    pub fn along(global: Grid, axis: usize, ranks: usize) -> Result<Self, DecompositionError> {
        let max = global.dim() - 1;
        if axis > max {
            return Err(DecompositionError::Axis { axis, max });
        }
        if ranks == 0 {
            return Err(DecompositionError::NoRanks);
        }
        let layers = extent(&global, axis);
        if ranks > layers {
            return Err(DecompositionError::TooManyRanks {
                ranks,
                layers,
                axis,
            });
        }
        Ok(Self {
            global,
            axis,
            ranks,
        })
    }

    /// The whole domain.
    pub fn global(&self) -> Grid {
        self.global
    }

    /// The axis the slabs are cut across (0: x, 1: y, 2: z).
    pub fn axis(&self) -> usize {
        self.axis
    }

    /// Number of slabs.
    pub fn ranks(&self) -> usize {
        self.ranks
    }

    /// The global layers (along [`Self::axis`]) rank `rank` holds.
    pub fn layers(&self, rank: usize) -> Range<usize> {
        assert!(rank < self.ranks, "rank {rank} of {}", self.ranks);
        let n = extent(&self.global, self.axis);
        let (base, extra) = (n / self.ranks, n % self.ranks);
        let start = rank * base + rank.min(extra);
        start..start + base + usize::from(rank < extra)
    }

    /// Offset of rank `rank`'s first cell in the global grid, (x, y, z).
    pub fn offset(&self, rank: usize) -> [usize; 3] {
        let mut offset = [0; 3];
        offset[self.axis] = self.layers(rank).start;
        offset
    }

    /// The grid of rank `rank`'s slab.
    pub fn local_grid(&self, rank: usize) -> Grid {
        let g = self.global;
        let layers = self.layers(rank).len();
        let mut n = [g.nx(), g.ny(), g.nz()];
        n[self.axis] = layers;
        let grid = if g.dim() == 2 {
            Grid::new_2d(n[0], n[1])
        } else {
            Grid::new_3d(n[0], n[1], n[2])
        };
        grid.expect("a slab of a valid grid is a valid grid")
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
        assert_eq!(parts.len(), self.ranks, "one part per rank");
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

    /// The whole domain's interior on every rank: each rank's slab `local` (this rank's, as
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

/// Values per cell of rank-ordered `parts` of `slabs` (their total over the global cells).
fn values_per_cell(parts: &[Vec<f64>], slabs: &Slabs) -> usize {
    parts.iter().map(Vec::len).sum::<usize>() / slabs.global.cells()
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

fn extent(grid: &Grid, axis: usize) -> usize {
    [grid.nx(), grid.ny(), grid.nz()][axis]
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
            match Slabs::along(grid, 1, ranks) {
                Ok(slabs) => {
                    let mut next = 0;
                    let sizes: Vec<usize> = (0..ranks).map(|k| {
                        let r = slabs.layers(k);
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

    /// Every rank gets the whole interior back from the slabs it was cut into, in every storage
    /// layout's logical order, and loading it into a fresh field restores the field exactly.
    #[test]
    fn gathered_slabs_are_the_whole_field_on_every_rank() {
        use crate::transport::Threads;
        use lbm_core::D2Q9;
        let grid = Grid::new_2d(7, 11).unwrap();
        let whole = crate::check::structured_state::<D2Q9>(grid);
        let expected = interior_values(&whole);
        for ranks in 1..=4 {
            let slabs = Slabs::new(grid, ranks).unwrap();
            let got: Vec<Vec<f64>> = std::thread::scope(|s| {
                let handles: Vec<_> = Threads::world(ranks)
                    .into_iter()
                    .map(|mut t| {
                        let part = interior_values(&slabs.scatter(&whole, t.rank()));
                        s.spawn(move || slabs.gather_whole(part, &mut t))
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            for values in got {
                assert_eq!(values, expected, "{ranks} ranks");
                let mut restored = Populations::<D2Q9, f64>::new(grid);
                load_interior_values(&mut restored, &values);
                assert_eq!(interior_values(&restored), expected);
            }
        }
    }

    #[test]
    fn the_longest_axis_is_cut_and_bad_input_is_refused() {
        let axis = |grid: Grid| Slabs::new(grid, 2).unwrap().axis();
        assert_eq!(axis(Grid::new_3d(8, 4, 9).unwrap()), 2);
        assert_eq!(axis(Grid::new_3d(8, 9, 4).unwrap()), 1);
        assert_eq!(axis(Grid::new_3d(8, 8, 8).unwrap()), 1);
        assert_eq!(axis(Grid::new_2d(1000, 50).unwrap()), 0);
        assert_eq!(axis(Grid::new_2d(64, 64).unwrap()), 1);
        let err = Slabs::along(Grid::new_2d(8, 4).unwrap(), 2, 2).unwrap_err();
        assert!(
            err.to_string().contains("axis = 2 is out of range: 0 to 1"),
            "{err}"
        );
        let err = Slabs::along(Grid::new_2d(8, 4).unwrap(), 1, 5).unwrap_err();
        assert!(
            err.to_string()
                .contains("ranks = 5 is out of range: 1 to 4"),
            "{err}"
        );
        assert_eq!(
            Slabs::new(Grid::new_2d(8, 4).unwrap(), 0),
            Err(DecompositionError::NoRanks)
        );
    }
}
