//! Cost of the entropic collision on the double shear layer at Re 30000 (the stability case of
//! `conduit validate shear-layer`): BGK, KBC (the entropic weights in closed form, no solve),
//! entropic-selective (threshold 1e-2), the same with each SIMD block's lanes solved one at a
//! time instead of together, and entropic-everywhere (threshold 0); one thread, one step from
//! the same rolled-up state.
//!
//! `cargo bench -p benches --bench entropic`. Throughput is in lattice-node updates (Melem/s =
//! MLUPS); ns per node = 1000 / MLUPS. BGK diverges on this case after ~1000 steps at N = 64, so
//! every sample starts from a copy of the state after 300 entropic steps (1200 at N = 256).

use conduit_app::validate::shear_layer::ShearLayer;
use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lbm_core::{Bgk, Collision, D2Q9, Grid, Kernel, Populations, Simulation};
use lbm_entropic::{Entropic, Kbc};
use std::time::Duration;

fn case(n: usize) -> ShearLayer {
    ShearLayer {
        n,
        re: 30_000.0,
        kappa: 80.0,
        delta: 0.05,
        u0: 0.04,
        periods: 4.0,
        kernel: Kernel::Simd,
        streaming: Default::default(),
        ranks: conduit_app::ranks::Ranks::one(),
    }
}

/// The shear layer after `steps` entropic steps.
fn rolled_up(n: usize, steps: u64) -> Populations<D2Q9, f64> {
    let layer = case(n);
    let op = Entropic::<f64>::new(layer.tau()).unwrap();
    let mut sim = Simulation::<D2Q9, f64, _>::new(Grid::new_2d(n, n).unwrap(), op);
    sim.populations_mut().fill_equilibrium(|x, y, _| {
        let [u, v] = layer.velocity(x, y);
        (1.0, [u, v, 0.0])
    });
    sim.run(steps);
    sim.populations().clone()
}

fn bench_operator<C: Collision<D2Q9, f64> + Clone>(
    pool: &rayon::ThreadPool,
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    n: usize,
    op: C,
    state: &Populations<D2Q9, f64>,
) {
    let mut sim = Simulation::<D2Q9, f64, _>::new(Grid::new_2d(n, n).unwrap(), op);
    *sim.populations_mut() = state.clone();
    group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
        pool.install(|| b.iter_batched_ref(|| sim.clone(), |s| s.step(), BatchSize::LargeInput))
    });
}

fn entropic(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("entropic/shear-layer-re30000");
    group.sample_size(30);
    group.measurement_time(Duration::from_secs(3));
    for n in [64, 256] {
        group.throughput(Throughput::Elements((n * n) as u64));
        let tau = case(n).tau();
        let state = rolled_up(n, 300 * n as u64 / 64);
        let bgk = Bgk::<f64>::new(tau).unwrap();
        bench_operator(&pool, &mut group, "bgk", n, bgk, &state);
        let kbc = Kbc::<f64>::new::<D2Q9>(tau).unwrap();
        bench_operator(&pool, &mut group, "kbc", n, kbc, &state);
        let selective = Entropic::<f64>::new(tau).unwrap();
        bench_operator(
            &pool,
            &mut group,
            "entropic-selective",
            n,
            selective,
            &state,
        );
        let one_lane_at_a_time = Entropic::<f64>::new(tau)
            .unwrap()
            .with_lane_batched_solve(false);
        bench_operator(
            &pool,
            &mut group,
            "entropic-selective-unbatched",
            n,
            one_lane_at_a_time,
            &state,
        );
        let everywhere = Entropic::<f64>::new(tau)
            .unwrap()
            .with_threshold(0.0)
            .unwrap();
        bench_operator(
            &pool,
            &mut group,
            "entropic-everywhere",
            n,
            everywhere,
            &state,
        );
    }
    group.finish();
}

criterion_group!(benches, entropic);
criterion_main!(benches);
