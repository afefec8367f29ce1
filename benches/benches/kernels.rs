//! Criterion benchmarks of the fused stream-collide step (throughput in lattice-node updates).
//!
//! `cargo bench -p benches --bench kernels` ; filter e.g. `-- d2q9/bgk/f64`.
//! Reported "elements per second" are lattice-node updates: Melem/s = MLUPS. All kernel variants
//! run on one thread (a dedicated rayon pool) so that they compare like with like; the `threads`
//! group measures the parallel speed-up.

use benches::periodic_case;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lbm_core::{Bgk, Collision, D2Q9, D3Q19, Kernel, Lattice, Real, Streaming, Trt};
use lbm_entropic::Kbc;
use std::time::Duration;

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

fn bench_step<L: Lattice, T: Real, C: Collision<L, T> + Clone>(
    c: &mut Criterion,
    group_name: &str,
    collision: C,
    sizes: &[usize],
    threads: usize,
) {
    let pool = pool(threads);
    let mut group = c.benchmark_group(group_name);
    for &n in sizes {
        let cells = n.pow(L::D as u32) as u64;
        group.throughput(Throughput::Elements(cells));
        if cells > 1 << 20 {
            group.sample_size(10);
            group.measurement_time(Duration::from_secs(4));
        } else {
            group.sample_size(30);
            group.measurement_time(Duration::from_secs(2));
        }
        // Two lattices named, so that the in-place entry below is measured against them (the
        // default, `auto`, streams in place at every size here but the smallest).
        for kernel in [Kernel::Scalar, Kernel::Simd] {
            let mut sim = periodic_case::<L, T, C>(n, collision.clone(), kernel)
                .with_streaming(Streaming::TwoLattice);
            group.bench_with_input(BenchmarkId::new(kernel.name(), n), &n, |b, _| {
                pool.install(|| b.iter(|| sim.step()))
            });
        }
        // The SIMD path again with one buffer: what in-place streaming saves (two steps per
        // iteration, a local and a pushing one, so that both kinds are in every sample).
        let mut sim = periodic_case::<L, T, C>(n, collision.clone(), Kernel::Simd)
            .with_streaming(Streaming::InPlace);
        group.throughput(Throughput::Elements(2 * cells));
        group.bench_with_input(BenchmarkId::new("simd-in-place", n), &n, |b, _| {
            pool.install(|| {
                b.iter(|| {
                    sim.step();
                    sim.step()
                })
            })
        });
        group.throughput(Throughput::Elements(cells));
    }
    group.finish();
}

fn kernels(c: &mut Criterion) {
    let sizes = [128, 2048];
    bench_step::<D2Q9, f64, _>(c, "d2q9/bgk/f64", Bgk::new(0.6).unwrap(), &sizes, 1);
    bench_step::<D2Q9, f32, _>(c, "d2q9/bgk/f32", Bgk::new(0.6).unwrap(), &sizes, 1);
    bench_step::<D2Q9, f64, _>(c, "d2q9/trt/f64", Trt::new(0.6).unwrap(), &sizes, 1);
    bench_step::<D2Q9, f32, _>(c, "d2q9/trt/f32", Trt::new(0.6).unwrap(), &sizes, 1);
    let kbc = Kbc::<f64>::new::<D2Q9>(0.6).unwrap();
    bench_step::<D2Q9, f64, _>(c, "d2q9/kbc/f64", kbc, &sizes, 1);
    bench_step::<D3Q19, f32, _>(c, "d3q19/bgk/f32", Bgk::new(0.6).unwrap(), &[32, 128], 1);
}

fn threads(c: &mut Criterion) {
    let mut group = c.benchmark_group("threads/d2q9/bgk/f64/2048");
    group.throughput(Throughput::Elements(2048 * 2048));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(4));
    for streaming in [Streaming::TwoLattice, Streaming::InPlace] {
        for threads in [1, 2] {
            let pool = pool(threads);
            let mut sim = periodic_case::<D2Q9, f64, _>(2048, Bgk::new(0.6).unwrap(), Kernel::Simd)
                .with_streaming(streaming);
            let id = BenchmarkId::new(streaming.name(), threads);
            group.bench_with_input(id, &threads, |b, _| pool.install(|| b.iter(|| sim.step())));
        }
    }
    group.finish();
}

/// What the boundaries of a lid-driven cavity cost against the same grid fully periodic: the walls
/// live in the halo, so the kernel is the same and only O(N) halo work is added.
fn boundaries(c: &mut Criterion) {
    use lbm_boundaries::{DomainSides, Face};
    let n = 1024;
    let pool = pool(1);
    let mut group = c.benchmark_group("boundaries/d2q9/bgk/f64/1024");
    group.throughput(Throughput::Elements((n * n) as u64));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(4));
    let mut periodic = periodic_case::<D2Q9, f64, _>(n, Bgk::new(0.6).unwrap(), Kernel::Simd);
    group.bench_function("periodic", |b| pool.install(|| b.iter(|| periodic.step())));
    let lid = DomainSides::closed_box().with_wall(Face::YMax, [0.1, 0.0, 0.0]);
    let mut cavity =
        periodic_case::<D2Q9, f64, _>(n, Bgk::new(0.6).unwrap(), Kernel::Simd).with_halo(lid);
    group.bench_function("cavity", |b| pool.install(|| b.iter(|| cavity.step())));
    group.finish();
}

criterion_group!(benches, kernels, threads, boundaries);
criterion_main!(benches);
