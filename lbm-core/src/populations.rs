//! Structure-of-arrays population storage with a one-cell halo.

use core::marker::PhantomData;

use crate::grid::Grid;
use crate::lattice::Lattice;
use crate::moments;
use crate::real::Real;

/// The populations f_i of every cell of a grid, halo included, in line layout (see [`crate::grid`]).
#[derive(Debug)]
pub struct Populations<L: Lattice, T: Real> {
    grid: Grid,
    /// Backing store; the lattice starts at `offset`, which is 64-byte aligned.
    buffer: Vec<T>,
    offset: usize,
    len: usize,
    /// Distance between consecutive population rows (a multiple of the 64-byte block).
    row_stride: usize,
    _lattice: PhantomData<L>,
}

/// Bytes of the alignment block: one AVX-512 vector, one cache line.
const ALIGN_BYTES: usize = 64;

impl<L: Lattice, T: Real> Clone for Populations<L, T> {
    fn clone(&self) -> Self {
        let mut copy = Self::new(self.grid);
        copy.data_mut().copy_from_slice(self.data());
        copy
    }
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
        // Row layout: [padding | left halo | nx interior cells | right halo | padding], with the
        // first interior cell on a 64-byte boundary so full SIMD blocks load and store aligned.
        let block = (ALIGN_BYTES / core::mem::size_of::<T>()).max(1);
        let row_stride = (block + grid.nx() + 1).next_multiple_of(block);
        let len = grid.lines() * L::Q * row_stride;
        let buffer = vec![T::zero(); len + block];
        let misalignment = (buffer.as_ptr() as usize / core::mem::size_of::<T>()) % block;
        let offset = (block - misalignment) % block;
        advise_huge_pages(&buffer);
        Self {
            grid,
            buffer,
            offset,
            len,
            row_stride,
            _lattice: PhantomData,
        }
    }

    /// Index in a row of the halo coordinate `xt = 0` (the left halo cell).
    #[inline]
    fn row_start(&self) -> usize {
        (ALIGN_BYTES / core::mem::size_of::<T>()).max(1) - 1
    }

    /// Distance between consecutive population rows.
    #[inline]
    pub fn row_stride(&self) -> usize {
        self.row_stride
    }

    /// Offset within a row of interior cell x = 0 (64-byte aligned).
    #[inline]
    pub fn interior_start(&self) -> usize {
        self.row_start() + 1
    }

    /// The grid these populations live on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Length of one line: `Q` padded rows.
    #[inline]
    pub fn line_len(&self) -> usize {
        L::Q * self.row_stride
    }

    /// Index in [`Self::data`] of population `i` at halo coordinate `xt` (0 = left halo,
    /// 1..=nx interior, nx + 1 right halo) on line `r`.
    #[inline]
    pub fn index(&self, i: usize, xt: usize, r: usize) -> usize {
        (r * L::Q + i) * self.row_stride + self.row_start() + xt
    }

    /// All values, in line layout (padding included).
    pub fn data(&self) -> &[T] {
        &self.buffer[self.offset..self.offset + self.len]
    }

    /// All values, mutable, in line layout (padding included).
    pub fn data_mut(&mut self) -> &mut [T] {
        &mut self.buffer[self.offset..self.offset + self.len]
    }

    /// Population `i` of interior cell `(x, y, z)`.
    #[inline]
    pub fn get(&self, i: usize, x: usize, y: usize, z: usize) -> T {
        self.data()[self.index(i, x + 1, self.grid.line(y, z))]
    }

    /// Sets population `i` of interior cell `(x, y, z)`.
    #[inline]
    pub fn set(&mut self, i: usize, x: usize, y: usize, z: usize, value: T) {
        let k = self.index(i, x + 1, self.grid.line(y, z));
        self.data_mut()[k] = value;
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
        let stride = self.row_stride;
        let start = self.row_start();
        let nx = self.grid.nx();
        for row in self.data_mut().chunks_exact_mut(stride) {
            row[start] = row[start + nx];
            row[start + nx + 1] = row[start + 1];
        }
    }

    /// Copies the first and last interior lines into the y halo lines (periodic in y).
    pub fn wrap_y(&mut self) {
        let g = self.grid;
        let len = self.line_len();
        for zt in 0..g.nz_total() {
            let lo = g.line_total(0, zt);
            let hi = g.line_total(g.ny() + 1, zt);
            let data = self.data_mut();
            let last = g.line_total(g.ny(), zt);
            let first = g.line_total(1, zt);
            data.copy_within(last * len..(last + 1) * len, lo * len);
            data.copy_within(first * len..(first + 1) * len, hi * len);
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
        let data = self.data_mut();
        data.copy_within(nz * layer..(nz + 1) * layer, 0);
        data.copy_within(layer..2 * layer, (nz + 1) * layer);
    }
}

/// Asks the kernel to back a large buffer with transparent huge pages.
///
/// A step streams through 2Q rows at once; with 4 KiB pages a large lattice then misses the TLB on
/// most rows (measured: D2Q9 f64 at 1024^2 runs 79 MLUPS without, see the `kernels` bench).
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
fn advise_huge_pages<T>(data: &[T]) {
    const PAGE: usize = 4096;
    let bytes = core::mem::size_of_val(data);
    if bytes < (4 << 20) {
        return;
    }
    let start = data.as_ptr() as usize;
    let aligned = start.next_multiple_of(PAGE);
    let len = (start + bytes - aligned) / PAGE * PAGE;
    // SAFETY: [aligned, aligned + len) lies inside the live allocation of `data`; MADV_HUGEPAGE is
    // advisory only and never changes the memory's contents, so no Rust invariant is touched.
    let _ = unsafe { libc::madvise(aligned as *mut libc::c_void, len, libc::MADV_HUGEPAGE) };
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages<T>(_data: &[T]) {}
