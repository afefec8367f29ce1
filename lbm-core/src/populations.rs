//! Structure-of-arrays population storage with a one-cell halo.
//!
//! With in-place streaming the values of a cell do not always sit in that cell's own slots (see
//! [`Layout`]); every accessor here, [`Populations::index`] first, maps the logical location
//! (population i of cell x, post-collision) to where the current layout keeps it, so halo rules,
//! health checks and output read and write the same logical state whatever the streaming.

use core::marker::PhantomData;

use crate::grid::Grid;
use crate::lattice::Lattice;
use crate::moments;
use crate::real::Real;
use crate::storage::Stored;

/// How many lines ahead the x wrap asks for the values it copies (two: about 40 KiB of D3Q19
/// f64 at 128 cells a row in flight while a line's ten copies are made).
const WRAP_AHEAD: usize = 2;

/// The populations f_i of every cell of a grid, halo included, in line layout (see
/// [`crate::grid`]), computed in `T` and stored as `S` ([`Stored`]: as they are by default, or
/// in less precision, shifted by their weights).
#[derive(Debug)]
pub struct Populations<L: Lattice, T: Real, S: Stored<T> = T> {
    grid: Grid,
    /// Backing store; the lattice starts at `offset`, which is 64-byte aligned.
    buffer: Vec<S>,
    offset: usize,
    len: usize,
    /// Distance between consecutive population rows (a multiple of the 64-byte block).
    row_stride: usize,
    layout: Layout,
    _lattice: PhantomData<(L, T)>,
}

/// Where the post-collision value f*_i of cell x is stored.
///
/// The two-lattice step always leaves [`Layout::Plain`]. The in-place (AA-pattern, Bailey et al.
/// 2009) step alternates between the other two: its local step writes every cell's values back
/// into the same cell with the directions swapped, its pushing step writes each value into the
/// neighbour it streams to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Layout {
    /// f*_i of x in slot i of x.
    #[default]
    Plain,
    /// f*_i of x in slot opp(i) of x (after an in-place local step).
    Swapped,
    /// f*_i of x in slot i of x + c_i (after an in-place pushing step).
    Pushed,
}

/// Bytes of the alignment block: one AVX-512 vector, one cache line.
const ALIGN_BYTES: usize = 64;

/// Bytes of a transparent huge page (x86-64 and most aarch64 kernels).
const HUGE_PAGE_BYTES: usize = 2 << 20;

/// Lattices from this size on are aligned to, and backed by, huge pages.
const HUGE_MIN_BYTES: usize = 1 << 20;

impl<L: Lattice, T: Real, S: Stored<T>> Clone for Populations<L, T, S> {
    fn clone(&self) -> Self {
        let mut copy = Self::new(self.grid);
        copy.data_mut().copy_from_slice(self.data());
        copy.layout = self.layout;
        copy
    }
}

impl<L: Lattice, T: Real, S: Stored<T>> Populations<L, T, S> {
    /// Populations on `grid` whose stored values are all zero (f_i = 0 stored as it is,
    /// f_i = w_i where stored shifted by the weights).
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
        // At least one cell of padding after the right halo: the pushed layout keeps a halo
        // value one cell beyond it (read and written by the periodic wraps, never used).
        let block = (ALIGN_BYTES / core::mem::size_of::<S>()).max(2);
        let mut row_stride = (block + grid.nx() + 2).next_multiple_of(block);
        // Rows a multiple of 4 KiB apart put the populations a cell reads and writes into the
        // same L1 sets (4K aliasing): D2Q9 KBC on 500 x 50 cells ran at 50 MLUPS against 86 on
        // 250 x 50 and 82 on 1000 x 50 (one thread). One block more keeps them apart.
        if (row_stride * core::mem::size_of::<S>()).is_multiple_of(4096) {
            row_stride += block;
        }
        let len = grid.lines() * L::Q * row_stride;
        // A lattice of a megabyte or more starts on a huge-page boundary and asks for huge pages:
        // with 4 KiB pages the physical pages, and so the L2 sets the rows fall in, change from
        // one allocation to the next, and with them the kernel's speed.
        let huge = len * core::mem::size_of::<S>() >= HUGE_MIN_BYTES;
        let align = if huge {
            HUGE_PAGE_BYTES / core::mem::size_of::<S>()
        } else {
            block
        };
        let backed = len.next_multiple_of(align);
        let buffer = vec![S::default(); backed + align];
        let misalignment = (buffer.as_ptr() as usize / core::mem::size_of::<S>()) % align;
        let offset = (align - misalignment) % align;
        if huge {
            advise_huge_pages(&buffer[offset..offset + backed]);
        }
        Self {
            grid,
            buffer,
            offset,
            len,
            row_stride,
            layout: Layout::Plain,
            _lattice: PhantomData,
        }
    }

    /// Where the values currently sit (see [`Layout`]).
    #[inline]
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Declares that the values now sit in `layout`: for the in-place kernel, which moved them.
    pub(crate) fn set_layout(&mut self, layout: Layout) {
        self.layout = layout;
    }

    /// Index in a row of the halo coordinate `xt = 0` (the left halo cell).
    #[inline]
    fn row_start(&self) -> usize {
        (ALIGN_BYTES / core::mem::size_of::<S>()).max(2) - 1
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
    /// 1..=nx interior, nx + 1 right halo) on line `r`, in the current [`Layout`].
    ///
    /// Consecutive `xt` of one population and line are consecutive in memory in every layout,
    /// so a row of values can be copied as a slice from the index of its first cell.
    #[inline]
    pub fn index(&self, i: usize, xt: usize, r: usize) -> usize {
        match self.layout {
            Layout::Plain => self.plain_index(i, xt, r),
            Layout::Swapped => self.plain_index(L::OPPOSITE[i], xt, r),
            Layout::Pushed => {
                // x + c_i on line r + c_i: the value that was pushed there. A left-halo value
                // with c_x = -1 sits in the padding before the row.
                let c = L::C[i];
                let line = (r as isize + self.grid.line_shift(c)) as usize;
                debug_assert!(line < self.grid.lines(), "pushed location off the storage");
                let x = (self.row_start() + xt) as isize + c[0] as isize;
                (line * L::Q + i) * self.row_stride + x as usize
            }
        }
    }

    /// Index of slot `i` at `xt` on line `r` of the storage itself (the plain layout).
    #[inline]
    fn plain_index(&self, i: usize, xt: usize, r: usize) -> usize {
        (r * L::Q + i) * self.row_stride + self.row_start() + xt
    }

    /// Whether logical `(i, *, r)` lies on a storage line in the current layout (in the pushed
    /// layout a halo line's outward populations do not: nothing ever streams there).
    #[inline]
    fn has_line(&self, i: usize, r: usize) -> bool {
        match self.layout {
            Layout::Pushed => {
                let line = r as isize + self.grid.line_shift(L::C[i]);
                (0..self.grid.lines() as isize).contains(&line)
            }
            _ => true,
        }
    }

    /// All stored values, in line layout (padding included).
    pub fn data(&self) -> &[S] {
        &self.buffer[self.offset..self.offset + self.len]
    }

    /// All stored values, mutable, in line layout (padding included).
    pub fn data_mut(&mut self) -> &mut [S] {
        &mut self.buffer[self.offset..self.offset + self.len]
    }

    /// Population `i` of interior cell `(x, y, z)`.
    #[inline]
    pub fn get(&self, i: usize, x: usize, y: usize, z: usize) -> T {
        self.data()[self.index(i, x + 1, self.grid.line(y, z))].decode(T::c(L::W[i]))
    }

    /// Sets population `i` of interior cell `(x, y, z)`.
    #[inline]
    pub fn set(&mut self, i: usize, x: usize, y: usize, z: usize, value: T) {
        let k = self.index(i, x + 1, self.grid.line(y, z));
        self.data_mut()[k] = S::encode(value, T::c(L::W[i]));
    }

    /// Population `i` stored at index `k` of [`Self::data`] (an index for population `i`, as
    /// [`Self::index`] gives it).
    #[inline]
    pub fn value_at(&self, i: usize, k: usize) -> T {
        self.data()[k].decode(T::c(L::W[i]))
    }

    /// Stores population `i` at index `k` of [`Self::data`] (an index for population `i`).
    #[inline]
    pub fn set_value_at(&mut self, i: usize, k: usize, value: T) {
        self.data_mut()[k] = S::encode(value, T::c(L::W[i]));
    }

    /// The same populations stored as `S2` (every value, halo and layout included, decoded and
    /// encoded again: exact where `S2` holds them, rounded to nearest where it has fewer digits).
    pub fn to_storage<S2: Stored<T>>(&self) -> Populations<L, T, S2> {
        let mut out = Populations::<L, T, S2>::new(self.grid);
        out.layout = self.layout;
        // A row's values run from one cell before the left halo (where the pushed layout keeps
        // a left-halo value with c_x = -1) to one cell past the right halo.
        let cells = self.grid.nx_total() + 2;
        let (from_start, to_start) = (self.row_start() - 1, out.row_start() - 1);
        let mut decoded = vec![T::zero(); cells];
        for row in 0..self.grid.lines() * L::Q {
            // Opposite directions share a weight, so the slot's own weight is right in every
            // layout.
            let w = T::c(L::W[row % L::Q]);
            let from = row * self.row_stride + from_start;
            S::decode_run(&self.data()[from..from + cells], w, &mut decoded);
            let to = row * out.row_stride + to_start;
            S2::encode_run(&mut decoded, w, &mut out.data_mut()[to..to + cells]);
        }
        out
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

    /// Periodic in x: fills the x halo of every line with the opposite edge cells. Only the
    /// populations the pull reads there are copied (those with c_x = +1 on the left, -1 on the
    /// right).
    pub fn wrap_x(&mut self) {
        use rayon::prelude::*;
        let nx = self.grid.nx();
        let lines = self.grid.lines() as isize;
        let (stride, line_len) = (self.row_stride, L::Q * self.row_stride);
        // Each copy stays inside one storage row, and where that row lies relative to the
        // logical line is the same on every line: read it off `index` (the one place the
        // layouts are mapped) on a middle line, whose neighbours through any c_i exist. Lines
        // then go in parallel, each touching only its own rows.
        let middle = self.grid.lines() / 2;
        let copies: Vec<(usize, isize, usize, usize)> = (0..L::Q)
            .filter_map(|i| {
                let (from, to) = match L::C[i][0] {
                    1 => (nx, 0),
                    -1 => (1, nx + 1),
                    _ => return None,
                };
                let (from, to) = (self.index(i, from, middle), self.index(i, to, middle));
                debug_assert_eq!(from / stride, to / stride, "a wrap copy leaves its row");
                let line_shift = (from / line_len) as isize - middle as isize;
                let row = from % line_len / stride * stride;
                Some((row, line_shift, from % line_len - row, to % line_len - row))
            })
            .collect();
        self.data_mut()
            .par_chunks_mut(line_len)
            .with_min_len(1024)
            .enumerate()
            .for_each(|(line, storage)| {
                for &(row, _, from, to) in &copies {
                    // The wrap waits on memory: every copy is two cache lines a line apart.
                    crate::prefetch::prefetch(storage, WRAP_AHEAD * line_len + row + from);
                    crate::prefetch::prefetch(storage, WRAP_AHEAD * line_len + row + to);
                }
                for &(row, line_shift, from, to) in &copies {
                    if (0..lines).contains(&(line as isize - line_shift)) {
                        storage[row + to] = storage[row + from];
                    }
                }
            });
    }

    /// Periodic across `axis` (1: y, 2: z): copies the runs [`Self::face_runs`] lists.
    fn wrap_across(&mut self, axis: usize) {
        for sign in [1, -1] {
            for (src, dst, len) in self.face_runs(axis, sign) {
                self.data_mut().copy_within(src..src + len, dst);
            }
        }
    }

    /// What a periodic wrap across `axis` (0: x, 1: y, 2: z) copies in direction `sign`: the
    /// populations with `C[i][axis] == sign` of the edge layer they leave (n for `sign` +1, 1
    /// for -1) into the halo layer they enter on the other side (0, or n + 1), as runs (source
    /// index, destination index, length) of [`Self::data`]. Across y or z a run is a row of the
    /// layer's lines, halo cells included; across x one value per line. A run is listed where
    /// both its lines exist in the current layout, as the wraps copy them.
    fn face_runs(&self, axis: usize, sign: i32) -> Vec<(usize, usize, usize)> {
        let g = self.grid;
        let n = [g.nx(), g.ny(), g.nz()][axis];
        let (edge, halo) = if sign > 0 { (n, 0) } else { (1, n + 1) };
        let populations = (0..L::Q).filter(|&i| L::C[i][axis] == sign);
        let mut runs = Vec::new();
        if axis == 0 {
            for r in 0..g.lines() {
                for i in populations.clone().filter(|&i| self.has_line(i, r)) {
                    runs.push((self.index(i, edge, r), self.index(i, halo, r), 1));
                }
            }
            return runs;
        }
        let line = |layer: usize, k: usize| match axis {
            1 => g.line_total(layer, k),
            _ => g.line_total(k, layer),
        };
        let cross = if axis == 1 {
            g.nz_total()
        } else {
            g.ny_total()
        };
        let cells = g.nx_total();
        for k in 0..cross {
            let (from, to) = (line(edge, k), line(halo, k));
            for i in populations.clone() {
                if self.has_line(i, from) && self.has_line(i, to) {
                    runs.push((self.index(i, 0, from), self.index(i, 0, to), cells));
                }
            }
        }
        runs
    }

    /// Appends to `out` the populations that leave this domain through its side across `axis`
    /// (0: x, 1: y, 2: z) in direction `sign` (+1: the high side): those with
    /// `C[i][axis] == sign` of the edge layer, halo cells of the other axes included. A
    /// neighbouring subdomain of the same cross-section, in the same layout, puts them into its
    /// halo with [`Self::unpack_face`]; packing and unpacking into the same domain is the
    /// periodic wrap.
    pub fn pack_face(&self, axis: usize, sign: i32, out: &mut Vec<S>) {
        for (src, _, len) in self.face_runs(axis, sign) {
            out.extend_from_slice(&self.data()[src..src + len]);
        }
    }

    /// Writes `values`, packed by a neighbour's [`Self::pack_face`] with the same `axis` and
    /// `sign`, into the halo layer they enter (0 for `sign` +1, n + 1 for -1); `Err(n)`, writing
    /// nothing, if `values` does not hold exactly one face of `n` values.
    pub fn unpack_face(&mut self, axis: usize, sign: i32, values: &[S]) -> Result<(), usize> {
        let runs = self.face_runs(axis, sign);
        let expected = runs.iter().map(|r| r.2).sum::<usize>();
        if values.len() != expected {
            return Err(expected);
        }
        let mut k = 0;
        for (_, dst, len) in runs {
            self.data_mut()[dst..dst + len].copy_from_slice(&values[k..k + len]);
            k += len;
        }
        Ok(())
    }

    /// The values in the plain layout (f*_i of x in slot i of x), whatever the current one:
    /// what a checkpoint stores, so that it restores into either streaming.
    pub fn plain_data(&self) -> std::borrow::Cow<'_, [S]> {
        match self.layout {
            Layout::Plain => std::borrow::Cow::Borrowed(self.data()),
            _ => {
                let mut plain = vec![S::default(); self.len];
                let cells = self.grid.nx_total();
                for r in 0..self.grid.lines() {
                    for i in 0..L::Q {
                        if !self.has_line(i, r) {
                            continue;
                        }
                        let (src, dst) = (self.index(i, 0, r), self.plain_index(i, 0, r));
                        plain[dst..dst + cells].copy_from_slice(&self.data()[src..src + cells]);
                    }
                }
                std::borrow::Cow::Owned(plain)
            }
        }
    }

    /// Replaces every value with `plain` (in the plain layout, as [`Self::plain_data`] gives
    /// it); `None` if its length does not match this grid.
    pub fn load_plain_data(&mut self, plain: &[S]) -> Option<()> {
        if plain.len() != self.len {
            return None;
        }
        self.data_mut().copy_from_slice(plain);
        self.layout = Layout::Plain;
        Some(())
    }

    /// Turns the plain layout into the swapped one (each cell's slots i and opp(i) exchanged):
    /// the state an in-place local step leaves, from which an in-place pushing step starts.
    pub(crate) fn swap_to_swapped(&mut self) {
        debug_assert_eq!(self.layout, Layout::Plain);
        let stride = self.row_stride;
        let line_len = self.line_len();
        for line in self.data_mut().chunks_exact_mut(line_len) {
            for i in 0..L::Q {
                let o = L::OPPOSITE[i];
                if i < o {
                    let (a, b) = line.split_at_mut(o * stride);
                    a[i * stride..(i + 1) * stride].swap_with_slice(&mut b[..stride]);
                }
            }
        }
        self.layout = Layout::Swapped;
    }

    /// Periodic in y: fills the y halo lines with the opposite edge lines (after [`Self::wrap_x`],
    /// so halo corners are right). Only populations with c_y = +1 (bottom) or -1 (top) are copied.
    pub fn wrap_y(&mut self) {
        self.wrap_across(1);
    }

    /// Periodic in z (3D only): fills the z halo layers with the opposite edge layers, after the
    /// x and y wraps. Only populations with c_z = +1 (front) or -1 (back) are copied.
    pub fn wrap_z(&mut self) {
        if self.grid.dim() == 3 {
            self.wrap_across(2);
        }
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
    let start = data.as_ptr() as usize;
    let aligned = start.next_multiple_of(PAGE);
    let len = (start + bytes - aligned) / PAGE * PAGE;
    // SAFETY: [aligned, aligned + len) lies inside the live allocation of `data`; MADV_HUGEPAGE is
    // advisory only and never changes the memory's contents, so no Rust invariant is touched.
    let _ = unsafe { libc::madvise(aligned as *mut libc::c_void, len, libc::MADV_HUGEPAGE) };
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages<T>(_data: &[T]) {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::D2Q9;

    /// Packing a face and unpacking it into the opposite halo layer is the periodic wrap, in
    /// every layout and across x, y and z.
    #[test]
    fn packed_faces_unpacked_opposite_are_the_periodic_wrap() {
        use crate::lattice::D3Q19;
        fn check<L: Lattice>(grid: Grid, axis: usize) {
            let mut f = Populations::<L, f64>::new(grid);
            for (k, v) in f.data_mut().iter_mut().enumerate() {
                *v = k as f64;
            }
            for layout in [Layout::Plain, Layout::Swapped, Layout::Pushed] {
                f.layout = layout;
                // The axes before `axis` wrapped first, as the periodic rule orders them.
                let mut packed = f.clone();
                if axis > 0 {
                    packed.wrap_x();
                }
                if axis == 2 {
                    packed.wrap_y();
                }
                let mut wrapped = packed.clone();
                match axis {
                    0 => wrapped.wrap_x(),
                    1 => wrapped.wrap_y(),
                    _ => wrapped.wrap_z(),
                }
                for sign in [1, -1] {
                    let mut face = Vec::new();
                    packed.pack_face(axis, sign, &mut face);
                    assert!(!face.is_empty());
                    assert_eq!(packed.unpack_face(axis, sign, &face), Ok(()));
                    assert_eq!(packed.unpack_face(axis, sign, &face[1..]), Err(face.len()));
                }
                assert_eq!(packed.data(), wrapped.data(), "{layout:?}, axis {axis}");
            }
        }
        check::<D2Q9>(Grid::new_2d(7, 5).unwrap(), 0);
        check::<D2Q9>(Grid::new_2d(7, 5).unwrap(), 1);
        check::<D3Q19>(Grid::new_3d(4, 5, 3).unwrap(), 0);
        check::<D3Q19>(Grid::new_3d(4, 5, 3).unwrap(), 1);
        check::<D3Q19>(Grid::new_3d(4, 3, 6).unwrap(), 2);
    }

    /// A lattice of a megabyte or more starts on a huge-page boundary; a smaller one keeps its
    /// first interior cell of every row on a 64-byte boundary. Both hold exactly their cells.
    #[test]
    fn storage_is_aligned_for_huge_pages_and_simd() {
        for (nx, ny) in [(1000, 50), (30, 7)] {
            let f = Populations::<D2Q9, f64>::new(Grid::new_2d(nx, ny).unwrap());
            let start = f.data().as_ptr() as usize;
            let bytes = core::mem::size_of_val(f.data());
            assert_eq!(f.data().len(), (ny + 2) * 9 * f.row_stride());
            if bytes >= HUGE_MIN_BYTES {
                assert_eq!(start % HUGE_PAGE_BYTES, 0, "{nx} x {ny}");
            }
            for line in [0, ny + 1] {
                let first_interior = start + f.index(0, 1, line) * 8;
                assert_eq!(first_interior % ALIGN_BYTES, 0, "{nx} x {ny}");
            }
            assert_eq!(
                f.clone().data().as_ptr() as usize % ALIGN_BYTES,
                start % ALIGN_BYTES
            );
        }
    }
}
