//! A 2D channel's inlet and outlet (the x-faces), a whole face at a time.
//!
//! In the line layout an x-face holds one value per population row, so each node of the face
//! touches a new cache line for every population, and after a sweep most of those lines sit in
//! the other core's cache or further out. The per-node path interleaves these loads with the
//! node's bookkeeping (corner test, closures, profile) and waits on them a node at a time. Here
//! the loads of the whole face come first, with nothing between them, so that they are in flight
//! together; the writes follow. The values are those of the per-node path, bit for bit (tested).

use lbm_core::{Grid, Lattice, Populations, Real, Stored};

use super::{Corner, DomainSides, Face};
use crate::profile::{Profile, Shape};

/// Halo x-coordinate of the node layer next to x-face `face`.
fn layer_xt(grid: &Grid, face: Face) -> usize {
    if face.inward() > 0 { 1 } else { grid.nx() }
}

/// Halo coordinate `t - c` (t a halo coordinate, c a lattice velocity component).
fn shifted(t: usize, c: i32) -> usize {
    (t as i64 - c as i64) as usize
}

/// A profile's shape at the node centres of a side `height` nodes long: the power law's `powf`
/// per node and step was a tenth of the channel's side fill.
#[derive(Clone, Debug)]
pub(crate) struct ShapeTable {
    shape: Shape,
    values: Vec<f64>,
}

impl ShapeTable {
    fn new(shape: Shape, height: usize) -> Self {
        let values = (0..height)
            .map(|y| shape.at(y as f64 + 0.5, height as f64))
            .collect();
        Self { shape, values }
    }

    /// The shape's values if the table holds this shape on this many nodes.
    fn values(&self, shape: Shape, height: usize) -> Option<&[f64]> {
        (self.shape == shape && self.values.len() == height).then_some(&self.values[..])
    }
}

impl<T: Real> DomainSides<T> {
    /// The wall that node `y` of x-face `face` touches, if any (only the face's two ends can).
    fn x_face_wall<L: Lattice>(&self, grid: &Grid, face: Face, y: usize) -> Option<Face> {
        if y != 0 && y + 1 != grid.ny() {
            return None;
        }
        let cell = [layer_xt(grid, face) - 1, y, 0];
        match self.corner::<L>(grid, face, cell) {
            Corner::Wall(wall) => Some(wall),
            Corner::None | Corner::Closed => None,
        }
    }

    /// [`Self::fill_inflow`] on an x-face of a 2D lattice.
    pub(crate) fn fill_inflow_x_2d<L: Lattice, S: Stored<T>>(
        &self,
        f: &mut Populations<L, T, S>,
        face: Face,
        profile: Profile,
        time: u64,
    ) {
        debug_assert!(L::D == 2 && face.axis() == 0);
        let grid = *f.grid();
        let (ny, xt, inward) = (grid.ny(), layer_xt(&grid, face), face.inward());
        let rho: Vec<f64> = (0..ny)
            .map(|y| {
                let r = grid.line(y, 0);
                (0..L::Q)
                    .map(|i| f.value_at(i, f.index(i, xt, r)).f64())
                    .sum()
            })
            .collect();
        let table =
            self.x_face_shapes[face.slot()].get_or_init(|| ShapeTable::new(profile.shape, ny));
        // A table made for another grid or shape (the sides reused elsewhere) is not used.
        let computed;
        let shape = match table.values(profile.shape, ny) {
            Some(values) => values,
            None => {
                computed = ShapeTable::new(profile.shape, ny);
                &computed.values[..]
            }
        };
        let scale = profile.scale(time);
        for (y, &rho) in rho.iter().enumerate() {
            let wall = self.x_face_wall::<L>(&grid, face, y);
            let u_n = scale * shape[y];
            let r = grid.line(y, 0);
            for i in (0..L::Q).filter(|&i| L::C[i][0] == inward) {
                let c = L::C[i];
                if wall.is_some_and(|w| c[w.axis()] == w.inward()) {
                    continue;
                }
                let ladd = 2.0 * L::W[i] * rho * u_n / L::CS2;
                let own = f.index(L::OPPOSITE[i], xt, r);
                let ghost = f.index(
                    i,
                    shifted(xt, c[0]),
                    grid.line_total(shifted(y + 1, c[1]), 0),
                );
                // Opposite directions share a weight: the value stored for opp(i) decodes as i.
                let value = f.value_at(i, own) + T::c(ladd);
                f.set_value_at(i, ghost, value);
            }
        }
    }

    /// [`Self::fill_outflow`] on an x-face of a 2D lattice: each incoming population is the one
    /// the next node inside pulls, which lies on the same population row one cell further in.
    pub(crate) fn fill_outflow_x_2d<L: Lattice, S: Stored<T>>(
        &self,
        f: &mut Populations<L, T, S>,
        face: Face,
    ) {
        debug_assert!(L::D == 2 && face.axis() == 0);
        let grid = *f.grid();
        let (ny, xt, inward) = (grid.ny(), layer_xt(&grid, face), face.inward());
        let inner_xt = shifted(xt, -inward);
        let walls = [0, ny - 1].map(|y| self.x_face_wall::<L>(&grid, face, y));
        for i in (0..L::Q).filter(|&i| L::C[i][0] == inward) {
            let c = L::C[i];
            for y in 0..ny {
                let wall = match y {
                    0 => walls[0],
                    _ if y + 1 == ny => walls[1],
                    _ => None,
                };
                if wall.is_some_and(|w| c[w.axis()] == w.inward()) {
                    continue;
                }
                let r = grid.line_total(shifted(y + 1, c[1]), 0);
                let from = f.index(i, shifted(inner_xt, c[0]), r);
                let to = f.index(i, shifted(xt, c[0]), r);
                let data = f.data_mut();
                data[to] = data[from];
            }
        }
    }
}
