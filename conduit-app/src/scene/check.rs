//! The checks of a scene's values: every number's physical range (used by the scene or not),
//! validity limits, and the disks against the conduit, the fluid and the grid. Errors name the key
//! and the allowed range with its unit.

use anyhow::{Result, bail, ensure};

use super::{Conduit, Fluid, ForceModel, MAX_DISKS, MIN_CELLS_PER_RADIUS, Scene};

/// Longest conduit length or height (m): a kilometre, beyond any flume or pipe a 2D lattice
/// resolves.
pub const MAX_LENGTH_M: f64 = 1e3;
/// Largest fluid or particle density (kg/m^3): above every material (osmium, 2.26e4).
pub const MAX_DENSITY: f64 = 1e5;
/// Largest kinematic viscosity (m^2/s): ten thousand times glycerol's (1.1e-3).
pub const MAX_VISCOSITY: f64 = 10.0;
/// Largest gravity (m/s^2): a hundred g.
pub const MAX_GRAVITY: f64 = 1e3;
/// Largest inlet speed (m/s): two thirds of water's speed of sound (1480 m/s); the lattice's
/// Mach number is set apart by `lattice.lattice_velocity`.
pub const MAX_SPEED: f64 = 1e3;
/// Largest power-law exponent n of u ~ distance^(1/n) (1/7 law: n = 7; beyond 100 the profile
/// is a plug).
pub const MAX_EXPONENT: f64 = 100.0;
/// Largest dimensionless coefficient (Coulomb friction, lift and added-mass coefficients, the
/// TRT magic parameter): an order of magnitude above any published value.
pub const MAX_COEFFICIENT: f64 = 10.0;

/// A value as a user wrote it: 1e300 in exponent form, not three hundred digits.
pub(super) fn shown(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// ` unit`, or nothing for a dimensionless value.
fn spaced(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// `key = v` must be finite and in (0, hi] (`unit` names the unit in the message).
pub(super) fn positive_up_to(key: &str, v: f64, hi: f64, unit: &str) -> Result<()> {
    ensure!(
        v.is_finite() && v > 0.0 && v <= hi,
        "{key} = {} is out of range: a finite value > 0 and at most {hi}{}",
        shown(v),
        spaced(unit)
    );
    Ok(())
}

/// `key = v` must be finite and in [0, hi].
pub(super) fn non_negative_up_to(key: &str, v: f64, hi: f64, unit: &str) -> Result<()> {
    ensure!(
        v.is_finite() && (0.0..=hi).contains(&v),
        "{key} = {} is out of range: a finite value >= 0 and at most {hi}{}",
        shown(v),
        spaced(unit)
    );
    Ok(())
}

/// `key = v` must be finite and > 0 (`unit` names the unit in the message).
pub(super) fn positive(key: &str, v: f64, unit: &str) -> Result<()> {
    ensure!(
        v.is_finite() && v > 0.0,
        "{key} = {} is out of range: a finite value > 0{}",
        shown(v),
        spaced(unit)
    );
    Ok(())
}

/// `key = v` must be finite and >= 0.
pub(super) fn non_negative(key: &str, v: f64, unit: &str) -> Result<()> {
    ensure!(
        v.is_finite() && v >= 0.0,
        "{key} = {} is out of range: a finite value >= 0{}",
        shown(v),
        spaced(unit)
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
            v.max_particle_speed_ratio.is_finite()
                && v.max_particle_speed_ratio > 0.0
                && v.max_particle_speed_ratio <= 1e3,
            "validity.max_particle_speed_ratio = {} is out of range: (0, 1e3]",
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
        // The disks' material and contact values are checked with or without disks: a value no
        // physics allows is refused wherever it is written.
        positive_up_to("particles.density", p.density, MAX_DENSITY, "kg/m^3")?;
        ensure!(
            (0.0..=1.0).contains(&p.restitution),
            "particles.restitution = {} is out of range: [0, 1]",
            p.restitution
        );
        non_negative_up_to("particles.friction", p.friction, MAX_COEFFICIENT, "")?;
        non_negative_up_to(
            "particles.lift_coefficient",
            p.lift_coefficient,
            MAX_COEFFICIENT,
            "",
        )?;
        non_negative_up_to(
            "particles.added_mass_coefficient",
            p.added_mass_coefficient,
            MAX_COEFFICIENT,
            "",
        )?;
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
