//! Contact-model throughput: 30 capsule links (radius 10 mm, ≈33 mm long, chained along the
//! axis) inside a vertical pipe of radius 40 mm and length 1 m, meshed with 64 and 256 facets.
//! Every `evaluate` call moves every link slightly (tens of µm, a few mrad). Criterion's
//! "thrpt" line is evaluations per second.
//!
//! Variants: `bounded` = default options (prediction 0.1 mm, clearance bounded beyond it);
//! `bounded_pred10um` = prediction 10 µm; `exact` = default prediction, exact clearance for every
//! link (parry distances beyond the prediction).
//!
//! Scenarios (lateral offset ρ of the link axis from the pipe axis; contact at ρ ≥ 30 mm):
//! * `wall`: every link rests on the wall (ρ ≈ 30 mm ± 50 µm, helical azimuth) — worst case;
//! * `mixed`: ρ = 27.5 + 2.55·sin(i) mm, about a third of the links touch;
//! * `centred`: ρ ≈ 0, no link near the wall (pipeline overhead only).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kresling::contact::physics::{
    Capsule, ClearanceMode, LinkContact, PhysicsContact, PhysicsOptions,
};
use kresling::geometry::pipe::Pipe;
use nalgebra::{Point3, Vector3};

const LINKS: usize = 30;
const R_LINK: f64 = 0.01;

#[derive(Clone, Copy)]
enum Scenario {
    Wall,
    Mixed,
    Centred,
}

/// Link chain for call `k`: link i spans z ∈ [i, i+1]·(1 m / 30) (inset 1 mm at the pipe ends),
/// its ends at lateral offset ρ(i, k) and azimuth θ(i, k).
fn links(s: Scenario, k: usize, out: &mut Vec<Capsule>) {
    out.clear();
    let kf = k as f64;
    let end = |j: usize| -> Point3<f64> {
        let jf = j as f64;
        let wobble = 5e-5 * (0.37 * kf + 1.3 * jf).sin(); // ±50 µm
        let rho = match s {
            Scenario::Wall => 0.03 + wobble,
            Scenario::Mixed => 0.0275 + 0.00255 * jf.sin() + wobble,
            Scenario::Centred => 1e-3 + wobble,
        };
        let th = 0.3 * jf + 2e-3 * (0.11 * kf).sin();
        let z = 0.001 + 0.998 * jf / LINKS as f64;
        Point3::new(rho * th.cos(), rho * th.sin(), z)
    };
    for i in 0..LINKS {
        out.push(Capsule {
            a: end(i),
            b: end(i + 1),
            radius: R_LINK,
        });
    }
}

fn bench(c: &mut Criterion) {
    let pipe = Pipe::straight(0.04, Point3::origin(), Vector3::z(), 1.0).unwrap();
    let mut group = c.benchmark_group("evaluate_30_links");
    group.throughput(Throughput::Elements(1));
    group.sample_size(20);
    group.warm_up_time(std::time::Duration::from_millis(500));
    group.measurement_time(std::time::Duration::from_secs(2));
    for facets in [64usize, 256] {
        // One axial span: the straight pipe's facets are exact planes over the whole length.
        let wall = pipe.wall_mesh(facets, 1.0).unwrap();
        for (name, s) in [
            ("wall", Scenario::Wall),
            ("mixed", Scenario::Mixed),
            ("centred", Scenario::Centred),
        ] {
            for (mode_name, mode, pred) in [
                ("bounded", ClearanceMode::Bounded, 1e-4),
                ("bounded_pred10um", ClearanceMode::Bounded, 1e-5),
                ("exact", ClearanceMode::Exact, 1e-4),
            ] {
                let opts = PhysicsOptions {
                    clearance: mode,
                    prediction_distance: pred,
                    ..Default::default()
                };
                let mut ls = Vec::new();
                links(s, 0, &mut ls);
                let mut pc = PhysicsContact::new(&wall, &ls, &opts).unwrap();
                let mut out: Vec<LinkContact> = Vec::with_capacity(LINKS);
                let mut k = 0usize;
                group.bench_function(format!("{facets}f/{name}/{mode_name}"), |bch| {
                    bch.iter(|| {
                        k += 1;
                        links(s, k, &mut ls);
                        pc.evaluate(&ls, &mut out).unwrap();
                        black_box(&out);
                    })
                });
                let touching = out.iter().filter(|c| c.in_contact).count();
                eprintln!("  {facets}f/{name}/{mode_name}: {touching}/{LINKS} links in contact");
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
