//! Scoring estimates against the truth.
//!
//! Per sample: position error `|p̂ − p|` (m), orientation error the
//! geodesic angle `|Log(R̂ᵀR)|`, and with a covariance the 6-dof NEES
//! `ξᵀ P⁻¹ ξ` with `ξ = local(est, truth)` ([`crate::geometry::lie::local`]: the
//! right perturbation that carries the estimate to the truth, the tangent
//! the covariances are in). A consistent estimator has NEES ~ χ²₆: mean 6,
//! and 95 % of samples inside the two-sided bounds
//! `[χ²₆(0.025), χ²₆(0.975)] = [1.2373, 14.4494]`
//! (Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to
//! Tracking and Navigation*, 2001, §5.4).
//!
//! One exception: while the bottom disk is still anchored at the initial
//! pose, which the estimators are given, its error can be exactly zero (the
//! ESKF holds it there), and a NEES of 0 is then correct rather than a sign
//! of an over-wide covariance. Those samples are tested one-sided
//! (`NEES ≤ 14.4494`: an over-narrow covariance still fails); without it
//! the ESKF's bottom-disk fraction on `estimate-free` was 0.49, all of the
//! misses in that phase (docs/smoother-diagnosis.md).

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Vector6};
use serde::Serialize;

use super::track::{Estimate, Track};
use crate::geometry::lie;

/// Lower two-sided 95 % bound of χ² with 6 degrees of freedom.
pub const CHI2_6_LO: f64 = 1.237_344;
/// Upper two-sided 95 % bound of χ² with 6 degrees of freedom.
pub const CHI2_6_HI: f64 = 14.449_375;

/// Errors of one estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleError {
    /// Position error (m).
    pub position: f64,
    /// Geodesic orientation error (rad).
    pub rotation: f64,
    /// NEES, when the estimate has a positive-definite covariance.
    pub nees: Option<f64>,
}

/// Errors of one estimate against the truth.
pub fn error(e: &Estimate, truth: &Isometry3<f64>) -> SampleError {
    let xi: Vector6<f64> = lie::local(&e.pose, truth);
    let nees = e
        .cov
        .and_then(|p| p.cholesky())
        .map(|c| xi.dot(&c.solve(&xi)));
    SampleError {
        position: (e.pose.translation.vector - truth.translation.vector).norm(),
        rotation: lie::angle_between(&e.pose.rotation, &truth.rotation),
        nees,
    }
}

/// Scores of one estimator on one run (keys are a stable contract).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// RMSE of the top disk's position (m).
    pub rmse_position: f64,
    /// The same in % of the robot's rest length.
    pub rmse_position_pct: f64,
    /// RMSE of the top disk's orientation (geodesic angle, degrees).
    pub rmse_orientation_deg: f64,
    /// Largest position error (m).
    pub max_position: f64,
    /// Largest orientation error (degrees).
    pub max_orientation_deg: f64,
    /// Position error at the last sample (m).
    pub final_position: f64,
    /// Orientation error at the last sample (degrees).
    pub final_orientation_deg: f64,
    /// Mean 6-dof NEES of the top disk (estimators with a covariance).
    pub nees_mean: Option<f64>,
    /// Fraction of samples whose NEES is inside the two-sided 95 % bounds.
    pub nees_in_bounds: Option<f64>,
    /// The same fraction for the bottom disk, except that while it is still
    /// anchored at the known initial pose only the upper bound is tested:
    /// an estimator that is given that pose has zero error there, and a
    /// zero NEES is then right, not a sign of an over-wide covariance.
    pub bottom_nees_in_bounds: Option<f64>,
    /// RMSE of the bottom disk's position (m).
    pub bottom_rmse_position: f64,
    /// RMSE of the bottom disk's orientation (degrees).
    pub bottom_rmse_orientation_deg: f64,
    /// IMU samples skipped (lost or NaN; predict only).
    pub imu_skipped: usize,
    /// Samples scored.
    pub samples: usize,
}

struct Disk {
    rmse_p: f64,
    rmse_r: f64,
    max_p: f64,
    max_r: f64,
    last: SampleError,
    nees_mean: Option<f64>,
    in_bounds: Option<f64>,
}

/// Scores of one disk; its first `known` samples are at a pose the
/// estimators are given exactly (the bottom disk anchored at the known
/// initial pose), where only the upper NEES bound is tested (module docs).
fn disk(est: &[Estimate], truth: &[Isometry3<f64>], known: usize) -> Disk {
    let errs: Vec<SampleError> = est.iter().zip(truth).map(|(e, t)| error(e, t)).collect();
    let n = errs.len().max(1) as f64;
    let nees: Vec<f64> = errs.iter().filter_map(|e| e.nees).collect();
    let has = !nees.is_empty() && nees.len() == errs.len();
    Disk {
        rmse_p: (errs.iter().map(|e| e.position.powi(2)).sum::<f64>() / n).sqrt(),
        rmse_r: (errs.iter().map(|e| e.rotation.powi(2)).sum::<f64>() / n).sqrt(),
        max_p: errs.iter().map(|e| e.position).fold(0.0, f64::max),
        max_r: errs.iter().map(|e| e.rotation).fold(0.0, f64::max),
        last: errs.last().copied().unwrap_or(SampleError {
            position: 0.0,
            rotation: 0.0,
            nees: None,
        }),
        nees_mean: has.then(|| nees.iter().sum::<f64>() / nees.len() as f64),
        in_bounds: has.then(|| {
            nees.iter()
                .enumerate()
                .filter(|(i, x)| {
                    let lo = if *i < known { 0.0 } else { CHI2_6_LO };
                    (lo..=CHI2_6_HI).contains(*x)
                })
                .count() as f64
                / nees.len() as f64
        }),
    }
}

/// Score a track against the true poses (`robot_length` for the %);
/// `bottom_known`: the leading samples with the bottom disk still anchored
/// at the known initial pose.
pub fn score(
    track: &Track,
    bottom: &[Isometry3<f64>],
    top: &[Isometry3<f64>],
    robot_length: f64,
    bottom_known: usize,
) -> Metrics {
    let t = disk(&track.top, top, 0);
    let b = disk(&track.bottom, bottom, bottom_known);
    Metrics {
        rmse_position: t.rmse_p,
        rmse_position_pct: 100.0 * t.rmse_p / robot_length,
        rmse_orientation_deg: t.rmse_r.to_degrees(),
        max_position: t.max_p,
        max_orientation_deg: t.max_r.to_degrees(),
        final_position: t.last.position,
        final_orientation_deg: t.last.rotation.to_degrees(),
        nees_mean: t.nees_mean,
        nees_in_bounds: t.in_bounds,
        bottom_nees_in_bounds: b.in_bounds,
        bottom_rmse_position: b.rmse_p,
        bottom_rmse_orientation_deg: b.rmse_r.to_degrees(),
        imu_skipped: track.skipped,
        samples: track.top.len(),
    }
}

/// Mean and sample standard deviation of every numeric metric over runs:
/// `{key: mean, key_std: std}` (keys of `null` values are left out when no
/// run has a value).
pub fn aggregate(runs: &[&Metrics]) -> serde_json::Map<String, serde_json::Value> {
    let vals: Vec<serde_json::Value> = runs
        .iter()
        .map(|m| serde_json::to_value(m).expect("metrics serialise"))
        .collect();
    let mut keys: Vec<String> = Vec::new();
    if let Some(serde_json::Value::Object(o)) = vals.first() {
        keys.extend(o.keys().cloned());
    }
    let mut out = serde_json::Map::new();
    for key in keys {
        let xs: Vec<f64> = vals.iter().filter_map(|v| v[&key].as_f64()).collect();
        if xs.is_empty() {
            out.insert(key, serde_json::Value::Null);
            continue;
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let std = if xs.len() > 1 {
            (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        out.insert(key.clone(), mean.into());
        out.insert(format!("{key}_std"), std.into());
    }
    out
}

/// `aggregate` for every estimator of several runs' metric tables.
pub fn aggregate_all(
    runs: &[&BTreeMap<String, Metrics>],
) -> BTreeMap<String, serde_json::Map<String, serde_json::Value>> {
    let mut out = BTreeMap::new();
    if let Some(first) = runs.first() {
        for name in first.keys() {
            let list: Vec<&Metrics> = runs.iter().filter_map(|r| r.get(name)).collect();
            out.insert(name.clone(), aggregate(&list));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix6, Translation3, UnitQuaternion};

    /// A disk at the identity with covariance `σ² I`, estimated with an
    /// error of `e` m along x at every sample.
    fn track(n: usize, e: f64, sigma: f64) -> (Vec<Estimate>, Vec<Isometry3<f64>>) {
        let est = Estimate {
            pose: Isometry3::from_parts(Translation3::new(e, 0.0, 0.0), UnitQuaternion::identity()),
            cov: Some(Matrix6::identity() * sigma * sigma),
        };
        (vec![est; n], vec![Isometry3::identity(); n])
    }

    #[test]
    fn known_samples_are_tested_one_sided_only() {
        // zero error: NEES 0, below the two-sided bound but allowed while known
        let (est, truth) = track(10, 0.0, 1e-3);
        assert_eq!(disk(&est, &truth, 0).in_bounds, Some(0.0));
        assert_eq!(disk(&est, &truth, 4).in_bounds, Some(0.4));
        assert_eq!(disk(&est, &truth, 10).in_bounds, Some(1.0));
        // an over-narrow covariance fails whether known or not: NEES 100
        let (est, truth) = track(10, 1e-2, 1e-3);
        assert_eq!(disk(&est, &truth, 10).in_bounds, Some(0.0));
        // a consistent error (NEES 4) passes both tests
        let (est, truth) = track(10, 2e-3, 1e-3);
        assert_eq!(disk(&est, &truth, 0).in_bounds, Some(1.0));
        assert_eq!(disk(&est, &truth, 10).in_bounds, Some(1.0));
    }
}
