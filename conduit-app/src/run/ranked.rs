//! The fluid side of a conduit run on several ranks: each rank steps a slab of whole columns of
//! the channel (lbm-mpi, cut across x), holds every disk, and computes the coupling on its own
//! cells; the disks' forces are added up over all ranks term by term in the order one rank adds
//! them ([`lbm_particles::Tally`]), so every rank takes the same particle step and the run is
//! the one-rank run bit for bit.
//!
//! A step's halo rule on a slab: the halo exchange and the domain's sides, then, with resolved
//! disks, the neighbours' whole edge cells (the refill of an uncovered cell averages its
//! neighbours), the covering and refill ([`DiskCoupling::prepare`]), the edge populations that
//! cross the cut again (a refilled edge cell is pulled by the neighbour), the bounce-back
//! ([`DiskCoupling::bounce`]) and the tallies of all ranks ([`DiskCoupling::finish`]).
//!
//! What reads the whole field (the VTK frames, a checkpoint) reads a copy gathered onto every
//! rank at [`FluidSide::sync`]; health and the validity scan run on the slabs and exchange their
//! verdicts; the explicit model samples the fluid in patches around the disks gathered from the
//! ranks that hold them.

use std::time::Instant;

use anyhow::{Context, Result, ensure};
use lbm_core::Simulation;
use lbm_core::moments::density_momentum;
use lbm_core::{CellFlags, Collision, D2Q9, Grid, HaloRule, HealthError, NoForce, Populations};
use lbm_entropic::EntropicStats;
use lbm_mpi::{Blocks, Shared, SubdomainSides, Transport, interior_values, load_interior_values};
use lbm_particles::{Columns, Disk, DiskCoupling, Tally};

use super::fluid::{ChannelSetup, DiskLink, FluidScan, FluidSide, FluidTimes, scan_cells};
use super::patches::Patches;
use crate::dispatch::OperatorStats;

/// The halo rule of one rank's slab of the channel: exchange and sides, then the disks.
pub struct RankedHalo<D> {
    sides: SubdomainSides<f64, Shared>,
    disks: D,
    boundary_seconds: f64,
    coupling_seconds: f64,
}

impl<D: DiskLink> HaloRule<D2Q9, f64> for RankedHalo<D> {
    fn fill(&mut self, f: &mut Populations<D2Q9, f64>, time: u64) {
        let start = Instant::now();
        self.sides.fill(f, time);
        self.boundary_seconds += start.elapsed().as_secs_f64();
        if !D::ACTIVE {
            return;
        }
        let start = Instant::now();
        let coupling = self
            .disks
            .coupling_mut()
            .expect("an active disk link has a coupling");
        self.sides.exchange_edge_cells(f, true);
        coupling.prepare(f);
        self.sides.exchange_edge_cells(f, false);
        coupling.bounce(f);
        let all = self
            .sides
            .transport_mut()
            .all_gather(coupling.tally().to_values());
        let tallies: Vec<Tally> = all
            .iter()
            .enumerate()
            .map(|(rank, values)| {
                Tally::from_values(values).unwrap_or_else(|| {
                    panic!("rank {rank} sent a disk tally of {} values that is no tally (the ranks run different scenes)", values.len())
                })
            })
            .collect();
        coupling.finish(&tallies);
        self.coupling_seconds += start.elapsed().as_secs_f64();
    }
}

/// One rank's part of a channel with operator `C` and disks `D`, and the whole field as last
/// gathered.
pub struct RankedChannel<C, D> {
    sim: Simulation<D2Q9, f64, C, NoForce, RankedHalo<D>>,
    slabs: Blocks,
    rank: usize,
    /// The whole field as of the last [`FluidSide::sync`] (or the start, or a restore).
    whole: Populations<D2Q9, f64>,
    /// Whether the slab has stepped since `whole` was gathered.
    stale: bool,
    stepping_seconds: f64,
}

impl<C, D> RankedChannel<C, D>
where
    C: Collision<D2Q9, f64> + OperatorStats + Send + Sync + 'static,
    D: DiskLink,
{
    /// This rank's slab of the channel `setup` describes, with operator `collision` and disks
    /// `disks`, on the ranks `transport` connects.
    pub fn new(setup: &ChannelSetup, collision: C, disks: D, transport: Shared) -> Result<Self> {
        let grid = Grid::new_2d(setup.nx, setup.ny)?;
        let rank = transport.rank();
        let slabs = Blocks::along(grid, 0, transport.size())
            .context("the conduit is cut into one slab of columns per rank")?;
        let columns = Columns {
            start: slabs.offset(rank)[0],
            width: slabs.range(rank, 0).len(),
        };
        ensure!(
            columns.width >= 2,
            "{} ranks: the conduit's {} columns give some rank fewer than 2 (use fewer ranks)",
            transport.size(),
            setup.nx
        );
        let disks = disks.on_columns(columns)?;
        let sides = SubdomainSides::new(&setup.sides(), &slabs, transport)?;
        let halo = RankedHalo {
            sides,
            disks,
            boundary_seconds: 0.0,
            coupling_seconds: 0.0,
        };
        let mut whole = Populations::<D2Q9, f64>::new(grid);
        setup.initial_state(&mut whole);
        let mut sim = Simulation::<D2Q9, f64, _>::new(slabs.local_grid(rank), collision)
            .with_halo(halo)
            .with_streaming(setup.streaming);
        *sim.populations_mut() = slabs.scatter(&whole, rank);
        Ok(Self {
            sim,
            slabs,
            rank,
            whole,
            stale: false,
            stepping_seconds: 0.0,
        })
    }

    fn columns(&self) -> std::ops::Range<usize> {
        self.slabs.range(self.rank, 0)
    }

    fn coupling(&self) -> Option<&DiskCoupling> {
        self.sim.halo().disks.coupling()
    }

    /// A handle to this rank's transport.
    fn transport(&self) -> Shared {
        self.sim.halo().sides.transport().clone()
    }

    /// The whole field (synced).
    fn whole(&self) -> &Populations<D2Q9, f64> {
        assert!(
            !self.stale,
            "RankedChannel: sync() before reading the whole field"
        );
        &self.whole
    }

    /// Health of the whole field as one rank checks it (every rank, on the gathered field).
    fn whole_health(&self, mach_limit: f64) -> Result<(), HealthError> {
        let time = self.sim.time();
        match self.coupling() {
            Some(c) => {
                let mut flags = CellFlags::new(*self.whole().grid());
                c.mark_flags(&mut flags);
                lbm_core::health::check_fluid(self.whole(), time, mach_limit, &flags).map(|_| ())
            }
            None => lbm_core::health::check(self.whole(), time, mach_limit).map(|_| ()),
        }
    }
}

impl<C, D> FluidSide for RankedChannel<C, D>
where
    C: Collision<D2Q9, f64> + OperatorStats + Send + Sync + 'static,
    D: DiskLink,
{
    fn step(&mut self) {
        let start = Instant::now();
        self.sim.step();
        self.stale = true;
        self.stepping_seconds += start.elapsed().as_secs_f64();
    }
    fn time(&self) -> u64 {
        self.sim.time()
    }
    fn size(&self) -> (usize, usize) {
        let g = self.slabs.global();
        (g.nx(), g.ny())
    }
    fn set_disks(&mut self, disks: &[Disk]) {
        if let Some(c) = self.sim.halo_mut().disks.coupling_mut() {
            c.set_disks(disks);
        }
    }
    fn hydro(&self) -> (&[[f64; 2]], &[f64]) {
        match self.coupling() {
            Some(c) => (c.mean_forces(), c.mean_torques()),
            None => (&[], &[]),
        }
    }
    fn macroscopic(&self, x: usize, y: usize) -> (f64, [f64; 2]) {
        let cell = self.whole().cell(x, y, 0);
        let (rho, j) = density_momentum::<D2Q9, f64>(&cell);
        (rho, [j[0] / rho, j[1] / rho])
    }
    fn is_solid(&self, x: usize, y: usize) -> bool {
        self.coupling().is_some_and(|c| c.is_solid(x, y))
    }
    fn health(&mut self, mach_limit: f64) -> Result<(), HealthError> {
        let own = match self.coupling() {
            Some(c) => {
                let mut flags = CellFlags::new(*self.sim.grid());
                c.mark_flags(&mut flags);
                self.sim.health_fluid(mach_limit, &flags).is_ok()
            }
            None => self.sim.health(mach_limit).is_ok(),
        };
        let verdicts = self.transport().all_gather(vec![f64::from(u8::from(own))]);
        if verdicts.iter().all(|v| v == &[1.0]) {
            return Ok(());
        }
        // The failure as one rank names it: its first failing cell in the whole field.
        self.sync();
        self.whole_health(mach_limit)
    }
    fn scan(&self, in_gap: &[bool]) -> FluidScan {
        let (nx, ny) = self.size();
        let start = self.columns().start;
        // Cells in the order one rank scans them (row by row): the first largest value wins.
        let scan = scan_cells(nx, ny, self.columns(), in_gap, |x, y| {
            (!self.is_solid(x, y)).then(|| {
                let (rho, u) = self.sim.macroscopic(x - start, y, 0);
                (rho, [u[0], u[1]])
            })
        });
        let own = vec![
            scan.max_density_deviation,
            scan.density_cell[0] as f64,
            scan.density_cell[1] as f64,
            scan.max_speed,
            scan.speed_cell[0] as f64,
            scan.speed_cell[1] as f64,
            scan.max_gap_density_deviation,
        ];
        let all = self.transport().all_gather(own);
        // The largest over the ranks; of equal ones the first in row order, as one rank finds it
        // (a value of 0 was never found: one rank reports cell (0, 0) then).
        let pick = |value: usize| {
            let mut best = (0.0f64, [0usize, 0usize]);
            for r in &all {
                let cell = [r[value + 1] as usize, r[value + 2] as usize];
                let earlier = (cell[1], cell[0]) < (best.1[1], best.1[0]);
                if r[value] > best.0 || (r[value] == best.0 && best.0 > 0.0 && earlier) {
                    best = (r[value], cell);
                }
            }
            best
        };
        let (density, speed) = (pick(0), pick(3));
        FluidScan {
            max_density_deviation: density.0,
            density_cell: density.1,
            max_speed: speed.0,
            speed_cell: speed.1,
            max_gap_density_deviation: all.iter().map(|r| r[6]).fold(0.0, f64::max),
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
        let own = self.sim.collision().take_entropic_stats()?;
        let mut merged = EntropicStats::empty();
        for part in self
            .transport()
            .all_gather(crate::validate::ranked::stats_values(&own))
        {
            merged.merge(&crate::validate::ranked::stats_from(&part));
        }
        Some(merged)
    }
    fn populations(&self) -> std::borrow::Cow<'_, [f64]> {
        self.whole().plain_data()
    }
    fn coupling_state(&self) -> Option<serde_json::Value> {
        self.coupling()
            .map(|c| serde_json::to_value(c).expect("coupling state is plain numbers"))
    }
    fn restore(
        &mut self,
        populations: &[f64],
        time: u64,
        coupling: Option<serde_json::Value>,
    ) -> Result<()> {
        let expected = self.whole.data().len();
        ensure!(
            self.whole.load_plain_data(populations).is_some(),
            "the checkpoint's grid does not match the scene ({} values, expected {expected})",
            populations.len(),
        );
        // In the plain layout, as a restored whole-domain simulation starts.
        *self.sim.populations_mut() = self.slabs.scatter(&self.whole, self.rank);
        self.sim.set_time(time);
        self.stale = false;
        if let (Some(c), Some(state)) = (self.sim.halo_mut().disks.coupling_mut(), coupling) {
            let columns = c.columns();
            let restored: DiskCoupling = serde_json::from_value(state)?;
            *c = restored.with_columns(columns)?;
        }
        Ok(())
    }
    fn sync(&mut self) {
        if !self.stale {
            return;
        }
        let part = interior_values(self.sim.populations());
        let mut transport = self.transport();
        let values = self.slabs.gather_whole(part, &mut transport);
        load_interior_values(&mut self.whole, &values);
        self.stale = false;
    }
    fn flow_near(&mut self, disks: &[Disk]) -> Option<Patches> {
        let (nx, ny) = self.size();
        let boxes = Patches::boxes(disks, nx, ny);
        let columns = self.columns();
        let start = columns.start;
        // Each rank fills the cells it holds; the others stay 0 and are taken from their ranks.
        let mut own = Vec::new();
        for (lo, hi) in &boxes {
            for y in lo[1]..hi[1] {
                for x in lo[0]..hi[0] {
                    let u = if !columns.contains(&x) || self.is_solid(x, y) {
                        [0.0; 2]
                    } else {
                        let (_, u) = self.sim.macroscopic(x - start, y, 0);
                        [u[0], u[1]]
                    };
                    own.extend([u[0], u[1]]);
                }
            }
        }
        let all = self.transport().all_gather(own);
        let owner = |x: usize| {
            (0..self.slabs.ranks())
                .find(|&r| self.slabs.range(r, 0).contains(&x))
                .expect("every column has a rank")
        };
        let mut k = 0;
        let boxes = boxes
            .iter()
            .map(|(lo, hi)| {
                let mut values = Vec::with_capacity((hi[0] - lo[0]) * (hi[1] - lo[1]));
                for _y in lo[1]..hi[1] {
                    for x in lo[0]..hi[0] {
                        let part = &all[owner(x)];
                        values.push([part[k], part[k + 1]]);
                        k += 2;
                    }
                }
                (*lo, hi[0] - lo[0], values)
            })
            .collect();
        Some(Patches { nx, ny, boxes })
    }
}
