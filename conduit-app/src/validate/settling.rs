//! Resolved disks settling under gravity in a closed 2D box of water: one disk (sedimentation,
//! checked by grid refinement) and two disks (drafting, kissing and tumbling).
//!
//! Physical inputs are converted at fixed tau (diffusive scaling): dx = d / N, dt = (tau - 1/2)
//! dx^2 / (3 nu), so refining the grid keeps the lattice viscosity and lowers the Mach number. The
//! fluid is D2Q9 BGK in a closed box of halfway bounce-back walls; the disks are coupled by moving
//! bounce-back and Galilean-invariant momentum exchange (lbm-particles), integrated by leap-frog
//! with gravity and buoyancy (m - m_f) g, with impulse contacts (e 0.9, mu 0.3), a repulsion of
//! range one cell and the virtual-mass stabilisation C = 1 that light disks need.

use anyhow::{Context, Result};
use lbm_boundaries::DomainSides;
use lbm_core::{Bgk, CellFlags, D2Q9, Grid, Simulation};
use lbm_particles::{Disk, DiskCoupling, Particles, Repulsion, Wall, WithDisks};

/// A settling case in physical units (SI).
#[derive(Clone, Debug)]
pub struct SettlingCase {
    /// Box width (m).
    pub width: f64,
    /// Box height (m).
    pub height: f64,
    /// Disk centres (m) at rest at t = 0.
    pub centers: Vec<[f64; 2]>,
    /// Disk diameter (m).
    pub diameter: f64,
    /// Disk density (kg/m^3).
    pub particle_density: f64,
    /// Fluid density (kg/m^3).
    pub fluid_density: f64,
    /// Kinematic viscosity (m^2/s).
    pub viscosity: f64,
    /// Gravitational acceleration (m/s^2), along -y.
    pub gravity: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// Relaxation time.
    pub tau: f64,
}

/// One recorded state of a disk.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    /// Time step.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Disk index.
    pub particle: usize,
    /// Centre (m).
    pub position: [f64; 2],
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Angular velocity (rad/s).
    pub omega: f64,
}

/// The outcome of a coupled run.
#[derive(Clone, Debug)]
pub struct SettlingRun {
    /// Cells per diameter.
    pub n: usize,
    /// Grid size.
    pub grid: [usize; 2],
    /// Steps run.
    pub steps: u64,
    /// Time step (s).
    pub dt: f64,
    /// Stepping time (s): fluid and particles.
    pub wall_seconds: f64,
    /// Trajectories, every `sample_every` steps.
    pub samples: Vec<Sample>,
    /// Contacts (time, first, second or wall).
    pub contacts: Vec<(f64, usize, Option<usize>)>,
    /// Smallest gap between two disks (m), or infinity for one disk.
    pub min_gap: f64,
    /// Health failure message, if the run diverged.
    pub failure: Option<String>,
}

impl SettlingCase {
    /// Wan & Turek (2006) style single-disk sedimentation: box 2 cm x 6 cm, d 0.25 cm starting at
    /// (1, 4) cm, rho_s 1250, rho_f 1000 kg/m^3, nu 1e-5 m^2/s (refdata/particle_benchmarks.csv:
    /// parameters from recollection, so the case is judged by grid convergence only).
    pub fn sedimentation() -> Self {
        Self {
            width: 0.02,
            height: 0.06,
            centers: vec![[0.01, 0.04]],
            diameter: 0.0025,
            particle_density: 1250.0,
            fluid_density: 1000.0,
            viscosity: 1e-5,
            gravity: 9.81,
            duration: 0.4,
            tau: 0.55,
        }
    }

    /// Drafting, kissing and tumbling (Glowinski et al. 2001; OpenLB dkt2d,
    /// refdata/particle_benchmarks.csv): box 2 cm x 8 cm, d 0.2 cm, centres (1, 6.8) and
    /// (0.999, 7.2) cm, rho_s 1010, rho_f 1000 kg/m^3, nu 1e-6 m^2/s, g 9.81 m/s^2.
    pub fn dkt() -> Self {
        Self {
            width: 0.02,
            height: 0.08,
            centers: vec![[0.01, 0.068], [0.00999, 0.072]],
            diameter: 0.002,
            particle_density: 1010.0,
            fluid_density: 1000.0,
            viscosity: 1e-6,
            gravity: 9.81,
            duration: 6.0,
            tau: 0.55,
        }
    }

    /// Runs with `n` cells per diameter, sampling every `sample_every` steps.
    pub fn run(&self, n: usize, sample_every: u64) -> Result<SettlingRun> {
        anyhow::ensure!(
            n >= 4,
            "--n = {n} is out of range: at least 4 cells per diameter"
        );
        anyhow::ensure!(self.tau > 0.5, "tau = {} must be > 0.5", self.tau);
        let per_diameter = |length: f64| (length / self.diameter * n as f64).ceil() as u128;
        super::check_grid_memory(
            "--n",
            per_diameter(self.width) * per_diameter(self.height),
            crate::dispatch::LatticeArg::D2q9,
            crate::dispatch::PrecisionArg::F64,
        )?;
        let dx = self.diameter / n as f64;
        let dt = (self.tau - 0.5) * dx * dx / (3.0 * self.viscosity);
        let nx = (self.width / dx).round() as usize;
        let ny = (self.height / dx).round() as usize;
        let radius = 0.5 * n as f64;
        let disks: Vec<Disk> = self
            .centers
            .iter()
            .map(|c| {
                Disk::at_rest(
                    [c[0] / dx, c[1] / dx],
                    radius,
                    self.particle_density / self.fluid_density,
                )
            })
            .collect();
        for (i, d) in disks.iter().enumerate() {
            let inside = d.center[0] - radius >= 1.0
                && d.center[1] - radius >= 1.0
                && d.center[0] + radius <= nx as f64 - 1.0
                && d.center[1] + radius <= ny as f64 - 1.0;
            anyhow::ensure!(
                inside,
                "disk {i} at {:?} m lies within one cell of a wall",
                self.centers[i]
            );
        }
        let mut particles: Particles = Particles::new(
            disks.clone(),
            Wall::box_walls(nx as f64, ny as f64).to_vec(),
        );
        particles.gravity = [0.0, -self.gravity * dt * dt / dx];
        particles.fluid_density = 1.0;
        particles.virtual_mass = 1.0;
        let weight = particles.buoyant_weight(&disks[0])[1].abs();
        particles.repulsion = Some(Repulsion {
            range: 1.0,
            stiffness: 10.0 * weight,
        });
        let halo = WithDisks {
            sides: DomainSides::<f64>::closed_box(),
            disks: DiskCoupling::new(nx, ny, disks),
        };
        let grid = Grid::new_2d(nx, ny)?;
        let mut sim = Simulation::<D2Q9, f64, _>::new(grid, Bgk::new(self.tau)?).with_halo(halo);
        let steps = (self.duration / dt).round() as u64;
        let mut flags = CellFlags::new(grid);
        let mut run = SettlingRun {
            n,
            grid: [nx, ny],
            steps: 0,
            dt,
            wall_seconds: 0.0,
            samples: Vec::new(),
            contacts: Vec::new(),
            min_gap: f64::INFINITY,
            failure: None,
        };
        let scale_v = dx / dt;
        let record = |run: &mut SettlingRun, p: &Particles, step: u64| {
            for (k, d) in p.disks.iter().enumerate() {
                run.samples.push(Sample {
                    step,
                    time: step as f64 * dt,
                    particle: k,
                    position: [d.center[0] * dx, d.center[1] * dx],
                    velocity: [d.velocity[0] * scale_v, d.velocity[1] * scale_v],
                    omega: d.omega / dt,
                });
            }
        };
        record(&mut run, &particles, 0);
        let start = std::time::Instant::now();
        for step in 1..=steps {
            sim.halo_mut().disks.set_disks(&particles.disks);
            sim.step();
            let coupling = &sim.halo().disks;
            let (forces, torques) = (coupling.forces().to_vec(), coupling.torques().to_vec());
            particles.step(1.0, &forces, &torques);
            for e in particles.take_events() {
                run.contacts.push((e.time * dt, e.first, e.second));
            }
            for i in 0..particles.disks.len() {
                for j in i + 1..particles.disks.len() {
                    let (a, b) = (&particles.disks[i], &particles.disks[j]);
                    let d = (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]);
                    run.min_gap = run.min_gap.min((d - a.radius - b.radius) * dx);
                }
            }
            if step % sample_every == 0 || step == steps {
                record(&mut run, &particles, step);
            }
            if step % 200 == 0 || step == steps {
                sim.halo().disks.mark_flags(&mut flags);
                if let Err(e) = sim.health_fluid(lbm_core::health::DEFAULT_MACH_LIMIT, &flags) {
                    run.failure = Some(format!("{}; {}", e.finding(), super::health_advice("bgk")));
                    run.steps = step;
                    break;
                }
            }
            run.steps = step;
        }
        run.wall_seconds = start.elapsed().as_secs_f64();
        Ok(run)
    }
}

/// Writes the trajectories as CSV (`particle,step,time_s,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s`).
pub fn write_trajectories(path: &std::path::Path, run: &SettlingRun) -> Result<()> {
    let mut s = String::from("particle,step,time_s,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s\n");
    for x in &run.samples {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            x.particle,
            x.step,
            x.time,
            x.position[0],
            x.position[1],
            x.velocity[0],
            x.velocity[1],
            x.omega
        ));
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    std::fs::write(path, s).with_context(|| format!("cannot write {}", path.display()))
}

/// Largest settling speed of disk `k` over the run (m/s).
pub fn terminal_velocity(run: &SettlingRun, k: usize) -> f64 {
    run.samples
        .iter()
        .filter(|s| s.particle == k)
        .map(|s| -s.velocity[1])
        .fold(0.0, f64::max)
}
