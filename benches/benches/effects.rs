//! Criterion group `effects`: the time of one step of the default conduit scene with each effect
//! switched off in turn (`conduit study effects` runs the same variants to their end); and group
//! `fluid-only-overhead`: the fluid-only scene against the bare kernel on the same grid and
//! operator (the overhead of the inlet, outlet, walls and the run loop). Criterion runs the two
//! one after the other; `conduit bench --scene FILE` interleaves them in rounds and gives the
//! ratio an interval, which is steadier on a shared machine.
//!
//! `cargo bench -p benches --bench effects`. Throughput is lattice-node updates summed over the
//! force models (Melem/s = MLUPS). Both threads of the default pool, as `conduit run` uses.

use conduit_app::bench::periodic_box;
use conduit_app::dispatch::OperatorArg;
use conduit_app::run::Run;
use conduit_app::scene::Scene;
use conduit_app::study::effects::variants;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lbm_core::{Bgk, D2Q9, Grid, Kernel};
use lbm_entropic::Kbc;
use std::time::Duration;

/// Steps run before timing, so the disks have left their release heights and the fluid around
/// them has developed (0.1 s of the 0.6 s scene).
const SETTLE_STEPS: u64 = 600;

fn effects(c: &mut Criterion) {
    let base = Scene::default();
    let derived = base.derive().expect("the default scene is valid");
    // Each variant's throughput counts the nodes of every force model it runs.
    let cells = (derived.nx * derived.ny) as u64;
    let mut group = c.benchmark_group("effects");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));

    for v in variants(&base) {
        if v.name == "bgk" {
            // BGK does not survive the default scene's tau = 0.5005; its cost is the bare BGK
            // kernel's (`kernels` group).
            continue;
        }
        let mut run = Run::new(v.scene).expect("variant of the default scene");
        let models = run.outcome().models.len() as u64;
        run.advance(SETTLE_STEPS);
        group.throughput(Throughput::Elements(cells * models));
        group.bench_function(v.name, |b| b.iter(|| run.advance(1)));
    }
    group.finish();
}

/// The fluid-only scene (inlet, outlet, walls, the run loop) against the bare periodic kernel on
/// the same grid with the same operator and tau. BGK's cost per node does not depend on the flow;
/// KBC's does (its stabiliser works on the local non-equilibrium), so each operator is compared
/// on its own. The BGK scene takes water 100 times more viscous (tau 0.55), which BGK survives.
fn overhead(c: &mut Criterion) {
    let mut group = c.benchmark_group("fluid-only-overhead");
    group.sample_size(20);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    let mut kbc_scene = Scene::default();
    kbc_scene.particles.disk.clear();
    let mut bgk_scene = kbc_scene.clone();
    bgk_scene.fluid.viscosity = 1e-4;
    bgk_scene.lattice.operator = OperatorArg::Bgk;
    for (name, scene) in [("kbc", kbc_scene), ("bgk", bgk_scene)] {
        let d = scene.derive().expect("a valid scene");
        group.throughput(Throughput::Elements((d.nx * d.ny) as u64));
        let grid = Grid::new_2d(d.nx, d.ny).expect("grid");
        if name == "kbc" {
            let kbc = Kbc::<f64>::new::<D2Q9>(d.tau).expect("tau > 1/2");
            let mut bare = periodic_box::<D2Q9, f64, _>(grid, kbc, Kernel::Simd).expect("box");
            group.bench_function(format!("{name}/bare-kernel"), |b| b.iter(|| bare.step()));
        } else {
            let bgk = Bgk::<f64>::new(d.tau).expect("tau > 1/2");
            let mut bare = periodic_box::<D2Q9, f64, _>(grid, bgk, Kernel::Simd).expect("box");
            group.bench_function(format!("{name}/bare-kernel"), |b| b.iter(|| bare.step()));
        }
        let mut run = Run::new(scene).expect("fluid-only scene");
        run.advance(SETTLE_STEPS);
        group.bench_function(format!("{name}/fluid-only-scene"), |b| {
            b.iter(|| run.advance(1))
        });
    }
    group.finish();
}

criterion_group!(benches, effects, overhead);
criterion_main!(benches);
