//! Inlet velocity profiles across a side, optionally ramped up smoothly in time.

/// The shape of a velocity profile across a side of height `H` (coordinate `s` in [0, H]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// The same velocity everywhere.
    Uniform,
    /// Poiseuille: 4 s (H - s) / H^2, peak 1 at mid-height.
    Parabolic,
    /// Closed-conduit power law (1 - |2 s / H - 1|)^(1/n), peak 1 on the centreline; n = 7 is the
    /// classic turbulent-pipe exponent (Nikuradse; e.g. Schlichting, Boundary-Layer Theory).
    PowerLaw {
        /// Exponent denominator n (u ~ distance^(1/n)).
        n: f64,
    },
    /// Boundary-layer power law (s / delta)^(1/n), clipped at 1 above s = delta.
    BoundaryLayer {
        /// Boundary-layer thickness (same units as `H`).
        delta: f64,
        /// Exponent denominator n.
        n: f64,
    },
}

impl Shape {
    /// Value in [0, 1] at `s` across a side of height `height`.
    pub fn at(&self, s: f64, height: f64) -> f64 {
        let s = s.clamp(0.0, height);
        match *self {
            Shape::Uniform => 1.0,
            Shape::Parabolic => 4.0 * s * (height - s) / (height * height),
            Shape::PowerLaw { n } => (1.0 - (2.0 * s / height - 1.0).abs())
                .max(0.0)
                .powf(1.0 / n),
            Shape::BoundaryLayer { delta, n } => (s / delta).min(1.0).powf(1.0 / n),
        }
    }
}

/// A velocity profile normal to a side: `peak * shape(s)`, ramped from zero over `ramp_steps`
/// with (1 - cos(pi t / T)) / 2 so that the start causes no pressure shock, and optionally
/// pulsed as one half sine sin(pi t / T_p) over `pulse_steps` (zero after it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Profile {
    /// Shape across the side.
    pub shape: Shape,
    /// Peak velocity into the domain, lattice units.
    pub peak: f64,
    /// Steps of the smooth start (0: full velocity at once).
    pub ramp_steps: u64,
    /// Steps of a half-sine pulse from rest to the peak and back to rest (0: steady), the
    /// inflow of Schaefer & Turek's time-dependent case 2D-3.
    pub pulse_steps: u64,
}

impl Profile {
    /// A profile without ramp.
    pub fn new(shape: Shape, peak: f64) -> Self {
        Self {
            shape,
            peak,
            ramp_steps: 0,
            pulse_steps: 0,
        }
    }

    /// The same profile as one half-sine pulse over `steps` steps: peak sin(pi t / steps),
    /// then at rest.
    pub fn pulsed(mut self, steps: u64) -> Self {
        self.pulse_steps = steps;
        self
    }

    /// Pulse factor in [0, 1] at time step `time` (1 without a pulse).
    pub fn pulse(&self, time: u64) -> f64 {
        if self.pulse_steps == 0 {
            1.0
        } else if time >= self.pulse_steps {
            0.0
        } else {
            (std::f64::consts::PI * time as f64 / self.pulse_steps as f64).sin()
        }
    }

    /// The same profile ramped up over `steps` steps.
    pub fn ramped(mut self, steps: u64) -> Self {
        self.ramp_steps = steps;
        self
    }

    /// Ramp factor in [0, 1] at time step `time`.
    pub fn ramp(&self, time: u64) -> f64 {
        if time >= self.ramp_steps {
            1.0
        } else {
            0.5 * (1.0 - (std::f64::consts::PI * time as f64 / self.ramp_steps as f64).cos())
        }
    }

    /// Normal velocity at coordinate `s` of a side of height `height`, at time step `time`.
    pub fn velocity(&self, s: f64, height: f64, time: u64) -> f64 {
        self.scale(time) * self.shape.at(s, height)
    }

    /// The factor of the shape at time step `time`: the peak, ramped and pulsed.
    pub fn scale(&self, time: u64) -> f64 {
        self.peak * self.ramp(time) * self.pulse(time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The half-sine pulse starts and ends at rest and peaks half way.
    #[test]
    fn a_pulse_rises_to_the_peak_half_way_and_returns_to_rest() {
        let p = Profile::new(Shape::Uniform, 0.1).pulsed(800);
        assert_eq!(p.scale(0), 0.0);
        assert!((p.scale(400) - 0.1).abs() < 1e-15);
        assert!((p.scale(200) - 0.1 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
        assert_eq!(p.scale(800), 0.0);
        assert_eq!(p.scale(5000), 0.0);
        assert_eq!(Profile::new(Shape::Uniform, 0.1).scale(5000), 0.1);
    }

    #[test]
    fn shapes_peak_where_documented() {
        assert_eq!(Shape::Parabolic.at(5.0, 10.0), 1.0);
        assert_eq!(Shape::Parabolic.at(0.0, 10.0), 0.0);
        assert!((Shape::PowerLaw { n: 7.0 }.at(5.0, 10.0) - 1.0).abs() < 1e-15);
        assert!((Shape::PowerLaw { n: 7.0 }.at(2.5, 10.0) - 0.5f64.powf(1.0 / 7.0)).abs() < 1e-15);
        let bl = Shape::BoundaryLayer { delta: 2.0, n: 7.0 };
        assert_eq!(bl.at(4.0, 10.0), 1.0);
        assert!((bl.at(1.0, 10.0) - 0.5f64.powf(1.0 / 7.0)).abs() < 1e-15);
        assert_eq!(Shape::Uniform.at(0.3, 1.0), 1.0);
    }

    #[test]
    fn ramp_rises_smoothly_to_one() {
        let p = Profile::new(Shape::Uniform, 0.1).ramped(100);
        assert_eq!(p.velocity(0.0, 1.0, 0), 0.0);
        assert!((p.velocity(0.0, 1.0, 50) - 0.05).abs() < 1e-15);
        assert_eq!(p.velocity(0.0, 1.0, 100), 0.1);
        assert_eq!(p.velocity(0.0, 1.0, 1000), 0.1);
    }
}
