//! Immersed-boundary coupling of disks with a lattice Boltzmann fluid: Lagrangian markers on each
//! disk's surface, a regularised delta function, multi-direct forcing through the operator's own
//! Guo forcing, and the rigid-body force with the inertia of the fluid inside the disk.
//!
//! The fluid fills the whole grid, the disks' insides included; nothing is covered or uncovered,
//! so a disk crossing cells changes nothing in the discrete equations but the markers' positions.
//! The force that makes the fluid follow the surface is smooth in time, where a sharp-interface
//! coupling's force jumps whenever a cell changes side.
//!
//! Every step, before the stream-and-collide (as [`HaloRule::fill`], after the domain sides):
//! 1. The momentum of the fluid inside each disk, sum phi (rho u) over the cells with the
//!    fraction phi of the cell inside the circle (and the angular momentum with that part's
//!    first moments; exact, [`inside_moments`]), is taken from the state the last step left;
//!    its change over that step is the internal fluid's inertia in the disk's equation (Kempe &
//!    Froehlich 2012, J. Comput. Phys. 231:3663; [`InnerFluid`] has the other ways, measured).
//! 2. Markers sit on a circle of radius R - r_d, r_d the retraction (Breugem 2012, J. Comput.
//!    Phys. 231:4469: so that the effective radius is the disk's; 0.4 cells here), about
//!    `spacing` cells apart, each with the volume 2 pi (R - r_d) / N x 1 cell (a shell one cell
//!    thick). Each marker wants the rigid-body velocity v + omega x (X_l - X).
//! 3. The fluid's velocity u* without the immersed force is taken from the populations each node
//!    is about to pull, at the nodes within the delta function's support of a marker.
//! 4. Multi-direct forcing (Luo, Wang, Fan, Cen 2007, Phys. Rev. E 76:066709; Breugem 2012):
//!    `iterations` times, the velocity u* + F / (2 rho) is interpolated to the markers, the force
//!    2 rho (U_target - U) (Guo's velocity carries half the force of the step) is added to the
//!    markers' and spread to the nodes with the same weights, so that the markers' slip shrinks
//!    with each pass; [`ImmersedReport`] gives the slip before and after.
//! 5. Each node's populations are collided once with its force and once without (the operator's
//!    own collision, with its own Guo forcing: written once, in lbm-core); the difference is
//!    added to the node after the stream-and-collide ([`HaloRule::after_collision`]), which
//!    without the force gave exactly the second. The result is the operator's forced collision,
//!    whatever the operator, and the state between steps is whole.
//!
//! The force on each disk is minus the force spread into the fluid (whose momentum it changes by
//! exactly that), plus the internal inertia; the torque likewise, about the disk's centre.
//!
//! Written over the lattice `L` and precision `T`; the markers are disks' circles in the plane
//! z = 0 of a 2D lattice (spheres need a marker set on the sphere and the 3D kernel, nothing else).

use lbm_core::moments::density_momentum;
use lbm_core::{Collision, HaloRule, Lattice, Populations, Real, Stored};

use crate::disk::{Disk, cross};

/// The regularised delta function that links markers and nodes.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Delta {
    /// Roma, Peskin & Berger 1999 (J. Comput. Phys. 153:509): three nodes each way, the default.
    #[default]
    Roma3,
    /// Peskin 2002 (Acta Numerica 11:479), four nodes each way: smoother, wider.
    Peskin4,
}

impl Delta {
    /// Distance (cells) beyond which the weight is zero.
    pub fn half_width(self) -> f64 {
        match self {
            Delta::Roma3 => 1.5,
            Delta::Peskin4 => 2.0,
        }
    }

    /// The one-dimensional weight phi(r) at a distance `r` (cells); the 2D weight is
    /// phi(dx) phi(dy). On the unit grid sum phi = 1 and sum r phi = 0 for any offset.
    pub fn weight(self, r: f64) -> f64 {
        let r = r.abs();
        match self {
            Delta::Roma3 if r <= 0.5 => (1.0 + (1.0 - 3.0 * r * r).sqrt()) / 3.0,
            Delta::Roma3 if r <= 1.5 => {
                (5.0 - 3.0 * r - (1.0 - 3.0 * (1.0 - r) * (1.0 - r)).max(0.0).sqrt()) / 6.0
            }
            Delta::Peskin4 if r <= 1.0 => {
                (3.0 - 2.0 * r + (1.0 + 4.0 * r - 4.0 * r * r).sqrt()) / 8.0
            }
            Delta::Peskin4 if r <= 2.0 => {
                (5.0 - 2.0 * r - (-7.0 + 12.0 * r - 4.0 * r * r).max(0.0).sqrt()) / 8.0
            }
            _ => 0.0,
        }
    }
}

/// How the fluid inside a disk enters the disk's equation of motion: the change of its momentum
/// (Kempe & Froehlich 2012, J. Comput. Phys. 231:3663), taken one of three ways. Measured on the
/// sand disk of `scripts/validity/sand-*.toml` at 100 cells across (4 cells radius, KBC, tau
/// 0.5005), turning rate before the bed in a uniform stream and in still water: lagged 2.3 and
/// 0.25 rad/s; over the step 73 and 7.5 rad/s (a slow growth of the spin); rigid 9.2 and 0.6
/// rad/s.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InnerFluid {
    /// The change of the fluid's momentum inside the disk over the previous step, from the
    /// disk's volume then to its volume now, summed over the cells: the default.
    #[default]
    Lagged,
    /// The change over the step under way within the disk's volume at its start.
    Integrated,
    /// The inside fluid moving rigidly with the disk: rho_f V (v^n - v^(n-1)) and
    /// rho_f J (omega^n - omega^(n-1)) (Uhlmann 2005, J. Comput. Phys. 209:448), for disks
    /// denser than the fluid.
    Rigid,
}

/// The immersed boundary's parameters (lattice units).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImmersedParams {
    /// The delta function.
    pub delta: Delta,
    /// How far inside the surface the markers sit (cells). Breugem (2012) found 0.3 for
    /// spheres with Roma's kernel; for disks the circular-Couette torque (integration test
    /// `couette_by_kernel_and_retraction`) is +2.5% at 0.3, +0.6% at 0.4 and -1.3% at 0.5 with
    /// Roma's kernel, and +0.9% at 0.5 with Peskin's: 0.4 by default.
    pub retraction: f64,
    /// Distance between neighbouring markers along the circle (cells).
    pub spacing: f64,
    /// Passes of the multi-direct forcing (at least 1).
    pub iterations: u32,
    /// The inside fluid's inertia.
    #[cfg_attr(feature = "serde", serde(default))]
    pub inner: InnerFluid,
}

impl Default for ImmersedParams {
    fn default() -> Self {
        Self {
            delta: Delta::Roma3,
            retraction: 0.4,
            spacing: 1.0,
            iterations: 3,
            inner: InnerFluid::Lagged,
        }
    }
}

/// Why parameters are refused.
#[derive(Clone, Debug, PartialEq)]
pub enum ImmersedError {
    /// A parameter outside its range.
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
    /// A disk too small for its markers.
    DiskTooSmall {
        /// The disk.
        disk: usize,
        /// Its radius (cells).
        radius: f64,
    },
}

impl core::fmt::Display for ImmersedError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ImmersedError::Parameter { name, value, range } => {
                write!(f, "{name} = {value} is outside {range}")
            }
            ImmersedError::DiskTooSmall { disk, radius } => write!(
                f,
                "disk {disk}: radius {radius} cells is too small for an immersed boundary (at least 2 cells)"
            ),
        }
    }
}

impl std::error::Error for ImmersedError {}

impl ImmersedParams {
    /// The markers' forcing gain on a disk of `radius` (cells) against its own velocity, as a
    /// fraction of the displaced fluid's mass (translation: sum 2 rho dV / (rho pi R^2) =
    /// 4 R_m / R^2) or inertia (rotation: sum 2 rho dV R_m^2 / (rho pi R^4 / 2) = 8 R_m^3 / R^4),
    /// the larger; R_m = R - r_d. The forcing takes from the disk in one step the momentum that
    /// brings that much fluid to its velocity, so an explicit update is stable only when the
    /// disk's effective mass exceeds it ([`ImmersedParams::virtual_mass`] adds it; a sand disk
    /// of 4 cells radius diverges within 120 steps at tau = 0.5005 without it: integration test
    /// `spin_settles_with_the_forcing_mass`).
    pub fn forcing_mass_ratio(&self, radius: f64) -> f64 {
        let marker_radius = radius - self.retraction;
        let translation = 4.0 * marker_radius / (radius * radius);
        let rotation = 8.0 * marker_radius.powi(3) / radius.powi(4);
        translation.max(rotation)
    }

    /// The virtual-mass coefficient (see [`crate::Particles::virtual_mass`]) that keeps the
    /// explicit update of a disk of `radius` (cells) stable: 1, as for the momentum exchange,
    /// plus the forcing's gain ([`ImmersedParams::forcing_mass_ratio`]), plus 1 where the inside
    /// fluid's inertia lags a step ([`InnerFluid::Lagged`], [`InnerFluid::Rigid`]: it adds
    /// about m_f a^(n-1) to the right-hand side). Measured: the spin of sand disks of 3 to 8 cells
    /// radius stays bounded down to tau = 0.5005 with it; a 3-cell disk's spin triples at
    /// tau = 0.5005 without the last term.
    pub fn virtual_mass(&self, radius: f64) -> f64 {
        let lag = match self.inner {
            InnerFluid::Lagged | InnerFluid::Rigid => 1.0,
            InnerFluid::Integrated => 0.0,
        };
        1.0 + self.forcing_mass_ratio(radius) + lag
    }

    /// Checks every parameter's range.
    pub fn check(&self) -> Result<(), ImmersedError> {
        let bad = |name, value: f64, range| Err(ImmersedError::Parameter { name, value, range });
        if !(0.0..=1.0).contains(&self.retraction) {
            return bad("retraction", self.retraction, "0 to 1 cell");
        }
        if !(0.25..=2.0).contains(&self.spacing) {
            return bad("spacing", self.spacing, "0.25 to 2 cells");
        }
        if !(1..=20).contains(&self.iterations) {
            return bad("iterations", self.iterations as f64, "1 to 20");
        }
        Ok(())
    }
}

/// What the forcing of the last step achieved.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImmersedReport {
    /// Markers on all disks.
    pub markers: usize,
    /// Fluid nodes that received a force.
    pub nodes: usize,
    /// Passes of the multi-direct forcing.
    pub iterations: u32,
    /// Largest |U_target - U| at a marker before any forcing (lattice units).
    pub slip_before: f64,
    /// Largest |U_target - U| at a marker after the last pass (lattice units).
    pub slip_after: f64,
}

const NONE: u32 = u32::MAX;

/// One marker of one step.
#[derive(Clone, Copy, Debug)]
struct Marker {
    disk: usize,
    target: [f64; 2],
    volume: f64,
    /// This marker's weights: `weights[first..first + count]`.
    first: usize,
    count: usize,
}

/// Disks seen by the fluid through an immersed boundary.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug)]
pub struct ImmersedDisks {
    nx: usize,
    ny: usize,
    disks: Vec<Disk>,
    params: ImmersedParams,
    forces: Vec<[f64; 2]>,
    torques: Vec<f64>,
    /// The internal fluid's momentum and angular momentum (about the centre) at the start of
    /// the step under way (from [`ImmersedDisks::apply`] to [`ImmersedDisks::settle`]).
    #[cfg_attr(feature = "serde", serde(skip))]
    inner: Vec<[f64; 3]>,
    /// The inside fluid's momenta at the start of the last step ([`InnerFluid::Lagged`]).
    #[cfg_attr(feature = "serde", serde(default))]
    last_start: Vec<[f64; 3]>,
    /// Each disk's velocity and angular velocity at the last step ([`InnerFluid::Rigid`]).
    #[cfg_attr(feature = "serde", serde(default))]
    previous: Vec<[f64; 3]>,
    /// Whether a step's forcing awaits [`ImmersedDisks::settle`].
    #[cfg_attr(feature = "serde", serde(skip))]
    unsettled: bool,
    /// The force density of the last step at every node that had one (cell index, force).
    forced: Vec<(usize, [f64; 2])>,
    /// Index into `forced` of every cell, `NONE` where no force acts (rebuilt from `forced`).
    #[cfg_attr(feature = "serde", serde(skip))]
    slot: Vec<u32>,
    /// What the collisions of the forced nodes lack until the stream-and-collide is done
    /// (empty between steps).
    #[cfg_attr(feature = "serde", serde(skip))]
    pending: Vec<f64>,
    #[cfg_attr(feature = "serde", serde(skip))]
    report: ImmersedReport,
}

/// A forcing node of one step.
struct Node {
    cell: usize,
    rho: f64,
    velocity: [f64; 2],
    force: [f64; 2],
}

impl ImmersedDisks {
    /// `disks` on an `nx` x `ny` grid with `params`.
    pub fn new(
        nx: usize,
        ny: usize,
        disks: Vec<Disk>,
        params: ImmersedParams,
    ) -> Result<Self, ImmersedError> {
        params.check()?;
        let n = disks.len();
        let mut this = Self {
            nx,
            ny,
            disks: Vec::new(),
            params,
            forces: vec![[0.0; 2]; n],
            torques: vec![0.0; n],
            inner: Vec::new(),
            unsettled: false,
            previous: Vec::new(),
            last_start: Vec::new(),
            forced: Vec::new(),
            slot: vec![NONE; nx * ny],
            pending: Vec::new(),
            report: ImmersedReport::default(),
        };
        this.set_disks(&disks)?;
        Ok(this)
    }

    /// Hands the disks' current state (positions, velocities) to the coupling.
    pub fn set_disks(&mut self, disks: &[Disk]) -> Result<(), ImmersedError> {
        for (k, d) in disks.iter().enumerate() {
            if !(d.radius >= 2.0 && d.radius.is_finite()) {
                return Err(ImmersedError::DiskTooSmall {
                    disk: k,
                    radius: d.radius,
                });
            }
        }
        if disks.len() != self.disks.len() {
            self.forces = vec![[0.0; 2]; disks.len()];
            self.torques = vec![0.0; disks.len()];
        }
        self.disks = disks.to_vec();
        Ok(())
    }

    /// The disks as the coupling last saw them.
    pub fn disks(&self) -> &[Disk] {
        &self.disks
    }

    /// The parameters.
    pub fn params(&self) -> ImmersedParams {
        self.params
    }

    /// The hydrodynamic force on each disk in the last step: minus what was spread into the
    /// fluid, plus the internal fluid's inertia.
    pub fn forces(&self) -> &[[f64; 2]] {
        &self.forces
    }

    /// The hydrodynamic torque on each disk (about its centre) in the last step.
    pub fn torques(&self) -> &[f64] {
        &self.torques
    }

    /// What the last step's forcing achieved.
    pub fn report(&self) -> ImmersedReport {
        self.report
    }

    /// The immersed force density of the last step at interior cell (x, y) (zero away from the
    /// markers): the fluid's velocity there is (sum f* c - F / 2) / rho.
    pub fn force_at(&self, x: usize, y: usize) -> [f64; 2] {
        if self.slot.len() != self.nx * self.ny {
            // Restored from a checkpoint: the index is rebuilt on the next step.
            return self
                .forced
                .iter()
                .find(|(c, _)| *c == y * self.nx + x)
                .map_or([0.0; 2], |(_, f)| *f);
        }
        match self.slot[y * self.nx + x] {
            NONE => [0.0; 2],
            s => self.forced[s as usize].1,
        }
    }

    /// The density and velocity of interior cell (x, y) of `f` (the state between steps), with
    /// the immersed force's half step taken out.
    pub fn macroscopic<L: Lattice, T: Real, S: Stored<T>>(
        &self,
        f: &Populations<L, T, S>,
        x: usize,
        y: usize,
    ) -> (f64, [f64; 2]) {
        let (rho, j) = density_momentum::<L, T>(&f.cell(x, y, 0));
        let (rho, force) = (rho.f64(), self.force_at(x, y));
        (
            rho,
            [
                (j[0].f64() - 0.5 * force[0]) / rho,
                (j[1].f64() - 0.5 * force[1]) / rho,
            ],
        )
    }

    /// The momentum and angular momentum of the fluid inside `disk` in the state `f` leaves
    /// between steps.
    fn inner_momentum<L: Lattice, T: Real, S: Stored<T>>(
        &self,
        f: &Populations<L, T, S>,
        disk: &Disk,
    ) -> [f64; 3] {
        // A cell cut by the circle has its centre at most sqrt(2) / 2 outside it.
        let reach = disk.radius + 0.75;
        let (x0, x1) = self.span(disk.center[0] - reach, disk.center[0] + reach, self.nx);
        let (y0, y1) = self.span(disk.center[1] - reach, disk.center[1] + reach, self.ny);
        let mut total = [0.0; 3];
        for y in y0..y1 {
            for x in x0..x1 {
                let r = [
                    x as f64 + 0.5 - disk.center[0],
                    y as f64 + 0.5 - disk.center[1],
                ];
                let [phi, mx, my] = inside_moments(r, disk.radius);
                if phi == 0.0 {
                    continue;
                }
                let (_, j) = density_momentum::<L, T>(&f.cell(x, y, 0));
                let force = self.force_at(x, y);
                let p = [j[0].f64() - 0.5 * force[0], j[1].f64() - 0.5 * force[1]];
                total[0] += phi * p[0];
                total[1] += phi * p[1];
                // The cell's momentum density, taken as uniform over it, about the centre.
                total[2] += cross([mx, my], p);
            }
        }
        total
    }

    /// The interior cells whose centres lie in `lo..=hi` along an axis of `n` cells.
    fn span(&self, lo: f64, hi: f64, n: usize) -> (usize, usize) {
        let first = (lo - 0.5).ceil().max(0.0);
        let last = (hi - 0.5).floor() + 1.0;
        let first = (first as usize).min(n);
        (first, (last.max(0.0) as usize).clamp(first, n))
    }

    /// The markers of every disk this step, and their weights (node slot, weight) into `nodes`.
    fn markers(&mut self, nodes: &mut Vec<Node>, weights: &mut Vec<(u32, f64)>) -> Vec<Marker> {
        let p = self.params;
        let reach = p.delta.half_width();
        let mut markers = Vec::new();
        for (k, d) in self.disks.iter().enumerate() {
            let radius = d.radius - p.retraction;
            let count = ((std::f64::consts::TAU * radius / p.spacing).round() as usize).max(8);
            let volume = std::f64::consts::TAU * radius / count as f64;
            for l in 0..count {
                let angle = d.angle + std::f64::consts::TAU * l as f64 / count as f64;
                let position = [
                    d.center[0] + radius * angle.cos(),
                    d.center[1] + radius * angle.sin(),
                ];
                let first = weights.len();
                let (x0, x1) = self.span(position[0] - reach, position[0] + reach, self.nx);
                let (y0, y1) = self.span(position[1] - reach, position[1] + reach, self.ny);
                let mut sum = 0.0;
                for y in y0..y1 {
                    let wy = p.delta.weight(y as f64 + 0.5 - position[1]);
                    for x in x0..x1 {
                        let w = wy * p.delta.weight(x as f64 + 0.5 - position[0]);
                        if w <= 0.0 {
                            continue;
                        }
                        let cell = y * self.nx + x;
                        if self.slot[cell] == NONE {
                            self.slot[cell] = nodes.len() as u32;
                            nodes.push(Node {
                                cell,
                                rho: 0.0,
                                velocity: [0.0; 2],
                                force: [0.0; 2],
                            });
                        }
                        weights.push((self.slot[cell], w));
                        sum += w;
                    }
                }
                // Near a wall part of the support lies outside the fluid: the weights that
                // remain are scaled to sum to one, so that the force spread is the marker's.
                if sum > 0.0 {
                    for w in &mut weights[first..] {
                        w.1 /= sum;
                    }
                }
                markers.push(Marker {
                    disk: k,
                    target: d.velocity_at(position),
                    volume,
                    first,
                    count: weights.len() - first,
                });
            }
        }
        markers
    }

    /// Computes this step's immersed force from `f` (post-collision, halo filled) with the
    /// operator `collision` that the step will use, and the force and torque on every disk.
    pub fn apply<L: Lattice, T: Real, S: Stored<T>, C: Collision<L, T>>(
        &mut self,
        f: &mut Populations<L, T, S>,
        collision: &C,
    ) {
        const { assert!(L::D == 2, "the immersed disks work on 2D lattices") };
        // Completes a step whose stream-and-collide ran without `after_collision` (a caller
        // stepping by hand): the result is the same.
        self.settle(f);
        if self.slot.len() != self.nx * self.ny {
            self.slot = vec![NONE; self.nx * self.ny];
            for (s, (cell, _)) in self.forced.iter().enumerate() {
                self.slot[*cell] = s as u32;
            }
        }
        let n = self.disks.len();
        // 1. The fluid's momentum inside each disk at the start of the step (with the force of
        // the last step taken out of its velocity); `settle` takes its change over the step.
        let start: Vec<[f64; 3]> = self
            .disks
            .iter()
            .map(|d| self.inner_momentum(f, d))
            .collect();
        let lagged: Vec<[f64; 3]> =
            if self.params.inner == InnerFluid::Lagged && self.last_start.len() == n {
                start
                    .iter()
                    .zip(&self.last_start)
                    .map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]])
                    .collect()
            } else {
                vec![[0.0; 3]; n]
            };
        self.last_start = start.clone();
        self.inner = start;
        for (cell, _) in self.forced.drain(..) {
            self.slot[cell] = NONE;
        }
        // 2. Markers and their nodes.
        let mut nodes = Vec::new();
        let mut weights = Vec::new();
        let mut markers = self.markers(&mut nodes, &mut weights);
        // 3. What each node is about to pull, and the velocity without the immersed force.
        let grid = *f.grid();
        let mut pulled: Vec<T> = Vec::with_capacity(nodes.len() * L::Q);
        for node in &mut nodes {
            let (x, y) = (node.cell % self.nx, node.cell / self.nx);
            let pops = L::pops_from_fn(|i| {
                let c = L::C[i];
                // Halo coordinates of the source x - c_i (the halo is filled).
                let xt = (x as i64 + 1 - c[0] as i64) as usize;
                let yt = (y as i64 + 1 - c[1] as i64) as usize;
                f.value_at(i, f.index(i, xt, grid.line_total(yt, 0)))
            });
            let (rho, j) = density_momentum::<L, T>(&pops);
            node.rho = rho.f64();
            node.velocity = [j[0].f64() / node.rho, j[1].f64() / node.rho];
            pulled.extend_from_slice(pops.as_ref());
        }
        // 4. Multi-direct forcing.
        let mut force_on = vec![[0.0; 2]; n];
        let mut torque_on = vec![0.0; n];
        let mut marker_force = vec![[0.0; 2]; markers.len()];
        let mut report = ImmersedReport {
            markers: markers.len(),
            nodes: nodes.len(),
            iterations: self.params.iterations,
            ..ImmersedReport::default()
        };
        for pass in 0..=self.params.iterations {
            let mut worst: f64 = 0.0;
            let mut corrections = Vec::with_capacity(markers.len());
            for m in &markers {
                let (mut u, mut rho) = ([0.0; 2], 0.0);
                for &(s, w) in &weights[m.first..m.first + m.count] {
                    let node = &nodes[s as usize];
                    u[0] += w * (node.velocity[0] + 0.5 * node.force[0] / node.rho);
                    u[1] += w * (node.velocity[1] + 0.5 * node.force[1] / node.rho);
                    rho += w * node.rho;
                }
                let slip = [m.target[0] - u[0], m.target[1] - u[1]];
                worst = worst.max(slip[0].hypot(slip[1]));
                corrections.push([2.0 * rho * slip[0], 2.0 * rho * slip[1]]);
            }
            if pass == 0 {
                report.slip_before = worst;
            }
            if pass == self.params.iterations {
                report.slip_after = worst;
                break;
            }
            for ((m, df), total) in markers.iter().zip(&corrections).zip(&mut marker_force) {
                total[0] += df[0];
                total[1] += df[1];
                let centre = self.disks[m.disk].center;
                for &(s, w) in &weights[m.first..m.first + m.count] {
                    let node = &mut nodes[s as usize];
                    let spread = [df[0] * w * m.volume, df[1] * w * m.volume];
                    node.force[0] += spread[0];
                    node.force[1] += spread[1];
                    // The fluid gains this force: the disk loses it, and its moment about the
                    // centre at the node where it acts.
                    let (x, y) = (node.cell % self.nx, node.cell / self.nx);
                    let r = [x as f64 + 0.5 - centre[0], y as f64 + 0.5 - centre[1]];
                    force_on[m.disk][0] -= spread[0];
                    force_on[m.disk][1] -= spread[1];
                    torque_on[m.disk] -= cross(r, spread);
                }
            }
        }
        markers.clear();
        for k in 0..n {
            self.forces[k] = [force_on[k][0] + lagged[k][0], force_on[k][1] + lagged[k][1]];
            self.torques[k] = torque_on[k] + lagged[k][2];
        }
        self.report = report;
        // 5. What the force changes in each node's collision.
        self.pending.clear();
        self.pending.reserve(nodes.len() * L::Q);
        for (node, pops) in nodes.iter().zip(pulled.chunks_exact(L::Q)) {
            let mut free = L::pops_from_fn(|i| pops[i]);
            let mut forced = free;
            let force = [T::c(node.force[0]), T::c(node.force[1]), T::zero()];
            collision.collide::<T>(&mut forced, Some(&force));
            collision.collide::<T>(&mut free, None);
            self.pending
                .extend((0..L::Q).map(|i| (forced[i] - free[i]).f64()));
            self.slot[node.cell] = self.forced.len() as u32;
            self.forced.push((node.cell, node.force));
        }
        self.unsettled = true;
    }

    /// Adds to each forced node what its collision lacked (after the stream-and-collide).
    ///
    /// Then adds to each disk's force and torque the change of its internal fluid's momentum
    /// over the step, within the disk's volume at the step's start (Kempe & Froehlich 2012):
    /// taken over the step itself, it returns to the disk at once what the markers gave the
    /// fluid inside it, which keeps the explicit coupling stable for smaller disks than a
    /// change lagging one step behind.
    pub fn settle<L: Lattice, T: Real, S: Stored<T>>(&mut self, f: &mut Populations<L, T, S>) {
        if !self.unsettled {
            return;
        }
        for ((cell, _), delta) in self.forced.iter().zip(self.pending.chunks_exact(L::Q)) {
            let (x, y) = (cell % self.nx, cell / self.nx);
            for (i, d) in delta.iter().enumerate() {
                let value = f.get(i, x, y, 0) + T::c(*d);
                f.set(i, x, y, 0, value);
            }
        }
        self.pending.clear();
        self.unsettled = false;
        let n = self.disks.len();
        for k in 0..n {
            let d = self.disks[k];
            let change = match self.params.inner {
                InnerFluid::Lagged => [0.0; 3],
                InnerFluid::Integrated => {
                    let (end, start) = (self.inner_momentum(f, &d), self.inner[k]);
                    [end[0] - start[0], end[1] - start[1], end[2] - start[2]]
                }
                InnerFluid::Rigid => match self.previous.get(k) {
                    Some(p) if self.previous.len() == n => {
                        let mass = d.area();
                        let inertia = 0.5 * mass * d.radius * d.radius;
                        [
                            mass * (d.velocity[0] - p[0]),
                            mass * (d.velocity[1] - p[1]),
                            inertia * (d.omega - p[2]),
                        ]
                    }
                    _ => [0.0; 3],
                },
            };
            self.forces[k][0] += change[0];
            self.forces[k][1] += change[1];
            self.torques[k] += change[2];
        }
        self.previous = self
            .disks
            .iter()
            .map(|d| [d.velocity[0], d.velocity[1], d.omega])
            .collect();
    }
}

/// The fraction of the unit cell centred at offset `r` from a circle's centre that lies inside
/// the circle of radius `radius` (exact; see [`inside_moments`]).
pub fn inside_fraction(r: [f64; 2], radius: f64) -> f64 {
    inside_moments(r, radius)[0]
}

/// The area of the part of the unit cell centred at offset `r` from a circle's centre that lies
/// inside the circle of radius `radius`, and its first moments about the circle's centre
/// (integral of x and of y over that part): exact, from the primitives of sqrt(R^2 - s^2) and
/// its moments between the abscissae where the circle crosses the cell's sides. A uniform field
/// summed with them has exactly the disk's integral, wherever the disk sits on the grid.
pub fn inside_moments(r: [f64; 2], radius: f64) -> [f64; 3] {
    let depth = radius - r[0].hypot(r[1]);
    if depth >= std::f64::consts::FRAC_1_SQRT_2 {
        return [1.0, r[0], r[1]];
    }
    if depth <= -std::f64::consts::FRAC_1_SQRT_2 {
        return [0.0; 3];
    }
    let (x0, x1, y0, y1) = (r[0] - 0.5, r[0] + 0.5, r[1] - 0.5, r[1] + 0.5);
    let r2 = radius * radius;
    let half = |s: f64| (r2 - s * s).max(0.0).sqrt();
    // Primitives of h = sqrt(R^2 - s^2), of s h, and of h^2.
    let chord = |s: f64| {
        let s = s.clamp(-radius, radius);
        0.5 * (s * half(s) + r2 * (s / radius).asin())
    };
    let chord_moment = |s: f64| -(r2 - s * s).max(0.0).powf(1.5) / 3.0;
    let square = |s: f64| r2 * s - s * s * s / 3.0;
    let (lo, hi) = (x0.max(-radius), x1.min(radius));
    if lo >= hi {
        return [0.0; 3];
    }
    let mut cuts = vec![lo, hi];
    for y in [y0, y1] {
        if y.abs() < radius {
            let s = half(y);
            cuts.extend([-s, s].into_iter().filter(|c| (lo..hi).contains(c)));
        }
    }
    cuts.sort_by(f64::total_cmp);
    let mut m = [0.0; 3];
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a <= 0.0 {
            continue;
        }
        let h = half(0.5 * (a + b));
        if y1.min(h) <= y0.max(-h) {
            continue;
        }
        let (len, s1, s2) = (b - a, 0.5 * (b * b - a * a), square(b) - square(a));
        let (h1, hs) = (chord(b) - chord(a), chord_moment(b) - chord_moment(a));
        // The upper side is the cell's top (y1) or the circle (+h), the lower the cell's
        // bottom (y0) or the circle (-h).
        let (top, top_x, top_sq) = if y1 < h {
            (y1 * len, y1 * s1, y1 * y1 * len)
        } else {
            (h1, hs, s2)
        };
        let (bottom, bottom_x, bottom_sq) = if y0 > -h {
            (y0 * len, y0 * s1, y0 * y0 * len)
        } else {
            (-h1, -hs, s2)
        };
        m[0] += top - bottom;
        m[1] += top_x - bottom_x;
        m[2] += 0.5 * (top_sq - bottom_sq);
    }
    m
}

/// A halo rule followed by immersed disks forced through the operator `operator` (the one the
/// simulation collides with: give it a copy).
#[derive(Clone, Debug)]
pub struct WithImmersed<H, C> {
    /// The domain sides (walls, inlets, outlets, periodic).
    pub sides: H,
    /// The disks.
    pub disks: ImmersedDisks,
    /// The simulation's collision operator.
    pub operator: C,
}

impl<L, T, S, H, C> HaloRule<L, T, S> for WithImmersed<H, C>
where
    L: Lattice,
    T: Real,
    S: Stored<T>,
    H: HaloRule<L, T, S>,
    C: Collision<L, T>,
{
    fn fill(&mut self, f: &mut Populations<L, T, S>, time: u64) {
        self.sides.fill(f, time);
        self.disks.apply(f, &self.operator);
    }
    fn after_collision(&mut self, f: &mut Populations<L, T, S>, time: u64) {
        self.sides.after_collision(f, time);
        self.disks.settle(f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Both kernels sum to one and have no first moment at any offset from the grid
        /// (Roma et al. 1999; Peskin 2002), so a spread force keeps its total and its moment.
        #[test]
        fn delta_moments(offset in 0.0f64..1.0, peskin in any::<bool>()) {
            let delta = if peskin { Delta::Peskin4 } else { Delta::Roma3 };
            let (mut sum, mut first) = (0.0, 0.0);
            for k in -4i32..=4 {
                let r = k as f64 - offset;
                sum += delta.weight(r);
                first += r * delta.weight(r);
            }
            prop_assert!((sum - 1.0).abs() < 1e-12, "sum {}", sum);
            prop_assert!(first.abs() < 1e-12, "first moment {}", first);
        }
    }

    /// The cells' fractions add up to the circle's area wherever it sits on the grid: what the
    /// internal fluid's inertia differentiates does not change as a disk crosses cells.
    #[test]
    fn inside_fractions_add_up_to_the_area() {
        for radius in [3.3, 7.0, 12.5] {
            let area_at = |centre: [f64; 2]| {
                let mut area = 0.0;
                for y in 0..40 {
                    for x in 0..40 {
                        let r = [x as f64 + 0.5 - centre[0], y as f64 + 0.5 - centre[1]];
                        area += inside_fraction(r, radius);
                    }
                }
                area
            };
            let exact = std::f64::consts::PI * radius * radius;
            let areas: Vec<f64> = (0..50)
                .map(|k| area_at([20.0 + 0.037 * k as f64, 20.0 + 0.0191 * k as f64]))
                .collect();
            let (lo, hi) = areas
                .iter()
                .fold((f64::MAX, f64::MIN), |(lo, hi), &a| (lo.min(a), hi.max(a)));
            println!("R {radius}: area {lo:.5}..{hi:.5} vs {exact:.5}");
            assert!((lo - exact).abs() < 1e-9 && (hi - exact).abs() < 1e-9);
            // The first moments about the centre vanish.
            let centre = [20.3, 19.9];
            let mut first = [0.0; 2];
            for y in 0..40 {
                for x in 0..40 {
                    let r = [x as f64 + 0.5 - centre[0], y as f64 + 0.5 - centre[1]];
                    let m = inside_moments(r, radius);
                    first = [first[0] + m[1], first[1] + m[2]];
                }
            }
            assert!(first[0].abs() < 1e-9 && first[1].abs() < 1e-9, "{first:?}");
        }
    }

    /// Out-of-range parameters and a disk too small for markers are refused by name.
    #[test]
    fn parameters_are_checked() {
        let d = vec![Disk::at_rest([10.0, 10.0], 4.0, 2.0)];
        let bad = ImmersedParams {
            iterations: 0,
            ..ImmersedParams::default()
        };
        let e = ImmersedDisks::new(20, 20, d.clone(), bad).unwrap_err();
        assert!(e.to_string().contains("iterations"), "{e}");
        let bad = ImmersedParams {
            retraction: f64::NAN,
            ..ImmersedParams::default()
        };
        assert!(ImmersedDisks::new(20, 20, d, bad).is_err());
        let tiny = vec![Disk::at_rest([10.0, 10.0], 1.0, 2.0)];
        let e = ImmersedDisks::new(20, 20, tiny, ImmersedParams::default()).unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
    }
}
