//! The checks of a scene's values that need more than one key: validity limits, and the disks
//! against the conduit, the fluid and the grid. Errors name the key and the allowed range.

use anyhow::{Result, bail, ensure};

use super::{Conduit, Fluid, ForceModel, MAX_DISKS, MIN_CELLS_PER_RADIUS, Scene};

/// `key = v` must be finite and > 0 (`unit` names the unit in the message).
pub(super) fn positive(key: &str, v: f64, unit: &str) -> Result<()> {
    ensure!(
        v.is_finite() && v > 0.0,
        "{key} = {v} is out of range: a finite value > 0 {unit}"
    );
    Ok(())
}

/// `key = v` must be finite and >= 0.
pub(super) fn non_negative(key: &str, v: f64, unit: &str) -> Result<()> {
    ensure!(
        v.is_finite() && v >= 0.0,
        "{key} = {v} is out of range: a finite value >= 0 {unit}"
    );
    Ok(())
}

impl Scene {
    pub(super) fn check_validity(&self) -> Result<()> {
        let v = &self.validity;
        ensure!(
            v.max_density_deviation.is_finite()
                && v.max_density_deviation > 0.0
                && v.max_density_deviation <= 1.0,
            "validity.max_density_deviation = {} is out of range: (0, 1]",
            v.max_density_deviation
        );
        ensure!(
            v.max_mach.is_finite() && v.max_mach > 0.0 && v.max_mach <= 1.0,
            "validity.max_mach = {} is out of range: (0, 1]",
            v.max_mach
        );
        ensure!(
            v.max_particle_speed_ratio.is_finite() && v.max_particle_speed_ratio > 0.0,
            "validity.max_particle_speed_ratio = {} is out of range: a finite value > 0",
            v.max_particle_speed_ratio
        );
        let p = &self.particles;
        ensure!(
            p.contact_gap_cells.is_finite() && (0.0..=4.0).contains(&p.contact_gap_cells),
            "particles.contact_gap_cells = {} is out of range: [0, 4]",
            p.contact_gap_cells
        );
        ensure!(
            p.seal_cells.is_finite() && (0.0..=2.0).contains(&p.seal_cells),
            "particles.seal_cells = {} is out of range: [0, 2]",
            p.seal_cells
        );
        ensure!(
            p.lubrication_cutoff_cells.is_finite()
                && p.lubrication_cutoff_cells > 0.0
                && p.lubrication_cutoff_cells <= 4.0,
            "particles.lubrication_cutoff_cells = {} is out of range: (0, 4]",
            p.lubrication_cutoff_cells
        );
        Ok(())
    }

    pub(super) fn check_particles(&self, c: &Conduit, f: &Fluid, dx: f64) -> Result<()> {
        let p = &self.particles;
        if p.disk.is_empty() {
            return Ok(());
        }
        ensure!(
            p.disk.len() <= MAX_DISKS,
            "particles.disk has {} entries: at most {MAX_DISKS}",
            p.disk.len()
        );
        ensure!(
            !p.force_models.is_empty(),
            "particles.force_models is empty: list \"resolved\" and/or \"explicit\" (or remove the disks)"
        );
        let mut models = p.force_models.clone();
        models.sort();
        models.dedup();
        ensure!(
            models.len() == p.force_models.len(),
            "particles.force_models lists a model twice"
        );
        positive("particles.density", p.density, "kg/m^3")?;
        ensure!(
            (0.0..=1.0).contains(&p.restitution),
            "particles.restitution = {} is out of range: [0, 1]",
            p.restitution
        );
        non_negative("particles.friction", p.friction, "")?;
        non_negative("particles.lift_coefficient", p.lift_coefficient, "")?;
        non_negative(
            "particles.added_mass_coefficient",
            p.added_mass_coefficient,
            "",
        )?;
        if p.force_models.contains(&ForceModel::Resolved) && p.density <= f.density {
            // Light disks need the virtual-mass stabilisation, which the conduit does not set up.
            bail!(
                "particles.density = {} kg/m^3 is out of range for the resolved model: > fluid.density = {} kg/m^3",
                p.density,
                f.density
            );
        }
        // One cell between a disk and a wall or the open ends: the coupling needs it.
        let margin = dx;
        for (k, d) in p.disk.iter().enumerate() {
            let key = format!("particles.disk[{k}]");
            positive(&format!("{key}.radius"), d.radius, "m")?;
            let cells = d.radius / dx;
            ensure!(
                cells >= MIN_CELLS_PER_RADIUS,
                "{key}.radius = {} m is {cells:.2} cells, out of range: at least {MIN_CELLS_PER_RADIUS} cells per radius; raise lattice.cells_across to >= {} or the radius to >= {:.3e} m",
                d.radius,
                (MIN_CELLS_PER_RADIUS * c.height / d.radius).ceil(),
                MIN_CELLS_PER_RADIUS * dx
            );
            let largest = 0.5 * c.height - margin;
            ensure!(
                d.radius <= largest,
                "{key}.radius = {} m is out of range: at most {largest:.4e} m (half of conduit.height = {} m less one cell: the disk must fit across the conduit with a cell to spare)",
                d.radius,
                c.height
            );
            let (lo_y, hi_y) = (d.radius + margin, c.height - d.radius - margin);
            ensure!(
                d.y.is_finite() && d.y >= lo_y && d.y <= hi_y,
                "{key}.y = {} m is out of range: [{lo_y:.4e}, {hi_y:.4e}] m (the disk must stay one cell clear of the bed and the roof)",
                d.y
            );
            let (lo_x, hi_x) = (d.radius + 2.0 * margin, c.length - d.radius - 2.0 * margin);
            ensure!(
                d.x.is_finite() && d.x >= lo_x && d.x <= hi_x,
                "{key}.x = {} m is out of range: [{lo_x:.4e}, {hi_x:.4e}] m (inside the conduit, two cells from the open ends)",
                d.x
            );
        }
        for (a, da) in p.disk.iter().enumerate() {
            for (b, db) in p.disk.iter().enumerate().skip(a + 1) {
                let dist = ((da.x - db.x).powi(2) + (da.y - db.y).powi(2)).sqrt();
                ensure!(
                    dist >= da.radius + db.radius + margin,
                    "particles.disk[{a}] and particles.disk[{b}] overlap or touch: centres {dist:.4e} m apart, allowed >= radius sum plus one cell = {:.4e} m",
                    da.radius + db.radius + margin
                );
            }
        }
        Ok(())
    }
}
