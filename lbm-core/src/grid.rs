//! Grid geometry: interior size, halo layer and the line layout of the storage.
//!
//! The storage is split into *lines*: one line holds one row of cells along x (halo included) for
//! every population, population after population (`[Q][nx + 2]`). Lines are ordered by y, then z.
//! A line is contiguous, so row blocks split cleanly across threads, while each population's row is
//! contiguous along x, so a SIMD load reads consecutive cells.

use crate::error::LbmError;

/// Interior size of a 2D or 3D grid with a one-cell halo on every side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    nx: usize,
    ny: usize,
    nz: usize,
    dim: usize,
}

impl Grid {
    /// A 2D grid of `nx` x `ny` interior cells.
    pub fn new_2d(nx: usize, ny: usize) -> Result<Self, LbmError> {
        check_axis("nx", nx)?;
        check_axis("ny", ny)?;
        Ok(Self {
            nx,
            ny,
            nz: 1,
            dim: 2,
        })
    }

    /// A 3D grid of `nx` x `ny` x `nz` interior cells.
    pub fn new_3d(nx: usize, ny: usize, nz: usize) -> Result<Self, LbmError> {
        check_axis("nx", nx)?;
        check_axis("ny", ny)?;
        check_axis("nz", nz)?;
        Ok(Self { nx, ny, nz, dim: 3 })
    }

    /// A grid of dimension `dim` (2 or 3) with `n` cells along each axis.
    pub fn cube(dim: usize, n: usize) -> Result<Self, LbmError> {
        if dim == 2 {
            Self::new_2d(n, n)
        } else {
            Self::new_3d(n, n, n)
        }
    }

    /// Spatial dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Interior cells along x.
    pub fn nx(&self) -> usize {
        self.nx
    }
    /// Interior cells along y.
    pub fn ny(&self) -> usize {
        self.ny
    }
    /// Interior cells along z (1 in 2D).
    pub fn nz(&self) -> usize {
        self.nz
    }
    /// Number of interior (simulated) cells.
    pub fn cells(&self) -> usize {
        self.nx * self.ny * self.nz
    }
    /// Cells along x including the two halo cells.
    pub fn nx_total(&self) -> usize {
        self.nx + 2
    }
    /// Lines along y including the two halo lines.
    pub fn ny_total(&self) -> usize {
        self.ny + 2
    }
    /// Layers along z including halos (1 in 2D: no halo in z).
    pub fn nz_total(&self) -> usize {
        if self.dim == 2 { 1 } else { self.nz + 2 }
    }
    /// Number of lines, halo lines included.
    pub fn lines(&self) -> usize {
        self.ny_total() * self.nz_total()
    }
    /// Line index of interior row `y`, layer `z` (0-based interior coordinates).
    #[inline]
    pub fn line(&self, y: usize, z: usize) -> usize {
        let zt = if self.dim == 2 { 0 } else { z + 1 };
        zt * self.ny_total() + y + 1
    }
    /// Line index from halo coordinates (`yt` in `0..ny + 2`, `zt` in `0..nz_total`).
    #[inline]
    pub fn line_total(&self, yt: usize, zt: usize) -> usize {
        zt * self.ny_total() + yt
    }
    /// Whether line `r` is an interior line (not part of the y or z halo).
    #[inline]
    pub fn is_interior_line(&self, r: usize) -> bool {
        let yt = r % self.ny_total();
        let zt = r / self.ny_total();
        (1..=self.ny).contains(&yt) && (self.dim == 2 || (1..=self.nz).contains(&zt))
    }
    /// Offset in lines of the neighbour line along velocity `c`.
    #[inline]
    pub fn line_shift(&self, c: [i32; 3]) -> isize {
        c[1] as isize + c[2] as isize * self.ny_total() as isize
    }
    /// Interior coordinates `(y, z)` of interior line `r`.
    #[inline]
    pub fn line_coords(&self, r: usize) -> (usize, usize) {
        let yt = r % self.ny_total();
        let zt = r / self.ny_total();
        (yt - 1, if self.dim == 2 { 0 } else { zt - 1 })
    }
}

fn check_axis(axis: &'static str, value: usize) -> Result<(), LbmError> {
    if value < 1 {
        return Err(LbmError::GridSize {
            axis,
            value,
            min: 1,
        });
    }
    Ok(())
}
