//! Cell flags: what each cell of the grid is (fluid, wall, inlet, ...).

use crate::grid::Grid;

/// Kind of a cell, one byte per cell.
pub mod kind {
    /// Ordinary fluid cell.
    pub const FLUID: u8 = 0;
    /// Fixed solid wall.
    pub const WALL: u8 = 1;
    /// Velocity or pressure inlet cell.
    pub const INLET: u8 = 2;
    /// Outlet cell.
    pub const OUTLET: u8 = 3;
    /// First flag value of particle-covered cells (particle k is `PARTICLE + k`, wrapping).
    pub const PARTICLE: u8 = 16;
}

/// One flag per cell, halo included, laid out like one population of the line storage.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CellFlags {
    grid: Grid,
    flags: Vec<u8>,
}

impl CellFlags {
    /// All cells fluid.
    pub fn new(grid: Grid) -> Self {
        Self {
            grid,
            flags: vec![kind::FLUID; grid.lines() * grid.nx_total()],
        }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    #[inline]
    fn index(&self, x: usize, y: usize, z: usize) -> usize {
        self.grid.line(y, z) * self.grid.nx_total() + x + 1
    }

    /// Flag of interior cell `(x, y, z)`.
    #[inline]
    pub fn get(&self, x: usize, y: usize, z: usize) -> u8 {
        self.flags[self.index(x, y, z)]
    }

    /// Sets the flag of interior cell `(x, y, z)`.
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, z: usize, flag: u8) {
        let k = self.index(x, y, z);
        self.flags[k] = flag;
    }

    /// Whether interior cell `(x, y, z)` is fluid.
    #[inline]
    pub fn is_fluid(&self, x: usize, y: usize, z: usize) -> bool {
        self.get(x, y, z) == kind::FLUID
    }

    /// Number of interior cells with flag `flag`.
    pub fn count(&self, flag: u8) -> usize {
        let g = self.grid;
        let mut n = 0;
        for z in 0..g.nz() {
            for y in 0..g.ny() {
                for x in 0..g.nx() {
                    n += usize::from(self.get(x, y, z) == flag);
                }
            }
        }
        n
    }
}
