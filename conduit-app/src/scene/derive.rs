//! The lattice a scene derives: grid, time step, relaxation time and lattice velocity, with every
//! value checked on the way (errors name the key and the allowed range).

use anyhow::{Result, ensure};

use lbm_core::units::{MACH_LIMIT, Units};

use super::check::{
    MAX_COEFFICIENT, MAX_DENSITY, MAX_EXPONENT, MAX_GRAVITY, MAX_LENGTH_M, MAX_SPEED,
    MAX_VISCOSITY, non_negative, non_negative_up_to, positive, positive_up_to, shown,
};
use super::{
    Derived, Fluid, ForceModel, InletProfile, MAX_CELLS, MAX_STEPS, MIN_CELLS_ACROSS, Scene,
};
use crate::dispatch::OperatorArg;

impl Scene {
    /// Checks every value and derives the lattice. Errors name the key and the allowed range.
    pub fn derive(&self) -> Result<Derived> {
        let c = &self.conduit;
        positive_up_to("conduit.length", c.length, MAX_LENGTH_M, "m")?;
        positive_up_to("conduit.height", c.height, MAX_LENGTH_M, "m")?;
        let f = &self.fluid;
        positive_up_to("fluid.density", f.density, MAX_DENSITY, "kg/m^3")?;
        positive_up_to("fluid.viscosity", f.viscosity, MAX_VISCOSITY, "m^2/s")?;
        non_negative_up_to("fluid.gravity", f.gravity, MAX_GRAVITY, "m/s^2")?;
        let i = &self.inlet;
        positive_up_to("inlet.max_velocity", i.max_velocity, MAX_SPEED, "m/s")?;
        // Profile-specific values are checked whatever the profile: a scene that switches
        // profile later must not carry a value no physics allows.
        positive_up_to("inlet.exponent", i.exponent, MAX_EXPONENT, "")?;
        non_negative("inlet.ramp_time", i.ramp_time, "s")?;
        if i.profile == InletProfile::BoundaryLayer {
            ensure!(
                i.boundary_layer_thickness > 0.0 && i.boundary_layer_thickness <= c.height,
                "inlet.boundary_layer_thickness = {} is out of range: (0, conduit.height = {}] m",
                i.boundary_layer_thickness,
                c.height
            );
        } else {
            // Unused here, but a value no physics allows is refused all the same; its bound by
            // the height applies once the profile uses it.
            positive_up_to(
                "inlet.boundary_layer_thickness",
                i.boundary_layer_thickness,
                MAX_LENGTH_M,
                "m (checked although only the \"boundary-layer\" profile uses it)",
            )?;
        }
        let l = &self.lattice;
        ensure!(
            l.cells_across >= MIN_CELLS_ACROSS && l.cells_across <= 100_000,
            "lattice.cells_across = {} is out of range: {MIN_CELLS_ACROSS} ..= 100000",
            l.cells_across
        );
        let mach_velocity = MACH_LIMIT / 3f64.sqrt();
        ensure!(
            l.lattice_velocity > 0.0 && l.lattice_velocity < mach_velocity,
            "lattice.lattice_velocity = {} is out of range: (0, {mach_velocity:.4}) (Mach < {MACH_LIMIT})",
            l.lattice_velocity
        );
        non_negative("lattice.entropic_threshold", l.entropic_threshold, "")?;
        ensure!(
            l.entropy_limit > 0.0,
            "lattice.entropy_limit = {} is out of range: a number > 0 (inf: no limiter)",
            l.entropy_limit
        );
        positive_up_to("lattice.trt_magic", l.trt_magic, MAX_COEFFICIENT, "")?;
        let units = Units::new(
            c.height,
            l.cells_across as f64,
            i.max_velocity,
            f.viscosity,
            f.density,
            l.lattice_velocity,
        )
        .map_err(|e| {
            // tau - 1/2 = 3 nu dt / dx^2 = 3 viscosity lattice_velocity cells_across / (max_velocity
            // height): the viscosity is named first, the grid keys are the other remedies.
            anyhow::anyhow!(
                "fluid.viscosity = {:e} m^2/s is out of range for this lattice: with inlet.max_velocity = {} m/s, lattice.cells_across = {} and lattice.lattice_velocity = {} it gives {e}; the lattice viscosity nu dt/dx^2 = viscosity x lattice_velocity x cells_across / (max_velocity x height) must stay > 0: raise fluid.viscosity, lattice.cells_across or lattice.lattice_velocity",
                f.viscosity,
                i.max_velocity,
                l.cells_across,
                l.lattice_velocity
            )
        })?;
        let (dx, dt) = (units.dx, units.dt);
        let cells_long = c.length / dx;
        ensure!(
            cells_long * l.cells_across as f64 <= MAX_CELLS as f64,
            "conduit.length = {} m is out of range for lattice.cells_across = {}: the grid would be {cells_long:.3e} x {} cells, at most {MAX_CELLS:.0e} cells in all (conduit.length <= {:.4e} m)",
            c.length,
            l.cells_across,
            l.cells_across,
            MAX_CELLS as f64 / l.cells_across as f64 * dx
        );
        let nx = cells_long.round() as usize;
        ensure!(
            nx >= MIN_CELLS_ACROSS,
            "conduit.length = {} m is {nx} cells long, out of range: at least {MIN_CELLS_ACROSS} cells (conduit.length >= {:.4e} m)",
            c.length,
            MIN_CELLS_ACROSS as f64 * dx
        );
        let r = &self.run;
        positive("run.duration", r.duration, "s")?;
        positive("run.trajectory_interval", r.trajectory_interval, "s")?;
        positive("run.health_interval", r.health_interval, "s")?;
        non_negative("run.field_interval", r.field_interval, "s (0: no fields)")?;
        let steps_wanted = r.duration / dt;
        ensure!(
            steps_wanted <= MAX_STEPS,
            "run.duration = {} s is out of range: it is {steps_wanted:.3e} steps of dt = {dt:.3e} s, at most {MAX_STEPS:.0e}",
            r.duration
        );
        // Times past the step counter's range would wrap it: each is held to MAX_STEPS steps.
        for (key, t) in [
            ("inlet.ramp_time", i.ramp_time),
            ("run.trajectory_interval", r.trajectory_interval),
            ("run.health_interval", r.health_interval),
            ("run.field_interval", r.field_interval),
        ] {
            ensure!(
                t / dt <= MAX_STEPS,
                "{key} = {} s is out of range: at most {:.3e} s ({MAX_STEPS:.0e} steps of dt = {dt:.3e} s)",
                shown(t),
                MAX_STEPS * dt
            );
        }
        let steps = units.steps_for(r.duration).max(1);
        let every = |t: f64| units.steps_for(t).max(1);
        self.check_particles(c, f, dx)?;
        self.check_validity()?;
        ensure!(
            self.particles.release_time.is_finite()
                && (0.0..=r.duration).contains(&self.particles.release_time),
            "particles.release_time = {} s is out of range: [0, run.duration = {} s]",
            self.particles.release_time,
            r.duration
        );
        if self.particles.coupling == super::SceneCoupling::ImmersedBoundary
            && self
                .particles
                .force_models
                .contains(&super::ForceModel::Resolved)
        {
            for (k, d) in self.particles.disk.iter().enumerate() {
                ensure!(
                    d.radius / dx >= 2.0,
                    "particles.disk[{k}].radius = {} m is {:.2} cells at lattice.cells_across = {}: particles.coupling = \"immersed-boundary\" needs at least 2 cells of radius (its markers' supports reach 1.5 cells each way)",
                    d.radius,
                    d.radius / dx,
                    self.lattice.cells_across
                );
            }
        }
        let cells_per_radius = self.particles.disk.iter().map(|d| d.radius / dx).collect();
        let speed = self.particle_speed_reference(f);
        let boundary_layer_cells: Vec<f64> = self
            .particles
            .disk
            .iter()
            .map(|d| {
                let diameter = 2.0 * d.radius;
                diameter / (speed * diameter / f.viscosity).sqrt() / dx
            })
            .collect();
        // The near-1/2 warning depends on the operator: the entropic ones are the remedy.
        let mut warnings: Vec<String> = units
            .warnings
            .iter()
            .filter(|w| !w.starts_with("relaxation time tau"))
            .cloned()
            .collect();
        if units.tau < lbm_core::units::TAU_WARN {
            match l.operator {
                OperatorArg::Bgk => warnings.push(format!(
                    "BGK at tau = {:.5}: expect the health monitor to stop the run; use lattice.operator = \"kbc\" (entropic) or raise lattice.cells_across",
                    units.tau
                )),
                OperatorArg::Trt => warnings.push(format!(
                    "TRT at tau = {:.5}: close to 1/2 TRT may be unstable; use lattice.operator = \"kbc\" (entropic) or raise lattice.cells_across",
                    units.tau
                )),
                OperatorArg::Entropic | OperatorArg::Kbc => {}
            }
        }
        let thinnest = boundary_layer_cells
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if thinnest < 1.0 && self.particles.force_models.contains(&ForceModel::Resolved) {
            warnings.push(format!(
                "the resolved disks' boundary layers, d / sqrt(Re_p) at the reference speed {speed:.3} m/s, span {thinnest:.2} cells at the thinnest (under one): their torques are under-resolved, a disk carried across the grid while it falls turns the wrong way, and its path converges slowly under refinement (docs/validity.md)"
            ));
        }
        let immersed = self.particles.coupling == super::SceneCoupling::ImmersedBoundary
            && self.particles.force_models.contains(&ForceModel::Resolved);
        let smallest = self
            .particles
            .disk
            .iter()
            .map(|d| d.radius / dx)
            .fold(f64::INFINITY, f64::min);
        if immersed && smallest < 3.0 {
            warnings.push(format!(
                "the immersed-boundary disks are {smallest:.2} cells in radius at the smallest: under 3 the fluid the markers force rivals a disk's rotational inertia and the explicit coupling may diverge (a sand disk's spin grows at 2 cells and tau 0.5005, docs/validity.md); raise lattice.cells_across"
            ));
        }
        Ok(Derived {
            dx,
            dt,
            nx,
            ny: l.cells_across,
            tau: units.tau,
            lattice_viscosity: units.viscosity_to_lattice(f.viscosity),
            mach: units.mach,
            reynolds: i.max_velocity * c.height / f.viscosity,
            steps,
            trajectory_every: every(r.trajectory_interval),
            field_every: if r.field_interval > 0.0 {
                every(r.field_interval)
            } else {
                0
            },
            health_every: every(r.health_interval),
            ramp_steps: units.steps_for(i.ramp_time),
            release_steps: units.steps_for(self.particles.release_time),
            particle_speed_reference: speed * dt / dx,
            cells_per_radius,
            boundary_layer_cells,
            lattice_gravity: if self.effects.gravity {
                units.acceleration_to_lattice(f.gravity)
            } else {
                0.0
            },
            warnings,
        })
    }

    /// The speed (m/s) a disk's speed is bounded by: the larger of the inlet's peak and the
    /// settling speed scale of the largest disk (gravity on).
    fn particle_speed_reference(&self, f: &Fluid) -> f64 {
        let ratio = self.particles.density / f.density;
        let settling = self
            .particles
            .disk
            .iter()
            .map(|d| {
                let g = if self.effects.gravity { f.gravity } else { 0.0 };
                (core::f64::consts::PI * 2.0 * d.radius * (ratio - 1.0).abs() * g / 2.0).sqrt()
            })
            .fold(0.0, f64::max);
        self.inlet.max_velocity.max(settling)
    }
}
