//! Contact-model probe on a scene (default `scenes/climb-straight.toml`): per evaluation, how
//! many links go through rapier (the centreline filter lets the others skip it) and the
//! manifolds they produce; then `RUNS` whole runs (`run::simulate`, model construction
//! included) timed, best of them printed. Under load, compare instruction counts instead:
//! `perf stat -e instructions:u` with `RUNS=20`, `MODEL=analytic` vs `MODEL=physics`.
//!
//! `cargo run --release --example climb_probe -- [SCENE] [FACETS] [AXIAL_STEP] [PREDICTION] [nofilter]`
//! (env `MODEL=analytic|physics`, `RUNS=n`, `DIAG=0` skips the per-evaluation statistics).

use std::path::Path;
use std::time::Instant;

use kresling::config::scene::Scene;
use kresling::contact::physics::PhysicsContact;
use kresling::contact::{Capsule, ContactError, ContactModel, LinkContact, ModelKind};
use kresling::locomotion::sim;
use kresling::run;

struct Probe {
    pc: PhysicsContact,
    evals: usize,
    active: usize,
    manifolds: usize,
    points: usize,
    touching: usize,
}

impl ContactModel for Probe {
    fn kind(&self) -> ModelKind {
        ModelKind::Physics
    }
    fn evaluate(&mut self, b: &[Capsule], out: &mut Vec<LinkContact>) -> Result<(), ContactError> {
        self.pc.evaluate(b, out)?;
        self.evals += 1;
        self.active += self.pc.active_links();
        let (m, p) = self.pc.manifold_stats();
        self.manifolds += m;
        self.points += p;
        self.touching += out.iter().filter(|c| c.in_contact).count();
        Ok(())
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .cloned()
        .unwrap_or("scenes/climb-straight.toml".into());
    let mut scene = Scene::load(Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
    if let Some(f) = args.get(1) {
        scene.contact.facets = f.parse().unwrap();
    }
    if let Some(s) = args.get(2) {
        scene.contact.axial_step = s.parse().unwrap();
    }
    if let Some(s) = args.get(3) {
        scene.contact.prediction_distance = s.parse().unwrap();
    }
    let filter = !args.iter().any(|a| a == "nofilter");
    let kind = match std::env::var("MODEL").as_deref() {
        Ok("analytic") => ModelKind::Analytic,
        _ => ModelKind::Physics,
    };
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let p = scene.pipe.as_ref().unwrap();
    let g = p.geometry.as_ref().unwrap();
    if kind == ModelKind::Physics && std::env::var("DIAG").as_deref() != Ok("0") {
        let mesh = g
            .wall_mesh(scene.contact.facets, scene.contact.axial_step)
            .unwrap();
        let pc = run::physics_contact(&scene, filter).unwrap();
        let mut probe = Probe {
            pc,
            evals: 0,
            active: 0,
            manifolds: 0,
            points: 0,
            touching: 0,
        };
        let r = sim::simulate(&run::setup(&scene), &mut probe, |_, _| {}).unwrap();
        let n = probe.evals as f64;
        println!(
            "{} facets {} step {} prediction {} filter {filter}: {} triangles, {} samples, {} evals",
            scene.name,
            scene.contact.facets,
            scene.contact.axial_step,
            scene.contact.prediction_distance,
            mesh.indices.len(),
            r.samples.len(),
            probe.evals
        );
        println!(
            "  per eval: {:.2} links through rapier of {}, {:.2} manifolds ({:.2} points), {:.2} touching",
            probe.active as f64 / n,
            probe.pc.num_links(),
            probe.manifolds as f64 / n,
            probe.points as f64 / n,
            probe.touching as f64 / n,
        );
    }
    let cpu = || -> f64 {
        std::fs::read_to_string("/proc/thread-self/schedstat")
            .ok()
            .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
            .map_or(f64::NAN, |ns| ns * 1e-9)
    };
    // Thread CPU time (schedstat, updated at ticks: read around all the runs) and best wall time.
    let mut best = f64::INFINITY;
    let mut samples = 0;
    let c0 = cpu();
    for _ in 0..runs {
        let t0 = Instant::now();
        let (r, _) = run::simulate(&scene, kind, |_, _| {}).unwrap();
        best = best.min(t0.elapsed().as_secs_f64());
        samples = r.samples.len();
    }
    let mean_cpu = (cpu() - c0) / runs as f64;
    println!(
        "  {}: run::simulate × {runs}: best {:.2} ms wall, mean {:.2} ms CPU ({:.0} samples/s CPU)",
        kind.name(),
        best * 1e3,
        mean_cpu * 1e3,
        samples as f64 / mean_cpu
    );
}
