//! Body forces, applied in the collision by the Guo et al. (2002) scheme.

use crate::lane::Lane;
use crate::real::Real;

/// A body-force density field (force per unit volume, lattice units) acting on the fluid.
///
/// `ACTIVE = false` lets kernels drop every forcing term at compile time.
pub trait BodyForce<T: Real>: Send + Sync {
    /// Whether this force is present at all.
    const ACTIVE: bool;
    /// The force on the lane block starting at interior cell `(x, y, z)` and running along x.
    fn lanes<V: Lane<Scalar = T>>(&self, token: V::Token, x: usize, y: usize, z: usize) -> [V; 3];
}

/// No body force: costs nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoForce;

impl<T: Real> BodyForce<T> for NoForce {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn lanes<V: Lane<Scalar = T>>(&self, token: V::Token, _: usize, _: usize, _: usize) -> [V; 3] {
        [V::splat(token, T::zero()); 3]
    }
}

/// The same body-force density in every cell (e.g. a pressure gradient driving channel flow).
#[derive(Clone, Copy, Debug)]
pub struct UniformForce<T: Real>(pub [T; 3]);

impl<T: Real> BodyForce<T> for UniformForce<T> {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn lanes<V: Lane<Scalar = T>>(&self, token: V::Token, _: usize, _: usize, _: usize) -> [V; 3] {
        self.0.map(|component| V::splat(token, component))
    }
}
