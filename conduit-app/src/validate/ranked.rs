//! A validation case's flow on one rank or on several: the whole simulation, or this rank's slab
//! of it (lbm-mpi) with the whole field gathered onto every rank before each diagnostic that
//! reads it ([`Stepper::sync`]), so that the case's diagnostics (errors against its reference,
//! its steady-state test) read the same values in the same order as on one rank and every rank
//! takes the same decisions. The report is then identical, bit for bit, for any number of
//! ranks.
//!
//! Health is checked on the blocks and only its verdict and extremes are exchanged (a few
//! values); a failure gathers the field and reports the failing cell as one rank would. Every
//! rank holds the whole field and each diagnostic copies it: right for validation grids, not for
//! production runs.

use std::ops::Deref;

use anyhow::{Result, bail};
use lbm_boundaries::DomainSides;
use lbm_core::{
    CellFlags, Collision, HaloRule, HealthError, HealthReport, Lattice, NoForce, Real, Simulation,
    Stored,
};
use lbm_entropic::EntropicStats;
use lbm_mpi::{Blocks, Shared, SubdomainSides, Transport, interior_values, load_interior_values};

use super::Stepper;
use crate::dispatch::OperatorStats;
use crate::ranks::Ranks;

/// One rank's slab: its own simulation and where it lies in the whole.
struct Slab<L: Lattice, T: Real, C> {
    sim: Simulation<L, T, C, NoForce, SubdomainSides<T, Shared>>,
    blocks: Blocks,
}

/// The flow a case steps: `whole` holds the whole field on every rank; with several ranks it
/// is never stepped itself but loaded from the blocks at each [`Stepper::sync`].
pub struct Ranked<L: Lattice, T: Real, C, H, S: Stored<T>> {
    whole: Simulation<L, T, C, NoForce, H, S>,
    slab: Option<Slab<L, T, C>>,
    /// Whether the blocks have run since `whole` was last loaded from them.
    stale: bool,
}

impl<L, T, C, H, S> Ranked<L, T, C, H, S>
where
    L: Lattice,
    T: Real,
    C: Collision<L, T> + Clone,
    H: HaloRule<L, T, S>,
    S: Stored<T>,
{
    /// `whole`, set up and initialised, on `ranks`: cut into one slab per rank with the domain's
    /// sides `sides` (the same rule as `whole`'s halo) and this rank's part of the initial field.
    /// Refused where the field is stored in another precision than it is computed in (the blocks
    /// exchange compute-precision populations) or where the domain has fewer layers than ranks.
    pub fn new(
        whole: Simulation<L, T, C, NoForce, H, S>,
        sides: &DomainSides<T>,
        ranks: &Ranks,
    ) -> Result<Self> {
        let Some(transport) = ranks.transport() else {
            return Ok(Self {
                whole,
                slab: None,
                stale: false,
            });
        };
        if whole.storage_name() != T::NAME {
            bail!(
                "--storage = {}: on {} ranks the populations are stored in the --precision ({}) only",
                whole.storage_name(),
                ranks.count(),
                T::NAME
            );
        }
        let blocks = Blocks::new(*whole.grid(), ranks.count())?;
        let rank = transport.rank();
        let halo = SubdomainSides::new(sides, &blocks, transport)?;
        let mut sim = Simulation::new(blocks.local_grid(rank), whole.collision().clone())
            .with_kernel(whole.kernel())
            .with_streaming(whole.streaming())
            .with_halo(halo);
        *sim.populations_mut() = blocks.scatter(whole.populations(), rank);
        sim.set_time(whole.time());
        Ok(Self {
            whole,
            slab: Some(Slab { sim, blocks }),
            stale: false,
        })
    }
}

impl<L: Lattice, T: Real, C: Collision<L, T>, H: HaloRule<L, T, S>, S: Stored<T>>
    Ranked<L, T, C, H, S>
{
    /// The grid this rank steps: its slab, or the whole domain on one rank.
    pub fn stepped_grid(&self) -> lbm_core::Grid {
        match &self.slab {
            Some(slab) => slab.blocks.local_grid(slab.sim.halo().transport().rank()),
            None => *self.whole.grid(),
        }
    }
}

impl<L: Lattice, T: Real, C, H, S: Stored<T>> Deref for Ranked<L, T, C, H, S> {
    type Target = Simulation<L, T, C, NoForce, H, S>;

    /// The whole field, as after the last run on every rank.
    ///
    /// # Panics
    /// If the blocks ran since the last [`Stepper::sync`] (a case that reads the field without
    /// syncing it first would read an old one on several ranks).
    fn deref(&self) -> &Self::Target {
        assert!(
            !self.stale,
            "Ranked: sync() before reading the whole field after a run"
        );
        &self.whole
    }
}

impl<L, T, C, H, S> Stepper for Ranked<L, T, C, H, S>
where
    L: Lattice,
    T: Real,
    C: Collision<L, T>,
    H: HaloRule<L, T, S>,
    S: Stored<T>,
{
    fn advance(&mut self, steps: u64) {
        match &mut self.slab {
            None => self.whole.run(steps),
            Some(slab) => {
                slab.sim.run(steps);
                self.stale = true;
            }
        }
    }

    fn sync(&mut self) {
        let Some(slab) = self.slab.as_mut().filter(|_| self.stale) else {
            return;
        };
        let part = interior_values(slab.sim.populations());
        let values = slab
            .blocks
            .gather_whole(part, slab.sim.halo_mut().transport_mut());
        load_interior_values(self.whole.populations_mut(), &values);
        self.whole.set_time(slab.sim.time());
        self.stale = false;
    }

    fn check_health(
        &mut self,
        mach_limit: f64,
        flags: Option<&CellFlags>,
    ) -> Result<HealthReport, HealthError> {
        let Some(slab) = self.slab.as_mut().filter(|_| flags.is_none()) else {
            // Flags describe the whole grid: checked there.
            self.sync();
            return self.whole.check_health(mach_limit, flags);
        };
        let own = match slab.sim.health(mach_limit) {
            Ok(r) => vec![1.0, r.min_density, r.max_density, r.max_mach],
            Err(_) => vec![0.0; 4],
        };
        let transport = slab.sim.halo_mut().transport_mut();
        let gathered = transport
            .gather(own)
            .map(|p| p.concat())
            .unwrap_or_default();
        let all = transport.broadcast(gathered);
        if all.chunks_exact(4).any(|r| r[0] == 0.0) {
            // The failure as one rank names it: its first failing cell in the whole field.
            self.sync();
            return self.whole.check_health(mach_limit, None);
        }
        // Extremes over the blocks are the extremes over the whole field, exactly.
        let ranks = all.chunks_exact(4);
        Ok(HealthReport {
            min_density: ranks.clone().map(|r| r[1]).fold(f64::INFINITY, f64::min),
            max_density: ranks
                .clone()
                .map(|r| r[2])
                .fold(f64::NEG_INFINITY, f64::max),
            max_mach: ranks.map(|r| r[3]).fold(0.0, f64::max),
        })
    }

    fn operator_name(&self) -> &'static str {
        self.whole.collision().name()
    }
}

impl<L, T, C, H, S> OperatorStats for Ranked<L, T, C, H, S>
where
    L: Lattice,
    T: Real,
    C: Collision<L, T> + OperatorStats,
    H: HaloRule<L, T, S>,
    S: Stored<T>,
{
    /// Every rank's statistics, merged in rank order (on every rank: each calls this in turn).
    fn take_entropic_stats(&self) -> Option<EntropicStats> {
        let Some(slab) = &self.slab else {
            return self.whole.collision().take_entropic_stats();
        };
        let own = slab.sim.collision().take_entropic_stats()?;
        // A handle to this rank's transport (the slab's halo rule holds it).
        let mut transport = slab.sim.halo().transport().clone();
        let mut merged = EntropicStats::empty();
        for part in transport.all_gather(stats_values(&own)) {
            merged.merge(&stats_from(&part));
        }
        Some(merged)
    }

    fn entropy_limit(&self) -> Option<f64> {
        self.whole.collision().entropy_limit()
    }
}

/// `stats` as values for a transport (counts below 2^53 are exact as f64).
pub(crate) fn stats_values(stats: &EntropicStats) -> Vec<f64> {
    vec![
        stats.solved as f64,
        stats.iterations as f64,
        stats.max_iterations as f64,
        stats.no_descent as f64,
        stats.positivity_limited as f64,
        stats.unconverged as f64,
        stats.non_positive as f64,
        stats.entropy_limited as f64,
        stats.alpha_min,
        stats.alpha_max,
    ]
}

/// The statistics [`stats_values`] gave.
pub(crate) fn stats_from(v: &[f64]) -> EntropicStats {
    EntropicStats {
        solved: v[0] as u64,
        iterations: v[1] as u64,
        max_iterations: v[2] as u64,
        no_descent: v[3] as u64,
        positivity_limited: v[4] as u64,
        unconverged: v[5] as u64,
        non_positive: v[6] as u64,
        entropy_limited: v[7] as u64,
        alpha_min: v[8],
        alpha_max: v[9],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbm_boundaries::Face;
    use lbm_core::{Bgk, D2Q9, Grid};
    use lbm_mpi::Threads;

    /// On two ranks each steps half the cavity, and the whole field it sees after a run is the
    /// one-rank field bit for bit.
    #[test]
    fn each_rank_steps_its_slab_and_sees_the_whole_field() {
        let grid = Grid::new_2d(12, 10).unwrap();
        let sides = DomainSides::closed_box().with_wall(Face::YMax, [0.1, 0.0, 0.0]);
        let setup = || {
            Simulation::<D2Q9, f64, _>::new(grid, Bgk::new(0.6).unwrap()).with_halo(sides.clone())
        };
        let mut one = Ranked::new(setup(), &sides, &Ranks::one()).unwrap();
        one.advance(37);
        assert_eq!(one.stepped_grid(), grid);
        let expected = interior_values(one.populations());
        std::thread::scope(|s| {
            for t in Threads::world(2) {
                let (setup, sides, expected) = (&setup, &sides, &expected);
                s.spawn(move || {
                    let mut ranked = Ranked::new(setup(), sides, &Ranks::of(t)).unwrap();
                    // Cut across x, the longer axis.
                    assert_eq!(ranked.stepped_grid(), Grid::new_2d(6, 10).unwrap());
                    ranked.advance(37);
                    let health = ranked.check_health(0.5, None).unwrap();
                    ranked.sync();
                    assert_eq!(ranked.time(), 37);
                    assert_eq!(Ok(health), ranked.whole.health(0.5));
                    assert_eq!(&interior_values(ranked.populations()), expected);
                });
            }
        });
    }
}
