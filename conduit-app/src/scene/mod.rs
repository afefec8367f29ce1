//! Scene files: the conduit case in physical units (TOML, strict), and the lattice derived from it.
//!
//! The default scene is `default.toml` (the seed paper's case), embedded so that
//! `conduit scene --print-default` prints it with its comments. Every key is optional and takes the
//! default value; an unknown key or an out-of-range value is an error naming the key and the
//! allowed range.

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::dispatch::{OperatorArg, OperatorSpec, StreamingArg};

/// The default scene, with comments.
pub const DEFAULT_SCENE: &str = include_str!("default.toml");

mod check;
mod derive;
pub mod read;

/// Smallest disk radius the resolved coupling accepts, in cells.
pub const MIN_CELLS_PER_RADIUS: f64 = 2.0;
/// Fewest cells across the conduit.
pub const MIN_CELLS_ACROSS: usize = 8;
/// Most cells of a scene's grid.
pub const MAX_CELLS: u64 = 400_000_000;
/// Most steps a scene may ask for (beyond this the step and sample counters lose meaning).
pub const MAX_STEPS: f64 = 1e15;
/// Most disks in a scene (the paper's "up to ten" is a default, not a limit: this guards memory).
pub const MAX_DISKS: usize = 10_000;

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Geometry.
    pub conduit: Conduit,
    /// Fluid properties.
    pub fluid: Fluid,
    /// Inlet profile.
    pub inlet: Inlet,
    /// Outlet rule.
    pub outlet: Outlet,
    /// Lattice resolution and operator.
    pub lattice: LatticeSpec,
    /// Run length and outputs.
    pub run: RunSpec,
    /// Particles and force models.
    pub particles: ParticleSpec,
    /// Which effects are simulated.
    pub effects: Effects,
    /// Limits of the physics the models are valid in: a run past one stops.
    pub validity: Validity,
}

/// The range in which the lattice fluid is an incompressible Navier-Stokes solution and the
/// particles move as a flow can move them. A run that leaves it has failed, finite or not.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Validity {
    /// Largest |rho / rho0 - 1| over the fluid cells: the compressibility error is O(Ma^2).
    pub max_density_deviation: f64,
    /// Largest local Mach number |u| / c_s over the fluid cells.
    pub max_mach: f64,
    /// Largest disk speed as a multiple of the flow's reference speed, the larger of
    /// inlet.max_velocity and the settling speed scale sqrt(pi d (rho_s/rho_f - 1) g / 2) of the
    /// largest disk.
    pub max_particle_speed_ratio: f64,
}

/// The conduit: a closed horizontal channel, inlet at x = 0, outlet at x = length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Conduit {
    /// Length L along x (m).
    pub length: f64,
    /// Height across y (m).
    pub height: f64,
}

/// The fluid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Density (kg/m^3).
    pub density: f64,
    /// Kinematic viscosity (m^2/s).
    pub viscosity: f64,
    /// Gravitational acceleration (m/s^2), along -y.
    pub gravity: f64,
}

/// Shape of the inlet velocity profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InletProfile {
    /// (1 - |2 y / H - 1|)^(1/n), peak on the centreline.
    PowerLaw,
    /// (y / delta)^(1/n) up to delta, then uniform.
    BoundaryLayer,
    /// Uniform.
    Uniform,
    /// Poiseuille parabola.
    Parabolic,
}

/// How the inlet velocity is imposed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InletRule {
    /// Bounce-back with the inlet velocity (Ladd's moving-wall rule): robust near tau = 1/2.
    BounceBack,
    /// Zou & He (1997): exact velocity, unstable close to tau = 1/2.
    ZouHe,
}

/// The inlet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inlet {
    /// How the velocity is imposed.
    pub boundary: InletRule,
    /// Profile shape.
    pub profile: InletProfile,
    /// Power-law exponent denominator n.
    pub exponent: f64,
    /// Peak velocity (m/s).
    pub max_velocity: f64,
    /// Boundary-layer thickness (m), for the boundary-layer profile.
    pub boundary_layer_thickness: f64,
    /// Smooth start duration (s).
    pub ramp_time: f64,
}

/// How the outlet lets the flow out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutletRule {
    /// Zero normal gradient of the incoming populations (the paper's do-nothing outlet). No side
    /// then fixes the pressure level: the mean density sloshes (1030-1085 kg/m^3 in the default
    /// scene's first second) and in a slow viscous channel it drifts.
    ZeroGradient,
    /// Anti-bounce-back constant pressure (rho = 1), the do-nothing condition nu du/dn - p n = 0
    /// of Heywood, Rannacher & Turek (1996) with the pressure level fixed; at the default
    /// scene's former tau = 0.5005 (lattice_velocity 0.05) it diverged at the outlet after 0.7 s.
    Pressure,
}

/// The outlet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outlet {
    /// How the flow leaves.
    pub boundary: OutletRule,
}

/// Lattice parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeSpec {
    /// Cells across the height.
    pub cells_across: usize,
    /// Peak inlet velocity in lattice units.
    pub lattice_velocity: f64,
    /// Collision operator.
    pub operator: OperatorArg,
    /// Entropic selectivity threshold.
    pub entropic_threshold: f64,
    /// Entropic limit on the non-equilibrium entropy per unit density (infinity: no limiter).
    /// Left out of the scene's JSON at its default, so that checkpoints of earlier scenes
    /// still match.
    #[serde(
        default = "default_entropy_limit",
        skip_serializing_if = "is_default_entropy_limit"
    )]
    pub entropy_limit: f64,
    /// TRT magic parameter.
    pub trt_magic: f64,
    /// Streaming scheme (results identical bit for bit; in place holds one buffer). Left out
    /// of the scene's JSON at its default, so that checkpoints of earlier scenes still match.
    #[serde(default, skip_serializing_if = "is_default_streaming")]
    pub streaming: StreamingArg,
}

fn default_entropy_limit() -> f64 {
    lbm_entropic::DEFAULT_ENTROPY_LIMIT
}

fn is_default_entropy_limit(limit: &f64) -> bool {
    *limit == lbm_entropic::DEFAULT_ENTROPY_LIMIT
}

fn is_default_streaming(s: &StreamingArg) -> bool {
    *s == StreamingArg::default()
}

impl LatticeSpec {
    /// The scene's operator with its parameters at relaxation time `tau` (polynomial
    /// equilibrium for the entropic one).
    pub fn operator_spec(&self, tau: f64) -> OperatorSpec {
        OperatorSpec {
            magic: self.trt_magic,
            threshold: self.entropic_threshold,
            entropy_limit: self.entropy_limit,
            ..OperatorSpec::new(self.operator, tau)
        }
    }
}

/// Run length and output intervals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Simulated time (s).
    pub duration: f64,
    /// Time between trajectory samples (s).
    pub trajectory_interval: f64,
    /// Time between VTK fields (s); 0: none.
    pub field_interval: f64,
    /// Time between health checks (s).
    pub health_interval: f64,
    /// How each frame's fields are written: one file, or one piece per rank and a `.pvti`
    /// naming them. Left out of the scene's JSON at its default, so that checkpoints of
    /// earlier scenes still match.
    #[serde(default, skip_serializing_if = "is_default_field_files")]
    pub field_files: FieldFiles,
}

/// How a frame's fields are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldFiles {
    /// One `.vti` per frame, written by the first rank from the whole field: the same files
    /// on any number of ranks.
    #[default]
    Whole,
    /// Each rank writes its own columns' piece (`<model>_<step>_p<rank>.vti`) and the first
    /// rank a parallel image (`<model>_<step>.pvti`) naming them (VTK's parallel format).
    PerRank,
}

fn is_default_field_files(f: &FieldFiles) -> bool {
    *f == FieldFiles::default()
}

/// How the hydrodynamic force on the disks is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "kebab-case")]
pub enum ForceModel {
    /// Momentum exchange with the LBM fluid; the disks block the flow.
    Resolved,
    /// Explicit drag, lift and added mass from the sampled fluid velocity (Wiberg & Smith 1985).
    Explicit,
}

impl ForceModel {
    /// Lower-case name, as in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            ForceModel::Resolved => "resolved",
            ForceModel::Explicit => "explicit",
        }
    }
}

/// How the resolved model couples the disks with the fluid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneCoupling {
    /// Cells inside a disk are solid; moving bounce-back and momentum exchange on the links
    /// (Ladd 1994; Wen et al. 2014), the paper's method.
    MomentumExchange,
    /// Fluid everywhere; markers on each surface force the fluid to the disk's motion
    /// (multi-direct forcing, Breugem 2012; internal inertia, Kempe & Froehlich 2012).
    ImmersedBoundary,
}

/// How the immersed boundary puts the fluid inside a disk into its equation of motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneInnerFluid {
    /// Its momentum's change over the last step, summed over the cells (Kempe & Froehlich
    /// 2012): the default.
    Lagged,
    /// The same change over the step under way.
    Integrated,
    /// Moving rigidly with the disk (Uhlmann 2005): for disks denser than the fluid.
    Rigid,
}

/// Momentum-exchange form of the resolved model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneExchange {
    /// Wen et al. (2014).
    GalileanInvariant,
    /// Ladd (1994).
    Ladd,
}

/// Which relative velocity the explicit lift squares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneLiftVelocity {
    /// The streamwise component (Wiberg & Smith 1985).
    Streamwise,
    /// The whole relative velocity (Dolansky's Eq. 1 as printed).
    Magnitude,
}

/// Where the resolved bounce-back puts the disk surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneSurface {
    /// Where each link crosses the circle (Bouzidi et al. 2001).
    Interpolated,
    /// At the link midpoints (Ladd 1994; the staircase disk).
    Halfway,
    /// Grad's approximation for moving walls (Dorschner et al. 2015): the entering populations
    /// rebuilt from the node's density, a velocity interpolated from the surface and the local
    /// strain rate.
    Grad,
}

/// What the resolved model fills a cell a disk uncovers with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneRefill {
    /// The equilibrium at the surface's velocity (no stress).
    Equilibrium,
    /// That equilibrium plus the non-equilibrium part of the fluid neighbour along the outward
    /// normal (Caiazzo 2008; Peng et al. 2016).
    NonEquilibrium,
}

/// How the disks move until the release.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneHold {
    /// At rest where they were placed: the resolved flow builds a wake behind each disk, whose
    /// impulse the disk receives after the release.
    Fixed,
    /// Carried with the undisturbed flow: at the inlet profile's velocity at the centre's height,
    /// turning at half its vorticity (a torque-free disk in shear), so no wake forms and both
    /// models start from the same motion.
    Carried,
}

/// Drag law of the explicit model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneDrag {
    /// Circular cylinder: Lamb below Re 1, White above.
    Cylinder,
    /// Sphere: Schiller-Naumann.
    Sphere,
}

/// One disk released at rest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiskSpec {
    /// Centre x (m).
    pub x: f64,
    /// Centre y (m).
    pub y: f64,
    /// Radius (m).
    pub radius: f64,
}

/// The particles and the force models.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Particle density (kg/m^3).
    pub density: f64,
    /// Force models to run, each from the same initial state.
    pub force_models: Vec<ForceModel>,
    /// Normal restitution.
    pub restitution: f64,
    /// Coulomb friction.
    pub friction: f64,
    /// How the resolved model couples disks and fluid.
    pub coupling: SceneCoupling,
    /// Immersed boundary: the inside fluid's inertia.
    pub immersed_inner_fluid: SceneInnerFluid,
    /// Momentum exchange form (resolved).
    pub exchange: SceneExchange,
    /// Drag law (explicit).
    pub drag_law: SceneDrag,
    /// Lift coefficient (explicit).
    pub lift_coefficient: f64,
    /// Added-mass coefficient (explicit).
    pub added_mass_coefficient: f64,
    /// The relative velocity the lift squares (explicit).
    pub lift_velocity: SceneLiftVelocity,
    /// Time (s) the disks are held at rest while the flow develops around them; both models
    /// release them at this time.
    pub release_time: f64,
    /// How the disks move until the release.
    pub hold: SceneHold,
    /// Where the resolved model's bounce-back puts the disk surface on each link.
    pub surface: SceneSurface,
    /// What the resolved model fills a cell a disk uncovers with.
    pub refill: SceneRefill,
    /// Gap (cells) at which contacts act and that the position corrections keep; 0: at the
    /// physical surface.
    pub contact_gap_cells: f64,
    /// Resolved model: lubrication correction for gaps below `lubrication_cutoff_cells`.
    pub lubrication: bool,
    /// Gap (cells) below which the lubrication correction acts.
    pub lubrication_cutoff_cells: f64,
    /// Short-range repulsion over one cell from other disks and walls (both models).
    pub repulsion: bool,
    /// Resolved model: fluid cells within this many cells of a disk and of the bed, the roof or
    /// another disk are covered by the disk (0: none).
    pub seal_cells: f64,
    /// The disks.
    #[serde(default)]
    pub disk: Vec<DiskSpec>,
}

/// Effect switches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Effects {
    /// Rotation of the disks.
    pub rotation: bool,
    /// Contacts (impulses, repulsion).
    pub collisions: bool,
    /// Lift (explicit model).
    pub lift: bool,
    /// Added mass (explicit model).
    pub added_mass: bool,
    /// Gravity with buoyancy.
    pub gravity: bool,
}

/// Lattice parameters derived from a scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Derived {
    /// Lattice spacing (m).
    pub dx: f64,
    /// Time step (s).
    pub dt: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Relaxation time.
    pub tau: f64,
    /// Lattice viscosity.
    pub lattice_viscosity: f64,
    /// Lattice Mach number of the peak inlet velocity.
    pub mach: f64,
    /// Reynolds number u_max H / nu.
    pub reynolds: f64,
    /// Steps to run.
    pub steps: u64,
    /// Steps between trajectory samples.
    pub trajectory_every: u64,
    /// Steps between field files (0: none).
    pub field_every: u64,
    /// Steps between health checks.
    pub health_every: u64,
    /// Steps of the inlet ramp.
    pub ramp_steps: u64,
    /// Steps the disks are held at rest.
    pub release_steps: u64,
    /// Reference speed of the particle-speed limit, lattice units.
    pub particle_speed_reference: f64,
    /// Cells per radius of each disk.
    pub cells_per_radius: Vec<f64>,
    /// Thickness of each disk's boundary layer in cells, d / sqrt(Re_p) / dx with
    /// Re_p = U d / nu and U the particle-speed reference (the larger of the inlet's peak and
    /// the settling speed scale): under one cell the resolved model's torques are under-resolved.
    pub boundary_layer_cells: Vec<f64>,
    /// Gravity in lattice units.
    pub lattice_gravity: f64,
    /// Warnings (parameters near their limits).
    pub warnings: Vec<String>,
}

impl Default for Scene {
    fn default() -> Self {
        toml::from_str(DEFAULT_SCENE).expect("the embedded default scene parses")
    }
}

impl Scene {
    /// Parses and checks a scene: keys it leaves out take the default scene's values; unknown
    /// keys, values of the wrong type and values out of range are errors naming the line, the key
    /// and the allowed range.
    pub fn from_toml(text: &str) -> Result<Self> {
        let (scene, lines) = read::parse(text)?;
        if let Err(e) = scene.derive() {
            let message = format!("{e:#}");
            let place = crate::refusal::key_in(&message)
                .map(|key| format!(" ({})", read::place(&lines, &key)))
                .unwrap_or_default();
            bail!("{message}{place}");
        }
        Ok(scene)
    }

    /// Reads and parses a scene file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the scene file {}", path.display()))?;
        Self::from_toml(&text).with_context(|| format!("in scene file {}", path.display()))
    }
}

#[cfg(test)]
mod tests;
