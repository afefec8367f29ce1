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
