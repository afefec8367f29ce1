//! A simulation: populations, a collision operator, a body force and a halo rule, as types.

use crate::collision::Collision;
use crate::flags::CellFlags;
use crate::forcing::{BodyForce, NoForce};
use crate::grid::Grid;
use crate::halo::{HaloRule, Periodic};
use crate::health::{self, HealthError, HealthReport};
use crate::lattice::Lattice;
use crate::moments::density_momentum;
use crate::populations::{Layout, Populations};
use crate::real::Real;
use crate::storage::Stored;
use crate::stream::{Kernel, Streaming, stream_collide, stream_collide_in_place};

/// Owns the population buffers (two, or one when streaming in place) and the (monomorphised)
/// pieces of a time step.
///
/// Absent pieces are zero-sized: [`NoForce`] and [`Periodic`] by default. The populations are
/// computed in `T` and stored as `S`: as they are by default, or in less precision
/// ([`Simulation::with_storage`]).
#[derive(Clone, Debug)]
pub struct Simulation<L: Lattice, T: Real, C, F = NoForce, H = Periodic, S: Stored<T> = T> {
    f: Populations<L, T, S>,
    /// The second buffer of two-lattice streaming, allocated at its first step.
    scratch: Option<Populations<L, T, S>>,
    collision: C,
    force: F,
    halo: H,
    kernel: Kernel,
    streaming: Streaming,
    time: u64,
}

impl<L: Lattice, T: Real, C: Collision<L, T>> Simulation<L, T, C> {
    /// A periodic, force-free simulation on `grid`, all cells at rest with density 1.
    pub fn new(grid: Grid, collision: C) -> Self {
        let mut f = Populations::new(grid);
        f.fill_equilibrium(|_, _, _| (T::one(), [T::zero(); 3]));
        let streaming =
            Streaming::default().resolve(grid.dim(), core::mem::size_of_val(f.data()) as u128);
        Self {
            scratch: None,
            f,
            collision,
            force: NoForce,
            halo: Periodic,
            kernel: Kernel::default(),
            streaming,
            time: 0,
        }
    }
}

impl<L, T, C, F, H, S> Simulation<L, T, C, F, H, S>
where
    L: Lattice,
    T: Real,
    C: Collision<L, T>,
    F: BodyForce<T>,
    H: HaloRule<L, T, S>,
    S: Stored<T>,
{
    /// The same simulation driven by body force `force`.
    pub fn with_force<F2: BodyForce<T>>(self, force: F2) -> Simulation<L, T, C, F2, H, S> {
        Simulation {
            f: self.f,
            scratch: self.scratch,
            collision: self.collision,
            force,
            halo: self.halo,
            kernel: self.kernel,
            streaming: self.streaming,
            time: self.time,
        }
    }

    /// The same simulation with halo rule `halo` (walls on the domain sides, ...).
    pub fn with_halo<H2: HaloRule<L, T, S>>(self, halo: H2) -> Simulation<L, T, C, F, H2, S> {
        Simulation {
            f: self.f,
            scratch: self.scratch,
            collision: self.collision,
            force: self.force,
            halo,
            kernel: self.kernel,
            streaming: self.streaming,
            time: self.time,
        }
    }

    /// The same simulation with its populations stored as `S2`: in less precision than `T`,
    /// shifted by their weights ([`crate::storage`]), or as they are. The state is rounded to
    /// `S2` once here; every step computes in `T` and rounds what it stores.
    pub fn with_storage<S2: Stored<T>>(self) -> Simulation<L, T, C, F, H, S2>
    where
        H: HaloRule<L, T, S2>,
    {
        Simulation {
            f: self.f.to_storage::<S2>(),
            scratch: None,
            collision: self.collision,
            force: self.force,
            halo: self.halo,
            kernel: self.kernel,
            streaming: self.streaming,
            time: self.time,
        }
    }

    /// Name of the storage precision, `"f64"`, `"f32"` or `"f16"`.
    pub fn storage_name(&self) -> &'static str {
        S::STORAGE_NAME
    }

    /// Selects the scalar or SIMD code path.
    pub fn with_kernel(mut self, kernel: Kernel) -> Self {
        self.kernel = kernel;
        self
    }

    /// Selects two-lattice or in-place streaming ([`Streaming::Auto`] decides by size); the
    /// populations are the same bit for bit either way, only their storage differs.
    pub fn with_streaming(mut self, streaming: Streaming) -> Self {
        let bytes = core::mem::size_of_val(self.f.data()) as u128;
        let streaming = streaming.resolve(self.f.grid().dim(), bytes);
        if streaming == Streaming::TwoLattice && self.f.layout() != Layout::Plain {
            let plain = self.f.plain_data().into_owned();
            self.f
                .load_plain_data(&plain)
                .expect("the plain data of the same grid");
        }
        if streaming == Streaming::InPlace {
            self.scratch = None;
        }
        self.streaming = streaming;
        self
    }

    /// The streaming scheme in use (never [`Streaming::Auto`]: that is decided at construction).
    pub fn streaming(&self) -> Streaming {
        self.streaming
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        self.f.grid()
    }

    /// Post-collision populations after the last step.
    pub fn populations(&self) -> &Populations<L, T, S> {
        &self.f
    }

    /// Mutable populations, e.g. to set an initial state.
    pub fn populations_mut(&mut self) -> &mut Populations<L, T, S> {
        &mut self.f
    }

    /// The halo rule (boundaries), e.g. to read the forces it measured.
    pub fn halo(&self) -> &H {
        &self.halo
    }

    /// The halo rule, mutable (e.g. to move a wall).
    pub fn halo_mut(&mut self) -> &mut H {
        &mut self.halo
    }

    /// The collision operator.
    pub fn collision(&self) -> &C {
        &self.collision
    }

    /// Number of steps done.
    pub fn time(&self) -> u64 {
        self.time
    }

    /// Sets the step counter, for a restart from a checkpoint (the populations are restored
    /// through [`Simulation::populations_mut`]).
    pub fn set_time(&mut self, time: u64) {
        self.time = time;
    }

    /// The code path in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// One time step: halo rule, fused stream + collide, then the halo rule's completion
    /// ([`HaloRule::after_collision`]).
    pub fn step(&mut self) {
        match self.streaming {
            // `Auto` is decided when the simulation is built; it never reaches a step.
            Streaming::TwoLattice | Streaming::Auto => {
                self.halo.fill(&mut self.f, self.time);
                let grid = *self.f.grid();
                let scratch = self.scratch.get_or_insert_with(|| Populations::new(grid));
                stream_collide(&self.f, scratch, &self.collision, &self.force, self.kernel);
                core::mem::swap(&mut self.f, scratch);
                self.halo.after_collision(&mut self.f, self.time);
            }
            Streaming::InPlace => {
                if self.f.layout() == Layout::Plain {
                    self.f.swap_to_swapped();
                }
                self.halo.fill(&mut self.f, self.time);
                stream_collide_in_place(&mut self.f, &self.collision, &self.force, self.kernel);
                self.halo.after_collision(&mut self.f, self.time);
            }
        }
        self.time += 1;
    }

    /// `steps` time steps.
    pub fn run(&mut self, steps: u64) {
        for _ in 0..steps {
            self.step();
        }
    }

    /// Density and velocity of interior cell `(x, y, z)` at its last collision.
    ///
    /// The stored populations are post-collision. Collision conserves mass, and with Guo forcing
    /// (BGK or TRT alike) it adds exactly F to the momentum, so the fluid velocity
    /// u = (sum f c + F/2) / rho of the pre-collision state is (sum f* c - F/2) / rho here.
    pub fn macroscopic(&self, x: usize, y: usize, z: usize) -> (T, [T; 3]) {
        let cell = self.f.cell(x, y, z);
        let (rho, j) = density_momentum::<L, T>(&cell);
        if !F::ACTIVE {
            return (rho, j.map(|c| c / rho));
        }
        let force: [T; 3] = self.force.lanes::<T>((), x, y, z);
        let half = T::c(0.5);
        (rho, [0, 1, 2].map(|a| (j[a] - force[a] * half) / rho))
    }

    /// Checks every cell for NaN, non-positive density and Mach >= `mach_limit`.
    pub fn health(&self, mach_limit: f64) -> Result<HealthReport, HealthError> {
        health::check(&self.f, self.time, mach_limit)
    }

    /// The same check over the fluid cells of `flags` only (solid cells hold boundary ghosts).
    pub fn health_fluid(
        &self,
        mach_limit: f64,
        flags: &CellFlags,
    ) -> Result<HealthReport, HealthError> {
        health::check_fluid(&self.f, self.time, mach_limit, flags)
    }
}
