//! The fused stream-and-collide step, parallel over lines, scalar or SIMD, two-lattice or in place.
//!
//! Two lattices: every interior cell pulls f_i from its neighbour at x - c_i (the halo supplies
//! neighbours beyond the edge), relaxes the pulled populations and writes them to the other
//! buffer.
//!
//! In place (the AA pattern of Bailey, Myre, Walsh, Lilja & Saar 2009): one buffer, two kinds of
//! step. The *local* step reads each cell's own slots, where the last pushing step left the
//! streamed values, and writes the relaxed f*_i back into slot opp(i) of the same cell. The
//! *pushing* step reads f_i from slot opp(i) of x - c_i (where the local step left f*_i of that
//! cell) and writes f*_i into slot i of x + c_i. Each storage row (one population of one line) is
//! read and written by one line of cells only, and each block of cells reads and writes the same
//! positions of it, so lines run in parallel without sharing a row and no value is overwritten
//! before it is read. The values are the same as the pull's, bit for bit; only where they sit
//! differs ([`crate::populations::Layout`]).
//!
//! Lines are independent, so the result does not depend on how rayon splits them between threads.

use rayon::prelude::*;

use crate::collision::Collision;
use crate::dispatch::simd_or_scalar;
use crate::forcing::BodyForce;
use crate::grid::Grid;
use crate::lane::Lane;
use crate::lattice::Lattice;
use crate::populations::{Layout, Populations};
use crate::prefetch;
use crate::pushing::OwnedRows;
use crate::real::Real;
use crate::storage::Stored;

/// Largest number of directions the kernel supports (D3Q27).
pub const MAX_Q: usize = 27;

/// Which code path runs the collision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Kernel {
    /// One cell at a time, compiled for the baseline instruction set.
    Scalar,
    /// Native-width SIMD blocks of cells along x, instruction set chosen at run time.
    #[default]
    Simd,
}

impl Kernel {
    /// Short name, `"scalar"` or `"simd"`.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Simd => "simd",
        }
    }
}

/// How populations move between time steps. The results are the same bit for bit; only memory
/// and speed differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Streaming {
    /// [`Streaming::InPlace`] where two lattices would take [`IN_PLACE_FROM_BYTES`] or more
    /// ([`IN_PLACE_FROM_BYTES_3D`] in 3D), [`Streaming::TwoLattice`] below: the faster of the
    /// two at each size, measured.
    #[default]
    Auto,
    /// Pull from one buffer into another (twice the memory; writes allocate cache lines).
    TwoLattice,
    /// One buffer, the AA pattern: local and pushing steps in turn (half the memory, and every
    /// value is written where one was read).
    InPlace,
}

/// Bytes of two population buffers from which [`Streaming::Auto`] streams in place on a 2D
/// grid.
///
/// Measured with `conduit bench` (`scripts/streaming-sweep.sh`: D2Q9 f64, BGK and KBC, the two
/// schemes alternated, medians of three; a 2-core AMD EPYC with AVX-512, 1 MiB of L2 per core,
/// 32 MiB of L3, 2026-12-24): in place runs 1.07-1.47x faster from 96^2 (two lattices 1.3 MB)
/// up, 256^2 and the default scene's 1000 x 50 included, and 0.90-0.95x at 64^2 (0.6 MB),
/// where two lattices sit in L2 and the pushing step's short rows cost more than the bytes
/// saved. (Earlier, on an AVX2 machine and before the pushing step took its rows without
/// lists, the crossover was near 16 MiB; docs/performance.md keeps both tables.)
pub const IN_PLACE_FROM_BYTES: u128 = 1 << 20;

/// Bytes of two population buffers from which [`Streaming::Auto`] streams in place on a 3D
/// grid: the same measurement for D3Q19 BGK gave 0.74-0.92x in place at 16^3 (two lattices
/// 1.8 MB), 0.90-0.99x at 24^3 (5.3 MB), 1.15x at 32^3 (12 MB) and 1.8-2.0x at 48^3. The
/// pushing step's nineteen shifted rows per line cost more than in 2D.
pub const IN_PLACE_FROM_BYTES_3D: u128 = 8 << 20;

impl Streaming {
    /// Short name, `"auto"`, `"two-lattice"` or `"in-place"`.
    pub fn name(self) -> &'static str {
        match self {
            Streaming::Auto => "auto",
            Streaming::TwoLattice => "two-lattice",
            Streaming::InPlace => "in-place",
        }
    }

    /// The scheme for populations of `buffer_bytes` bytes on a grid of `dim` dimensions:
    /// [`Streaming::Auto`] decided, the others as they are.
    pub fn resolve(self, dim: usize, buffer_bytes: u128) -> Self {
        let from = if dim >= 3 {
            IN_PLACE_FROM_BYTES_3D
        } else {
            IN_PLACE_FROM_BYTES
        };
        match self {
            Streaming::Auto if 2 * buffer_bytes >= from => Streaming::InPlace,
            Streaming::Auto => Streaming::TwoLattice,
            other => other,
        }
    }

    /// The most buffers of populations the scheme holds for populations of `buffer_bytes`
    /// bytes on a grid of any dimension (for memory estimates: never fewer than it allocates).
    pub fn buffers(self, buffer_bytes: u128) -> usize {
        match self.resolve(3, buffer_bytes) {
            Streaming::InPlace => 1,
            _ => 2,
        }
    }
}

/// The kernels hold a cell's populations in arrays of [`MAX_Q`].
fn assert_supported<L: Lattice>() {
    assert!(
        L::Q <= MAX_Q,
        "lattices with more than {MAX_Q} directions are not supported"
    );
}

/// Tasks of at least ~16k cells: small grids stay on one thread instead of paying for the split.
fn min_lines(grid: &Grid) -> usize {
    (16_384 / grid.nx()).max(1)
}

/// One in-place stream + collide of `f` (halo filled for its layout): a pushing step from the
/// swapped layout, a local step from the pushed one. The plain layout must first become the
/// swapped one (the simulation does it).
///
/// Populations stored in less precision than `T` ([`Stored`]) are decoded as each block of
/// cells is loaded and encoded as it is stored: the collision runs in `T` on the same code.
pub fn stream_collide_in_place<L, T, S, C, F>(
    f: &mut Populations<L, T, S>,
    collision: &C,
    force: &F,
    kernel: Kernel,
) where
    L: Lattice,
    T: Real,
    S: Stored<T>,
    C: Collision<L, T>,
    F: BodyForce<T>,
{
    assert_supported::<L>();
    let grid = *f.grid();
    let (stride, first) = (f.row_stride(), f.interior_start());
    let level = fearless_simd::Level::new();
    let layout = f.layout();
    let min_lines = min_lines(&grid);
    let buffer_bytes = core::mem::size_of_val(f.data());
    let prefetch = prefetch::wanted::<S>(grid.nx(), prefetch::IN_PLACE_ROW_BYTES, buffer_bytes);
    // Both steps read population i from slot i and write f*_i to slot opp(i) of `rows`; the
    // pushing step lays its rows out so that this holds and shifts the read back by c_i and the
    // write forward by c_i (`shift` 1, the local step 0). One kernel serves both steps.
    let run = |r: usize, rows: &mut [&mut [S]; MAX_Q], shift: usize| {
        let line = InPlaceLine {
            grid: &grid,
            r,
            first,
            shift,
            stride,
            prefetch,
        };
        LineKernels::<L, T>::in_place_line(collision, &line, rows, force, kernel, level);
    };
    match layout {
        Layout::Pushed => {
            // Local: a line's own rows, population i read from row i, f*_i written to row opp(i).
            f.data_mut()
                .par_chunks_mut(L::Q * stride)
                .with_min_len(min_lines)
                .enumerate()
                .for_each(|(r, line)| {
                    if !grid.is_interior_line(r) {
                        return;
                    }
                    let mut rows: [&mut [S]; MAX_Q] = Default::default();
                    for (slot, row) in rows.iter_mut().zip(line.chunks_exact_mut(stride)) {
                        *slot = row;
                    }
                    run(r, &mut rows, 0);
                });
            f.set_layout(Layout::Swapped);
        }
        Layout::Swapped => {
            // Pushing: line r owns row j of line r + c_j for every j; it reads f_i from the row it
            // owns for opp(i) (that of line r - c_i) and writes f*_i to the row it owns for i.
            // That row for j sits in slot opp(j), so that f_i is read from slot i. The rows are
            // disjoint between lines; `OwnedRows` hands them out without lists of handles.
            OwnedRows::new(f.data_mut(), stride).for_each_line::<L, _>(
                &grid,
                min_lines,
                |r, rows| run(r, rows, 1),
            );
            f.set_layout(Layout::Pushed);
        }
        Layout::Plain => panic!("the in-place step starts from the swapped layout"),
    }
}

/// One fused pull stream + collide from `src` (halo filled) into `dst`.
///
/// Populations stored in less precision than `T` are decoded as each block of cells is loaded
/// and encoded as it is stored: the collision runs in `T` on the same code.
pub fn stream_collide<L, T, S, C, F>(
    src: &Populations<L, T, S>,
    dst: &mut Populations<L, T, S>,
    collision: &C,
    force: &F,
    kernel: Kernel,
) where
    L: Lattice,
    T: Real,
    S: Stored<T>,
    C: Collision<L, T>,
    F: BodyForce<T>,
{
    let grid = *src.grid();
    assert_eq!(grid, *dst.grid(), "source and destination grids differ");
    assert_supported::<L>();
    let len = src.line_len();
    let (row_stride, interior_start) = (src.row_stride(), src.interior_start());
    let src = src.data();
    let level = fearless_simd::Level::new();
    let min_lines = min_lines(&grid);
    let prefetch = prefetch::wanted::<S>(
        grid.nx(),
        prefetch::PULL_ROW_BYTES,
        core::mem::size_of_val(src),
    );
    dst.data_mut()
        .par_chunks_mut(len)
        .with_min_len(min_lines)
        .enumerate()
        .for_each(|(r, out)| {
            if !grid.is_interior_line(r) {
                return;
            }
            let line = Line {
                grid: &grid,
                src,
                r,
                row_stride,
                interior_start,
                prefetch,
            };
            LineKernels::<L, T>::pull_line(collision, &line, out, force, kernel, level);
        });
}

/// The line kernels of one collision operator: SIMD blocks for each instruction set, and the
/// cells left over (the row's tail, or the whole row on the scalar path) one at a time.
///
/// Implemented once for every operator; its methods are never inlined, so that each
/// (lattice, precision, storage, operator, force) kernel is compiled once, however many places
/// step it (both steps of the in-place scheme call one function), and, because rustc places the
/// methods of an impl with the code of its `Self` type, in the code-generation unit of the
/// operator's own module: the kernels of different operators are optimised in parallel instead
/// of in one unit. The cells a SIMD row leaves over are updated by the one scalar kernel, called
/// from each instruction set's code rather than compiled into it again: the same arithmetic
/// (`mul_add` rounds once on every path), two copies of the collision fewer per kernel
/// (docs/performance.md, "What the build compiles").
trait LineKernels<L: Lattice, T: Real>: Collision<L, T> + Sized {
    /// One line of the pull from `line`'s source into `out`.
    fn pull_line<S: Stored<T>, F: BodyForce<T>>(
        &self,
        line: &Line<'_, S>,
        out: &mut [S],
        force: &F,
        kernel: Kernel,
        level: fearless_simd::Level,
    );

    /// Cells `k0..` of one line of the pull, one at a time.
    fn pull_cells<S: Stored<T>, F: BodyForce<T>>(
        &self,
        line: &Line<'_, S>,
        out: &mut [S],
        k0: usize,
        force: &F,
    );

    /// One line of an in-place step on `rows`.
    fn in_place_line<S: Stored<T>, F: BodyForce<T>>(
        &self,
        line: &InPlaceLine<'_>,
        rows: &mut [&mut [S]; MAX_Q],
        force: &F,
        kernel: Kernel,
        level: fearless_simd::Level,
    );

    /// Cells `k0..` of one line of an in-place step, one at a time.
    fn in_place_cells<S: Stored<T>, F: BodyForce<T>>(
        &self,
        line: &InPlaceLine<'_>,
        rows: &mut [&mut [S]; MAX_Q],
        k0: usize,
        force: &F,
    );
}

impl<L: Lattice, T: Real, C: Collision<L, T>> LineKernels<L, T> for C {
    #[inline(never)]
    fn pull_line<S: Stored<T>, F: BodyForce<T>>(
        &self,
        line: &Line<'_, S>,
        out: &mut [S],
        force: &F,
        kernel: Kernel,
        level: fearless_simd::Level,
    ) {
        let next = match kernel {
            Kernel::Scalar => 0,
            Kernel::Simd => simd_or_scalar!(
                level,
                simd => line.run_simd::<_, L, T, C, F>(simd, out, self, force),
                0
            ),
        };
        if next < line.grid.nx() {
            LineKernels::<L, T>::pull_cells(self, line, out, next, force);
        }
    }

    #[inline(never)]
    fn pull_cells<S: Stored<T>, F: BodyForce<T>>(
        &self,
        line: &Line<'_, S>,
        out: &mut [S],
        k0: usize,
        force: &F,
    ) {
        line.run::<L, T, T, C, F>((), out, k0, self, force);
    }

    #[inline(never)]
    fn in_place_line<S: Stored<T>, F: BodyForce<T>>(
        &self,
        line: &InPlaceLine<'_>,
        rows: &mut [&mut [S]; MAX_Q],
        force: &F,
        kernel: Kernel,
        level: fearless_simd::Level,
    ) {
        let next = match kernel {
            Kernel::Scalar => 0,
            Kernel::Simd => simd_or_scalar!(
                level,
                simd => line.run_simd::<_, L, C, F, T, S>(simd, rows, self, force),
                0
            ),
        };
        if next < line.grid.nx() {
            LineKernels::<L, T>::in_place_cells(self, line, rows, next, force);
        }
    }

    #[inline(never)]
    fn in_place_cells<S: Stored<T>, F: BodyForce<T>>(
        &self,
        line: &InPlaceLine<'_>,
        rows: &mut [&mut [S]; MAX_Q],
        k0: usize,
        force: &F,
    ) {
        line.run::<L, T, S, T, C, F>((), rows, k0, self, force);
    }
}

/// One line of the pull: the source buffer and where the line sits.
struct Line<'a, S> {
    grid: &'a Grid,
    src: &'a [S],
    r: usize,
    row_stride: usize,
    interior_start: usize,
    /// Whether to ask for the next line's source rows ([`prefetch::wanted`]).
    prefetch: bool,
}

impl<S> Line<'_, S> {
    #[inline(always)]
    fn run_simd<X, L, T, C, F>(&self, simd: X, out: &mut [S], collision: &C, force: &F) -> usize
    where
        X: fearless_simd::Simd,
        L: Lattice,
        T: Real,
        S: Stored<T>,
        C: Collision<L, T>,
        F: BodyForce<T>,
    {
        self.run::<L, T, T::Simd<X>, C, F>(simd, out, 0, collision, force)
    }

    /// Updates cells `k0..` of the line in blocks of `V::LANES`; returns the first cell not done.
    #[inline(always)]
    fn run<L, T, V, C, F>(
        &self,
        token: V::Token,
        out: &mut [S],
        k0: usize,
        collision: &C,
        force: &F,
    ) -> usize
    where
        L: Lattice,
        T: Real,
        S: Stored<T>,
        V: Lane<Scalar = T>,
        C: Collision<L, T>,
        F: BodyForce<T>,
    {
        let grid = self.grid;
        let nx = grid.nx();
        let stride = self.row_stride;
        let first = self.interior_start;
        let r = self.r as isize;
        let sources: L::Pops<&[S]> = L::pops_from_fn(|i| {
            let c = L::C[i];
            let rs = (r - grid.line_shift(c)) as usize;
            let start = (((rs * L::Q + i) * stride + first) as isize - c[0] as isize) as usize;
            &self.src[start..start + nx]
        });
        let weights: L::Pops<T> = L::pops_from_fn(|i| T::c(L::W[i]));
        let (y, z) = if F::ACTIVE {
            grid.line_coords(self.r)
        } else {
            (0, 0)
        };
        // Destination rows cut to the interior, so that the block bounds below are provably in
        // range. (A fixed array rather than a Vec: no allocation per line.)
        let mut rows: [&mut [S]; MAX_Q] = Default::default();
        for (slot, row) in rows.iter_mut().zip(out.chunks_exact_mut(stride)) {
            *slot = &mut row[first..first + nx];
        }
        assert!(rows[..L::Q].iter().all(|row| row.len() == nx));
        // The next line's sources and destinations lie one line of storage further.
        let next_line = L::Q * stride;
        let mut k = k0;
        while k + V::LANES <= nx {
            if self.prefetch && prefetch::opens_cache_line::<S>(k, V::LANES) {
                L::for_each_direction(
                    #[inline(always)]
                    |i| prefetch::prefetch(sources[i], next_line + k),
                );
            }
            let mut f = L::pops_from_fn(|_| V::splat(token, T::zero()));
            L::for_each_direction(
                #[inline(always)]
                |i| f[i] = S::load_lanes::<V>(token, &sources[i][k..k + V::LANES], weights[i]),
            );
            if F::ACTIVE {
                let fv = force.lanes::<V>(token, k, y, z);
                collision.collide(&mut f, Some(&fv));
            } else {
                collision.collide(&mut f, None);
            }
            L::for_each_direction(
                #[inline(always)]
                |i| S::store_lanes(f[i], &mut rows[i][k..k + V::LANES], weights[i]),
            );
            k += V::LANES;
        }
        k
    }
}

/// One line of an in-place step: where it sits and how far its reads and writes shift along x
/// (0 for the local step, 1 for the pushing one); its rows are passed in.
struct InPlaceLine<'a> {
    grid: &'a Grid,
    r: usize,
    first: usize,
    shift: usize,
    stride: usize,
    /// Whether to ask for the next line's rows ([`prefetch::wanted`]).
    prefetch: bool,
}

impl InPlaceLine<'_> {
    #[inline(always)]
    fn run_simd<X, L, C, F, T, S>(
        &self,
        simd: X,
        rows: &mut [&mut [S]; MAX_Q],
        collision: &C,
        force: &F,
    ) -> usize
    where
        X: fearless_simd::Simd,
        T: Real,
        S: Stored<T>,
        L: Lattice,
        C: Collision<L, T>,
        F: BodyForce<T>,
    {
        self.run::<L, T, S, T::Simd<X>, C, F>(simd, rows, 0, collision, force)
    }

    /// Updates cells `k0..` of the line in blocks of `V::LANES`; returns the first cell not done.
    ///
    /// f_i from slot i at x - shift c_i, f*_i to slot opp(i) at x + shift c_i.
    #[inline(always)]
    fn run<L, T, S, V, C, F>(
        &self,
        token: V::Token,
        handles: &mut [&mut [S]; MAX_Q],
        k0: usize,
        collision: &C,
        force: &F,
    ) -> usize
    where
        L: Lattice,
        T: Real,
        S: Stored<T>,
        V: Lane<Scalar = T>,
        C: Collision<L, T>,
        F: BodyForce<T>,
    {
        let nx = self.grid.nx();
        // Offsets of a block's reads and writes for c_x = -1, 0, +1; every row spans them (said
        // once here, so that the block bounds below are provably in range).
        let shift = self.shift;
        let (behind, at, ahead) = (self.first - shift, self.first, self.first + shift);
        // A local copy of the row handles, so that their lengths stay known across the stores.
        let mut local: [&mut [S]; MAX_Q] = core::mem::take(handles);
        let weights: L::Pops<T> = L::pops_from_fn(|i| T::c(L::W[i]));
        let rows = &mut local;
        assert!(rows[..L::Q].iter().all(|row| row.len() >= ahead + nx));
        let offset = |c: i32, sign: i32| match c * sign {
            1 => ahead,
            -1 => behind,
            _ => at,
        };
        let (y, z) = if F::ACTIVE {
            self.grid.line_coords(self.r)
        } else {
            (0, 0)
        };
        // The next line's rows lie one line of storage further, in both steps.
        let next_line = L::Q * self.stride + at;
        let mut k = k0;
        while k + V::LANES <= nx {
            if self.prefetch && prefetch::opens_cache_line::<S>(k, V::LANES) {
                L::for_each_direction(
                    #[inline(always)]
                    |i| prefetch::prefetch(rows[i], next_line + k),
                );
            }
            let mut f = L::pops_from_fn(|_| V::splat(token, T::zero()));
            L::for_each_direction(
                #[inline(always)]
                |i| {
                    let from = offset(L::C[i][0], -1) + k;
                    f[i] = S::load_lanes::<V>(token, &rows[i][from..from + V::LANES], weights[i]);
                },
            );
            if F::ACTIVE {
                let fv = force.lanes::<V>(token, k, y, z);
                collision.collide(&mut f, Some(&fv));
            } else {
                collision.collide(&mut f, None);
            }
            L::for_each_direction(
                #[inline(always)]
                |i| {
                    let to = offset(L::C[i][0], 1) + k;
                    // Opposite directions share a weight.
                    S::store_lanes(
                        f[i],
                        &mut rows[L::OPPOSITE[i]][to..to + V::LANES],
                        weights[i],
                    );
                },
            );
            k += V::LANES;
        }
        *handles = local;
        k
    }
}
