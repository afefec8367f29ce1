//! The halo rule of one block: the halo exchange with the neighbouring blocks, then the
//! domain's own sides where this block holds them.

use std::time::{Duration, Instant};

use lbm_boundaries::{DomainSides, Face, Side};
use lbm_core::{HaloRule, Lattice, Populations, Real};

use crate::blocks::{Blocks, DecompositionError};
use crate::transport::Transport;

/// One rank's halo rule: a block of a domain with sides `DomainSides`, exchanging its faces
/// across the cuts with its neighbours through transport `X`.
///
/// Each fill runs in the order a whole domain's [`DomainSides`] runs its periodic copies, axis
/// by axis, x first: an axis that is cut exchanges with the neighbours along it (the
/// populations that leave through each cut face are sent to the neighbour there, and those that
/// enter are received into the halo, halo cells of the other axes included, as a periodic copy
/// takes them), a periodic axis that is not cut is wrapped; then the domain's sides are applied
/// to the block, the cut faces being [`Side::External`] except where the block holds a side of
/// the domain. A halo cell at an edge or corner between two cut faces is thus filled by the
/// later axis's exchange from the neighbour's halo, which the earlier exchange filled from the
/// diagonal neighbour. Every ghost value an interior node pulls is then the one the whole
/// domain would give it, so the blocks step bit for bit as the whole domain does (tested for
/// slabs of 1 to 4 ranks and for blocks cut along two and three axes, both streaming schemes).
///
/// Sides normal to the axes other than a cut one must be periodic or walls: their halo values
/// belong to the node that pulls them. An inlet profile across the cut, or an outflow copying
/// halo values by location, would need the neighbours' halo values after their own sides;
/// refused for now.
#[derive(Debug)]
pub struct SubdomainSides<T, X> {
    sides: DomainSides<T>,
    transport: X,
    /// Per axis (x, y, z): the cut, where the domain is cut across the axis.
    cuts: [Option<Cut>; 3],
    /// Per axis: whether it is periodic, not cut, and wrapped before a later axis's exchange
    /// (an axis after the last cut one is wrapped by the sides).
    wrap_before: [bool; 3],
    /// Time spent in the exchange so far: packing, transport and unpacking.
    exchange_time: Duration,
}

/// This block's side of a cut across one axis.
#[derive(Clone, Copy, Debug)]
struct Cut {
    /// The ranks of the blocks before and after this one along the axis (counted around).
    neighbours: [usize; 2],
    /// Whether the block exchanges across its low and its high face (not at a closed side of
    /// the domain).
    exchange: [bool; 2],
}

impl<T: Real, X: Transport> SubdomainSides<T, X> {
    /// The halo rule of `transport`'s rank for `blocks` of a domain with sides `global`.
    ///
    /// Its fill panics, naming both counts, if a neighbour sends a face of another size than
    /// this block's (the ranks were given different grids, blocks or streaming schemes).
    pub fn new(
        global: &DomainSides<T>,
        blocks: &Blocks,
        transport: X,
    ) -> Result<Self, DecompositionError> {
        let (rank, ranks) = (transport.rank(), blocks.ranks());
        if transport.size() != ranks {
            return Err(DecompositionError::Ranks {
                transport: transport.size(),
                slabs: ranks,
            });
        }
        let dim = blocks.global().dim();
        for face in Face::ALL {
            if face.axis() >= dim {
                continue;
            }
            let Some(cut_axis) = (0..dim).find(|&a| a != face.axis() && blocks.is_cut(a)) else {
                continue;
            };
            let side = global.side(face);
            if !matches!(side, Side::Periodic | Side::Wall(_)) {
                return Err(DecompositionError::Side {
                    face: format!("{face:?}"),
                    side: format!("{side:?}"),
                    axis: cut_axis,
                });
            }
        }
        let periodic = |a: usize| {
            global.side(Face::ALL[2 * a]).continues()
                || global.side(Face::ALL[2 * a + 1]).continues()
        };
        let coords = blocks.coords(rank);
        let mut sides = global.clone();
        let mut cuts = [None; 3];
        for axis in (0..dim).filter(|&a| blocks.is_cut(a)) {
            let last = blocks.counts()[axis] - 1;
            let exchange = [
                periodic(axis) || coords[axis] > 0,
                periodic(axis) || coords[axis] < last,
            ];
            for (face, exchanged) in [Face::ALL[2 * axis], Face::ALL[2 * axis + 1]]
                .into_iter()
                .zip(exchange)
            {
                if exchanged {
                    sides = sides.with(face, Side::External);
                }
            }
            cuts[axis] = Some(Cut {
                neighbours: blocks.neighbours(rank, axis),
                exchange,
            });
        }
        let last_cut = (0..dim).rfind(|&a| blocks.is_cut(a));
        let wrap_before = core::array::from_fn(|a| {
            a < dim && periodic(a) && !blocks.is_cut(a) && last_cut.is_some_and(|c| a < c)
        });
        Ok(Self {
            sides,
            transport,
            cuts,
            wrap_before,
            exchange_time: Duration::ZERO,
        })
    }

    /// The sides this block applies (its cut faces [`Side::External`]).
    pub fn sides(&self) -> &DomainSides<T> {
        &self.sides
    }

    /// The transport.
    pub fn transport(&self) -> &X {
        &self.transport
    }

    /// The transport, mutable.
    pub fn transport_mut(&mut self) -> &mut X {
        &mut self.transport
    }

    /// Seconds this block has spent exchanging faces (packing, waiting for and unpacking its
    /// neighbours' data) since it was built.
    pub fn exchange_seconds(&self) -> f64 {
        self.exchange_time.as_secs_f64()
    }

    /// Sends this block's edge cells across each cut and receives the neighbours' into the
    /// halo, axis by axis (x first): all `Q` populations of each cell where `whole`, otherwise
    /// only those that cross the cut face (as the halo exchange of each fill sends them). The
    /// cells are the interior ones of the other axes, and the halo cells of an earlier cut axis
    /// where its exchange filled them, so that the edges and corners between two cuts reach
    /// the diagonal neighbour. For a rule that works after the sides (such as a particle
    /// coupling) and reads the neighbours' cells beyond the populations the pull takes, or
    /// changes edge cells that the neighbours pull. Every rank of the blocks must call it at
    /// the same point.
    pub fn exchange_edge_cells<L: Lattice>(&mut self, f: &mut Populations<L, T>, whole: bool) {
        let start = Instant::now();
        let g = *f.grid();
        let n = [g.nx(), g.ny(), g.nz()];
        for axis in 0..g.dim() {
            let Some(cut) = self.cuts[axis] else { continue };
            // Halo coordinates of the cells of layer `layer` (halo coordinate) across the
            // cut, as (x, line) pairs.
            let cuts = self.cuts;
            let cells = |layer: usize| {
                let along = |a: usize| -> std::ops::RangeInclusive<usize> {
                    if a == axis {
                        return layer..=layer;
                    }
                    if a >= g.dim() {
                        return 0..=0;
                    }
                    match cuts[a] {
                        Some(earlier) if a < axis => {
                            let low = usize::from(!earlier.exchange[0]);
                            let high = n[a] + usize::from(earlier.exchange[1]);
                            low..=high
                        }
                        _ => 1..=n[a],
                    }
                };
                let mut out = Vec::new();
                for zt in along(2) {
                    for yt in along(1) {
                        for xt in along(0) {
                            out.push((xt, g.line_total(yt, zt)));
                        }
                    }
                }
                out
            };
            let chosen = |sign: i32| -> Vec<usize> {
                (0..L::Q)
                    .filter(|&i| whole || L::C[i][axis] == sign)
                    .collect()
            };
            let pack = |sign: i32| {
                let layer = if sign > 0 { n[axis] } else { 1 };
                let populations = chosen(sign);
                let mut values = Vec::new();
                for (xt, line) in cells(layer) {
                    for &i in &populations {
                        values.push(f.data()[f.index(i, xt, line)].f64());
                    }
                }
                values
            };
            let to_low = cut.exchange[0].then(|| pack(-1));
            let to_high = cut.exchange[1].then(|| pack(1));
            let (from_low, from_high) = self.transport.exchange(cut.neighbours, to_low, to_high);
            // What the low neighbour sent left it upwards and enters the low halo, and back.
            for (values, sign) in [(from_low, 1), (from_high, -1)] {
                let Some(values) = values else { continue };
                let layer = if sign > 0 { 0 } else { n[axis] + 1 };
                let targets = cells(layer);
                let populations = chosen(sign);
                let expected = targets.len() * populations.len();
                if values.len() != expected {
                    let got = values.len();
                    panic!("{}", DecompositionError::Face { got, expected });
                }
                let mut k = 0;
                for (xt, line) in targets {
                    for &i in &populations {
                        let at = f.index(i, xt, line);
                        f.data_mut()[at] = T::c(values[k]);
                        k += 1;
                    }
                }
            }
        }
        self.exchange_time += start.elapsed();
    }

    /// Sends the faces across the cut along `axis` and receives the neighbours' into the halo.
    fn exchange<L: Lattice>(&mut self, f: &mut Populations<L, T>, axis: usize, cut: Cut) {
        let start = Instant::now();
        let pack = |sign: i32| {
            let mut values = Vec::new();
            f.pack_face(axis, sign, &mut values);
            values.into_iter().map(|v| v.f64()).collect::<Vec<f64>>()
        };
        let to_low = cut.exchange[0].then(|| pack(-1));
        let to_high = cut.exchange[1].then(|| pack(1));
        let (from_low, from_high) = self.transport.exchange(cut.neighbours, to_low, to_high);
        // What the low neighbour sent leaves it upwards and enters the low halo, and back.
        for (values, sign) in [(from_low, 1), (from_high, -1)] {
            if let Some(values) = values {
                let values: Vec<T> = values.into_iter().map(T::c).collect();
                if let Err(expected) = f.unpack_face(axis, sign, &values) {
                    let got = values.len();
                    panic!("{}", DecompositionError::Face { got, expected });
                }
            }
        }
        self.exchange_time += start.elapsed();
    }
}

impl<L: Lattice, T: Real, X: Transport> HaloRule<L, T> for SubdomainSides<T, X> {
    fn fill(&mut self, f: &mut Populations<L, T>, time: u64) {
        for axis in 0..L::D {
            if let Some(cut) = self.cuts[axis] {
                self.exchange(f, axis, cut);
            } else if self.wrap_before[axis] {
                match axis {
                    0 => f.wrap_x(),
                    _ => f.wrap_y(),
                }
            }
        }
        self.sides.fill(f, time);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::Threads;
    use lbm_core::{D2Q9, D3Q19, Grid};

    /// A value that names its global cell and population.
    fn value(i: usize, x: usize, y: usize, z: usize) -> f64 {
        (((z * 100 + y) * 100 + x) * 100 + i) as f64
    }

    /// A block's populations, each interior one [`value`] of its global cell (the block at
    /// `offset`) and population, the halo -1.
    fn labelled<L: Lattice>(grid: Grid, offset: [usize; 3]) -> Populations<L, f64> {
        let mut f = Populations::<L, f64>::new(grid);
        f.data_mut().fill(-1.0);
        for z in 0..grid.nz() {
            for y in 0..grid.ny() {
                for x in 0..grid.nx() {
                    let g = [x + offset[0], y + offset[1], z + offset[2]];
                    for i in 0..L::Q {
                        f.set(i, x, y, z, value(i, g[0], g[1], g[2]));
                    }
                }
            }
        }
        f
    }

    /// After the exchange each halo cell across the cut holds the neighbour's edge cell: every
    /// population with `whole`, only those crossing into the slab without (the rest untouched),
    /// interior cells of the other axes only.
    fn edge_cells_reach_the_halo<L: Lattice>(global: Grid, axis: usize, ranks: usize) {
        let slabs = Blocks::along(global, axis, ranks).unwrap();
        std::thread::scope(|s| {
            for t in Threads::world(ranks) {
                s.spawn(move || {
                    let rank = t.rank();
                    let grid = slabs.local_grid(rank);
                    let offset = slabs.offset(rank);
                    let mut sides =
                        SubdomainSides::new(&DomainSides::<f64>::closed_box(), &slabs, t).unwrap();
                    for whole in [false, true] {
                        let mut f = labelled::<L>(grid, offset);
                        sides.exchange_edge_cells(&mut f, whole);
                        let n = [grid.nx(), grid.ny(), grid.nz()];
                        let layers = slabs.range(rank, axis);
                        for (halo, global_layer, sign) in [
                            (0usize, layers.start.checked_sub(1), 1),
                            (n[axis] + 1, Some(layers.end).filter(|&e| e < extent(&slabs, axis)), -1),
                        ] {
                            let zs = if grid.dim() == 3 { 1..=n[2] } else { 0..=0 };
                            for zt in zs {
                                for yt in 1..=n[1] {
                                    for xt in 1..=n[0] {
                                        let mut c = [xt, yt, zt];
                                        if c[axis] != 1 {
                                            continue;
                                        }
                                        c[axis] = halo;
                                        let line = grid.line_total(c[1], c[2]);
                                        let mut g = [
                                            (c[0] + offset[0]).wrapping_sub(1),
                                            (c[1] + offset[1]).wrapping_sub(1),
                                            (c[2] + offset[2]).wrapping_sub(1),
                                        ];
                                        if grid.dim() == 2 {
                                            g[2] = 0;
                                        }
                                        for i in 0..L::Q {
                                            let got = f.data()[f.index(i, c[0], line)];
                                            let crossing = L::C[i][axis] == sign;
                                            let expected = match global_layer {
                                                Some(layer) if whole || crossing => {
                                                    g[axis] = layer;
                                                    value(i, g[0], g[1], g[2])
                                                }
                                                _ => -1.0,
                                            };
                                            assert_eq!(got, expected, "rank {rank}, whole {whole}, cell {c:?}, population {i}");
                                        }
                                    }
                                }
                            }
                        }
                    }
                });
            }
        });
    }

    fn extent(blocks: &Blocks, axis: usize) -> usize {
        let g = blocks.global();
        [g.nx(), g.ny(), g.nz()][axis]
    }

    #[test]
    fn edge_cells_reach_the_neighbours_halo_in_2d_and_3d() {
        edge_cells_reach_the_halo::<D2Q9>(Grid::new_2d(9, 4).unwrap(), 0, 3);
        edge_cells_reach_the_halo::<D2Q9>(Grid::new_2d(5, 8).unwrap(), 1, 2);
        edge_cells_reach_the_halo::<D3Q19>(Grid::new_3d(3, 4, 6).unwrap(), 2, 2);
    }

    /// Blocks cut along every axis of a closed box: after the exchange of whole edge cells,
    /// every halo cell of a block that lies inside the domain holds the cell there (across a
    /// face, an edge or a corner between cuts), and the halo cells outside the domain are
    /// untouched.
    fn whole_cells_reach_every_neighbour<L: Lattice>(global: Grid, counts: [usize; 3]) {
        let blocks = Blocks::with_counts(global, counts).unwrap();
        let n_global = [global.nx(), global.ny(), global.nz()];
        std::thread::scope(|s| {
            for t in Threads::world(blocks.ranks()) {
                s.spawn(move || {
                    let rank = t.rank();
                    let grid = blocks.local_grid(rank);
                    let offset = blocks.offset(rank);
                    let mut sides =
                        SubdomainSides::new(&DomainSides::<f64>::closed_box(), &blocks, t).unwrap();
                    let mut f = labelled::<L>(grid, offset);
                    sides.exchange_edge_cells(&mut f, true);
                    let n = [grid.nx(), grid.ny(), grid.nz()];
                    let dim = grid.dim();
                    let span = |a: usize| if a < dim { 0..=n[a] + 1 } else { 0..=0 };
                    let mut checked = 0;
                    for zt in span(2) {
                        for yt in span(1) {
                            for xt in span(0) {
                                let c = [xt, yt, zt];
                                let halo = (0..dim).any(|a| c[a] == 0 || c[a] == n[a] + 1);
                                if !halo {
                                    continue;
                                }
                                // The global cell, where it lies inside the domain.
                                let inside: Option<Vec<usize>> = (0..3)
                                    .map(|a| {
                                        if a >= dim {
                                            return Some(0);
                                        }
                                        (c[a] + offset[a])
                                            .checked_sub(1)
                                            .filter(|&g| g < n_global[a])
                                    })
                                    .collect();
                                let line = grid.line_total(c[1], c[2]);
                                for i in 0..L::Q {
                                    let got = f.data()[f.index(i, c[0], line)];
                                    let expected = inside
                                        .as_ref()
                                        .map_or(-1.0, |g| value(i, g[0], g[1], g[2]));
                                    assert_eq!(
                                        got, expected,
                                        "{counts:?}, rank {rank}, cell {c:?}, population {i}"
                                    );
                                    checked += usize::from(inside.is_some());
                                }
                            }
                        }
                    }
                    assert!(checked > 0, "rank {rank} has neighbours");
                });
            }
        });
    }

    #[test]
    fn whole_cells_reach_the_neighbours_across_edges_and_corners() {
        whole_cells_reach_every_neighbour::<D2Q9>(Grid::new_2d(7, 6).unwrap(), [2, 2, 1]);
        whole_cells_reach_every_neighbour::<D2Q9>(Grid::new_2d(9, 5).unwrap(), [3, 2, 1]);
        whole_cells_reach_every_neighbour::<D3Q19>(Grid::new_3d(5, 4, 6).unwrap(), [2, 2, 2]);
    }
}
