//! Smoother speed: batch solve (Levenberg–Marquardt from the initial
//! values to convergence) for N = 1,000, 10,000 and 100,000 samples of a
//! synthetic climb (the growth should be linear), the graph build and the
//! marginals at N = 10,000, and the fixed-lag smoother's cost per sample.
//!
//! On `scenes/estimate-climb.toml` (simulated once, not timed; 893
//! samples, 27-dimensional blocks, consider parameters on): each estimator
//! alone over the whole run (criterion's "thrpt" is samples per second;
//! issue 18's targets: the fixed-lag smoother ≤ 100 µs per sample), and
//! all six together (`estimate_climb/all`, target ≤ 0.5 s).
//!
//! `cargo bench --bench smoother -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use kresling::config::scene::Scene;
use kresling::estimation::config::{EstimatorsSpec, Kind};
use kresling::estimation::runner;
use kresling::estimation::smoother::{FixedLag, SmootherConfig, build_graph};

#[path = "../tests/common/climb_data.rs"]
mod climb_data;
use climb_data::{Noise, climb};

fn noise(cfg: &SmootherConfig) -> Noise {
    Noise::of(cfg)
}

fn batch(c: &mut Criterion) {
    let cfg = SmootherConfig::default();
    let mut group = c.benchmark_group("batch_solve");
    group.sample_size(10);
    for n in [1_000usize, 10_000, 100_000] {
        let data = climb(n, 25, 1, &noise(&cfg));
        let graph = build_graph(&data.model, &data.samples, data.dt, &data.prior, &cfg, None)
            .expect("graph");
        let probe = graph.optimize(&cfg.lm).expect("solve");
        eprintln!(
            "batch_solve/{n}: {} LM iterations, {:?}",
            probe.iterations, probe.termination
        );
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &graph, |b, g| {
            b.iter(|| g.optimize(black_box(&cfg.lm)).expect("solve").final_cost)
        });
    }
    group.finish();

    let n = 10_000;
    let data = climb(n, 25, 1, &noise(&cfg));
    let mut group = c.benchmark_group("batch_parts");
    group.sample_size(10);
    group.bench_function("build_graph/10000", |b| {
        b.iter(|| {
            build_graph(
                &data.model,
                black_box(&data.samples),
                data.dt,
                &data.prior,
                &cfg,
                None,
            )
            .expect("graph")
            .len()
        })
    });
    let graph =
        build_graph(&data.model, &data.samples, data.dt, &data.prior, &cfg, None).expect("graph");
    let sol = graph.optimize(&cfg.lm).expect("solve");
    group.bench_function("marginals/10000", |b| {
        b.iter(|| sol.marginals().expect("marginals").len())
    });
    group.finish();
}

fn fixed_lag(c: &mut Criterion) {
    let cfg = SmootherConfig::default();
    let data = climb(20_000, 25, 2, &noise(&cfg));
    let fresh = || {
        let mut lag = FixedLag::new(&data.model, data.dt, &data.prior, &cfg, None).expect("lag");
        // fill the window first (not timed)
        for s in &data.samples[..cfg.window] {
            lag.push(s).expect("push");
        }
        lag
    };
    let mut group = c.benchmark_group("fixed_lag");
    group.bench_function(format!("push/window{}", cfg.window), |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut lag = fresh();
            let mut k = cfg.window;
            for _ in 0..iters {
                if k == data.samples.len() {
                    lag = fresh();
                    k = cfg.window;
                }
                let t = Instant::now();
                black_box(lag.push(&data.samples[k]).expect("push"));
                total += t.elapsed();
                k += 1;
            }
            total
        })
    });
    group.finish();
}

fn estimate_climb(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/estimate-climb.toml");
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let (run, _) =
        kresling::run::simulate(&scene, scene.contact.model, |_, _| {}).expect("simulate");
    let default = EstimatorsSpec::default();
    let setup = runner::scene_setup(&scene, &default).expect("estimation scene");
    let data = runner::evaluate(&setup, &run, None).imu;
    let n = run.samples.len();
    let mut group = c.benchmark_group("estimate_climb");
    group.sample_size(10);
    let mut variants: Vec<(String, Vec<Kind>)> = Kind::ALL
        .iter()
        .map(|k| (k.name().to_string(), vec![*k]))
        .collect();
    variants.push(("all".into(), Kind::ALL.to_vec()));
    for (name, kinds) in variants {
        let mut spec = setup.spec.clone();
        spec.run = kinds;
        let s = runner::Setup {
            spec: &spec,
            ..setup
        };
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(&name, |b| {
            b.iter(|| black_box(runner::evaluate(&s, &run, data.clone()).metrics.len()))
        });
    }
    group.finish();
}

criterion_group!(benches, batch, fixed_lag, estimate_climb);
criterion_main!(benches);
