//! Structure-of-arrays population storage with a one-cell halo.

use core::marker::PhantomData;

use crate::grid::Grid;
use crate::lattice::Lattice;
use crate::moments;
use crate::real::Real;

/// The populations f_i of every cell of a grid, halo included, in line layout (see [`crate::grid`]).
#[derive(Clone, Debug)]
pub struct Populations<L: Lattice, T: Real> {
    grid: Grid,
    data: Vec<T>,
    _lattice: PhantomData<L>,
}

impl<L: Lattice, T: Real> Populations<L, T> {
    /// Zero populations on `grid`.
    pub fn new(grid: Grid) -> Self {
        assert_eq!(
            grid.dim(),
            L::D,
            "a {} lattice needs a {}D grid",
            L::NAME,
            L::D
        );
        Self {
            grid,
            data: vec![T::zero(); grid.lines() * L::Q * grid.nx_total()],
            _lattice: PhantomData,
        }
    }

    /// The grid these populations live on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Length of one line: `Q` rows of `nx + 2` cells.
    #[inline]
    pub fn line_len(&self) -> usize {
        L::Q * self.grid.nx_total()
    }

    /// Flat index of population `i` at halo coordinate `xt` on line `r`.
    #[inline]
    pub fn index(&self, i: usize, xt: usize, r: usize) -> usize {
        (r * L::Q + i) * self.grid.nx_total() + xt
    }

    /// All values, in line layout.
    pub fn data(&self) -> &[T] {
        &self.data
    }

    /// All values, mutable, in line layout.
    pub fn data_mut(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// Population `i` of interior cell `(x, y, z)`.
    #[inline]
    pub fn get(&self, i: usize, x: usize, y: usize, z: usize) -> T {
        self.data[self.index(i, x + 1, self.grid.line(y, z))]
    }

    /// Sets population `i` of interior cell `(x, y, z)`.
    #[inline]
    pub fn set(&mut self, i: usize, x: usize, y: usize, z: usize, value: T) {
        let k = self.index(i, x + 1, self.grid.line(y, z));
        self.data[k] = value;
    }

    /// All populations of interior cell `(x, y, z)`.
    pub fn cell(&self, x: usize, y: usize, z: usize) -> L::Pops<T> {
        L::pops_from_fn(|i| self.get(i, x, y, z))
    }

    /// Sets all populations of interior cell `(x, y, z)`.
    pub fn set_cell(&mut self, x: usize, y: usize, z: usize, f: &L::Pops<T>) {
        for i in 0..L::Q {
            self.set(i, x, y, z, f[i]);
        }
    }

    /// Initialises every interior cell at equilibrium with the density and velocity `state(x, y, z)`.
    pub fn fill_equilibrium(&mut self, mut state: impl FnMut(usize, usize, usize) -> (T, [T; 3])) {
        let g = self.grid;
        for z in 0..g.nz() {
            for y in 0..g.ny() {
                for x in 0..g.nx() {
                    let (rho, u) = state(x, y, z);
                    let feq = moments::equilibrium::<L, T>(rho, u);
                    self.set_cell(x, y, z, &feq);
                }
            }
        }
    }

    /// Total of every population over the interior cells, summed in a fixed order (f64).
    pub fn population_sums(&self) -> Vec<f64> {
        let g = self.grid;
        let mut sums = vec![0.0; L::Q];
        for z in 0..g.nz() {
            for y in 0..g.ny() {
                for x in 0..g.nx() {
                    for (i, s) in sums.iter_mut().enumerate() {
                        *s += self.get(i, x, y, z).f64();
                    }
                }
            }
        }
        sums
    }

    /// Copies interior edge cells into the x halo of every line (periodic in x).
    pub fn wrap_x(&mut self) {
        let nxt = self.grid.nx_total();
        let nx = self.grid.nx();
        for row in self.data.chunks_exact_mut(nxt) {
            row[0] = row[nx];
            row[nx + 1] = row[1];
        }
    }

    /// Copies the first and last interior lines into the y halo lines (periodic in y).
    pub fn wrap_y(&mut self) {
        let g = self.grid;
        let len = self.line_len();
        for zt in 0..g.nz_total() {
            let lo = g.line_total(0, zt);
            let hi = g.line_total(g.ny() + 1, zt);
            self.data.copy_within(
                g.line_total(g.ny(), zt) * len..(g.line_total(g.ny(), zt) + 1) * len,
                lo * len,
            );
            self.data.copy_within(
                g.line_total(1, zt) * len..(g.line_total(1, zt) + 1) * len,
                hi * len,
            );
        }
    }

    /// Copies the first and last interior layers into the z halo layers (periodic in z; 3D only).
    pub fn wrap_z(&mut self) {
        let g = self.grid;
        if g.dim() < 3 {
            return;
        }
        let layer = g.ny_total() * self.line_len();
        let nz = g.nz();
        self.data.copy_within(nz * layer..(nz + 1) * layer, 0);
        self.data.copy_within(layer..2 * layer, (nz + 1) * layer);
    }
}
