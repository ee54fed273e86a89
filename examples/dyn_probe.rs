//! Probe of the dynamic model (development aid): settling of the cantilever
//! and sliding on a ramp, printed over time.
use std::path::Path;

use kresling::RobotModel;
use kresling::contact::dynamic::{DynamicOptions, DynamicWorld, PrbChain};
use kresling::geometry::pipe::TriMesh;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

fn main() {
    let mut m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    for s in &mut m.sections {
        s.dynamics.links = env("N", 4);
        s.dynamics.damping_ratio = env("ZETA", 0.3);
    }
    let chain = PrbChain::new(&m, 0.0);
    let mut t = Vec::new();
    chain.targets(&m, &m.rest(), &mut t);
    let mode: String = env("MODE", "cant".to_string());
    let dt: f64 = env("DT", 0.005);
    if mode == "cant" {
        let g = env("G", 0.01) * 9.80665;
        let base = Isometry3::from_parts(
            Default::default(),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        );
        let opts = DynamicOptions {
            dt,
            gravity: Vector3::new(0.0, 0.0, -g),
            ..Default::default()
        };
        let mut w = DynamicWorld::new(chain, None, &base, &t, &opts).unwrap();
        w.clamp_root();
        let mut p = Vec::new();
        let n = (env("T", 8.0) / dt) as usize;
        let t0 = std::time::Instant::now();
        for i in 0..n {
            w.step();
            if i % (0.5 / dt) as usize == 0 {
                w.poses(&mut p);
                let tip = p[w.chain().top()] * Point3::new(0.0, 0.0, 0.008);
                println!("t {:.2} tip z {:.7e} x {:.6}", i as f64 * dt, tip.z, tip.x);
            }
        }
        println!("{:.1} us/step", t0.elapsed().as_secs_f64() / n as f64 * 1e6);
    } else {
        let mu: f64 = env("MU", 0.8);
        let alpha = (env::<f64>("R", 0.97) * mu).atan();
        let normal = Vector3::new(0.0, -alpha.sin(), alpha.cos());
        let downhill = Vector3::new(0.0, -alpha.cos(), -alpha.sin());
        let u = normal.cross(&Vector3::y()).normalize();
        let v = normal.cross(&u);
        let c = |a: f64, b: f64| Point3::from(u * a + v * b);
        let mesh = TriMesh {
            vertices: vec![c(-2.0, -2.0), c(2.0, -2.0), c(2.0, 2.0), c(-2.0, 2.0)],
            indices: vec![[0, 1, 2], [0, 2, 3]],
        };
        let base = Isometry3::from_parts(
            (normal * 0.016).into(),
            UnitQuaternion::rotation_between(&Vector3::z(), &downhill).unwrap(),
        );
        let opts = DynamicOptions {
            dt,
            friction: mu,
            sweeps: env("SW", 4),
            substeps: env("SUB", 1),
            ..Default::default()
        };
        let mut w = DynamicWorld::new(chain, Some(&mesh), &base, &t, &opts).unwrap();
        let c0 = w.center_of_mass();
        let mut f = Vec::new();
        for i in 0..(2.0 / dt) as usize {
            w.step();
            if i % (0.1 / dt) as usize == 0 {
                w.forces(&mut f);
                let nt: f64 = f.iter().map(|x| x.normal).sum();
                let ft: f64 = f.iter().map(|x| x.friction).sum();
                let r = f.iter().map(|x| x.coulomb_ratio).fold(0.0, f64::max);
                let d = w.center_of_mass() - c0;
                println!(
                    "t {:.2} down {:+.3e} normal-dir {:+.3e} side {:+.3e} N {nt:.4} F {ft:.4} ratio {r:.4} pen {:.2e}",
                    i as f64 * dt,
                    d.dot(&downhill),
                    d.dot(&normal),
                    d.x,
                    f.iter().map(|x| x.penetration).fold(0.0, f64::max)
                );
            }
        }
    }
}
