//! Estimation speed: one EKF predict + update, one ESKF step (predict and
//! the updates of a sample) in its configurations. Targets: ≤ 1 µs each.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use kresling::RobotModel;
use kresling::estimation::config::{EkfConfig, EskfConfig, Prediction};
use kresling::estimation::ekf::Ekf;
use kresling::estimation::eskf::{Assumptions, Eskf};
use kresling::gait::End;
use kresling::sensors::imu::{ImuKind, ImuModel, ImuSpec};
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};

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

fn bench(c: &mut Criterion) {
    let m = RobotModel::load(Path::new("models/kresling-3.toml")).expect("model");
    let us: Vec<Vec<[f64; 3]>> = (0..1000).map(lengths).collect();
    let qa = UnitQuaternion::from_scaled_axis(Vector3::new(1e-3, -2e-3, 0.0));
    let qf = UnitQuaternion::from_scaled_axis(Vector3::new(0.01, 0.02, 1e-3));
    let sigma = Matrix3::identity() * 1e-5;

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
    let mut k = 0;
    c.bench_function("ekf_predict_update", |b| {
        b.iter(|| {
            k = (k + 1) % us.len();
            ekf.predict(black_box(&us[k]));
            ekf.update_imu(black_box(&qa), black_box(&qf), black_box(&sigma));
        })
    });

    let imu = ImuModel::load(Path::new("models/imu/bmi088.toml")).expect("imu");
    let asm = Assumptions {
        noise: 5e-6,
        walk: 2e-5,
        dt: 0.05,
    };
    let full = EskfConfig {
        walk_states: true,
        calibration: Some([0.03, 0.02, 0.001]),
        calibration_common: [0.0; 3],
        calibration_consider: true,
        model_sigma: [1e-4, 1e-5],
        use_gyro: true,
        use_orientation: true,
    };
    let minimal = EskfConfig {
        walk_states: false,
        calibration: None,
        ..full
    };
    for (name, cfg, kind) in [
        ("eskf_step_pose_ahrs_18", minimal, ImuKind::Orientation),
        ("eskf_step_full_ahrs_36", full, ImuKind::Orientation),
        ("eskf_step_pose_gyro_18", minimal, ImuKind::Raw),
    ] {
        let spec = ImuSpec::new(imu.clone(), kind);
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
        let mut k = 0;
        c.bench_function(&format!("{name} (n = {})", f.layout.n), |b| {
            b.iter(|| {
                k = (k + 1) % us.len();
                match kind {
                    ImuKind::Raw => {
                        f.predict(black_box(&us[k]), Some(w));
                        f.update_model(black_box(&us[k]));
                        f.update_zupt(black_box(&w));
                    }
                    _ => {
                        f.predict(black_box(&us[k]), None);
                        f.update_ahrs(0, black_box(&qa));
                        f.update_ahrs(1, black_box(&qf));
                    }
                }
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
