//! Physical <-> lattice unit conversion.

use crate::collision::tau_from_viscosity;
use crate::error::LbmError;

/// Largest lattice Mach number accepted when setting up a run (compressibility error ~ Ma^2).
pub const MACH_LIMIT: f64 = 0.3;
/// Mach number above which a warning is given.
pub const MACH_WARN: f64 = 0.15;
/// Relaxation time below which a warning is given (BGK becomes fragile close to 1/2).
pub const TAU_WARN: f64 = 0.51;

/// Conversion factors between physical (SI) and lattice units: dx (m), dt (s), rho0 (kg/m^3).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Units {
    /// Lattice spacing in metres.
    pub dx: f64,
    /// Time step in seconds.
    pub dt: f64,
    /// Reference density in kg/m^3 (lattice density 1).
    pub density: f64,
    /// Lattice relaxation time for the given viscosity.
    pub tau: f64,
    /// Characteristic velocity in lattice units.
    pub lattice_velocity: f64,
    /// Lattice Mach number of the characteristic velocity, u / cs.
    pub mach: f64,
    /// Warnings about parameters close to their limits.
    pub warnings: Vec<String>,
}

impl Units {
    /// Units for a characteristic `length` (m) resolved by `cells` cells, a characteristic
    /// `velocity` (m/s) represented by `lattice_velocity`, a kinematic `viscosity` (m^2/s) and a
    /// `density` (kg/m^3). Rejects tau <= 1/2 and Mach >= 0.3, naming the quantity.
    pub fn new(
        length: f64,
        cells: f64,
        velocity: f64,
        viscosity: f64,
        density: f64,
        lattice_velocity: f64,
    ) -> Result<Self, LbmError> {
        positive("length", length)?;
        positive("cells", cells)?;
        positive("velocity", velocity)?;
        positive("viscosity", viscosity)?;
        positive("density", density)?;
        positive("lattice velocity", lattice_velocity)?;
        let dx = length / cells;
        let dt = lattice_velocity * dx / velocity;
        let nu_lattice = viscosity * dt / (dx * dx);
        let tau = tau_from_viscosity(nu_lattice);
        if tau <= 0.5 || tau.is_nan() {
            return Err(LbmError::RelaxationTime { tau });
        }
        let mach = lattice_velocity / (1.0f64 / 3.0).sqrt();
        if mach >= MACH_LIMIT {
            return Err(LbmError::Mach {
                mach,
                velocity: lattice_velocity,
                limit: MACH_LIMIT,
            });
        }
        let mut warnings = Vec::new();
        if tau < TAU_WARN {
            warnings.push(format!(
                "relaxation time tau = {tau:.5} is close to 1/2: BGK may be unstable, consider TRT or the entropic operator or a finer grid"
            ));
        }
        if mach > MACH_WARN {
            warnings.push(format!(
                "lattice Mach number {mach:.3} > {MACH_WARN}: compressibility errors ~ Ma^2 grow"
            ));
        }
        Ok(Self {
            dx,
            dt,
            density,
            tau,
            lattice_velocity,
            mach,
            warnings,
        })
    }

    /// Physical velocity (m/s) -> lattice velocity.
    pub fn velocity_to_lattice(&self, u: f64) -> f64 {
        u * self.dt / self.dx
    }
    /// Lattice velocity -> physical velocity (m/s).
    pub fn velocity_to_physical(&self, u: f64) -> f64 {
        u * self.dx / self.dt
    }
    /// Physical time (s) -> number of steps (rounded to nearest).
    pub fn steps_for(&self, time: f64) -> u64 {
        (time / self.dt).round() as u64
    }
    /// Physical viscosity (m^2/s) -> lattice viscosity.
    pub fn viscosity_to_lattice(&self, nu: f64) -> f64 {
        nu * self.dt / (self.dx * self.dx)
    }
    /// Physical acceleration [m/s^2] -> lattice acceleration.
    pub fn acceleration_to_lattice(&self, a: f64) -> f64 {
        a * self.dt * self.dt / self.dx
    }
    /// Lattice force density -> physical force density [N/m^3].
    pub fn force_density_to_physical(&self, f: f64) -> f64 {
        f * self.density * self.dx / (self.dt * self.dt)
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), LbmError> {
    if value <= 0.0 || !value.is_finite() {
        return Err(LbmError::OutOfRange {
            name,
            value,
            allowed: "a finite value > 0",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn water_channel_conversion_round_trips() {
        // 5 cm channel, 100 cells, 0.3 m/s as lattice 0.05, water.
        let u = Units::new(0.05, 100.0, 0.3, 1e-6, 1000.0, 0.05).unwrap();
        assert!((u.dx - 5e-4).abs() < 1e-15);
        assert!((u.velocity_to_physical(u.velocity_to_lattice(0.3)) - 0.3).abs() < 1e-12);
        assert!((u.velocity_to_lattice(0.3) - 0.05).abs() < 1e-12);
        let nu = u.viscosity_to_lattice(1e-6);
        assert!((u.tau - (3.0 * nu + 0.5)).abs() < 1e-15);
        assert!(u.tau > 0.5);
    }

    #[test]
    fn rejects_high_mach_naming_it() {
        let err = Units::new(1.0, 100.0, 1.0, 1e-3, 1000.0, 0.2).unwrap_err();
        assert!(matches!(err, LbmError::Mach { .. }));
        assert!(err.to_string().contains("Mach"));
        assert!(err.to_string().contains("< 0.3"));
    }

    #[test]
    fn rejects_tau_at_or_below_half() {
        // Vanishing viscosity -> tau = 1/2 exactly.
        let err = Units::new(1.0, 100.0, 1.0, 1e-30, 1000.0, 0.05).unwrap_err();
        assert!(matches!(err, LbmError::RelaxationTime { .. }));
        assert!(err.to_string().contains("tau must be > 0.5"));
    }

    #[test]
    fn warns_near_limits() {
        let u = Units::new(0.05, 100.0, 0.3, 1e-6, 1000.0, 0.05).unwrap();
        assert!(u.tau < TAU_WARN);
        assert!(!u.warnings.is_empty());
    }
}
