//! Dynamic co-simulation throughput: gait samples per second of a whole
//! `climb-straight-dynamic` run (`kresling::run::simulate` with the dynamic
//! model: placement, settle, every cycle, the forces; 50 ms samples, so the
//! real-time factor is samples/s ÷ 20), and the cost per rapier step (the
//! settle included). The target: ≥ 200 samples/s (real-time factor
//! ≥ 10). The split of a step into collision detection and the solver
//! comes from rapier's own stage counters (also in a run's `timing.json`).
//!
//! `cargo bench --bench dynamic -- --warm-up-time 1 --measurement-time 20`.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kresling::config::scene::Scene;
use kresling::contact::ModelKind;
use kresling::run;

fn scene(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn bench(c: &mut Criterion) {
    let s = scene("climb-straight-dynamic.toml");
    let (r, sum) = run::simulate(&s, ModelKind::Dynamic, |_, _| {}).expect("run");
    let samples = r.samples.len();
    let steps = sum.dynamics.as_ref().map_or(0, |d| d.rapier_steps);
    let mut g = c.benchmark_group("dynamic");
    g.sample_size(10);
    g.throughput(Throughput::Elements(samples as u64));
    g.bench_function("climb_straight_dynamic", |b| {
        b.iter(|| black_box(run::simulate(&s, ModelKind::Dynamic, |_, _| {}).expect("run")))
    });
    g.finish();
    let t0 = Instant::now();
    let n = 3;
    let mut times = Vec::new();
    for _ in 0..n {
        let (r, _) = run::simulate(&s, ModelKind::Dynamic, |_, _| {}).expect("run");
        times.push(r.dynamics.expect("dynamic").stage_times);
    }
    let per_run = t0.elapsed().as_secs_f64() / n as f64;
    let per = |f: fn(&kresling::locomotion::record::StageTimes) -> f64| {
        times.iter().map(f).sum::<f64>() / times.iter().map(|t| t.steps).sum::<usize>() as f64 * 1e6
    };
    println!(
        "climb-straight-dynamic: {samples} samples, {steps} rapier steps, {:.3} s per run: {:.1} samples/s (real-time factor {:.2}); per rapier step ({} substeps): {:.0} µs in all, {:.0} µs in rapier's step, of which {:.0} µs collision detection and {:.0} µs solver",
        per_run,
        samples as f64 / per_run,
        samples as f64 * s.gait.sample_period / per_run,
        s.contact.dynamic.substeps,
        per_run / steps as f64 * 1e6,
        per(|t| t.step_s),
        per(|t| t.collision_s),
        per(|t| t.solver_s),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
