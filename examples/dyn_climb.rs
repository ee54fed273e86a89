//! Development probe: run a scene's gait with the dynamic model and print
//! what happened per cycle (forces, slip, height). Settings by environment.
use std::path::Path;

use kresling::config::scene::Scene;
use kresling::contact::dynamic::DynamicOptions;
use kresling::locomotion::dynamic::{DynamicSetup, simulate};
use nalgebra::Vector3;

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

fn main() {
    let path: String = std::env::args().nth(1).expect("scene");
    let scene = Scene::load(Path::new(&path)).expect("scene");
    let p = scene.pipe.as_ref().expect("pipe");
    let g = p.geometry.as_ref().expect("centreline");
    let mesh = g
        .wall_mesh(scene.contact.facets, scene.contact.axial_step)
        .expect("mesh");
    let (origin, axis) = scene.height_frame();
    let mut model = scene.truth_model().clone();
    for s in &mut model.sections {
        s.dynamics.links = env("N", 4);
        s.dynamics.bending_stiffness = env("EI", s.dynamics.bending_stiffness);
    }
    let ga: f64 = env("GANG", 0.0);
    let mut initial_tendons = scene.initial_tendons.clone();
    if let Ok(spec) = std::env::var("INIT") {
        initial_tendons = spec
            .split(';')
            .map(|p| {
                let v: Vec<f64> = p.split(',').map(|x| x.parse().unwrap()).collect();
                let (s, th) = (v[0] / 1000.0, v[1]);
                let phi: f64 = if th >= 0.0 { 0.0 } else { std::f64::consts::PI };
                let r = 0.012;
                let sig = [
                    0.0,
                    -2.0 * std::f64::consts::FRAC_PI_3,
                    2.0 * std::f64::consts::FRAC_PI_3,
                ];
                [0, 1, 2].map(|i| s - r * th.abs() * (sig[i] - phi).cos())
            })
            .collect();
    }
    let setup = DynamicSetup {
        model: &model,
        gait: &scene.gait,
        initial: scene.initial,
        initial_tendons,
        wall: Some(&mesh),
        pipe: Some(g),
        opts: DynamicOptions {
            dt: env("DT", 0.005),
            friction: env("MU", 0.5),
            gravity: Vector3::new(0.0, ga.sin(), -ga.cos()) * 9.80665 * env("GS", 1.0),
            sweeps: env("SW", 1),
            contact_frequency: env("HZ", 0.0),
            substeps: env("SUB", 2),
            kernel: match std::env::var("KERNEL").as_deref() {
                Ok("facets") => kresling::contact::physics::ManifoldKernel::ExactFacets,
                Ok("triangles") => kresling::contact::physics::ManifoldKernel::ExactTriangles,
                Ok("gjk") => kresling::contact::physics::ManifoldKernel::Gjk,
                _ => kresling::contact::physics::ManifoldKernel::NearestFacet,
            },
            ..Default::default()
        },
        payload: env("PAY", 0.0),
        anchor_force: env("AF", 0.3),
        fall_distance: env("FALL", 0.02),
        settle: env("SETTLE", 0.5),
        release_samples: env("REL", 0),
        release_force: env("RF", 0.1),
        height_origin: origin,
        height_axis: axis,
        actuator: None,
        control: None,
    };
    let t0 = std::time::Instant::now();
    let run = simulate(&setup, |_, _| {}).expect("run");
    let rec = run.dynamics.clone().expect("dynamic record");
    let el = t0.elapsed().as_secs_f64();
    println!(
        "samples {} steps {} in {:.2} s: {:.0} samples/s, {:.1} us/step; fell {} at {:?}",
        run.samples.len(),
        rec.steps,
        el,
        run.samples.len() as f64 / el,
        el / rec.steps as f64 * 1e6,
        rec.fell,
        rec.fall_sample
    );
    let verbose: usize = env("V", 0);
    for (i, s) in run.samples.iter().enumerate() {
        let f = &rec.forces[i];
        let halted = s.halted;
        if verbose > 0 && (i % verbose == 0 || halted) || (verbose == 0 && halted) {
            let touch: Vec<String> = f
                .iter()
                .enumerate()
                .filter(|(_, b)| b.contact)
                .map(|(j, b)| format!("{}:{:.2}", rec.body_ids[j], b.normal))
                .collect();
            println!(
                "  s{i} c{} {} a={:.2} bot z {:.4} x {:+.4} top z {:.4} x {:+.4} com z {:.4} pen {:.1e} {}{}",
                s.cycle,
                s.anchored.name(),
                s.param,
                s.bottom.translation.z,
                s.bottom.translation.x,
                s.top.translation.z,
                s.top.translation.x,
                rec.com[i].z,
                s.penetration,
                touch.join(" "),
                if halted { " HALT" } else { "" }
            );
        }
    }
    for ph in &rec.phases {
        println!(
            "phase c{} {} samples {:?} slip {:+.4}",
            ph.cycle,
            ph.end.name(),
            ph.samples,
            ph.slip
        );
    }
    let last = run.samples.last().unwrap();
    println!(
        "final bottom z {:.4} top z {:.4} com z {:.4}",
        last.bottom.translation.z,
        last.top.translation.z,
        rec.com.last().unwrap().z
    );
}
