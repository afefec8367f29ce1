//! The fluid velocity around each disk, gathered from the ranks that hold it: what a decomposed
//! channel hands the explicit force model (a module of its own, below both the fluid side's
//! trait and the ranked channel that fills it).

use lbm_particles::{Disk, FlowField};

/// Fluid velocity of the cells of a box around each disk, gathered from the ranks that hold
/// them: what the explicit model samples (the centre, the top and bottom, half a cell around
/// the centre, each by bilinear interpolation).
pub struct Patches {
    pub(super) nx: usize,
    pub(super) ny: usize,
    /// Each box: first column, first row, columns, and its velocities row by row.
    pub(super) boxes: Vec<([usize; 2], usize, Vec<[f64; 2]>)>,
}

/// Cells beyond a disk's radius that its patch holds (the explicit model reads up to two).
const PATCH_MARGIN: f64 = 3.0;

impl Patches {
    /// The boxes around `disks` on an `nx` x `ny` grid: (first cell, last cell + 1).
    pub(super) fn boxes(disks: &[Disk], nx: usize, ny: usize) -> Vec<([usize; 2], [usize; 2])> {
        disks
            .iter()
            .map(|d| {
                let reach = d.radius + PATCH_MARGIN;
                let lo = |c: f64| (c - reach).floor().max(0.0) as usize;
                let hi = |c: f64, n: usize| ((c + reach).ceil().max(0.0) as usize + 1).min(n);
                (
                    [lo(d.center[0]).min(nx - 1), lo(d.center[1]).min(ny - 1)],
                    [hi(d.center[0], nx), hi(d.center[1], ny)],
                )
            })
            .collect()
    }
}

impl FlowField for Patches {
    fn nx(&self) -> usize {
        self.nx
    }
    fn ny(&self) -> usize {
        self.ny
    }
    fn cell_velocity(&self, x: usize, y: usize) -> [f64; 2] {
        for (start, width, values) in &self.boxes {
            if (start[0]..start[0] + width).contains(&x) && y >= start[1] {
                let k = (y - start[1]) * width + x - start[0];
                if let Some(v) = values.get(k) {
                    return *v;
                }
            }
        }
        panic!(
            "the explicit model sampled cell ({x}, {y}), outside the patches gathered around the disks"
        )
    }
}
