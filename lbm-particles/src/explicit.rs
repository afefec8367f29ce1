//! Explicit hydrodynamic force model (Wiberg & Smith 1985, J. Geophys. Res. 90(C4):7341, as used
//! by Dolansky's conduit paper, Eq. 1): the particle does not block the fluid; its force comes from
//! the fluid velocity sampled at its position,
//!
//! F = rho A C_D/2 |v_r| v_r + m_f C_m du/dt + rho A C_L/2 (v_rT^2 - v_rB^2) e_y
//!
//! with v_r = u(X) - v the relative velocity, A = 2 r the projected area per unit depth, m_f =
//! rho pi r^2 the displaced fluid mass, v_rT and v_rB the streamwise relative velocities at the top
//! and bottom of the disk (X +- r e_y; [`LiftVelocity`] selects the paper's printed magnitude
//! instead) and e_y pointing away from the bed. Gravity with buoyancy is added by
//! [`crate::Particles`]. The added-mass reaction -m_f C_m dv/dt moves to the left-hand side as
//! [`crate::Particles::added_mass`] = C_m, so that (m + C_m m_f) dv/dt = F is solved without an
//! explicit-in-time added-mass instability; du/dt is the change of the sampled fluid velocity along
//! the particle path over the last step.
//!
//! Torque: the exact Navier-Stokes solution for a circular cylinder rotating in fluid that rotates
//! at Omega_f at its centre gives 4 pi mu r^2 (Omega_f - omega) per unit depth (the steady rotlet,
//! u_theta = omega r^2 / s, e.g. Batchelor 1967, An Introduction to Fluid Dynamics, Sec. 4.5), with
//! Omega_f half the fluid vorticity.
//!
//! Lift, added mass and rotation are compile-time switches ([`On`]/[`Off`](crate::Off)):
//! a switched-off term is not sampled or computed at all.

use core::marker::PhantomData;

use crate::disk::Disk;
use crate::effects::{On, Switch};

/// Drag coefficient C_D as a function of the particle Reynolds number Re = |v_r| 2 r / nu.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DragLaw {
    /// Circular cylinder (the 2D disk): Lamb's Oseen solution C_D = 8 pi / (Re (2.002 - ln Re))
    /// below Re = 1 (Lamb 1911, Phil. Mag. 21:112) and White's fit C_D = 1 + 10 Re^(-2/3) for
    /// 1 <= Re <= 2e5 (White, Viscous Fluid Flow, McGraw-Hill, cylinder curve fit). The two meet
    /// with a 14% step at Re = 1; the default.
    Cylinder,
    /// Sphere (Schiller & Naumann 1933): C_D = 24/Re (1 + 0.15 Re^0.687) below Re = 1000, 0.44
    /// above; for users who model the disks as sections of spheres, as Wiberg & Smith did.
    Sphere,
    /// A constant C_D (tests, calibration).
    Constant(f64),
}

impl DragLaw {
    /// C_D at Reynolds number `re` (> 0).
    pub fn coefficient(self, re: f64) -> f64 {
        match self {
            DragLaw::Cylinder if re < 1.0 => 8.0 * core::f64::consts::PI / (re * (2.002 - re.ln())),
            DragLaw::Cylinder => 1.0 + 10.0 * re.powf(-2.0 / 3.0),
            DragLaw::Sphere if re < 1000.0 => 24.0 / re * (1.0 + 0.15 * re.powf(0.687)),
            DragLaw::Sphere => 0.44,
            DragLaw::Constant(c) => c,
        }
    }

    /// Drag force per unit depth on a disk of radius `radius` moving at `relative` = u - v through
    /// fluid of density `density` and kinematic viscosity `viscosity`: rho r C_D |v_r| v_r.
    pub fn force(self, relative: [f64; 2], radius: f64, density: f64, viscosity: f64) -> [f64; 2] {
        let speed = (relative[0] * relative[0] + relative[1] * relative[1]).sqrt();
        if speed == 0.0 {
            return [0.0; 2];
        }
        let re = speed * 2.0 * radius / viscosity;
        // rho A C_D / 2 with A = 2 r per unit depth.
        let k = density * radius * self.coefficient(re) * speed;
        [k * relative[0], k * relative[1]]
    }
}

/// A fluid velocity field the explicit model samples: cell-centred values, cell (x, y) centred at
/// (x + 1/2, y + 1/2) as in [`crate::DiskCoupling`].
pub trait FlowField {
    /// Cells along x.
    fn nx(&self) -> usize;
    /// Cells along y.
    fn ny(&self) -> usize;
    /// Fluid velocity of cell (x, y); zero (the wall velocity) for solid cells.
    fn cell_velocity(&self, x: usize, y: usize) -> [f64; 2];

    /// Bilinear interpolation at point `p`, clamped to the outermost cell centres.
    fn velocity_at(&self, p: [f64; 2]) -> [f64; 2] {
        let locate = |coord: f64, n: usize| {
            let s = (coord - 0.5).clamp(0.0, (n - 1) as f64);
            let i = (s.floor() as usize).min(n.saturating_sub(2));
            (i, s - i as f64)
        };
        let (i, tx) = locate(p[0], self.nx());
        let (j, ty) = locate(p[1], self.ny());
        let (i1, j1) = ((i + 1).min(self.nx() - 1), (j + 1).min(self.ny() - 1));
        let (a, b) = (self.cell_velocity(i, j), self.cell_velocity(i1, j));
        let (c, d) = (self.cell_velocity(i, j1), self.cell_velocity(i1, j1));
        [0, 1].map(|k| {
            (1.0 - ty) * ((1.0 - tx) * a[k] + tx * b[k]) + ty * ((1.0 - tx) * c[k] + tx * d[k])
        })
    }

    /// Fluid vorticity du_y/dx - du_x/dy at `p`, by central differences of the interpolated field
    /// over one cell.
    fn vorticity_at(&self, p: [f64; 2]) -> f64 {
        let (e, w) = (
            self.velocity_at([p[0] + 0.5, p[1]]),
            self.velocity_at([p[0] - 0.5, p[1]]),
        );
        let (n, s) = (
            self.velocity_at([p[0], p[1] + 0.5]),
            self.velocity_at([p[0], p[1] - 0.5]),
        );
        (e[1] - w[1]) - (n[0] - s[0])
    }
}

/// A velocity field held as a slice of cell values, row-major (index y * nx + x).
#[derive(Clone, Copy, Debug)]
pub struct VelocityGrid<'a> {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell velocities.
    pub velocity: &'a [[f64; 2]],
}

impl FlowField for VelocityGrid<'_> {
    fn nx(&self) -> usize {
        self.nx
    }
    fn ny(&self) -> usize {
        self.ny
    }
    fn cell_velocity(&self, x: usize, y: usize) -> [f64; 2] {
        self.velocity[y * self.nx + x]
    }
}

/// Which relative velocity the lift squares at the disk's top and bottom.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum LiftVelocity {
    /// The streamwise component u - v_x, as Wiberg & Smith (1985) define their lift from the
    /// velocities above and below the grain (their u_T, u_B): the default.
    #[default]
    Streamwise,
    /// The whole relative velocity |u - v|, as Dolansky's Eq. 1 prints v_rT^2 - v_rB^2; it differs
    /// from the streamwise form by the squares of the vertical parts.
    Magnitude,
}

/// Lift coefficient default C_L = 0.2: Wiberg & Smith (1985) from Chepil's data (the value is
/// recorded as unconfirmed in `refdata/saltation_model_reference.csv`).
pub const DEFAULT_LIFT_COEFFICIENT: f64 = 0.2;

/// Added-mass coefficient default C_m = 1: the potential-flow value of a circular cylinder
/// (Batchelor 1967, Sec. 6.4); Wiberg & Smith's spheres use 0.5.
pub const DEFAULT_ADDED_MASS_COEFFICIENT: f64 = 1.0;

/// The explicit force model for a set of disks: coefficients, the fluid's properties, and the fluid
/// velocity each disk saw at the last step (for du/dt). `L` switches lift, `M` added mass, `R` the
/// torque.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct ExplicitForces<L: Switch = On, M: Switch = On, R: Switch = On> {
    /// Drag coefficient law.
    pub drag: DragLaw,
    /// Lift coefficient C_L.
    pub lift_coefficient: f64,
    /// Added-mass coefficient C_m.
    pub added_mass_coefficient: f64,
    /// The relative velocity the lift squares.
    #[cfg_attr(feature = "serde", serde(default))]
    pub lift_velocity: LiftVelocity,
    /// Fluid density rho.
    pub fluid_density: f64,
    /// Kinematic viscosity nu.
    pub viscosity: f64,
    previous_fluid_velocity: Vec<Option<[f64; 2]>>,
    _effects: PhantomData<(L, M, R)>,
}

/// The hydrodynamic force on one disk split by term (per unit depth).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForceTerms {
    /// Drag.
    pub drag: [f64; 2],
    /// Lift.
    pub lift: [f64; 2],
    /// Fluid-acceleration part of the added-mass force, m_f C_m du/dt.
    pub added_mass: [f64; 2],
    /// Torque about the centre.
    pub torque: f64,
}

impl ForceTerms {
    /// Sum of the force terms.
    pub fn total(&self) -> [f64; 2] {
        [0, 1].map(|k| self.drag[k] + self.lift[k] + self.added_mass[k])
    }
}

impl<L: Switch, M: Switch, R: Switch> ExplicitForces<L, M, R> {
    /// The model for a fluid of `fluid_density` and kinematic `viscosity`, with the default
    /// coefficients.
    pub fn new(fluid_density: f64, viscosity: f64) -> Self {
        Self {
            drag: DragLaw::Cylinder,
            lift_coefficient: DEFAULT_LIFT_COEFFICIENT,
            added_mass_coefficient: DEFAULT_ADDED_MASS_COEFFICIENT,
            lift_velocity: LiftVelocity::default(),
            fluid_density,
            viscosity,
            previous_fluid_velocity: Vec::new(),
            _effects: PhantomData,
        }
    }

    /// The coefficient to set as [`crate::Particles::added_mass`]: C_m with added mass on, 0 off.
    pub fn left_hand_added_mass(&self) -> f64 {
        if M::ON {
            self.added_mass_coefficient
        } else {
            0.0
        }
    }

    /// The force terms on each disk from `field`, `dt` being the time since the previous call (for
    /// du/dt; the first call takes du/dt = 0).
    pub fn terms<F: FlowField + ?Sized>(
        &mut self,
        disks: &[Disk],
        field: &F,
        dt: f64,
    ) -> Vec<ForceTerms> {
        self.previous_fluid_velocity.resize(disks.len(), None);
        let rho = self.fluid_density;
        disks
            .iter()
            .zip(self.previous_fluid_velocity.iter_mut())
            .map(|(d, previous)| {
                let u = field.velocity_at(d.center);
                let relative = [u[0] - d.velocity[0], u[1] - d.velocity[1]];
                let mut t = ForceTerms {
                    drag: self.drag.force(relative, d.radius, rho, self.viscosity),
                    ..ForceTerms::default()
                };
                if L::ON {
                    let r = d.radius;
                    let top = field.velocity_at([d.center[0], d.center[1] + r]);
                    let bottom = field.velocity_at([d.center[0], d.center[1] - r]);
                    let square = |w: [f64; 2]| match self.lift_velocity {
                        LiftVelocity::Streamwise => (w[0] - d.velocity[0]).powi(2),
                        LiftVelocity::Magnitude => {
                            (w[0] - d.velocity[0]).powi(2) + (w[1] - d.velocity[1]).powi(2)
                        }
                    };
                    // rho A C_L / 2 with A = 2 r per unit depth.
                    t.lift[1] = rho * r * self.lift_coefficient * (square(top) - square(bottom));
                }
                if M::ON {
                    if let Some(p) = *previous
                        && dt > 0.0
                    {
                        let m_f = rho * d.area();
                        let c = m_f * self.added_mass_coefficient / dt;
                        t.added_mass = [c * (u[0] - p[0]), c * (u[1] - p[1])];
                    }
                    *previous = Some(u);
                }
                if R::ON {
                    let fluid_rotation = 0.5 * field.vorticity_at(d.center);
                    let mu = rho * self.viscosity;
                    t.torque = 4.0
                        * core::f64::consts::PI
                        * mu
                        * d.radius
                        * d.radius
                        * (fluid_rotation - d.omega);
                }
                t
            })
            .collect()
    }

    /// Total force and torque on each disk from `field`, written into `forces` and `torques`.
    pub fn forces<F: FlowField + ?Sized>(
        &mut self,
        disks: &[Disk],
        field: &F,
        dt: f64,
        forces: &mut Vec<[f64; 2]>,
        torques: &mut Vec<f64>,
    ) {
        let terms = self.terms(disks, field, dt);
        forces.clear();
        torques.clear();
        forces.extend(terms.iter().map(ForceTerms::total));
        torques.extend(terms.iter().map(|t| t.torque));
    }
}
