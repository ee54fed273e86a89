mod common;
use common::climb_data::{Noise, climb};
use kresling::estimation::smoother::*;
use nalgebra::Vector3;
use std::time::Instant;

#[test]
fn scratch_lag() {
    let cfg = SmootherConfig::default();
    let nz = Noise {
        actuator: cfg.actuator_sigma,
        imu: cfg.imu_sigmas[0],
        prior: cfg.prior_sigmas,
        gyro_density: 0.0,
        gyro_bias: [Vector3::zeros(); 2],
    };
    let c = climb(
        std::env::var("KR_N")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(2000),
        25,
        2,
        &nz,
    );
    let mut lag = FixedLag::new(&c.model, c.dt, &c.prior, &cfg, None).unwrap();
    let mut it = 0;
    let t = Instant::now();
    let mut hist = std::collections::BTreeMap::new();
    for s in &c.samples {
        let e = lag.push(s).unwrap();
        it += e.iterations;
        *hist.entry(e.iterations).or_insert(0) += 1;
    }
    eprintln!(
        "LAG: {:.3} ms/push, mean iterations {:.2} {:?}",
        t.elapsed().as_secs_f64() * 1e3 / c.samples.len() as f64,
        it as f64 / c.samples.len() as f64,
        hist
    );
}
