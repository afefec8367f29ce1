//! The fluid side of a conduit run: a D2Q9 channel (power-law or other inlet profile by Zou-He,
//! do-nothing outlet, halfway bounce-back bed and roof), monomorphised once per operator and per
//! disk coupling (none, or resolved disks), and driven through one trait object per step.

use std::time::Instant;

use anyhow::{Result, ensure};
use lbm_boundaries::{DomainSides, Face, Profile, Shape, Side};
use lbm_core::{CellFlags, Collision, D2Q9, Grid, HaloRule, HealthError, Populations, Simulation};
use lbm_entropic::EntropicStats;
use lbm_particles::{Columns, Disk, DiskCoupling, FlowField, ImmersedDisks};

use super::patches::Patches;
use crate::dispatch::OperatorStats;
use crate::scene::{InletRule, OutletRule};

/// Disks as the fluid sees them: none (a zero-sized type, the bare kernel), resolved by
/// momentum exchange or by an immersed boundary.
pub trait DiskLink: Send + Sync + 'static {
    /// Whether disks act on the fluid.
    const ACTIVE: bool;
    /// Before the stream-and-collide: covering, refill, moving bounce-back and momentum
    /// exchange, or the immersed boundary's forcing (which collides its nodes with `operator`).
    fn apply<C: Collision<D2Q9, f64>>(&mut self, f: &mut Populations<D2Q9, f64>, operator: &C);
    /// After the stream-and-collide (the immersed boundary completes its nodes' collisions).
    fn after_collision(&mut self, _f: &mut Populations<D2Q9, f64>) {}
    /// Hands the disks' state to the coupling.
    fn set_disks(&mut self, _disks: &[Disk]) {}
    /// Force and torque on each disk during the last step (empty without disks).
    fn hydro(&self) -> (&[[f64; 2]], &[f64]) {
        (&[], &[])
    }
    /// Whether cell (x, y) is covered by a disk (no fluid there).
    fn is_solid(&self, _x: usize, _y: usize) -> bool {
        false
    }
    /// The force density the disks put on cell (x, y) in the last step (lattice units): the
    /// fluid's velocity there is (sum f* c - F / 2) / rho.
    fn force_at(&self, _x: usize, _y: usize) -> [f64; 2] {
        [0.0; 2]
    }
    /// The coupling's state, for a checkpoint.
    fn state(&self) -> Option<serde_json::Value> {
        None
    }
    /// Restores a state saved by [`DiskLink::state`].
    fn restore_state(&mut self, _state: serde_json::Value) -> Result<()> {
        Ok(())
    }
    /// The momentum-exchange coupling, if that is the link (the ranks exchange its tallies).
    fn coupling(&self) -> Option<&DiskCoupling>;
    /// The momentum-exchange coupling, if that is the link.
    fn coupling_mut(&mut self) -> Option<&mut DiskCoupling>;
    /// The same link working on the columns `columns` of the grid only (one rank's slab).
    fn on_columns(self, columns: Columns) -> Result<Self>
    where
        Self: Sized;
}

/// No disks in the fluid.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoDisks;

impl DiskLink for NoDisks {
    const ACTIVE: bool = false;
    fn apply<C: Collision<D2Q9, f64>>(&mut self, _f: &mut Populations<D2Q9, f64>, _: &C) {}
    fn coupling(&self) -> Option<&DiskCoupling> {
        None
    }
    fn coupling_mut(&mut self) -> Option<&mut DiskCoupling> {
        None
    }
    fn on_columns(self, _columns: Columns) -> Result<Self> {
        Ok(self)
    }
}

impl DiskLink for DiskCoupling {
    const ACTIVE: bool = true;
    fn apply<C: Collision<D2Q9, f64>>(&mut self, f: &mut Populations<D2Q9, f64>, _: &C) {
        DiskCoupling::apply(self, f);
    }
    fn set_disks(&mut self, disks: &[Disk]) {
        DiskCoupling::set_disks(self, disks);
    }
    fn hydro(&self) -> (&[[f64; 2]], &[f64]) {
        (self.mean_forces(), self.mean_torques())
    }
    fn is_solid(&self, x: usize, y: usize) -> bool {
        DiskCoupling::is_solid(self, x, y)
    }
    fn state(&self) -> Option<serde_json::Value> {
        Some(serde_json::to_value(self).expect("coupling state is plain numbers"))
    }
    fn restore_state(&mut self, state: serde_json::Value) -> Result<()> {
        *self = serde_json::from_value(state)?;
        Ok(())
    }
    fn coupling(&self) -> Option<&DiskCoupling> {
        Some(self)
    }
    fn coupling_mut(&mut self) -> Option<&mut DiskCoupling> {
        Some(self)
    }
    fn on_columns(self, columns: Columns) -> Result<Self> {
        self.with_columns(columns)
            .map_err(|e| anyhow::anyhow!("particles.surface: {e}"))
    }
}

impl DiskLink for ImmersedDisks {
    const ACTIVE: bool = true;
    fn apply<C: Collision<D2Q9, f64>>(&mut self, f: &mut Populations<D2Q9, f64>, operator: &C) {
        ImmersedDisks::apply(self, f, operator);
    }
    fn after_collision(&mut self, f: &mut Populations<D2Q9, f64>) {
        self.settle(f);
    }
    fn set_disks(&mut self, disks: &[Disk]) {
        // The radii were checked when the link was built and do not change.
        ImmersedDisks::set_disks(self, disks).expect("disk radii checked at the start");
    }
    fn hydro(&self) -> (&[[f64; 2]], &[f64]) {
        (self.forces(), self.torques())
    }
    fn force_at(&self, x: usize, y: usize) -> [f64; 2] {
        ImmersedDisks::force_at(self, x, y)
    }
    fn state(&self) -> Option<serde_json::Value> {
        Some(serde_json::to_value(self).expect("coupling state is plain numbers"))
    }
    fn restore_state(&mut self, state: serde_json::Value) -> Result<()> {
        *self = serde_json::from_value(state)?;
        Ok(())
    }
    fn coupling(&self) -> Option<&DiskCoupling> {
        None
    }
    fn coupling_mut(&mut self) -> Option<&mut DiskCoupling> {
        None
    }
    fn on_columns(self, _columns: Columns) -> Result<Self> {
        anyhow::bail!(
            "particles.coupling = \"immersed-boundary\" runs on one rank for now (its markers' \
             supports cross the slabs' edges); use \"momentum-exchange\" on several ranks"
        )
    }
}

/// The conduit's halo rule: the domain sides, then the disks, each timed; `operator` is a copy
/// of the fluid's collision operator (an immersed boundary collides its nodes with it).
#[derive(Clone, Debug)]
pub struct ConduitHalo<C, D> {
    sides: DomainSides<f64>,
    disks: D,
    operator: C,
    boundary_seconds: f64,
    coupling_seconds: f64,
}

impl<C: Collision<D2Q9, f64>, D: DiskLink> HaloRule<D2Q9, f64> for ConduitHalo<C, D> {
    fn fill(&mut self, f: &mut Populations<D2Q9, f64>, time: u64) {
        let start = Instant::now();
        self.sides.fill(f, time);
        self.boundary_seconds += start.elapsed().as_secs_f64();
        if D::ACTIVE {
            let start = Instant::now();
            self.disks.apply(f, &self.operator);
            self.coupling_seconds += start.elapsed().as_secs_f64();
        }
    }
    fn after_collision(&mut self, f: &mut Populations<D2Q9, f64>, _time: u64) {
        if D::ACTIVE {
            let start = Instant::now();
            self.disks.after_collision(f);
            self.coupling_seconds += start.elapsed().as_secs_f64();
        }
    }
}

/// The conduit's sides: `profile` at the inlet (x = 0) by bounce-back or Zou-He, pressure or
/// zero-gradient outlet, walls at rest.
pub fn conduit_sides(profile: Profile, rule: InletRule, outlet: OutletRule) -> DomainSides<f64> {
    let inlet = match rule {
        InletRule::BounceBack => Side::Inflow(profile),
        InletRule::ZouHe => Side::Velocity(profile),
    };
    let outlet = match outlet {
        OutletRule::Pressure => Side::OpenPressure(1.0),
        OutletRule::ZeroGradient => Side::Outflow,
    };
    DomainSides::closed_box()
        .with(Face::XMin, inlet)
        .with(Face::XMax, outlet)
}

/// Seconds per phase so far.
#[derive(Clone, Copy, Debug, Default)]
pub struct FluidTimes {
    /// Stream-collide (everything in the step that is not a side or a disk).
    pub fluid: f64,
    /// Domain sides.
    pub boundaries: f64,
    /// Disk coupling (rasterisation, refill, moving bounce-back, momentum exchange).
    pub coupling: f64,
}

/// Where the fluid strays furthest from the incompressible range: the largest density deviation
/// and the largest speed over the fluid cells (lattice units), and the cells they occur in.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidScan {
    /// Largest |rho - 1|.
    pub max_density_deviation: f64,
    /// Cell of the largest density deviation.
    pub density_cell: [usize; 2],
    /// Largest |u|.
    pub max_speed: f64,
    /// Cell of the largest speed.
    pub speed_cell: [usize; 2],
    /// Largest |rho - 1| over the cells of unresolved gaps (left out of the other figures).
    pub max_gap_density_deviation: f64,
}

/// The fluid cells of gaps the grid does not resolve: cells whose centre lies within `cutoff`
/// of a disk's surface, on either side (an immersed boundary keeps fluid inside its disks; a
/// momentum-exchange disk covers its inside), and within `cutoff` of another disk or a wall.
/// Row major, `nx` x `ny`.
/// There the lubrication correction supplies the squeeze force, and the few trapped cells'
/// density is no incompressible solution whatever the operator.
pub fn unresolved_gaps(
    nx: usize,
    ny: usize,
    disks: &[Disk],
    walls: &[lbm_particles::Wall],
    cutoff: f64,
) -> Vec<bool> {
    let mut mask = vec![false; nx * ny];
    if disks.is_empty() {
        return mask;
    }
    for (k, d) in disks.iter().enumerate() {
        let reach = d.radius + cutoff;
        let lo = |c: f64| (c - reach - 1.0).floor().max(0.0) as usize;
        let (x0, y0) = (lo(d.center[0]), lo(d.center[1]));
        let x1 = ((d.center[0] + reach + 1.0).ceil().max(0.0) as usize).min(nx);
        let y1 = ((d.center[1] + reach + 1.0).ceil().max(0.0) as usize).min(ny);
        for y in y0..y1 {
            for x in x0..x1 {
                let p = [x as f64 + 0.5, y as f64 + 0.5];
                let own = (p[0] - d.center[0]).hypot(p[1] - d.center[1]) - d.radius;
                if !(-cutoff..cutoff).contains(&own) {
                    continue;
                }
                let near_wall = walls.iter().any(|w| w.distance(p) < cutoff);
                let near_disk = disks.iter().enumerate().any(|(j, e)| {
                    j != k && (p[0] - e.center[0]).hypot(p[1] - e.center[1]) - e.radius < cutoff
                });
                if near_wall || near_disk {
                    mask[y * nx + x] = true;
                }
            }
        }
    }
    mask
}

/// One fluid, whatever its operator and coupling.
pub trait FluidSide: Send {
    /// One step.
    fn step(&mut self);
    /// Steps done.
    fn time(&self) -> u64;
    /// Grid size.
    fn size(&self) -> (usize, usize);
    /// Hands the disks' state to the coupling (resolved only).
    fn set_disks(&mut self, disks: &[Disk]);
    /// Force and torque on each disk during the last step (resolved only; empty otherwise).
    fn hydro(&self) -> (&[[f64; 2]], &[f64]);
    /// Density and velocity of cell (x, y), lattice units.
    fn macroscopic(&self, x: usize, y: usize) -> (f64, [f64; 2]);
    /// Whether cell (x, y) is covered by a disk.
    fn is_solid(&self, x: usize, y: usize) -> bool;
    /// Health over the fluid cells (on several ranks every rank calls it at the same step).
    fn health(&mut self, mach_limit: f64) -> Result<(), HealthError>;
    /// Density deviation and speed extremes over the fluid cells; the cells `in_gap` marks (row
    /// major) are scanned apart.
    fn scan(&self, in_gap: &[bool]) -> FluidScan {
        let (nx, ny) = self.size();
        scan_cells(nx, ny, 0..nx, in_gap, |x, y| {
            (!self.is_solid(x, y)).then(|| self.macroscopic(x, y))
        })
    }
    /// Phase times so far.
    fn times(&self) -> FluidTimes;
    /// Entropic statistics since the last call.
    fn take_entropic_stats(&self) -> Option<EntropicStats>;
    /// The populations in the plain layout (whatever the streaming), for a checkpoint.
    fn populations(&self) -> std::borrow::Cow<'_, [f64]>;
    /// The coupling's state, for a checkpoint.
    fn coupling_state(&self) -> Option<serde_json::Value>;
    /// Restores populations, step counter and coupling.
    fn restore(
        &mut self,
        populations: &[f64],
        time: u64,
        coupling: Option<serde_json::Value>,
    ) -> Result<()>;
    /// Makes the whole field readable where it lives on several ranks (the ranks gather it; every
    /// rank calls this at the same step): before [`Self::macroscopic`] and
    /// [`Self::populations`]. Nothing to do on one rank.
    fn sync(&mut self) {}
    /// The fluid velocity around `disks`, gathered from the ranks that hold it, for the explicit
    /// model (every rank calls this at the same step); `None` on one rank, where the whole
    /// field is at hand ([`Sampled`]).
    fn flow_near(&mut self, _disks: &[Disk]) -> Option<Patches> {
        None
    }
}

/// What a channel is, whatever its operator and disks: its size, inlet, outlet, initial state
/// and streaming.
#[derive(Clone, Copy, Debug)]
pub struct ChannelSetup {
    /// Cells along the conduit.
    pub nx: usize,
    /// Cells across it.
    pub ny: usize,
    /// The inlet profile.
    pub profile: Profile,
    /// How the inlet imposes it.
    pub rule: InletRule,
    /// The outlet.
    pub outlet: OutletRule,
    /// Initialised with the inlet profile everywhere (otherwise at rest with density 1).
    pub developed: bool,
    /// Streaming scheme.
    pub streaming: lbm_core::Streaming,
}

impl ChannelSetup {
    /// The initial populations of the whole channel.
    pub fn initial_state(&self, f: &mut lbm_core::Populations<D2Q9, f64>) {
        if self.developed {
            let (h, profile) = (self.ny as f64, self.profile);
            f.fill_equilibrium(|_, y, _| (1.0, [profile.velocity(y as f64 + 0.5, h, 0), 0.0, 0.0]));
        }
    }

    /// The domain's sides.
    pub fn sides(&self) -> DomainSides<f64> {
        conduit_sides(self.profile, self.rule, self.outlet)
    }
}

/// The largest density deviation and speed over the fluid cells of columns `columns` of an
/// `nx` x `ny` grid, visited row by row (the first of equal values is kept); `cell(x, y)` gives
/// a fluid cell's density and velocity and `None` for a covered one, and the cells `in_gap`
/// marks (row major) are scanned apart.
pub fn scan_cells(
    nx: usize,
    ny: usize,
    columns: std::ops::Range<usize>,
    in_gap: &[bool],
    cell: impl Fn(usize, usize) -> Option<(f64, [f64; 2])>,
) -> FluidScan {
    let mut scan = FluidScan::default();
    for y in 0..ny {
        for x in columns.clone() {
            let Some((rho, u)) = cell(x, y) else { continue };
            let deviation = (rho - 1.0).abs();
            if in_gap.get(y * nx + x).copied().unwrap_or(false) {
                scan.max_gap_density_deviation = scan.max_gap_density_deviation.max(deviation);
                continue;
            }
            // NaN compares false: a non-finite cell is caught by the health check first.
            if deviation > scan.max_density_deviation {
                scan.max_density_deviation = deviation;
                scan.density_cell = [x, y];
            }
            let speed = u[0].hypot(u[1]);
            if speed > scan.max_speed {
                scan.max_speed = speed;
                scan.speed_cell = [x, y];
            }
        }
    }
    scan
}

/// The FluidSide of a simulation with operator `C` and disks `D`.
pub struct Channel<C, D> {
    sim: Simulation<D2Q9, f64, C, lbm_core::NoForce, ConduitHalo<C, D>>,
    stepping_seconds: f64,
}

impl<C, D> Channel<C, D>
where
    C: Collision<D2Q9, f64> + Clone + OperatorStats + Send + Sync + 'static,
    D: DiskLink,
{
    /// The channel `setup` describes, with operator `collision` and disks `disks`.
    pub fn new(setup: &ChannelSetup, collision: C, disks: D) -> Result<Self> {
        let grid = Grid::new_2d(setup.nx, setup.ny)?;
        let halo = ConduitHalo {
            sides: setup.sides(),
            disks,
            operator: collision.clone(),
            boundary_seconds: 0.0,
            coupling_seconds: 0.0,
        };
        let mut sim = Simulation::<D2Q9, f64, _>::new(grid, collision)
            .with_halo(halo)
            .with_streaming(setup.streaming);
        setup.initial_state(sim.populations_mut());
        Ok(Self {
            sim,
            stepping_seconds: 0.0,
        })
    }
}

/// The inlet profile in lattice units.
pub fn shape_of(scene: &crate::scene::Scene, dx: f64) -> Shape {
    use crate::scene::InletProfile;
    let n = scene.inlet.exponent;
    match scene.inlet.profile {
        InletProfile::PowerLaw => Shape::PowerLaw { n },
        InletProfile::BoundaryLayer => Shape::BoundaryLayer {
            delta: scene.inlet.boundary_layer_thickness / dx,
            n,
        },
        InletProfile::Uniform => Shape::Uniform,
        InletProfile::Parabolic => Shape::Parabolic,
    }
}

impl<C, D> FluidSide for Channel<C, D>
where
    C: Collision<D2Q9, f64> + Clone + OperatorStats + Send + Sync + 'static,
    D: DiskLink,
{
    fn step(&mut self) {
        let start = Instant::now();
        self.sim.step();
        self.stepping_seconds += start.elapsed().as_secs_f64();
    }
    fn time(&self) -> u64 {
        self.sim.time()
    }
    fn size(&self) -> (usize, usize) {
        (self.sim.grid().nx(), self.sim.grid().ny())
    }
    fn set_disks(&mut self, disks: &[Disk]) {
        self.sim.halo_mut().disks.set_disks(disks);
    }
    fn hydro(&self) -> (&[[f64; 2]], &[f64]) {
        self.sim.halo().disks.hydro()
    }
    fn macroscopic(&self, x: usize, y: usize) -> (f64, [f64; 2]) {
        let (rho, u) = self.sim.macroscopic(x, y, 0);
        let force = self.sim.halo().disks.force_at(x, y);
        (
            rho,
            [u[0] - 0.5 * force[0] / rho, u[1] - 0.5 * force[1] / rho],
        )
    }
    fn is_solid(&self, x: usize, y: usize) -> bool {
        self.sim.halo().disks.is_solid(x, y)
    }
    fn health(&mut self, mach_limit: f64) -> Result<(), HealthError> {
        match self.sim.halo().disks.coupling() {
            Some(c) => {
                let mut flags = CellFlags::new(*self.sim.grid());
                c.mark_flags(&mut flags);
                self.sim.health_fluid(mach_limit, &flags).map(|_| ())
            }
            None => self.sim.health(mach_limit).map(|_| ()),
        }
    }
    fn times(&self) -> FluidTimes {
        let h = self.sim.halo();
        FluidTimes {
            fluid: (self.stepping_seconds - h.boundary_seconds - h.coupling_seconds).max(0.0),
            boundaries: h.boundary_seconds,
            coupling: h.coupling_seconds,
        }
    }
    fn take_entropic_stats(&self) -> Option<EntropicStats> {
        self.sim.collision().take_entropic_stats()
    }
    fn populations(&self) -> std::borrow::Cow<'_, [f64]> {
        self.sim.populations().plain_data()
    }
    fn coupling_state(&self) -> Option<serde_json::Value> {
        self.sim.halo().disks.state()
    }
    fn restore(
        &mut self,
        populations: &[f64],
        time: u64,
        coupling: Option<serde_json::Value>,
    ) -> Result<()> {
        let expected = self.sim.populations().data().len();
        ensure!(
            self.sim
                .populations_mut()
                .load_plain_data(populations)
                .is_some(),
            "the checkpoint's grid does not match the scene ({} values, expected {expected})",
            populations.len(),
        );
        self.sim.set_time(time);
        if let Some(state) = coupling {
            self.sim.halo_mut().disks.restore_state(state)?;
        }
        Ok(())
    }
}

/// A fluid side seen as a velocity field (walls are outside the grid, disks do not block it in
/// the explicit model).
pub struct Sampled<'a>(pub &'a dyn FluidSide);

impl FlowField for Sampled<'_> {
    fn nx(&self) -> usize {
        self.0.size().0
    }
    fn ny(&self) -> usize {
        self.0.size().1
    }
    fn cell_velocity(&self, x: usize, y: usize) -> [f64; 2] {
        if self.0.is_solid(x, y) {
            [0.0; 2]
        } else {
            self.0.macroscopic(x, y).1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disk 0.5 cell above the bed: the cells of the gap under it, and those inside it within
    /// the cut-off of the bed (an immersed boundary keeps fluid there), are unresolved; cells
    /// inside it away from the bed, and fluid away from both, are not.
    #[test]
    fn the_gap_under_a_disk_includes_its_inside_near_the_bed() {
        let (nx, ny) = (40, 20);
        let disk = Disk::at_rest([20.0, 4.5], 4.0, 2.5);
        let mask = unresolved_gaps(nx, ny, &[disk], &crate::run::build::walls(nx, ny), 2.0);
        let gap = |x: usize, y: usize| mask[y * nx + x];
        // Centre (20.5, 0.5): 0.03 cells outside the surface, 0.5 from the bed.
        assert!(gap(20, 0));
        // Centre (20.5, 1.5): 1.0 cell inside the surface, 1.5 from the bed.
        assert!(gap(20, 1));
        // Centre (20.5, 4.5): 4 cells inside, 4.5 from the bed.
        assert!(!gap(20, 4));
        // Centre (20.5, 10.5): 2 cells outside the surface.
        assert!(!gap(20, 10));
        // Centre (30.5, 0.5): by the bed, 6 cells from the disk.
        assert!(!gap(30, 0));
    }
}
