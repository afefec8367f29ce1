//! Scene files: the conduit case in physical units (TOML, strict), and the lattice derived from it.
//!
//! The default scene is `default.toml` (the seed paper's case), embedded so that
//! `conduit scene --print-default` prints it with its comments. Every key is optional and takes the
//! default value; an unknown key or an out-of-range value is an error naming the key and the
//! allowed range.

use anyhow::{Context, Result, bail, ensure};
use serde::{Deserialize, Serialize};

use lbm_core::units::{MACH_LIMIT, Units};

use crate::dispatch::{OperatorArg, OperatorSpec, StreamingArg};

/// The default scene, with comments.
pub const DEFAULT_SCENE: &str = include_str!("default.toml");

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

/// `key = v` must be finite and > 0 (`unit` names the unit in the message).
fn positive(key: &str, v: f64, unit: &str) -> Result<()> {
    ensure!(
        v.is_finite() && v > 0.0,
        "{key} = {v} is out of range: a finite value > 0 {unit}"
    );
    Ok(())
}

/// `key = v` must be finite and >= 0.
fn non_negative(key: &str, v: f64, unit: &str) -> Result<()> {
    ensure!(
        v.is_finite() && v >= 0.0,
        "{key} = {v} is out of range: a finite value >= 0 {unit}"
    );
    Ok(())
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

    /// Checks every value and derives the lattice. Errors name the key and the allowed range.
    pub fn derive(&self) -> Result<Derived> {
        let c = &self.conduit;
        positive("conduit.length", c.length, "m")?;
        positive("conduit.height", c.height, "m")?;
        let f = &self.fluid;
        positive("fluid.density", f.density, "kg/m^3")?;
        positive("fluid.viscosity", f.viscosity, "m^2/s")?;
        non_negative("fluid.gravity", f.gravity, "m/s^2")?;
        let i = &self.inlet;
        positive("inlet.max_velocity", i.max_velocity, "m/s")?;
        positive("inlet.exponent", i.exponent, "")?;
        non_negative("inlet.ramp_time", i.ramp_time, "s")?;
        if i.profile == InletProfile::BoundaryLayer {
            ensure!(
                i.boundary_layer_thickness > 0.0 && i.boundary_layer_thickness <= c.height,
                "inlet.boundary_layer_thickness = {} is out of range: (0, conduit.height = {}] m",
                i.boundary_layer_thickness,
                c.height
            );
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
        ensure!(
            l.trt_magic.is_finite() && l.trt_magic > 0.0,
            "lattice.trt_magic = {} is out of range: a finite value > 0",
            l.trt_magic
        );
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

    fn check_validity(&self) -> Result<()> {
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

    fn check_particles(&self, c: &Conduit, f: &Fluid, dx: f64) -> Result<()> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_derives_the_papers_lattice() {
        let s = Scene::default();
        let d = s.derive().unwrap();
        assert_eq!((d.nx, d.ny), (1000, 50));
        assert!((d.dx - 1e-3).abs() < 1e-15);
        assert!(d.tau > 0.5 && d.tau < 0.501, "tau {}", d.tau);
        assert!((d.reynolds - 15_000.0).abs() < 1e-9);
        assert_eq!(s.particles.disk.len(), 6);
        for (k, c) in d.cells_per_radius.iter().enumerate() {
            assert!(*c >= 2.0, "disk {k}: {c} cells");
        }
    }

    /// The boundary layer of a disk at Re_p = U d / nu is about d / sqrt(Re_p) thick: for the
    /// default sand disks (U = 0.48 m/s, the settling speed scale of the largest disk; d = 5-10
    /// mm, water) 0.10-0.14 mm, a tenth of the 1 mm cell, so the resolved model is warned about;
    /// a fluid 100 times more viscous spans 1.0-1.4 cells and is not.
    #[test]
    fn the_resolved_disks_unresolved_boundary_layer_is_reported_and_warned_about() {
        let d = Scene::default().derive().unwrap();
        assert_eq!(d.boundary_layer_cells.len(), 6);
        for c in &d.boundary_layer_cells {
            assert!((0.09..0.15).contains(c), "{c} cells");
        }
        let warned = |d: &Derived| d.warnings.iter().any(|w| w.contains("boundary layer"));
        assert!(warned(&d), "{:?}", d.warnings);
        let viscous = Scene::from_toml("[fluid]\nviscosity = 1e-4\n")
            .unwrap()
            .derive()
            .unwrap();
        assert!(viscous.boundary_layer_cells.iter().all(|c| *c > 1.0));
        assert!(!warned(&viscous));
        let explicit = Scene::from_toml("[particles]\nforce_models = [\"explicit\"]\n")
            .unwrap()
            .derive()
            .unwrap();
        assert!(!warned(&explicit));
    }

    #[test]
    fn a_partial_scene_takes_defaults_and_unknown_keys_are_errors() {
        let s = Scene::from_toml("[lattice]\ncells_across = 60\n").unwrap();
        assert_eq!(s.lattice.cells_across, 60);
        assert_eq!(s.conduit, Scene::default().conduit);
        let e = Scene::from_toml("[lattice]\ncell_across = 60\n").unwrap_err();
        assert!(format!("{e:#}").contains("cell_across"), "{e:#}");
        let e = Scene::from_toml("[lattice]\noperator = \"mrt\"\n").unwrap_err();
        assert!(format!("{e:#}").contains("mrt"), "{e:#}");
    }

    #[test]
    fn a_user_disk_list_replaces_the_default_one() {
        let s =
            Scene::from_toml("[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.004\n").unwrap();
        assert_eq!(s.particles.disk.len(), 1);
        let none = Scene::from_toml("[particles]\ndisk = []\n").unwrap();
        assert!(none.particles.disk.is_empty());
        none.derive().unwrap();
    }

    fn error_of(text: &str) -> String {
        match Scene::from_toml(text).and_then(|s| s.derive()) {
            Ok(_) => panic!("accepted: {text}"),
            Err(e) => format!("{e:#}"),
        }
    }

    #[test]
    fn bad_values_name_their_key_and_range() {
        let cases = [
            ("[conduit]\nlength = -1.0\n", "conduit.length"),
            ("[conduit]\nheight = 0.0\n", "conduit.height"),
            ("[fluid]\nviscosity = 0.0\n", "fluid.viscosity"),
            (
                "[lattice]\nlattice_velocity = 0.2\n",
                "lattice.lattice_velocity",
            ),
            ("[lattice]\ncells_across = 4\n", "lattice.cells_across"),
            ("[run]\nduration = 0.0\n", "run.duration"),
            ("[particles]\nrestitution = 1.5\n", "particles.restitution"),
            (
                "[[particles.disk]]\nx = 0.5\ny = 0.002\nradius = 0.003\n",
                "particles.disk[0].y",
            ),
            (
                "[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.001\n",
                "particles.disk[0].radius",
            ),
            (
                "[[particles.disk]]\nx = 0.001\ny = 0.025\nradius = 0.003\n",
                "particles.disk[0].x",
            ),
            (
                "[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.004\n[[particles.disk]]\nx = 0.505\ny = 0.025\nradius = 0.004\n",
                "overlap",
            ),
            ("[particles]\nforce_models = []\n", "particles.force_models"),
            // tau <= 1/2 cannot be reached with a positive viscosity; a vanishing one is refused.
            ("[fluid]\nviscosity = -1e-6\n", "fluid.viscosity"),
        ];
        for (text, key) in cases {
            let e = error_of(text);
            assert!(e.contains(key), "{text:?}: {e}");
            assert!(
                e.contains("range") || e.contains("overlap") || e.contains("empty"),
                "{e}"
            );
        }
    }

    #[test]
    fn mach_too_high_is_refused_with_the_limit() {
        let e = error_of("[lattice]\nlattice_velocity = 0.18\n");
        assert!(e.contains("Mach"), "{e}");
    }
}
