//! The health and validity watch of a run: after each step the samples and checks due, the
//! verdict against the scene's validity limits, and the advice a failure prints.

use super::*;

/// Where a failing cell lies next to a disk (within two radii of its surface): which disk, how
/// far, and that the disk's near field is then the place to look.
fn near_disk(disks: &[Disk], cell: [usize; 3], dx: f64) -> Option<String> {
    let centre = [cell[0] as f64 + 0.5, cell[1] as f64 + 0.5];
    let (k, gap, disk) = disks
        .iter()
        .enumerate()
        .map(|(k, d)| {
            (
                k,
                (centre[0] - d.center[0]).hypot(centre[1] - d.center[1]) - d.radius,
                d,
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    (gap <= 2.0 * disk.radius).then(|| {
        format!(
            "; the cell is {gap:.1} cells from the surface of disk {k} (centre at x = {:.4} m, y = {:.4} m, {:.1} cells in radius): the disk's near field went unhealthy first",
            disk.center[0] * dx,
            disk.center[1] * dx,
            disk.radius
        )
    })
}

/// What to change after a health failure, given the operator and whether the failing cell lies
/// next to a disk of the resolved model with an entropic operator (`disk_limit`).
fn health_advice(operator: OperatorArg, disk_limit: bool, derived: &Derived) -> String {
    match operator {
        OperatorArg::Entropic | OperatorArg::Kbc if disk_limit => format!(
            "; this scene already uses an entropic operator and the resolved disk coupling is the weak point: a disk that lands or closes a gap squeezes the fluid by a pressure the lattice holds as a density change (docs/validity.md), so a lower lattice.lattice_velocity (now {:.3}; half of it takes twice the steps) may help, raising lattice.cells_across (now {}) may not help; particles.force_models = [\"explicit\"] avoids the resolved coupling",
            derived.mach / 3f64.sqrt(),
            derived.ny
        ),
        OperatorArg::Entropic | OperatorArg::Kbc => format!(
            "; this scene already uses an entropic operator: raise lattice.cells_across (now {}) so that tau - 1/2 = {:.1e} grows with the resolution, or try lattice.operator = \"{}\"",
            derived.ny,
            derived.tau - 0.5,
            if operator == OperatorArg::Kbc {
                "entropic"
            } else {
                "kbc"
            }
        ),
        _ => format!(
            "; set lattice.operator = \"kbc\" or \"entropic\" (the entropic family), or use a finer grid (raise lattice.cells_across, now {})",
            derived.ny
        ),
    }
}

impl Run {
    /// After a step: the trajectory sample and the health check due at it (a failure goes into
    /// the outcome).
    pub(super) fn monitor(&mut self) {
        let (step, total) = (self.outcome.steps, self.derived.steps);
        if step.is_multiple_of(self.derived.trajectory_every) || step == total {
            self.record_samples();
        }
        if step.is_multiple_of(self.derived.health_every) || step == total {
            if let Some(f) = self.particle_failure() {
                self.outcome.failure = Some(f);
                return;
            }
            for (m, model) in self.models.iter_mut().enumerate() {
                if let Err(e) = model.fluid.health(HEALTH_MACH_LIMIT) {
                    let near = model
                        .particles
                        .as_ref()
                        .and_then(|p| near_disk(p.disks(), e.cell, self.derived.dx));
                    let operator = self.scene.lattice.operator;
                    // Next to a resolved disk, with an entropic operator already, the
                    // generic remedies (a finer grid among them) do not apply; the advice
                    // says what does.
                    let disk_limit = model.resolved
                        && near.is_some()
                        && matches!(operator, OperatorArg::Entropic | OperatorArg::Kbc);
                    let advice = health_advice(operator, disk_limit, &self.derived);
                    let finding = e.finding();
                    let near = near.unwrap_or_default();
                    self.outcome.failure = Some(format!(
                        "model {}: {finding} (time {:.4} s){near}{advice}",
                        self.outcome.models[m],
                        step as f64 * self.derived.dt
                    ));
                    return;
                }
            }
            if let Some(f) = self.validity_failure() {
                self.outcome.failure = Some(f);
            }
        }
    }

    /// Updates each model's validity figures and returns the first limit of `[validity]` a
    /// model is past, with where and when.
    fn validity_failure(&mut self) -> Option<String> {
        let (dx, dt) = (self.derived.dx, self.derived.dt);
        let limits = self.scene.validity.clone();
        let cs = 1.0 / 3f64.sqrt();
        let time = self.outcome.steps as f64 * dt;
        let speed_limit = limits.max_particle_speed_ratio * self.derived.particle_speed_reference;
        let mut failure = None;
        self.outcome
            .validity
            .resize(self.models.len(), ModelValidity::default());
        let walls = walls(self.derived.nx, self.derived.ny);
        // The screens at the open ends hold disks in the conduit but are not fluid walls.
        let fluid_walls = &walls[2..];
        let cutoff = self.scene.particles.lubrication_cutoff_cells;
        for (m, model) in self.models.iter().enumerate() {
            let gaps = match (&model.particles, model.resolved) {
                (Some(p), true) => fluid::unresolved_gaps(
                    self.derived.nx,
                    self.derived.ny,
                    p.disks(),
                    fluid_walls,
                    cutoff,
                ),
                _ => Vec::new(),
            };
            let scan = model.fluid.scan(&gaps);
            let v = &mut self.outcome.validity[m];
            v.max_gap_density_deviation = v
                .max_gap_density_deviation
                .max(scan.max_gap_density_deviation);
            v.max_density_deviation = v.max_density_deviation.max(scan.max_density_deviation);
            v.max_mach = v.max_mach.max(scan.max_speed / cs);
            v.max_fluid_speed_m_s = v.max_fluid_speed_m_s.max(scan.max_speed * dx / dt);
            let name = &self.outcome.models[m];
            let operator = self.scene.lattice.operator;
            let step = self.outcome.steps;
            let derived = &self.derived;
            // Where and when, the nearest disk, and what to change: as for a health failure.
            let place = |cell: [usize; 2]| {
                let near = model
                    .particles
                    .as_ref()
                    .and_then(|p| near_disk(p.disks(), [cell[0], cell[1], 0], dx));
                let disk_limit = model.resolved
                    && near.is_some()
                    && matches!(operator, OperatorArg::Entropic | OperatorArg::Kbc);
                format!(
                    "at step {step}, cell ({}, {}) (x = {:.4} m, y = {:.4} m, time {time:.4} s){}; the run is not a valid solution{}",
                    cell[0],
                    cell[1],
                    (cell[0] as f64 + 0.5) * dx,
                    (cell[1] as f64 + 0.5) * dx,
                    near.unwrap_or_default(),
                    health_advice(operator, disk_limit, derived)
                )
            };
            if failure.is_none() && scan.max_density_deviation > limits.max_density_deviation {
                failure = Some(format!(
                    "model {name}: the fluid left the range of the incompressible model: |rho/rho0 - 1| = {:.4} is above validity.max_density_deviation = {} {}",
                    scan.max_density_deviation,
                    limits.max_density_deviation,
                    place(scan.density_cell)
                ));
            }
            if failure.is_none() && scan.max_speed / cs > limits.max_mach {
                failure = Some(format!(
                    "model {name}: the local Mach number {:.3} is above validity.max_mach = {} {}",
                    scan.max_speed / cs,
                    limits.max_mach,
                    place(scan.speed_cell)
                ));
            }
            let Some(p) = &model.particles else { continue };
            for (k, d) in p.disks().iter().enumerate() {
                let speed = d.velocity[0].hypot(d.velocity[1]);
                v.max_particle_speed_m_s = v.max_particle_speed_m_s.max(speed * dx / dt);
                v.max_particle_streamwise_speed_m_s = v
                    .max_particle_streamwise_speed_m_s
                    .max(d.velocity[0].abs() * dx / dt);
                if failure.is_none() && speed > speed_limit {
                    failure = Some(format!(
                        "model {name}: disk {k} moves at {:.3} m/s (time {time:.4} s), above validity.max_particle_speed_ratio = {} times the flow's reference speed {:.3} m/s: no flow of this scene moves a disk so fast; the {name} force model left its range",
                        speed * dx / dt,
                        limits.max_particle_speed_ratio,
                        self.derived.particle_speed_reference * dx / dt
                    ));
                }
            }
        }
        failure
    }

    /// The first disk of any model whose position, velocity or angular velocity is not finite.
    fn particle_failure(&self) -> Option<String> {
        for (m, model) in self.models.iter().enumerate() {
            let Some(p) = &model.particles else { continue };
            for (k, d) in p.disks().iter().enumerate() {
                let what = if !(d.center[0].is_finite() && d.center[1].is_finite()) {
                    "position"
                } else if !(d.velocity[0].is_finite() && d.velocity[1].is_finite()) {
                    "velocity"
                } else if !d.omega.is_finite() {
                    "angular velocity"
                } else {
                    continue;
                };
                return Some(format!(
                    "model {}: disk {k}: its {what} is not finite at step {} (time {:.4} s); the {} force model left its range: check fluid.viscosity, particles.density and the disk sizes against the grid",
                    self.outcome.models[m],
                    self.outcome.steps,
                    self.outcome.steps as f64 * self.derived.dt,
                    self.outcome.models[m],
                ));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failing_cell_next_to_a_disk_names_the_disk() {
        // Node (x, y) sits at (x + 1/2, y + 1/2): the cell (15, 10) is hypot(5.5, 0.5) - 4 = 1.52
        // cells from the surface of a disk of radius 4 centred at (10, 10).
        let disks = [
            Disk::at_rest([40.0, 10.0], 3.0, 2.5),
            Disk::at_rest([10.0, 10.0], 4.0, 2.5),
        ];
        let note = near_disk(&disks, [15, 10, 0], 1e-3).expect("next to disk 1");
        assert!(
            note.contains("1.5 cells from the surface of disk 1"),
            "{note}"
        );
        assert!(note.contains("x = 0.0100 m"), "{note}");
        // More than two radii from every surface: no note.
        assert_eq!(near_disk(&disks, [25, 10, 0], 1e-3), None);
        assert_eq!(near_disk(&[], [15, 10, 0], 1e-3), None);
    }

    #[test]
    fn advice_after_a_failure_fits_the_operator_and_the_place() {
        let derived = Scene::default().derive().expect("the default scene");
        let bgk = health_advice(OperatorArg::Bgk, true, &derived);
        assert!(bgk.contains("lattice.operator = \"kbc\""), "{bgk}");
        let refine = health_advice(OperatorArg::Kbc, false, &derived);
        assert!(
            refine.contains("raise lattice.cells_across (now 50)"),
            "{refine}"
        );
        let disk = health_advice(OperatorArg::Entropic, true, &derived);
        assert!(
            disk.contains("may not help") && disk.contains("\"explicit\""),
            "{disk}"
        );
    }
}
