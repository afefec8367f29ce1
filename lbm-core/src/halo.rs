//! Halo rules: what the one-cell halo holds before each fused stream-and-collide.
//!
//! A rule fills the halo populations that interior cells will pull. Periodic copies wrap the
//! domain; a boundary crate can instead put there the populations that implement a wall, an inlet
//! or an outlet (and, in the storage of solid cells, those of an obstacle's links), so boundaries
//! cost nothing inside the kernel: the pull reads them like any neighbour.

use crate::lattice::Lattice;
use crate::populations::Populations;
use crate::real::Real;
use crate::storage::Stored;

/// Fills the halo of the post-collision populations (computed in `T`, stored as `S`) before
/// streaming.
pub trait HaloRule<L: Lattice, T: Real, S: Stored<T> = T>: Send + Sync {
    /// Fills `f`'s halo; `time` is the number of steps done so far. A rule may record what it
    /// measures on the way (e.g. the momentum exchanged with an obstacle).
    fn fill(&mut self, f: &mut Populations<L, T, S>, time: u64);

    /// Called after the stream-and-collide that followed [`HaloRule::fill`], with the new
    /// post-collision populations and `time` the number of steps done before it: a rule that
    /// acts on the collision of a few cells (an immersed boundary's forcing) completes it here,
    /// so that the state between steps is whole. Nothing by default.
    #[inline(always)]
    fn after_collision(&mut self, _f: &mut Populations<L, T, S>, _time: u64) {}
}

/// Periodic in every direction: the default.
#[derive(Clone, Copy, Debug, Default)]
pub struct Periodic;

impl<L: Lattice, T: Real, S: Stored<T>> HaloRule<L, T, S> for Periodic {
    fn fill(&mut self, f: &mut Populations<L, T, S>, _time: u64) {
        f.wrap_x();
        f.wrap_y();
        f.wrap_z();
    }
}
