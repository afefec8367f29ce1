//! The fused pull stream-and-collide step, parallel over lines, scalar or SIMD.
//!
//! Every interior cell pulls f_i from its neighbour at x - c_i (the halo supplies neighbours beyond
//! the edge), relaxes the pulled populations and writes them to the other buffer. Lines are
//! independent, so the result does not depend on how rayon splits them between threads.

use rayon::prelude::*;

use crate::collision::Collision;
use crate::forcing::BodyForce;
use crate::grid::Grid;
use crate::lane::Lane;
use crate::lattice::Lattice;
use crate::populations::Populations;
use crate::real::Real;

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

/// One fused pull stream + collide from `src` (halo filled) into `dst`.
pub fn stream_collide<L, T, C, F>(
    src: &Populations<L, T>,
    dst: &mut Populations<L, T>,
    collision: &C,
    force: &F,
    kernel: Kernel,
) where
    L: Lattice,
    T: Real,
    C: Collision<L, T>,
    F: BodyForce<T>,
{
    let grid = *src.grid();
    assert_eq!(grid, *dst.grid(), "source and destination grids differ");
    assert!(
        L::Q <= MAX_Q,
        "lattices with more than {MAX_Q} directions are not supported"
    );
    let len = src.line_len();
    let (row_stride, interior_start) = (src.row_stride(), src.interior_start());
    let src = src.data();
    let level = fearless_simd::Level::new();
    // Tasks of at least ~16k cells: small grids stay on one thread instead of paying for the split.
    let min_lines = (16_384 / grid.nx()).max(1);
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
            };
            match kernel {
                Kernel::Scalar => {
                    line.run::<L, T, C, F>((), out, 0, collision, force);
                }
                Kernel::Simd => {
                    fearless_simd::dispatch!(level, simd => line.run_simd::<_, L, C, F>(simd, out, collision, force));
                }
            }
        });
}

/// One line of the pull: the source buffer and where the line sits.
struct Line<'a, T> {
    grid: &'a Grid,
    src: &'a [T],
    r: usize,
    row_stride: usize,
    interior_start: usize,
}

impl<T: Real> Line<'_, T> {
    #[inline(always)]
    fn run_simd<S, L, C, F>(&self, simd: S, out: &mut [T], collision: &C, force: &F)
    where
        S: fearless_simd::Simd,
        L: Lattice,
        C: Collision<L, T>,
        F: BodyForce<T>,
    {
        let next = self.run::<L, T::Simd<S>, C, F>(simd, out, 0, collision, force);
        self.run::<L, T, C, F>((), out, next, collision, force);
    }

    /// Updates cells `k0..` of the line in blocks of `V::LANES`; returns the first cell not done.
    #[inline(always)]
    fn run<L, V, C, F>(
        &self,
        token: V::Token,
        out: &mut [T],
        k0: usize,
        collision: &C,
        force: &F,
    ) -> usize
    where
        L: Lattice,
        V: Lane<Scalar = T>,
        C: Collision<L, T>,
        F: BodyForce<T>,
    {
        let grid = self.grid;
        let nx = grid.nx();
        let stride = self.row_stride;
        let first = self.interior_start;
        let r = self.r as isize;
        let sources: L::Pops<&[T]> = L::pops_from_fn(|i| {
            let c = L::C[i];
            let rs = (r - grid.line_shift(c)) as usize;
            let start = (((rs * L::Q + i) * stride + first) as isize - c[0] as isize) as usize;
            &self.src[start..start + nx]
        });
        let (y, z) = if F::ACTIVE {
            grid.line_coords(self.r)
        } else {
            (0, 0)
        };
        // Destination rows cut to the interior, so that the block bounds below are provably in range.
        // (A fixed array rather than a Vec: no allocation per line.)
        let mut rows: [&mut [T]; MAX_Q] = Default::default();
        for (slot, row) in rows.iter_mut().zip(out.chunks_exact_mut(stride)) {
            *slot = &mut row[first..first + nx];
        }
        let mut k = k0;
        while k + V::LANES <= nx {
            let mut f = L::pops_from_fn(|_| V::splat(token, T::zero()));
            L::for_each_direction(
                #[inline(always)]
                |i| f[i] = V::load(token, &sources[i][k..k + V::LANES]),
            );
            if F::ACTIVE {
                let fv = force.lanes::<V>(token, k, y, z);
                collision.collide(&mut f, Some(&fv));
            } else {
                collision.collide(&mut f, None);
            }
            L::for_each_direction(
                #[inline(always)]
                |i| f[i].store(&mut rows[i][k..k + V::LANES]),
            );
            k += V::LANES;
        }
        k
    }
}
