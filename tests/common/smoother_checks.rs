//! Checks shared by the smoother tests: noise of a synthetic climb, tight
//! solver options, errors between values, RMSE and NEES against the truth.
#![allow(dead_code)]

use kresling::estimation::smoother::{FactorGraph, SmootherConfig, Values, build_graph};
use kresling::geometry::lie::{angle_between, local};
use nalgebra::{Isometry3, Matrix6, Vector6};

use super::climb_data::{Climb, Noise};

pub const DEG: f64 = std::f64::consts::PI / 180.0;

pub fn noise(cfg: &SmootherConfig) -> Noise {
    Noise::of(cfg)
}

pub fn tight() -> kresling::estimation::smoother::LmOptions {
    kresling::estimation::smoother::LmOptions {
        relative_tolerance: 0.0,
        absolute_tolerance: 0.0,
        step_tolerance: 1e-14,
        max_iterations: 60,
        ..Default::default()
    }
}

pub fn graph_of(c: &Climb, cfg: &SmootherConfig) -> FactorGraph {
    build_graph(&c.model, &c.samples, c.dt, &c.prior, cfg, None).expect("graph")
}

pub fn max_pose_diff(a: &Values, b: &Values) -> (f64, f64) {
    let mut rot: f64 = 0.0;
    let mut pos: f64 = 0.0;
    for (sa, sb) in a.samples.iter().zip(&b.samples) {
        for (x, y) in [(&sa.bottom, &sb.bottom), (&sa.top, &sb.top)] {
            rot = rot.max(angle_between(&x.rotation, &y.rotation));
            pos = pos.max((x.translation.vector - y.translation.vector).norm());
        }
    }
    (rot, pos)
}

pub struct Score {
    pub rmse_pos: f64,
    pub rmse_rot_deg: f64,
}

pub fn score(
    est: &[(Isometry3<f64>, Isometry3<f64>)],
    truth: &[(Isometry3<f64>, Isometry3<f64>)],
) -> Score {
    let mut sp = 0.0;
    let mut sr = 0.0;
    for (e, t) in est.iter().zip(truth) {
        for (x, y) in [(&e.0, &t.0), (&e.1, &t.1)] {
            sp += (x.translation.vector - y.translation.vector).norm_squared();
            sr += angle_between(&x.rotation, &y.rotation).powi(2);
        }
    }
    let n = 2.0 * est.len() as f64;
    Score {
        rmse_pos: (sp / n).sqrt(),
        rmse_rot_deg: (sr / n).sqrt() / DEG,
    }
}

/// χ²₆ 2.5 % and 97.5 % quantiles.
pub const CHI2_6: (f64, f64) = (1.237347, 14.449375);

pub fn nees(est: &Isometry3<f64>, truth: &Isometry3<f64>, cov: &Matrix6<f64>) -> f64 {
    let e: Vector6<f64> = local(est, truth);
    (e.transpose() * cov.try_inverse().unwrap() * e)[0]
}
