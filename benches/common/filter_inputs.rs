//! The filters' benchmark inputs, shared by `benches/estimation.rs` and
//! `examples/ekf_probe.rs` (included by `#[path]`): a smooth tendon-length
//! sequence for the three-section robot, two AHRS orientations, and the
//! EKF and ESKF set up as the benchmark runs them. SI units.
#![allow(dead_code)] // each includer uses part of it

use std::path::Path;

use kresling::RobotModel;
use kresling::estimation::config::{EkfConfig, EskfConfig, Prediction};
use kresling::estimation::ekf::Ekf;
use kresling::estimation::eskf::{Assumptions, Eskf};
use kresling::locomotion::gait::End;
use kresling::sensors::imu::{ImuKind, ImuModel, ImuSpec};
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};

/// Tendon lengths (m) of sample `k`: each tendon a sine about 45 mm.
pub fn lengths(k: usize) -> Vec<[f64; 3]> {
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

/// The model, 1000 samples of lengths, the anchored and free disks' AHRS
/// orientations, their error covariance (rad²) and the gyro reading (rad/s).
pub struct Inputs {
    pub model: RobotModel,
    pub imu: ImuModel,
    pub us: Vec<Vec<[f64; 3]>>,
    pub qa: UnitQuaternion<f64>,
    pub qf: UnitQuaternion<f64>,
    pub sigma: Matrix3<f64>,
    pub gyro: Vector3<f64>,
}

/// Load the inputs (from the repository root).
pub fn inputs() -> Inputs {
    Inputs {
        model: RobotModel::load(Path::new("models/kresling-3.toml")).expect("model"),
        imu: ImuModel::load(Path::new("models/imu/bmi088.toml")).expect("imu"),
        us: (0..1000).map(lengths).collect(),
        qa: UnitQuaternion::from_scaled_axis(Vector3::new(1e-3, -2e-3, 0.0)),
        qf: UnitQuaternion::from_scaled_axis(Vector3::new(0.01, 0.02, 1e-3)),
        sigma: Matrix3::identity() * 1e-5,
        gyro: Vector3::new(0.01, -0.02, 0.005),
    }
}

/// The paper-form EKF (increment prediction), bottom anchored.
pub fn ekf(i: &Inputs) -> Ekf<'_> {
    let cfg = EkfConfig {
        prediction: Prediction::Increment,
        q_scale: 1.0,
        r_scale: 1.0,
    };
    Ekf::new(
        &i.model.sections,
        End::Bottom,
        &i.us[0],
        Isometry3::identity(),
        5e-6,
        2e-5,
        0.05,
        &cfg,
    )
}

/// The ESKF's configuration: `full` adds the walk and calibration states.
pub fn eskf_config(full: bool) -> EskfConfig {
    EskfConfig {
        walk_states: full,
        calibration: full.then_some([0.03, 0.02, 0.001]),
        calibration_common: [0.0; 3],
        calibration_consider: true,
        model_sigma: [1e-4, 1e-5],
        use_gyro: true,
        use_orientation: true,
    }
}

/// The ESKF with `cfg`, reading an IMU of `kind`, bottom anchored.
pub fn eskf<'a>(i: &'a Inputs, cfg: &EskfConfig, kind: ImuKind) -> Eskf<'a> {
    let asm = Assumptions {
        noise: 5e-6,
        walk: 2e-5,
        dt: 0.05,
    };
    let spec = ImuSpec::new(i.imu.clone(), kind);
    Eskf::new(
        &i.model.sections,
        cfg,
        asm,
        Some(&spec),
        End::Bottom,
        &i.us[0],
        Isometry3::identity(),
    )
}

/// One ESKF step at sample `k`: with a raw IMU the prediction on the gyro,
/// the model and zero-rate updates; otherwise the model's prediction and
/// both AHRS updates.
pub fn eskf_step(f: &mut Eskf<'_>, i: &Inputs, kind: ImuKind, k: usize) {
    let u = &i.us[k % i.us.len()];
    match kind {
        ImuKind::Raw => {
            f.predict(u, Some(i.gyro));
            f.update_model(u);
            f.update_zupt(&i.gyro);
        }
        _ => {
            f.predict(u, None);
            f.update_ahrs(0, &i.qa);
            f.update_ahrs(1, &i.qf);
        }
    }
}
