//! The halo rule of one slab: the halo exchange with the neighbouring slabs, then the domain's
//! own sides where this slab holds them.

use std::time::{Duration, Instant};

use lbm_boundaries::{DomainSides, Face, Side};
use lbm_core::{HaloRule, Lattice, Populations, Real};

use crate::slabs::{DecompositionError, Slabs};
use crate::transport::Transport;

/// One rank's halo rule: a slab of a domain with sides `DomainSides`, exchanging its faces
/// across the cut with its neighbours through transport `X`.
///
/// Each fill runs in the order a whole domain's [`DomainSides`] runs its periodic copies: the
/// periodic axes before the cut are wrapped; then the populations that leave through each face
/// across the cut are sent to the neighbour there, and those that enter are received into the
/// halo, halo cells of the other axes included (as a periodic copy takes them); then the
/// domain's sides are applied to the slab, the cut faces being [`Side::External`] except where
/// the slab holds a side of the domain. Every ghost value an interior node pulls is then the
/// one the whole domain would give it, so the slabs step bit for bit as the whole domain does
/// (tested for 1 to 4 ranks, both streaming schemes).
///
/// Sides normal to the other axes must be periodic or walls: their halo values belong to the
/// node that pulls them. An inlet profile across the cut, or an outflow copying halo values
/// by location, would need the neighbours' halo values after their own sides; refused for now.
#[derive(Debug)]
pub struct SubdomainSides<T, X> {
    sides: DomainSides<T>,
    transport: X,
    axis: usize,
    /// Whether the slab exchanges across its low and its high cut face.
    exchange: [bool; 2],
    /// Whether x (for a cut across y or z) and y (for a cut across z) are wrapped before the
    /// exchange.
    wrap_before: [bool; 2],
    /// Time spent in the exchange so far: packing, transport and unpacking.
    exchange_time: Duration,
}

impl<T: Real, X: Transport> SubdomainSides<T, X> {
    /// The halo rule of `transport`'s rank for `slabs` of a domain with sides `global`.
    ///
    /// Its fill panics, naming both counts, if a neighbour sends a face of another size than
    /// this slab's (the ranks were given different grids, slabs or streaming schemes).
    pub fn new(
        global: &DomainSides<T>,
        slabs: &Slabs,
        transport: X,
    ) -> Result<Self, DecompositionError> {
        let (axis, rank, ranks) = (slabs.axis(), transport.rank(), slabs.ranks());
        if transport.size() != ranks {
            return Err(DecompositionError::Ranks {
                transport: transport.size(),
                slabs: ranks,
            });
        }
        let dim = slabs.global().dim();
        for face in Face::ALL {
            if face.axis() >= dim || face.axis() == axis {
                continue;
            }
            let side = global.side(face);
            if !matches!(side, Side::Periodic | Side::Wall(_)) {
                return Err(DecompositionError::Side {
                    face: format!("{face:?}"),
                    side: format!("{side:?}"),
                    axis,
                });
            }
        }
        let (low_face, high_face) = (Face::ALL[2 * axis], Face::ALL[2 * axis + 1]);
        let periodic = global.side(low_face).continues() || global.side(high_face).continues();
        let exchange = [periodic || rank > 0, periodic || rank + 1 < ranks];
        let mut sides = global.clone();
        if exchange[0] {
            sides = sides.with(low_face, Side::External);
        }
        if exchange[1] {
            sides = sides.with(high_face, Side::External);
        }
        let periodic_axis = |a: usize| {
            global.side(Face::ALL[2 * a]).continues()
                || global.side(Face::ALL[2 * a + 1]).continues()
        };
        let wrap_before = [axis > 0 && periodic_axis(0), axis == 2 && periodic_axis(1)];
        Ok(Self {
            sides,
            transport,
            axis,
            exchange,
            wrap_before,
            exchange_time: Duration::ZERO,
        })
    }

    /// The sides this slab applies (its cut faces [`Side::External`]).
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

    /// Seconds this slab has spent exchanging faces (packing, waiting for and unpacking its
    /// neighbours' data) since it was built.
    pub fn exchange_seconds(&self) -> f64 {
        self.exchange_time.as_secs_f64()
    }

    /// Sends this slab's edge cells across the cut and receives the neighbours' into the halo,
    /// interior cells of the other axes only: all `Q` populations of each cell where `whole`,
    /// otherwise only those that cross the cut face (as the halo exchange of each fill sends
    /// them). For a rule that works after the sides (such as a particle coupling) and reads the
    /// neighbours' cells beyond the populations the pull takes, or changes edge cells that the
    /// neighbours pull. Every rank of the slabs must call it at the same point.
    pub fn exchange_edge_cells<L: Lattice>(&mut self, f: &mut Populations<L, T>, whole: bool) {
        let start = Instant::now();
        let axis = self.axis;
        let g = *f.grid();
        let n = [g.nx(), g.ny(), g.nz()];
        // Halo coordinates of the interior cells of layer `layer` (halo coordinate) across the
        // cut, as (x, line) pairs.
        let cells = |layer: usize| {
            let along = |a: usize, interior: std::ops::RangeInclusive<usize>| {
                if a == axis { layer..=layer } else { interior }
            };
            let z_interior = if g.dim() == 3 { 1..=n[2] } else { 0..=0 };
            let mut out = Vec::new();
            for zt in along(2, z_interior) {
                for yt in along(1, 1..=n[1]) {
                    for xt in along(0, 1..=n[0]) {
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
        let to_low = self.exchange[0].then(|| pack(-1));
        let to_high = self.exchange[1].then(|| pack(1));
        let (from_low, from_high) = self.transport.exchange(to_low, to_high);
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
        self.exchange_time += start.elapsed();
    }

    /// Sends the faces across the cut and receives the neighbours' into the halo.
    fn exchange<L: Lattice>(&mut self, f: &mut Populations<L, T>) {
        let start = Instant::now();
        let axis = self.axis;
        let pack = |sign: i32| {
            let mut values = Vec::new();
            f.pack_face(axis, sign, &mut values);
            values.into_iter().map(|v| v.f64()).collect::<Vec<f64>>()
        };
        let to_low = self.exchange[0].then(|| pack(-1));
        let to_high = self.exchange[1].then(|| pack(1));
        let (from_low, from_high) = self.transport.exchange(to_low, to_high);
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
        if self.wrap_before[0] {
            f.wrap_x();
        }
        if self.wrap_before[1] {
            f.wrap_y();
        }
        self.exchange(f);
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

    /// After the exchange each halo cell across the cut holds the neighbour's edge cell: every
    /// population with `whole`, only those crossing into the slab without (the rest untouched),
    /// interior cells of the other axes only.
    fn edge_cells_reach_the_halo<L: Lattice>(global: Grid, axis: usize, ranks: usize) {
        let slabs = Slabs::along(global, axis, ranks).unwrap();
        std::thread::scope(|s| {
            for t in Threads::world(ranks) {
                s.spawn(move || {
                    let rank = t.rank();
                    let grid = slabs.local_grid(rank);
                    let offset = slabs.offset(rank);
                    let mut sides =
                        SubdomainSides::new(&DomainSides::<f64>::closed_box(), &slabs, t).unwrap();
                    for whole in [false, true] {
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
                        sides.exchange_edge_cells(&mut f, whole);
                        let n = [grid.nx(), grid.ny(), grid.nz()];
                        let layers = slabs.layers(rank);
                        for (halo, global_layer, sign) in [
                            (0usize, layers.start.checked_sub(1), 1),
                            (n[axis] + 1, Some(layers.end).filter(|&e| e < slabs_extent(&slabs)), -1),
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

    fn slabs_extent(slabs: &Slabs) -> usize {
        let g = slabs.global();
        [g.nx(), g.ny(), g.nz()][slabs.axis()]
    }

    #[test]
    fn edge_cells_reach_the_neighbours_halo_in_2d_and_3d() {
        edge_cells_reach_the_halo::<D2Q9>(Grid::new_2d(9, 4).unwrap(), 0, 3);
        edge_cells_reach_the_halo::<D2Q9>(Grid::new_2d(5, 8).unwrap(), 1, 2);
        edge_cells_reach_the_halo::<D3Q19>(Grid::new_3d(3, 4, 6).unwrap(), 2, 2);
    }
}
