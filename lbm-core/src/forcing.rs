//! Body forces, applied in the collision by the Guo et al. (2002) scheme.

use crate::lane::Lane;
use crate::lattice::Lattice;
use crate::moments::c_dot;
use crate::real::Real;

/// The Guo et al. (2002) source of direction `i` before its relaxation factor, S_i / w_i =
/// 3 c_i.F - 3 u.F + 9 (c_i.u)(c_i.F), with `u_dot_f3` = 3 u.F (from `collision_moments`). Every
/// operator adds it as `(1 - omega/2) w_i S_i / w_i` at its own rate omega; written once, here.
#[inline(always)]
pub fn guo_source<L: Lattice, V: Lane>(
    i: usize,
    u: &[V; 3],
    force: &[V; 3],
    u_dot_f3: V,
    zero: V,
) -> V {
    let cf = c_dot::<L, V>(i, force, zero);
    let cu = c_dot::<L, V>(i, u, zero);
    cf * V::Scalar::c(3.0) - u_dot_f3 + cu * cf * V::Scalar::c(9.0)
}

/// The Guo source of direction `i` (see [`guo_source`]) split into its parts even and odd in
/// c_i: (9 (c_i.u)(c_i.F) - 3 u.F, 3 c_i.F), for operators that relax the two at different
/// rates (TRT).
#[inline(always)]
pub fn guo_source_parts<L: Lattice, V: Lane>(
    i: usize,
    u: &[V; 3],
    force: &[V; 3],
    u_dot_f3: V,
    zero: V,
) -> (V, V) {
    let cf = c_dot::<L, V>(i, force, zero);
    let cu = c_dot::<L, V>(i, u, zero);
    (
        cu * cf * V::Scalar::c(9.0) - u_dot_f3,
        cf * V::Scalar::c(3.0),
    )
}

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
