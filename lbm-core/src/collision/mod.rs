//! Collision operators: the local relaxation of one cell's populations.

mod bgk;
mod trt;

pub use bgk::Bgk;
pub use trt::Trt;

use crate::error::LbmError;
use crate::lane::Lane;
use crate::lattice::Lattice;
use crate::real::Real;

/// A collision operator for lattice `L` in precision `T`.
///
/// `collide` is written once over lanes `V`: the kernel calls it with `V = T` for one cell and with
/// a SIMD vector for a block of neighbouring cells. `force` is the body-force density (Guo et al.
/// 2002) or `None`; kernels pass a compile-time `None` when there is no force, so the forcing
/// terms vanish from the generated code.
pub trait Collision<L: Lattice, T: Real>: Send + Sync {
    /// Short name, e.g. `"bgk"`.
    fn name(&self) -> &'static str;
    /// Relaxation time of the shear modes; sets the viscosity nu = cs^2 (tau - 1/2).
    fn relaxation_time(&self) -> T;
    /// Relaxes the populations `f` of one cell or lane block in place.
    fn collide<V: Lane<Scalar = T>>(&self, f: &mut L::Pops<V>, force: Option<&[V; 3]>);
}

/// Checks tau > 1/2 (positive viscosity), naming `name` in the error.
pub(crate) fn check_tau(tau: f64) -> Result<(), LbmError> {
    if tau <= 0.5 || !tau.is_finite() {
        return Err(LbmError::RelaxationTime { tau });
    }
    Ok(())
}

/// Kinematic viscosity nu = cs^2 (tau - 1/2) in lattice units.
pub fn viscosity_from_tau(tau: f64) -> f64 {
    (tau - 0.5) / 3.0
}

/// Relaxation time tau = nu / cs^2 + 1/2 for a lattice viscosity `nu`.
pub fn tau_from_viscosity(nu: f64) -> f64 {
    3.0 * nu + 0.5
}
