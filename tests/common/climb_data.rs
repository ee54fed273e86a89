//! Synthetic climbs for the smoother's tests and benchmarks: truth from the
//! exact PCC model with alternating anchors, noisy commanded lengths and
//! noisy IMUs. Deterministic for a seed.
#![allow(dead_code)]

use kresling::RobotModel;
use kresling::estimation::smoother::GraphSample;
use kresling::geometry::lie::{exp_so3, retract};
use kresling::kinematics;
use kresling::locomotion::gait::End;
use nalgebra::{Isometry3, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Noise levels of the synthetic data.
#[derive(Debug, Clone, Copy)]
pub struct Noise {
    /// Actuator noise per tendon per sample (m).
    pub actuator: f64,
    /// IMU orientation noise per body axis (rad).
    pub imu: f64,
    /// Prior sigmas of B(0) (rotation rad, position m).
    pub prior: [f64; 6],
    /// Gyro white-noise density (rad/s/√Hz), 0 = no gyro output.
    pub gyro_density: f64,
    /// Constant gyro biases (rad/s) of the bottom and top IMU.
    pub gyro_bias: [Vector3<f64>; 2],
}

impl Noise {
    /// The noise a smoother configuration assumes (no gyro).
    pub fn of(cfg: &kresling::estimation::smoother::SmootherConfig) -> Self {
        Noise {
            actuator: cfg.actuator_sigma,
            imu: cfg.imu_sigmas[0],
            prior: cfg.prior_sigmas,
            gyro_density: 0.0,
            gyro_bias: [Vector3::zeros(); 2],
        }
    }
}

/// A synthetic run.
pub struct Climb {
    pub model: RobotModel,
    pub samples: Vec<GraphSample>,
    pub truth: Vec<(Isometry3<f64>, Isometry3<f64>)>,
    pub prior: Isometry3<f64>,
    pub dt: f64,
}

pub fn model() -> RobotModel {
    RobotModel::load(std::path::Path::new("models/kresling-3.toml")).expect("model")
}

fn gauss(rng: &mut ChaCha8Rng, s: f64) -> f64 {
    Normal::new(0.0, s).expect("sigma").sample(rng)
}

fn gauss3(rng: &mut ChaCha8Rng, s: f64) -> Vector3<f64> {
    Vector3::new(gauss(rng, s), gauss(rng, s), gauss(rng, s))
}

/// `n` samples, cycles of `cycle` samples with random targets, anchors
/// alternating every cycle (bottom first).
pub fn climb(n: usize, cycle: usize, seed: u64, noise: &Noise) -> Climb {
    let model = model();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dt = 0.02;
    let prior = Isometry3::new(Vector3::new(0.0, 0.01, 0.2), Vector3::new(0.0, 0.0, 0.3));
    let mut xi0 = Vector6::zeros();
    for k in 0..6 {
        xi0[k] = gauss(&mut rng, noise.prior[k]);
    }
    let b0 = retract(&prior, &xi0);
    let sections = model.sections.len();
    let mut from: Vec<[f64; 3]> = model.rest();
    let mut to = from.clone();
    let mut anchored = End::Top;
    let mut samples = Vec::with_capacity(n);
    let mut truth: Vec<(Isometry3<f64>, Isometry3<f64>)> = Vec::with_capacity(n);
    for i in 0..n {
        if i % cycle == 0 {
            from = to.clone();
            to = (0..sections)
                .map(|_| {
                    [
                        rng.random_range(0.036..0.054),
                        rng.random_range(0.036..0.054),
                        rng.random_range(0.036..0.054),
                    ]
                })
                .collect();
            anchored = anchored.other();
        }
        let a = ((i % cycle) + 1) as f64 / cycle as f64;
        let cmd: Vec<[f64; 3]> = from
            .iter()
            .zip(&to)
            .map(|(f, t)| {
                [
                    f[0] + a * (t[0] - f[0]),
                    f[1] + a * (t[1] - f[1]),
                    f[2] + a * (t[2] - f[2]),
                ]
            })
            .collect();
        let actual: Vec<[f64; 3]> = cmd
            .iter()
            .map(|l| {
                [
                    l[0] + gauss(&mut rng, noise.actuator),
                    l[1] + gauss(&mut rng, noise.actuator),
                    l[2] + gauss(&mut rng, noise.actuator),
                ]
            })
            .collect();
        let fk = kinematics::tip(&model.sections, &actual).expect("fk");
        let (b, t) = match truth.last() {
            None => (b0, b0 * fk),
            Some(&(pb, pt)) => match anchored {
                End::Bottom => (pb, pb * fk),
                End::Top => (pt * fk.inverse(), pt),
            },
        };
        let imu = |rng: &mut ChaCha8Rng, x: &Isometry3<f64>| -> UnitQuaternion<f64> {
            x.rotation * exp_so3(&gauss3(rng, noise.imu))
        };
        let mut s = GraphSample::new(anchored, cmd);
        s.imu_bottom = Some(imu(&mut rng, &b));
        s.imu_top = Some(imu(&mut rng, &t));
        if noise.gyro_density > 0.0
            && let Some(&(pb, pt)) = truth.last()
        {
            let rate = |rng: &mut ChaCha8Rng,
                        p: &Isometry3<f64>,
                        x: &Isometry3<f64>,
                        bias: &Vector3<f64>| {
                (p.rotation.inverse() * x.rotation).scaled_axis() / dt
                    + bias
                    + gauss3(rng, noise.gyro_density / dt.sqrt())
            };
            s.gyro_bottom = Some(rate(&mut rng, &pb, &b, &noise.gyro_bias[0]));
            s.gyro_top = Some(rate(&mut rng, &pt, &t, &noise.gyro_bias[1]));
        }
        samples.push(s);
        truth.push((b, t));
    }
    Climb {
        model,
        samples,
        truth,
        prior,
        dt,
    }
}

/// Plain dead reckoning from the commanded lengths (the `model_only`
/// baseline): `B(0)` = the prior, then the anchored disk stays and the free
/// one follows `FK(u_cmd)`.
pub fn dead_reckoning(c: &Climb) -> Vec<(Isometry3<f64>, Isometry3<f64>)> {
    let mut out: Vec<(Isometry3<f64>, Isometry3<f64>)> = Vec::with_capacity(c.samples.len());
    for s in &c.samples {
        let fk = kinematics::tip(&c.model.sections, &s.tendons).expect("fk");
        let next = match out.last() {
            None => (c.prior, c.prior * fk),
            Some(&(b, t)) => match s.anchored {
                End::Bottom => (b, b * fk),
                End::Top => (t * fk.inverse(), t),
            },
        };
        out.push(next);
    }
    out
}
