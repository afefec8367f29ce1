//! What a run records as it goes: trajectory samples with their force terms, contacts, and each
//! model's distance from its range of validity (SI units; the rows of the CSVs and summary).

use serde::{Deserialize, Serialize};

/// One trajectory sample (SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Model index into [`Outcome::models`](super::Outcome::models).
    pub model: usize,
    /// Disk index.
    pub particle: usize,
    /// Time step.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Centre (m).
    pub position: [f64; 2],
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Angular velocity (rad/s).
    pub omega: f64,
    /// Hydrodynamic force of the last step (N per m of depth).
    #[serde(default)]
    pub force: [f64; 2],
    /// Hydrodynamic torque of the last step about the centre (N m per m of depth).
    #[serde(default)]
    pub torque: f64,
    /// The explicit model's force terms (N per m of depth); none for the resolved model.
    #[serde(default)]
    pub terms: Option<SampleTerms>,
    /// Gravity with buoyancy, (m - m_f) g (N per m of depth).
    #[serde(default)]
    pub buoyant_weight: [f64; 2],
}

/// The explicit model's force terms in one sample (N per m of depth).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SampleTerms {
    /// Drag.
    pub drag: [f64; 2],
    /// Lift.
    pub lift: [f64; 2],
    /// Fluid-acceleration part of the added mass.
    pub added_mass: [f64; 2],
}

/// How far one model went from the range it is valid in, over the run (SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelValidity {
    /// Largest |rho / rho0 - 1| over the fluid cells at the health checks.
    pub max_density_deviation: f64,
    /// Largest local Mach number |u| / c_s over the fluid cells at the health checks.
    pub max_mach: f64,
    /// Largest disk speed at the health checks (m/s).
    pub max_particle_speed_m_s: f64,
    /// Largest streamwise disk speed at the health checks (m/s).
    pub max_particle_streamwise_speed_m_s: f64,
    /// Largest fluid speed at the health checks (m/s).
    pub max_fluid_speed_m_s: f64,
    /// Largest |rho / rho0 - 1| in the cells of gaps under `particles.lubrication_cutoff_cells`
    /// between a disk and a wall or another disk (resolved model): reported, not held to the
    /// limit, as the grid does not resolve those gaps.
    #[serde(default)]
    pub max_gap_density_deviation: f64,
}

/// The start of a contact between two disks or a disk and a wall (SI units): a row of
/// `collisions.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Model index.
    pub model: usize,
    /// Time (s).
    pub time: f64,
    /// `"particle-particle"` or `"particle-wall"`.
    pub kind: String,
    /// First disk.
    pub particle: usize,
    /// The other disk's index, or the wall's name.
    pub other: String,
    /// Contact point (m): between the centres, or the disk's point on the wall.
    pub point: [f64; 2],
    /// Normal impulse (N s per m of depth).
    pub normal_impulse: f64,
}
