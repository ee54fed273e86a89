//! Instruction-count probe of the filters: `N` steps of the EKF (predict + update) or, with
//! `ESKF=1`, of the ESKF (18 states: poses and AHRS biases; predict and both AHRS updates; with
//! `GYRO=1` poses and gyro biases: predict on the gyro, the model and zero-rate updates), on
//! the inputs of `benches/estimation.rs`. On a shared machine, where wall times wander,
//! `valgrind --tool=callgrind` of `N = 1` and `N = 2001` gives the instructions per step:
//! `cargo run --release --example ekf_probe -- N`. With `TIME=1` it also prints the least time
//! per step over 200 batches of `N / 200` steps (a batch minimum filters the other tenants'
//! bursts out of the wall time on a shared VM; criterion's estimate includes them).
use kresling::RobotModel;
use kresling::estimation::config::{EkfConfig, EskfConfig, Prediction};
use kresling::estimation::ekf::Ekf;
use kresling::estimation::eskf::{Assumptions, Eskf};
use kresling::gait::End;
use kresling::sensors::imu::{ImuKind, ImuModel, ImuSpec};
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use std::path::Path;
fn lengths(k: usize) -> Vec<[f64; 3]> {
    let t = k as f64 * 0.01;
    (0..3)
        .map(|s| {
            let mut l = [0.0; 3];
            for (i, x) in l.iter_mut().enumerate() {
                *x = 0.045 + 0.01 * (t * (1.0 + 0.3 * s as f64) + 2.1 * i as f64).sin();
            }
            l
        })
        .collect()
}
fn main() {
    let n: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    let us: Vec<Vec<[f64; 3]>> = (0..1000).map(lengths).collect();
    let qa = UnitQuaternion::from_scaled_axis(Vector3::new(1e-3, -2e-3, 0.0));
    let qf = UnitQuaternion::from_scaled_axis(Vector3::new(0.01, 0.02, 1e-3));
    let sigma = Matrix3::identity() * 1e-5;
    if std::env::var("ESKF").is_ok() {
        let imu = ImuModel::load(Path::new("models/imu/bmi088.toml")).unwrap();
        let asm = Assumptions {
            noise: 5e-6,
            walk: 2e-5,
            dt: 0.05,
        };
        let cfg = EskfConfig {
            walk_states: false,
            calibration: None,
            calibration_common: [0.0; 3],
            calibration_consider: true,
            model_sigma: [1e-4, 1e-5],
            use_gyro: true,
            use_orientation: true,
        };
        let gyro = std::env::var("GYRO").is_ok();
        let kind = if gyro {
            ImuKind::Raw
        } else {
            ImuKind::Orientation
        };
        let spec = ImuSpec::new(imu, kind);
        let mut f = Eskf::new(
            &m.sections,
            &cfg,
            asm,
            Some(&spec),
            End::Bottom,
            &us[0],
            Isometry3::identity(),
        );
        let w = Vector3::new(0.01, -0.02, 0.005);
        let best = batches(n, |k| {
            if gyro {
                f.predict(&us[k % 1000], Some(w));
                f.update_model(&us[k % 1000]);
                f.update_zupt(&w);
            } else {
                f.predict(&us[k % 1000], None);
                f.update_ahrs(0, &qa);
                f.update_ahrs(1, &qf);
            }
        });
        println!("{} {best}", f.p[(0, 0)]);
        return;
    }
    let cfg = EkfConfig {
        prediction: Prediction::Increment,
        q_scale: 1.0,
        r_scale: 1.0,
    };
    let mut ekf = Ekf::new(
        &m.sections,
        End::Bottom,
        &us[0],
        Isometry3::identity(),
        5e-6,
        2e-5,
        0.05,
        &cfg,
    );
    let best = batches(n, |k| {
        ekf.predict(&us[k % 1000]);
        ekf.update_imu(&qa, &qf, &sigma);
    });
    println!("{} {best}", ekf.p[(0, 0)]);
}

/// Runs `step(k)` for `k < n`; with `TIME=1`, in 200 timed batches, returning the least time
/// per step (µs) as text.
fn batches(n: usize, mut step: impl FnMut(usize)) -> String {
    if std::env::var("TIME").is_err() {
        (0..n).for_each(&mut step);
        return String::new();
    }
    let per = (n / 200).max(1);
    let mut best = f64::INFINITY;
    for b in 0..n.div_ceil(per) {
        let t = std::time::Instant::now();
        (b * per..((b + 1) * per).min(n)).for_each(&mut step);
        best = best.min(t.elapsed().as_secs_f64() / per as f64);
    }
    format!("best batch: {:.3} µs per step", best * 1e6)
}
