//! Cost of resolved disks: 10 disks of radius 5 cells on a 2000 x 100 closed channel against the
//! same grid without particles (one full step: halo rule, stream-collide, particle update), and
//! the contact phase for 1,000 and 10,000 small disks in a large box (time per particle).
//!
//! `cargo bench -p benches --bench particles`.

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lbm_boundaries::DomainSides;
use lbm_core::{Bgk, D2Q9, Grid, Simulation};
use lbm_particles::{Disk, DiskCoupling, Particles, Wall, WithDisks};
use std::time::Duration;

fn channel_disks() -> Vec<Disk> {
    (0..10)
        .map(|k| {
            let mut d = Disk::at_rest([100.0 + 190.0 * k as f64, 30.0 + 4.0 * k as f64], 5.0, 2.5);
            d.velocity = [0.01, -0.002];
            d
        })
        .collect()
}

fn step_cost(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (nx, ny) = (2000, 100);
    let grid = Grid::new_2d(nx, ny).unwrap();
    let mut group = c.benchmark_group("particles/channel-2000x100");
    group.throughput(Throughput::Elements((nx * ny) as u64));
    group.sample_size(30);
    group.measurement_time(Duration::from_secs(3));
    let mut fluid = Simulation::<D2Q9, f64, _>::new(grid, Bgk::new(0.6).unwrap())
        .with_halo(DomainSides::<f64>::closed_box());
    group.bench_function(BenchmarkId::new("fluid-only", 0), |b| {
        pool.install(|| b.iter(|| fluid.step()))
    });
    let disks = channel_disks();
    let halo = WithDisks {
        sides: DomainSides::<f64>::closed_box(),
        disks: DiskCoupling::new(nx, ny, disks.clone()),
    };
    let mut sim = Simulation::<D2Q9, f64, _>::new(grid, Bgk::new(0.6).unwrap()).with_halo(halo);
    let mut particles: Particles =
        Particles::new(disks, Wall::box_walls(nx as f64, ny as f64).to_vec());
    group.bench_function(BenchmarkId::new("with-10-disks", 10), |b| {
        pool.install(|| {
            b.iter(|| {
                sim.halo_mut().disks.set_disks(&particles.disks);
                sim.step();
                let forces = sim.halo().disks.forces().to_vec();
                let torques = sim.halo().disks.torques().to_vec();
                particles.step(1.0, &forces, &torques);
                // Keep the disks in the channel: they drift slowly; wrap them back along x.
                for d in &mut particles.disks {
                    if d.center[0] > nx as f64 - 20.0 {
                        d.center[0] -= 1500.0;
                    }
                }
            })
        })
    });
    group.finish();
}

fn contact_scaling(c: &mut Criterion) {
    // Disks of radius 0.4 on a jittered square lattice: spacing 0.82 (gap 0.02 +- 0.1) is a dense
    // packing where most neighbours touch, approach or overlap, so impulses and position
    // corrections are exercised for every disk; spacing 1.2 is a dilute granular gas where a few
    // pairs collide.
    for (label, spacing) in [("dense", 0.82), ("dilute", 1.2)] {
        let mut group = c.benchmark_group(format!("particles/contacts-{label}"));
        group.sample_size(20);
        for n in [1_000usize, 10_000] {
            let side = (n as f64).sqrt().ceil() as usize;
            let disks: Vec<Disk> = (0..n)
                .map(|k| {
                    let (i, j) = ((k % side) as f64, (k / side) as f64);
                    let jitter = ((k * 7919) % 97) as f64 / 97.0 - 0.5;
                    let mut d = Disk::at_rest(
                        [
                            1.0 + spacing * i + 0.1 * jitter,
                            1.0 + spacing * j - 0.1 * jitter,
                        ],
                        0.4,
                        2.5,
                    );
                    d.velocity = [jitter, -jitter];
                    d
                })
                .collect();
            let l = spacing * side as f64 + 2.0;
            group.throughput(Throughput::Elements(n as u64));
            let p: Particles = Particles::new(disks, Wall::box_walls(l, l).to_vec());
            let zeros = vec![[0.0; 2]; n];
            let torques = vec![0.0; n];
            // Every iteration starts from the same state, so 1,000 and 10,000 disks are measured
            // on the same kind of configuration (a state left to evolve would drift).
            group.bench_with_input(BenchmarkId::new("step", n), &n, |b, _| {
                b.iter_batched_ref(
                    || p.clone(),
                    |p| p.step(0.01, &zeros, &torques),
                    BatchSize::LargeInput,
                )
            });
        }
        group.finish();
    }
}

criterion_group!(benches, step_cost, contact_scaling);
criterion_main!(benches);
