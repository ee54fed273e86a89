//! Co-simulation throughput: samples per second of a whole `climb-straight` run
//! (`kresling::run::simulate`: contact model construction + gait loop) with each contact model:
//! `analytic`, and `physics` against the scene's wall mesh with 64 and 256 facets
//! (`scene.contact.facets` overridden). Criterion's "thrpt" line is recorded samples per second
//! (the run also evaluates the bisection steps: see `evaluations` in the printed table).
//!
//! Run with short settings, e.g.
//! `cargo bench --bench climb -- --warm-up-time 1 --measurement-time 5`.
//! After criterion, two tables time whole runs repeated for ≥ 2 s per variant: the best wall
//! time, and the mean CPU time of this thread (Linux `/proc/thread-self/schedstat`; on a loaded
//! machine wall times mostly measure the other processes): samples/s, µs per sample and per
//! evaluation, and the physics/analytic cost ratio (the targets: physics ≥ 20,000
//! samples/s and ≤ 5× the analytic cost).

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kresling::config::scene::Scene;
use kresling::contact::ModelKind;
use kresling::run;

fn scene() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/climb-straight.toml");
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The benchmarked variants: name, contact model, facets.
fn variants() -> Vec<(&'static str, ModelKind, usize)> {
    vec![
        ("analytic", ModelKind::Analytic, 64),
        ("physics_64f", ModelKind::Physics, 64),
        ("physics_256f", ModelKind::Physics, 256),
    ]
}

fn variant_scene(facets: usize) -> Scene {
    let mut s = scene();
    s.contact.facets = facets;
    s
}

/// CPU time of this thread (s), from `/proc/thread-self/schedstat` (Linux; nanoseconds on the
/// CPU), or `None` elsewhere. The kernel updates it at scheduler ticks and switches, so it is
/// only read around many runs. Unlike wall time it does not count the time other processes
/// hold the cores (a loaded machine).
fn thread_cpu_time() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Whole runs repeated for at least 2 s (and 5 runs): the best wall time (s), the mean thread
/// CPU time per run (s), and (samples, evaluations).
fn timed(s: &Scene, kind: ModelKind) -> (f64, Option<f64>, usize, usize) {
    let mut wall = f64::INFINITY;
    let mut counts = (0, 0);
    let c0 = thread_cpu_time();
    let start = Instant::now();
    let mut runs = 0;
    while runs < 5 || start.elapsed().as_secs_f64() < 2.0 {
        let t0 = Instant::now();
        let (r, sum) = run::simulate(s, kind, |_, _| {}).unwrap();
        wall = wall.min(t0.elapsed().as_secs_f64());
        counts = (r.samples.len(), sum.evaluations);
        runs += 1;
    }
    let cpu = match (c0, thread_cpu_time()) {
        (Some(c0), Some(c1)) => Some((c1 - c0) / runs as f64),
        _ => None,
    };
    (wall, cpu, counts.0, counts.1)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("climb_straight");
    group.sample_size(10);
    for (name, kind, facets) in variants() {
        let s = variant_scene(facets);
        let (r, _) = run::simulate(&s, kind, |_, _| {}).unwrap();
        group.throughput(Throughput::Elements(r.samples.len() as u64));
        group.bench_function(name, |b| {
            b.iter(|| black_box(run::simulate(&s, kind, |_, _| {}).unwrap()))
        });
    }
    group.finish();

    // Summary tables (own timing: best wall time, mean thread CPU time, over ≥ 2 s of runs).
    let mut rows = Vec::new();
    for (name, kind, facets) in variants() {
        let s = variant_scene(facets);
        rows.push((name, timed(&s, kind)));
    }
    for (label, pick) in [
        (
            "best wall time",
            (|r: &(f64, Option<f64>, usize, usize)| Some(r.0)) as fn(&_) -> Option<f64>,
        ),
        ("mean thread CPU time", |r| r.1),
    ] {
        let Some(analytic) = pick(&rows[0].1) else {
            continue;
        };
        eprintln!();
        eprintln!("{label} of whole runs (≥ 2 s of them per variant):");
        eprintln!(
            "{:<14} {:>8} {:>6} {:>11} {:>10} {:>8} {:>8}",
            "variant", "samples", "evals", "samples/s", "µs/sample", "µs/eval", "ratio"
        );
        for (name, r) in &rows {
            let Some(t) = pick(r) else { continue };
            let (samples, evals) = (r.2 as f64, r.3 as f64);
            eprintln!(
                "{:<14} {:>8} {:>6} {:>11.0} {:>10.2} {:>8.2} {:>8.2}",
                name,
                r.2,
                r.3,
                samples / t,
                t / samples * 1e6,
                t / evals * 1e6,
                t / analytic
            );
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
