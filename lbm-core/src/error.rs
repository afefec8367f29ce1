//! Errors of the core crate: each names the quantity and its allowed range.

/// What can be wrong with the parameters of a lattice Boltzmann run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LbmError {
    /// The relaxation time gives a non-positive viscosity.
    #[error(
        "relaxation time tau = {tau} is out of range: tau must be > 0.5 (nu = cs^2 (tau - 1/2) must be positive)"
    )]
    RelaxationTime {
        /// The rejected relaxation time.
        tau: f64,
    },
    /// The lattice velocity is too close to the lattice speed of sound.
    #[error(
        "lattice Mach number Ma = u/cs = {mach:.4} (u = {velocity:.4} in lattice units) is out of range: Ma must be < {limit}; lower the lattice velocity (a smaller time step) or refine the grid"
    )]
    Mach {
        /// The rejected Mach number.
        mach: f64,
        /// The lattice velocity it came from.
        velocity: f64,
        /// The largest accepted Mach number.
        limit: f64,
    },
    /// A grid dimension is too small.
    #[error("grid size {axis} = {value} is out of range: it must be at least {min}")]
    GridSize {
        /// Which axis (`"nx"`, `"ny"`, `"nz"`).
        axis: &'static str,
        /// The rejected size.
        value: usize,
        /// The smallest accepted size.
        min: usize,
    },
    /// A named parameter outside its allowed range.
    #[error("{name} = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        /// The parameter's name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
}
