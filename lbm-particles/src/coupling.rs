//! Resolved coupling of disks with a D2Q9 fluid: rasterisation, moving bounce-back, momentum
//! exchange, and the momentum of covered and uncovered cells.
//!
//! Lattice coordinates: cell (x, y) has its centre at (x + 1/2, y + 1/2); a cell is solid when its
//! centre lies inside a disk. Before each pull (as a [`HaloRule`], after the domain sides):
//! 1. Cells a disk newly covers give their fluid momentum to it; cells it uncovers are refilled
//!    with f^eq(rho_avg, u_s), rho_avg the mean density of the fluid neighbours and u_s the disk's
//!    surface velocity at the cell centre, and that momentum is taken from the disk (Aidun, Lu &
//!    Ding 1998). Ladd form: sum_i f_i c_i and rho_avg u_s; Galilean-invariant form (Wen et al.
//!    2014): the momenta relative to the surface, sum_i f_i (c_i - u_s) and 0, so that a disk
//!    carried by a uniform flow feels nothing while it crosses cells.
//! 2. Every link from a fluid node x_f to a solid node x_f + c_q gets moving bounce-back: the
//!    solid node's slot opp(q), which only x_f pulls, receives the population that leaves the
//!    surface towards x_f. With [`SurfaceRule::Halfway`] (Ladd 1994) the surface sits at the link
//!    midpoint: f*_q(x_f) - 2 w_q rho (c_q . u_w) / cs^2. With [`SurfaceRule::Interpolated`]
//!    (Bouzidi, Firdaouss & Lallemand 2001, Phys. Fluids 13:3452, linear, with the moving-wall
//!    term of Lallemand & Luo 2003, J. Comput. Phys. 184:406) the surface sits where the link
//!    crosses the circle, at the fraction q of the link:
//!    q < 1/2: 2q f*_q(x_f) + (1 - 2q) f*_q(x_f - c_q) - 2 w_q rho (c_q . u_w) / cs^2;
//!    q >= 1/2: [f*_q(x_f) + (2q - 1) f*_opp(x_f) - 2 w_q rho (c_q . u_w) / cs^2] / (2q);
//!    a link whose second fluid node x_f - c_q is missing (a wall or another disk) falls back to
//!    the halfway rule. In both, u_w = v + omega x (x_b - X) at the surface point x_b and rho is the
//!    local density at x_f (not the reference density: next to moving disks it varies by a few
//!    per cent). With [`SurfaceRule::Grad`] (Dorschner et al. 2015) the entering population is
//!    instead Grad's population of x_f's density, a velocity interpolated between the surface
//!    points and the next fluid nodes, and the stress of the local strain rate.
//! 3. The momentum exchanged on the links, Galilean-invariant (Wen et al. 2014, J. Comput. Phys.
//!    266:161) dF = f*_q (c_q - u_w) + f_opp (c_q + u_w) by default or Ladd's (f*_q + f_opp) c_q,
//!    adds up to the hydrodynamic force and torque (about each disk's centre) of the step, less
//!    the share 2 w_q c_q rho_m of the mean density rho_m at the links' fluid nodes: a gauge
//!    pressure, which is no change for a disk wholly in fluid and keeps the lattice's absolute
//!    pressure rho c_s^2 from pressing a disk onto the bed or another disk it touches.
//!
//! Disks must stay at least one cell away from the domain sides (contacts and repulsion keep them
//! there); solid cells' own populations are meaningless and excluded from health checks through
//! [`DiskCoupling::mark_flags`].

use lbm_core::flags::kind;
use lbm_core::moments::{density_momentum, equilibrium};
use lbm_core::{CellFlags, D2Q9, HaloRule, Lattice, Populations, Real};

use crate::disk::{Disk, cross};

/// Which momentum-exchange formula adds up the force on the links.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Exchange {
    /// Galilean invariant (Wen et al. 2014): the default.
    #[default]
    GalileanInvariant,
    /// Ladd (1994) / Aidun et al. (1998).
    Ladd,
}

/// Where the moving bounce-back puts the disk's surface on each fluid-solid link.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum SurfaceRule {
    /// At the link midpoint (Ladd 1994): the staircase disk, first order in the surface position.
    Halfway,
    /// Where the link crosses the circle (Bouzidi et al. 2001, linear interpolation): second
    /// order; the default.
    #[default]
    Interpolated,
    /// Grad's approximation for moving walls (Dorschner, Chikatamarla, Boesch & Karlin 2015,
    /// J. Comput. Phys. 295:340): every population entering the fluid from the disk is the Grad
    /// population of the node's density, a target velocity interpolated between the surface
    /// (where the link crosses the circle) and the next fluid node, and the stress
    /// -rho c_s^2 tau (grad u + grad u^T) of that velocity field; `tau` is the fluid's shear
    /// relaxation time.
    Grad {
        /// Shear relaxation time of the fluid (lattice units): nu = c_s^2 (tau - 1/2).
        tau: f64,
    },
}

/// What a cell the disk uncovers is filled with.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Refill {
    /// The equilibrium at the neighbours' mean density and the surface's velocity: the new
    /// fluid carries no stress.
    #[default]
    Equilibrium,
    /// That equilibrium plus the non-equilibrium part of the fluid neighbour along the outward
    /// normal (Caiazzo 2008; Peng et al. 2016): the new fluid carries the stress of the fluid
    /// beside it.
    NonEquilibrium,
}

const NONE: u32 = u32::MAX;

/// A cell index and the disk that covers (or covered) it.
type OwnedCell = (usize, u32);

/// Disks seen by the fluid: who covers which cell, and the force and torque of the last step.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug)]
pub struct DiskCoupling {
    nx: usize,
    ny: usize,
    disks: Vec<Disk>,
    owner: Vec<u32>,
    was_covered: Vec<bool>,
    covered: Vec<Vec<usize>>,
    exchange: Exchange,
    #[cfg_attr(feature = "serde", serde(default))]
    surface: SurfaceRule,
    #[cfg_attr(feature = "serde", serde(default))]
    seal: f64,
    #[cfg_attr(feature = "serde", serde(default))]
    refill: Refill,
    forces: Vec<[f64; 2]>,
    torques: Vec<f64>,
    mean_forces: Vec<[f64; 2]>,
    mean_torques: Vec<f64>,
    first: bool,
    /// The columns this coupling's populations hold (a slab of a decomposed grid); `None`: the
    /// whole grid. A rank's own layout, not part of the state.
    #[cfg_attr(feature = "serde", serde(skip))]
    columns: Option<Columns>,
    /// What the cells of this step added so far, before [`DiskCoupling::finish`] adds it up.
    #[cfg_attr(feature = "serde", serde(skip))]
    tally: Tally,
}

/// A slab of whole columns `start..start + width` of the grid: the interior of the populations
/// a decomposed coupling works on, with their one-cell halo around it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Columns {
    /// First column (global x).
    pub start: usize,
    /// Number of columns.
    pub width: usize,
}

/// Why a coupling cannot work on a slab of columns.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ColumnsError {
    /// The columns do not lie inside the grid.
    OutsideGrid {
        /// The columns asked for.
        columns: Columns,
        /// Columns of the grid.
        nx: usize,
    },
    /// Grad's rule reads the fluid two nodes from the surface, beyond a one-cell halo.
    GradSurface,
}

impl std::fmt::Display for ColumnsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::OutsideGrid { columns, nx } => write!(
                f,
                "columns {}..{} are not inside a grid of {nx} columns",
                columns.start,
                columns.start + columns.width
            ),
            Self::GradSurface => write!(
                f,
                "Grad's surface rule reads the fluid two nodes from the surface, beyond the one-cell halo of a slab: use the interpolated or halfway rule on several ranks"
            ),
        }
    }
}

impl std::error::Error for ColumnsError {}

/// What the cells of one step (of one slab, or of the whole grid) add to the disks' force and
/// torque, each term with its place in the order the whole grid adds them up: the tallies of
/// all slabs, merged by [`DiskCoupling::finish`], give the whole grid's sums bit for bit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    first: bool,
    /// Momentum of covered and uncovered cells: order, disk, momentum, its torque.
    momenta: Vec<MomentumTerm>,
    /// Bounce-back links: order, disk, exchanged momentum and the uniform pressure's share.
    links: Vec<LinkTerm>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct MomentumTerm {
    order: u64,
    disk: usize,
    momentum: [f64; 2],
    torque: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct LinkTerm {
    order: u64,
    disk: usize,
    momentum: [f64; 2],
    torque: f64,
    share: [f64; 2],
    share_torque: f64,
    rho: f64,
}

impl Tally {
    /// The tally as plain numbers, to send to other ranks (orders and indices below 2^53 are
    /// exact).
    pub fn to_values(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(3 + 5 * self.momenta.len() + 9 * self.links.len());
        v.push(if self.first { 1.0 } else { 0.0 });
        v.push(self.momenta.len() as f64);
        v.push(self.links.len() as f64);
        for m in &self.momenta {
            v.extend([
                m.order as f64,
                m.disk as f64,
                m.momentum[0],
                m.momentum[1],
                m.torque,
            ]);
        }
        for l in &self.links {
            v.extend([
                l.order as f64,
                l.disk as f64,
                l.momentum[0],
                l.momentum[1],
                l.torque,
                l.share[0],
                l.share[1],
                l.share_torque,
                l.rho,
            ]);
        }
        v
    }

    /// The tally [`Self::to_values`] gave; `None` if `v` is not one.
    pub fn from_values(v: &[f64]) -> Option<Self> {
        let (&first, rest) = v.split_first()?;
        let (&momenta, rest) = rest.split_first()?;
        let (&links, rest) = rest.split_first()?;
        let (momenta, links) = (momenta as usize, links as usize);
        if rest.len() != 5 * momenta + 9 * links {
            return None;
        }
        let (m, l) = rest.split_at(5 * momenta);
        Some(Self {
            first: first == 1.0,
            momenta: m
                .chunks_exact(5)
                .map(|c| MomentumTerm {
                    order: c[0] as u64,
                    disk: c[1] as usize,
                    momentum: [c[2], c[3]],
                    torque: c[4],
                })
                .collect(),
            links: l
                .chunks_exact(9)
                .map(|c| LinkTerm {
                    order: c[0] as u64,
                    disk: c[1] as usize,
                    momentum: [c[2], c[3]],
                    torque: c[4],
                    share: [c[5], c[6]],
                    share_torque: c[7],
                    rho: c[8],
                })
                .collect(),
        })
    }
}

impl DiskCoupling {
    /// Coupling on an `nx` x `ny` grid for `disks` (lattice units).
    pub fn new(nx: usize, ny: usize, disks: Vec<Disk>) -> Self {
        let n = disks.len();
        Self {
            nx,
            ny,
            disks,
            owner: vec![NONE; nx * ny],
            was_covered: vec![false; nx * ny],
            covered: vec![Vec::new(); n],
            exchange: Exchange::default(),
            surface: SurfaceRule::default(),
            seal: 0.0,
            refill: Refill::default(),
            forces: vec![[0.0; 2]; n],
            torques: vec![0.0; n],
            mean_forces: vec![[0.0; 2]; n],
            mean_torques: vec![0.0; n],
            first: true,
            columns: None,
            tally: Tally::default(),
        }
    }

    /// Works on the columns `columns` of the grid only: the populations handed over are a slab
    /// of those columns with a one-cell halo (lbm-mpi's slabs across x). Each slab takes the
    /// cells and links whose fluid node it holds; the covering is computed for the whole grid
    /// on every slab, as it depends on the disks only. Before [`Self::prepare`] the halo must
    /// hold the neighbours' whole edge cells, before [`Self::bounce`] the populations that cross
    /// into this slab as they are after the neighbours' `prepare`; [`Self::finish`] with every
    /// slab's [`Self::tally`] then gives every slab the whole grid's forces bit for bit.
    pub fn with_columns(mut self, columns: Columns) -> Result<Self, ColumnsError> {
        if columns.width == 0 || columns.start + columns.width > self.nx {
            return Err(ColumnsError::OutsideGrid {
                columns,
                nx: self.nx,
            });
        }
        if matches!(self.surface, SurfaceRule::Grad { .. }) {
            return Err(ColumnsError::GradSurface);
        }
        self.columns = Some(columns);
        Ok(self)
    }

    /// The columns this coupling works on (the whole grid unless [`Self::with_columns`]).
    pub fn columns(&self) -> Columns {
        self.columns.unwrap_or(Columns {
            start: 0,
            width: self.nx,
        })
    }

    /// Whether column `x` (global) is one of this coupling's own.
    fn owns(&self, x: usize) -> bool {
        let c = self.columns();
        (c.start..c.start + c.width).contains(&x)
    }

    /// Halo coordinate (0: the left halo) in the populations of global column `x`, one of the
    /// own columns or a neighbour of one.
    fn halo_x(&self, x: usize) -> usize {
        x + 1 - self.columns().start
    }

    /// All populations of cell (x, y) (global; an own cell or a halo cell).
    fn read_cell<T: Real>(&self, f: &Populations<D2Q9, T>, x: usize, y: usize) -> [f64; 9] {
        let (xt, line) = (self.halo_x(x), f.grid().line(y, 0));
        std::array::from_fn(|i| f.value_at(i, f.index(i, xt, line)).f64())
    }

    /// Selects the momentum-exchange formula.
    pub fn with_exchange(mut self, exchange: Exchange) -> Self {
        self.exchange = exchange;
        self
    }

    /// Selects where the bounce-back puts the surface on each link.
    pub fn with_surface(mut self, surface: SurfaceRule) -> Self {
        self.surface = surface;
        self
    }

    /// Seals gaps narrower than about two `width`s: a fluid cell whose centre lies within `width`
    /// of a disk's surface and within `width` of the bed or roof (y = 0, y = ny) or of another
    /// disk is covered by that disk. Such a cell, nearly enclosed between two surfaces, is no
    /// resolved fluid (at tau near 1/2 its density and speed run away as the gap closes); the
    /// lubrication correction supplies the squeeze force there. 0 (the default) seals nothing.
    pub fn with_seal(mut self, width: f64) -> Self {
        self.seal = width.max(0.0);
        self
    }

    /// Selects what uncovered cells are filled with.
    pub fn with_refill(mut self, refill: Refill) -> Self {
        self.refill = refill;
        self
    }

    /// Updates the disks' state (positions and velocities) for the next step.
    pub fn set_disks(&mut self, disks: &[Disk]) {
        assert_eq!(
            disks.len(),
            self.disks.len(),
            "the number of disks is fixed"
        );
        self.disks.copy_from_slice(disks);
    }

    /// The disks as the fluid sees them.
    pub fn disks(&self) -> &[Disk] {
        &self.disks
    }

    /// Hydrodynamic force on each disk during the last step (lattice units).
    pub fn forces(&self) -> &[[f64; 2]] {
        &self.forces
    }

    /// Hydrodynamic torque on each disk about its centre during the last step.
    pub fn torques(&self) -> &[f64] {
        &self.torques
    }

    /// Hydrodynamic force on each disk averaged over the last two steps.
    ///
    /// Near tau = 1/2 the non-equilibrium populations flip sign every step (they relax by the
    /// factor 1 - 1/tau ~ -1), so the link-wise force carries a period-2 part; fed back through
    /// the disk velocity into the moving bounce-back it grows (seen at tau = 0.5005 with disks of
    /// 2.5-5 cells radius). The mean of two successive steps removes that part and keeps the
    /// steady force, as Ladd (1994, J. Fluid Mech. 271:285) averaged his link forces.
    pub fn mean_forces(&self) -> &[[f64; 2]] {
        &self.mean_forces
    }

    /// Hydrodynamic torque on each disk averaged over the last two steps (see [`Self::mean_forces`]).
    pub fn mean_torques(&self) -> &[f64] {
        &self.mean_torques
    }

    /// Whether cell (x, y) is covered by a disk (after the last fill).
    pub fn is_solid(&self, x: usize, y: usize) -> bool {
        self.owner[y * self.nx + x] != NONE
    }

    /// Number of cells covered by disk `k`.
    pub fn covered_cells(&self, k: usize) -> usize {
        self.covered[k].len()
    }

    /// Flags the covered cells `PARTICLE` and the others `FLUID` (for health checks and output),
    /// on `flags` of the whole grid or of this coupling's columns (local x from 0).
    pub fn mark_flags(&self, flags: &mut CellFlags) {
        let start = if flags.grid().nx() == self.nx {
            0
        } else {
            self.columns().start
        };
        for y in 0..self.ny {
            for x in start..start + flags.grid().nx() {
                let kind = if self.is_solid(x, y) {
                    kind::PARTICLE
                } else {
                    kind::FLUID
                };
                flags.set(x - start, y, 0, kind);
            }
        }
    }

    fn centre(x: usize, y: usize) -> [f64; 2] {
        [x as f64 + 0.5, y as f64 + 0.5]
    }

    /// New covering of the grid, and the cells that changed owner. Only the cells the disks cover
    /// (before and now) are visited, never the whole grid.
    fn rasterise(&mut self) -> (Vec<OwnedCell>, Vec<OwnedCell>) {
        let previous = std::mem::take(&mut self.covered);
        for list in &previous {
            for &c in list {
                self.owner[c] = NONE;
            }
        }
        let mut covered = vec![Vec::new(); self.disks.len()];
        for (k, d) in self.disks.iter().enumerate() {
            let list = &mut covered[k];
            let x0 = (d.center[0] - d.radius - 1.0).floor().max(0.0) as usize;
            let y0 = (d.center[1] - d.radius - 1.0).floor().max(0.0) as usize;
            let x1 = ((d.center[0] + d.radius + 1.0).ceil().max(0.0) as usize).min(self.nx);
            let y1 = ((d.center[1] + d.radius + 1.0).ceil().max(0.0) as usize).min(self.ny);
            for y in y0..y1 {
                for x in x0..x1 {
                    let c = y * self.nx + x;
                    if d.contains(Self::centre(x, y)) && self.owner[c] == NONE {
                        self.owner[c] = k as u32;
                        list.push(c);
                    }
                }
            }
        }
        if self.seal > 0.0 {
            self.seal_gaps(&mut covered);
        }
        let mut newly_covered = Vec::new();
        let mut uncovered = Vec::new();
        if !self.first {
            // The previous covering, marked in a scratch map over the same cells only: a cell
            // covered before and now is neither new nor uncovered.
            for list in &previous {
                for &c in list {
                    self.was_covered[c] = true;
                }
            }
            for list in &covered {
                for &c in list {
                    if !self.was_covered[c] {
                        newly_covered.push((c, self.owner[c]));
                    }
                }
            }
            for list in &previous {
                for &c in list {
                    self.was_covered[c] = false;
                }
            }
            for (k, list) in previous.iter().enumerate() {
                for &c in list {
                    if self.owner[c] == NONE {
                        uncovered.push((c, k as u32));
                    }
                }
            }
        }
        self.covered = covered;
        self.first = false;
        (newly_covered, uncovered)
    }

    /// Covers the cells of gaps narrower than the seal (see [`Self::with_seal`]).
    fn seal_gaps(&mut self, covered: &mut [Vec<usize>]) {
        let w = self.seal;
        let ny = self.ny as f64;
        for (k, d) in self.disks.iter().enumerate() {
            let reach = d.radius + w + 1.0;
            let x0 = (d.center[0] - reach).floor().max(0.0) as usize;
            let y0 = (d.center[1] - reach).floor().max(0.0) as usize;
            let x1 = ((d.center[0] + reach).ceil().max(0.0) as usize).min(self.nx);
            let y1 = ((d.center[1] + reach).ceil().max(0.0) as usize).min(self.ny);
            for y in y0..y1 {
                for x in x0..x1 {
                    let c = y * self.nx + x;
                    if self.owner[c] != NONE {
                        continue;
                    }
                    let p = Self::centre(x, y);
                    let own = (p[0] - d.center[0]).hypot(p[1] - d.center[1]) - d.radius;
                    if !(0.0..w).contains(&own) {
                        continue;
                    }
                    let near_side = p[1] < w || ny - p[1] < w;
                    let near_disk = self.disks.iter().enumerate().any(|(j, e)| {
                        j != k && (p[0] - e.center[0]).hypot(p[1] - e.center[1]) - e.radius < w
                    });
                    if near_side || near_disk {
                        self.owner[c] = k as u32;
                        covered[k].push(c);
                    }
                }
            }
        }
    }

    /// Records the momentum a cell at `at` gives to disk `k` (order `order` in the step).
    fn record(&mut self, order: u64, k: usize, at: [f64; 2], momentum: [f64; 2]) {
        let d = &self.disks[k];
        let torque = cross([at[0] - d.center[0], at[1] - d.center[1]], momentum);
        self.tally.momenta.push(MomentumTerm {
            order,
            disk: k,
            momentum,
            torque,
        });
    }

    /// Covering, refill, bounce-back and momentum exchange for one step (D2Q9): on one grid,
    /// [`Self::prepare`], [`Self::bounce`] and [`Self::finish`] with this coupling's own tally.
    pub fn apply<T: Real>(&mut self, f: &mut Populations<D2Q9, T>) {
        self.prepare(f);
        self.bounce(f);
        let tally = std::mem::take(&mut self.tally);
        self.finish([&tally]);
    }

    /// The first stage of a step: the new covering (of the whole grid), the momentum of the
    /// own cells that a disk covers or uncovers, and the refill of the uncovered ones.
    pub fn prepare<T: Real>(&mut self, f: &mut Populations<D2Q9, T>) {
        let c = self.columns();
        assert_eq!(
            (f.grid().nx(), f.grid().ny()),
            (c.width, self.ny),
            "the populations are the coupling's columns"
        );
        self.tally = Tally {
            first: self.first,
            ..Tally::default()
        };
        let (newly_covered, uncovered) = self.rasterise();
        for (order, &(c, k)) in newly_covered.iter().enumerate() {
            let (x, y) = (c % self.nx, c / self.nx);
            if !self.owns(x) {
                continue;
            }
            let cell = self.read_cell(f, x, y);
            let (rho, j) = density_momentum::<D2Q9, f64>(&cell);
            let u_s = match self.exchange {
                Exchange::Ladd => [0.0; 2],
                Exchange::GalileanInvariant => {
                    self.disks[k as usize].velocity_at(Self::centre(x, y))
                }
            };
            self.record(
                order as u64,
                k as usize,
                Self::centre(x, y),
                [j[0] - rho * u_s[0], j[1] - rho * u_s[1]],
            );
        }
        for (order, &(c, k)) in uncovered.iter().enumerate() {
            let (x, y) = (c % self.nx, c / self.nx);
            if !self.owns(x) {
                continue;
            }
            let mut sum = 0.0;
            let mut count = 0;
            let centre = self.disks[k as usize].center;
            let out = [x as f64 + 0.5 - centre[0], y as f64 + 0.5 - centre[1]];
            // The fluid neighbour best aligned with the outward normal, for the stress.
            let mut along: Option<(f64, usize, usize)> = None;
            for q in 1..9 {
                let (nx, ny) = (
                    x as i64 + D2Q9::C[q][0] as i64,
                    y as i64 + D2Q9::C[q][1] as i64,
                );
                if nx < 0 || ny < 0 || nx >= self.nx as i64 || ny >= self.ny as i64 {
                    continue;
                }
                let nc = ny as usize * self.nx + nx as usize;
                if self.owner[nc] == NONE && !uncovered.iter().any(|&(u, _)| u == nc) {
                    if self.refill == Refill::NonEquilibrium {
                        let c = [D2Q9::C[q][0] as f64, D2Q9::C[q][1] as f64];
                        let cosine = (c[0] * out[0] + c[1] * out[1]) / c[0].hypot(c[1]);
                        if along.is_none_or(|(best, _, _)| cosine > best) {
                            along = Some((cosine, nx as usize, ny as usize));
                        }
                    }
                    sum += self
                        .read_cell(f, nx as usize, ny as usize)
                        .iter()
                        .sum::<f64>();
                    count += 1;
                }
            }
            let rho = if count > 0 { sum / count as f64 } else { 1.0 };
            let u = self.disks[k as usize].velocity_at(Self::centre(x, y));
            let mut fill = equilibrium::<D2Q9, f64>(rho, [u[0], u[1], 0.0]);
            if let Some((_, bx, by)) = along {
                let beside = self.read_cell(f, bx, by);
                let (rho_b, j_b) = density_momentum::<D2Q9, f64>(&beside);
                let eq_b = equilibrium::<D2Q9, f64>(rho_b, [j_b[0] / rho_b, j_b[1] / rho_b, 0.0]);
                for q in 0..9 {
                    fill[q] += beside[q] - eq_b[q];
                }
            }
            f.set_cell(x - self.columns().start, y, 0, &fill.map(T::c));
            if self.exchange == Exchange::Ladd {
                let order = (newly_covered.len() + order) as u64;
                self.record(
                    order,
                    k as usize,
                    Self::centre(x, y),
                    [-rho * u[0], -rho * u[1]],
                );
            }
        }
    }

    /// What the cells and links of this coupling's columns added in the step so far.
    pub fn tally(&self) -> &Tally {
        &self.tally
    }

    /// The last stage of a step: the force and torque on each disk from the tallies of all
    /// slabs (this coupling's own among them; in any order), added up term by term in the order
    /// the whole grid takes them, and their means over two steps.
    pub fn finish<'a>(&mut self, tallies: impl IntoIterator<Item = &'a Tally>) {
        let n = self.disks.len();
        let mut momenta = Vec::new();
        let mut links = Vec::new();
        let mut first = self.first;
        for t in tallies {
            first = t.first;
            momenta.extend_from_slice(&t.momenta);
            links.extend_from_slice(&t.links);
        }
        momenta.sort_unstable_by_key(|m| m.order);
        links.sort_unstable_by_key(|l| l.order);
        let mut forces = vec![[0.0f64; 2]; n];
        let mut torques = vec![0.0f64; n];
        for m in &momenta {
            forces[m.disk][0] += m.momentum[0];
            forces[m.disk][1] += m.momentum[1];
            torques[m.disk] += m.torque;
        }
        // Per disk: the exchanged momentum and its torque, the uniform pressure's shares and
        // torque, the density sum and the link count.
        let mut sums = vec![([0.0f64; 2], 0.0f64, [0.0f64; 2], 0.0f64, 0.0f64, 0usize); n];
        for l in &links {
            let s = &mut sums[l.disk];
            s.0[0] += l.momentum[0];
            s.0[1] += l.momentum[1];
            s.1 += l.torque;
            s.2[0] += l.share[0];
            s.2[1] += l.share[1];
            s.3 += l.share_torque;
            s.4 += l.rho;
            s.5 += 1;
        }
        for (k, (mut force, mut torque, uniform, uniform_torque, rho_sum, links)) in
            sums.into_iter().enumerate()
        {
            // Only pressure differences act. Around a disk wholly in fluid the shares of a
            // uniform pressure cancel exactly (as many links enter as leave along every lattice
            // line, and their torques cancel in pairs), so this changes nothing; a disk whose
            // surface meets the bed or another disk without a fluid node between (touching, or
            // sealed cells) would otherwise be pressed there by the whole lattice pressure
            // rho c_s^2 over the contact (336 N/m on a resting 4 mm disk at 50 cells, 450 times
            // its weight). The contact then sees the mean pressure around the disk, as fluid in
            // the roughness of a real contact does; the lubrication correction supplies the
            // squeeze.
            if links > 0 {
                let ambient = rho_sum / links as f64;
                force[0] -= ambient * uniform[0];
                force[1] -= ambient * uniform[1];
                torque -= ambient * uniform_torque;
            }
            forces[k][0] += force[0];
            forces[k][1] += force[1];
            torques[k] += torque;
        }
        for k in 0..n {
            let (f0, t0) = if first {
                (forces[k], torques[k])
            } else {
                (self.forces[k], self.torques[k])
            };
            self.mean_forces[k] = [0, 1].map(|a| 0.5 * (forces[k][a] + f0[a]));
            self.mean_torques[k] = 0.5 * (torques[k] + t0);
        }
        self.forces = forces;
        self.torques = torques;
        self.tally = Tally::default();
    }

    /// Grad's targets (see [`SurfaceRule::Grad`]) at every fluid node with a link into a disk,
    /// keyed by the node's cell index, from the fluid as it is before the pull.
    ///
    /// The density is the node's own. Each link q contributes the velocity at the node on the
    /// line from its surface point (fraction delta of the link, velocity u_w) through the next
    /// fluid node x_b - c_q: (u_w + delta u_f) / (1 + delta), or u_w where that node is no fluid;
    /// the target is their mean. The velocity gradient takes central differences where both
    /// neighbours along an axis are fluid, one-sided second-order ones from the target velocity
    /// where one is not (first order where the second node is missing too), zero where neither.
    fn grad_targets<T: Real>(
        &self,
        f: &Populations<D2Q9, T>,
        tau: f64,
    ) -> std::collections::HashMap<usize, GradTarget> {
        let grid = *f.grid();
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let fluid = |x: i64, y: i64| {
            x >= 0 && y >= 0 && x < nx && y < ny && self.owner[(y * nx + x) as usize] == NONE
        };
        let moments = |x: i64, y: i64| {
            let (x, y) = (x as usize, y as usize);
            let data = f.data();
            let cell: [f64; 9] =
                std::array::from_fn(|i| data[f.index(i, x + 1, grid.line(y, 0))].f64());
            let (rho, j) = density_momentum::<D2Q9, f64>(&cell);
            (rho, [j[0] / rho, j[1] / rho])
        };
        let mut links: std::collections::HashMap<usize, Vec<(usize, usize, f64)>> =
            std::collections::HashMap::new();
        for (k, cells) in self.covered.iter().enumerate() {
            let disk = &self.disks[k];
            for &s in cells {
                let (sx, sy) = ((s % self.nx) as i64, (s / self.nx) as i64);
                let sealed = !disk.contains(Self::centre(sx as usize, sy as usize));
                for q in 1..9 {
                    let c = D2Q9::C[q];
                    let (bx, by) = (sx - c[0] as i64, sy - c[1] as i64);
                    if !fluid(bx, by) {
                        continue;
                    }
                    let node = Self::centre(bx as usize, by as usize);
                    let delta = if sealed {
                        0.5
                    } else {
                        link_fraction(disk, node, [c[0] as f64, c[1] as f64])
                    };
                    links
                        .entry((by * nx + bx) as usize)
                        .or_default()
                        .push((q, k, delta));
                }
            }
        }
        let mut targets = std::collections::HashMap::with_capacity(links.len());
        for (b, node_links) in links {
            let (bx, by) = ((b % self.nx) as i64, (b / self.nx) as i64);
            let node = Self::centre(bx as usize, by as usize);
            let (rho, _) = moments(bx, by);
            let mut u = [0.0f64; 2];
            for &(q, k, delta) in &node_links {
                let c = D2Q9::C[q];
                let point = [node[0] + delta * c[0] as f64, node[1] + delta * c[1] as f64];
                let u_w = self.disks[k].velocity_at(point);
                let (fx, fy) = (bx - c[0] as i64, by - c[1] as i64);
                let u_q = if fluid(fx, fy) {
                    let (_, u_f) = moments(fx, fy);
                    [0, 1].map(|a| (u_w[a] + delta * u_f[a]) / (1.0 + delta))
                } else {
                    u_w
                };
                u[0] += u_q[0];
                u[1] += u_q[1];
            }
            let count = node_links.len() as f64;
            let u = [u[0] / count, u[1] / count];
            // gradient[a][b] = d u_b / d x_a
            let mut gradient = [[0.0f64; 2]; 2];
            for (a, row) in gradient.iter_mut().enumerate() {
                let e = if a == 0 { (1, 0) } else { (0, 1) };
                let at = |s: i64| (bx + s * e.0, by + s * e.1);
                let velocity = |s: i64| {
                    let (x, y) = at(s);
                    fluid(x, y).then(|| moments(x, y).1)
                };
                let (plus, minus) = (velocity(1), velocity(-1));
                for (beta, d) in row.iter_mut().enumerate() {
                    *d = match (minus, plus) {
                        (Some(m), Some(p)) => 0.5 * (p[beta] - m[beta]),
                        (None, Some(p)) => match velocity(2) {
                            Some(pp) => 0.5 * (-3.0 * u[beta] + 4.0 * p[beta] - pp[beta]),
                            None => p[beta] - u[beta],
                        },
                        (Some(m), None) => match velocity(-2) {
                            Some(mm) => 0.5 * (3.0 * u[beta] - 4.0 * m[beta] + mm[beta]),
                            None => u[beta] - m[beta],
                        },
                        (None, None) => 0.0,
                    };
                }
            }
            let scale = -rho * D2Q9::CS2 * tau;
            let stress = [
                scale * 2.0 * gradient[0][0],
                scale * (gradient[0][1] + gradient[1][0]),
                scale * 2.0 * gradient[1][1],
            ];
            targets.insert(b, GradTarget { rho, u, stress });
        }
        targets
    }

    /// The second stage of a step: moving bounce-back on every link whose fluid node is an own
    /// cell, and its momentum exchange into the tally.
    pub fn bounce<T: Real>(&mut self, f: &mut Populations<D2Q9, T>) {
        let grid = *f.grid();
        let start = self.columns().start;
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let fluid_at = |owner: &[u32], x: i64, y: i64| {
            x >= 0 && y >= 0 && x < nx && y < ny && owner[(y * nx + x) as usize] == NONE
        };
        let grad_targets = match self.surface {
            SurfaceRule::Grad { tau } => Some(self.grad_targets(f, tau)),
            _ => None,
        };
        // The place of each link in the whole grid's order: disk, covered cell, direction.
        let mut order = 0u64;
        let mut terms = Vec::new();
        for k in 0..self.disks.len() {
            let disk = self.disks[k];
            for &s in &self.covered[k] {
                let (sx, sy) = ((s % self.nx) as i64, (s / self.nx) as i64);
                for q in 1..9 {
                    let c = D2Q9::C[q];
                    let (fx, fy) = (sx - c[0] as i64, sy - c[1] as i64);
                    if !fluid_at(&self.owner, fx, fy) {
                        continue;
                    }
                    order += 1;
                    if !self.owns(fx as usize) {
                        continue;
                    }
                    let opp = D2Q9::OPPOSITE[q];
                    let (fxu, fyu) = (fx as usize, fy as usize);
                    let cq = [c[0] as f64, c[1] as f64];
                    let node = Self::centre(fxu, fyu);
                    let at =
                        |q: usize, x: usize, y: usize| f.index(q, x + 1 - start, grid.line(y, 0));
                    let data = f.data();
                    let outgoing = data[at(q, fxu, fyu)].f64();
                    let rho: f64 = (0..9).map(|i| data[at(i, fxu, fyu)].f64()).sum();
                    // The second fluid node behind x_f, for the interpolation at q < 1/2.
                    let (bx, by) = (fx - c[0] as i64, fy - c[1] as i64);
                    // A sealed cell lies outside the circle: its links end halfway.
                    let sealed = !disk.contains(Self::centre(sx as usize, sy as usize));
                    let fraction = match self.surface {
                        SurfaceRule::Interpolated | SurfaceRule::Grad { .. } if !sealed => {
                            link_fraction(&disk, node, cq)
                        }
                        _ => 0.5,
                    };
                    let grad = grad_targets.as_ref().map(|t| t[&(fyu * self.nx + fxu)]);
                    let (q_link, behind) = if grad.is_some() {
                        (fraction, None)
                    } else if fraction < 0.5 && !fluid_at(&self.owner, bx, by) {
                        (0.5, None)
                    } else if fraction < 0.5 {
                        (fraction, Some(data[at(q, bx as usize, by as usize)].f64()))
                    } else {
                        (fraction, None)
                    };
                    let point = [node[0] + q_link * cq[0], node[1] + q_link * cq[1]];
                    let u_w = disk.velocity_at(point);
                    let wall =
                        2.0 * D2Q9::W[q] * rho * (cq[0] * u_w[0] + cq[1] * u_w[1]) / D2Q9::CS2;
                    let bounced = if let Some(target) = grad {
                        target.population(opp)
                    } else if q_link == 0.5 {
                        outgoing - wall
                    } else if let Some(behind) = behind {
                        2.0 * q_link * outgoing + (1.0 - 2.0 * q_link) * behind - wall
                    } else {
                        let reflected = data[at(opp, fxu, fyu)].f64();
                        (outgoing + (2.0 * q_link - 1.0) * reflected - wall) / (2.0 * q_link)
                    };
                    let ghost = at(opp, sx as usize, sy as usize);
                    f.data_mut()[ghost] = T::c(bounced);
                    let df = match self.exchange {
                        Exchange::Ladd => {
                            [(outgoing + bounced) * cq[0], (outgoing + bounced) * cq[1]]
                        }
                        Exchange::GalileanInvariant => {
                            [0, 1].map(|a| outgoing * (cq[a] - u_w[a]) + bounced * (cq[a] + u_w[a]))
                        }
                    };
                    let arm = [point[0] - disk.center[0], point[1] - disk.center[1]];
                    // The links' share 2 w_q c_q of a uniform pressure, and its torque, with the
                    // density at the link's fluid node, to take out the ambient pressure (see
                    // [`Self::finish`]).
                    let share = [2.0 * D2Q9::W[q] * cq[0], 2.0 * D2Q9::W[q] * cq[1]];
                    terms.push(LinkTerm {
                        order,
                        disk: k,
                        momentum: df,
                        torque: cross(arm, df),
                        share,
                        share_torque: cross(arm, share),
                        rho,
                    });
                }
            }
        }
        self.tally.links.extend(terms);
    }
}

/// What Grad's rule imposes at a fluid node beside a disk (lattice units): the density, the
/// target velocity and the non-equilibrium stress P_neq (xx, xy, yy).
#[derive(Clone, Copy, Debug)]
struct GradTarget {
    rho: f64,
    u: [f64; 2],
    stress: [f64; 3],
}

impl GradTarget {
    /// Grad's population i: w_i [rho + rho c_i.u / cs^2 + (rho u u + P_neq) : (c_i c_i - cs^2 I)
    /// / (2 cs^4)], the equilibrium to second order plus the stress's share.
    fn population(&self, i: usize) -> f64 {
        let c = [D2Q9::C[i][0] as f64, D2Q9::C[i][1] as f64];
        let (rho, u, p) = (self.rho, self.u, self.stress);
        let cu = c[0] * u[0] + c[1] * u[1];
        let second = (rho * u[0] * u[0] + p[0]) * (c[0] * c[0] - D2Q9::CS2)
            + 2.0 * (rho * u[0] * u[1] + p[1]) * c[0] * c[1]
            + (rho * u[1] * u[1] + p[2]) * (c[1] * c[1] - D2Q9::CS2);
        D2Q9::W[i] * (rho + rho * cu / D2Q9::CS2 + second / (2.0 * D2Q9::CS2 * D2Q9::CS2))
    }
}

/// The fraction q in [0, 1] of the link from `node` along `c` at which it enters `disk`: the
/// smaller root of |node + q c - X|^2 = r^2, clamped (a node on the circle gives 0, a link that
/// only grazes it 1).
fn link_fraction(disk: &Disk, node: [f64; 2], c: [f64; 2]) -> f64 {
    let p = [node[0] - disk.center[0], node[1] - disk.center[1]];
    let a = c[0] * c[0] + c[1] * c[1];
    let b = p[0] * c[0] + p[1] * c[1];
    let rest = p[0] * p[0] + p[1] * p[1] - disk.radius * disk.radius;
    let discriminant = (b * b - a * rest).max(0.0);
    ((-b - discriminant.sqrt()) / a).clamp(0.0, 1.0)
}

/// A halo rule followed by the disk coupling: the domain sides first, then the disks.
#[derive(Clone, Debug)]
pub struct WithDisks<H> {
    /// The domain sides (walls, inlets, outlets, periodic).
    pub sides: H,
    /// The disks.
    pub disks: DiskCoupling,
}

impl<T: Real, H: HaloRule<D2Q9, T>> HaloRule<D2Q9, T> for WithDisks<H> {
    fn fill(&mut self, f: &mut Populations<D2Q9, T>, time: u64) {
        self.sides.fill(f, time);
        self.disks.apply(f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Grad's populations carry exactly the density, momentum and momentum flux they are
        /// built from: sum f = rho, sum f c = rho u, sum f c c = rho cs^2 I + rho u u + P_neq
        /// (the moments D2Q9 holds to second order; Chikatamarla, Ansumali & Karlin 2006).
        #[test]
        fn grad_populations_hold_their_moments(
            rho in 0.9f64..1.1,
            ux in -0.1f64..0.1,
            uy in -0.1f64..0.1,
            pxx in -1e-3f64..1e-3,
            pxy in -1e-3f64..1e-3,
            pyy in -1e-3f64..1e-3,
        ) {
            let t = GradTarget { rho, u: [ux, uy], stress: [pxx, pxy, pyy] };
            let f: Vec<f64> = (0..9).map(|i| t.population(i)).collect();
            let c = |i: usize, a: usize| D2Q9::C[i][a] as f64;
            let sum = |g: &dyn Fn(usize) -> f64| (0..9).map(|i| f[i] * g(i)).sum::<f64>();
            let cs2 = D2Q9::CS2;
            prop_assert!((sum(&|_| 1.0) - rho).abs() < 1e-14);
            prop_assert!((sum(&|i| c(i, 0)) - rho * ux).abs() < 1e-14);
            prop_assert!((sum(&|i| c(i, 1)) - rho * uy).abs() < 1e-14);
            prop_assert!((sum(&|i| c(i, 0) * c(i, 0)) - (rho * cs2 + rho * ux * ux + pxx)).abs() < 1e-14);
            prop_assert!((sum(&|i| c(i, 0) * c(i, 1)) - (rho * ux * uy + pxy)).abs() < 1e-14);
            prop_assert!((sum(&|i| c(i, 1) * c(i, 1)) - (rho * cs2 + rho * uy * uy + pyy)).abs() < 1e-14);
        }
    }

    /// A tally sent as plain numbers comes back the same; anything else is refused.
    #[test]
    fn a_tally_survives_its_values() {
        let disks = vec![Disk::at_rest([12.0, 8.0], 3.5, 2.5)];
        let mut c = DiskCoupling::new(24, 16, disks);
        let mut f = Populations::<D2Q9, f64>::new(lbm_core::Grid::new_2d(24, 16).unwrap());
        f.fill_equilibrium(|_, _, _| (1.0, [0.01, 0.0, 0.0]));
        c.prepare(&mut f);
        c.bounce(&mut f);
        let tally = c.tally().clone();
        assert!(!tally.links.is_empty());
        assert_eq!(Tally::from_values(&tally.to_values()), Some(tally.clone()));
        let values = tally.to_values();
        assert_eq!(Tally::from_values(&values[..values.len() - 1]), None);
        assert_eq!(Tally::from_values(&[]), None);
    }

    /// Columns outside the grid, and Grad's rule (which reads two nodes from the surface), are
    /// refused on a slab.
    #[test]
    fn columns_must_fit_and_grad_needs_the_whole_grid() {
        let c = || DiskCoupling::new(24, 16, vec![Disk::at_rest([12.0, 8.0], 3.5, 2.5)]);
        let fits = c()
            .with_columns(Columns {
                start: 12,
                width: 12,
            })
            .unwrap();
        assert_eq!(
            fits.columns(),
            Columns {
                start: 12,
                width: 12
            }
        );
        assert!(matches!(
            c().with_columns(Columns {
                start: 13,
                width: 12
            }),
            Err(ColumnsError::OutsideGrid { .. })
        ));
        assert!(c().with_columns(Columns { start: 0, width: 0 }).is_err());
        let grad = c().with_surface(SurfaceRule::Grad { tau: 0.6 });
        let refused = grad
            .with_columns(Columns {
                start: 0,
                width: 12,
            })
            .unwrap_err();
        assert_eq!(refused, ColumnsError::GradSurface);
        assert!(refused.to_string().contains("interpolated"));
    }

    /// Without stress Grad's population is the second-order equilibrium the lattice uses.
    #[test]
    fn grad_population_without_stress_is_the_equilibrium() {
        let (rho, u) = (1.02, [0.04, -0.03]);
        let eq = equilibrium::<D2Q9, f64>(rho, [u[0], u[1], 0.0]);
        let t = GradTarget {
            rho,
            u,
            stress: [0.0; 3],
        };
        for (i, e) in eq.iter().enumerate() {
            assert!((t.population(i) - e).abs() < 1e-15, "{i}");
        }
    }
}
