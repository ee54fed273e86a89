//! Reading the factors back ([`factor_from`]): one step per factor type,
//! each checking its keys (number and kind) and measurement.

use nalgebra::Vector3;

use super::convert::{noise_from, pose_from, quat, robust_from};
use super::schema::{FactorJson, GyroJson, PoseJson, QuatJson, WalkCouplingJson, WallJson};
use crate::estimation::smoother::error::SmootherError;
use crate::estimation::smoother::factors::{BetweenRole, Factor, FactorKind};
use crate::estimation::smoother::variables::{BiasKey, CalibKey, Key, PoseKey, WalkKey};

pub(super) fn parse_key(s: &str, what: &str) -> Result<Key, SmootherError> {
    Key::parse(s).ok_or_else(|| SmootherError::Json(format!("{what}: bad key {s:?}")))
}

fn pose_key(s: &str, what: &str) -> Result<PoseKey, SmootherError> {
    match parse_key(s, what)? {
        Key::Pose(k) => Ok(k),
        _ => Err(SmootherError::Json(format!(
            "{what}: {s} is not a pose key"
        ))),
    }
}

fn bias_key(s: &str, what: &str) -> Result<BiasKey, SmootherError> {
    match parse_key(s, what)? {
        Key::Bias(k) => Ok(k),
        _ => Err(SmootherError::Json(format!(
            "{what}: {s} is not a bias key"
        ))),
    }
}

fn walk_key(s: &str, what: &str) -> Result<WalkKey, SmootherError> {
    match parse_key(s, what)? {
        Key::Walk(k) => Ok(k),
        _ => Err(SmootherError::Json(format!(
            "{what}: {s} is not a walk key"
        ))),
    }
}

fn calib_key(s: &str, what: &str) -> Result<CalibKey, SmootherError> {
    match parse_key(s, what)? {
        Key::Calib(k) => Ok(k),
        _ => Err(SmootherError::Json(format!(
            "{what}: {s} is not a calibration key"
        ))),
    }
}

fn arity(keys: &[String], n: usize, what: &str) -> Result<(), SmootherError> {
    if keys.len() == n {
        Ok(())
    } else {
        Err(SmootherError::Json(format!(
            "{what}: expected {n} key(s), got {}",
            keys.len()
        )))
    }
}

/// Factor `i` of the document.
pub(super) fn factor_from(f: &FactorJson, i: usize) -> Result<Factor, SmootherError> {
    let what = format!("factor {i}");
    let w = what.as_str();
    let (kind, noise, robust) = match f {
        FactorJson::PriorFactorPose3 {
            keys,
            measurement,
            noise,
            robust,
        } => (prior_pose_from(keys, measurement, w)?, noise, robust),
        FactorJson::BetweenFactorPose3 {
            role,
            keys,
            measurement,
            noise,
            robust,
        } => (
            between_pose_from(role, keys, measurement, w)?,
            noise,
            robust,
        ),
        FactorJson::PoseRotationPrior {
            keys,
            measurement,
            noise,
            robust,
            ..
        } => (rotation_from(keys, measurement, w)?, noise, robust),
        FactorJson::AhrsRotationFactor {
            keys,
            measurement,
            noise,
            robust,
        } => (ahrs_rotation_from(keys, measurement, w)?, noise, robust),
        FactorJson::GyroRotationFactor {
            keys,
            measurement,
            noise,
            robust,
        } => (gyro_from(keys, measurement, w)?, noise, robust),
        FactorJson::PriorFactorVector3 {
            keys,
            measurement,
            noise,
            robust,
        } => (prior_vector_from(keys, measurement, w)?, noise, robust),
        FactorJson::BetweenFactorVector3 {
            keys,
            measurement,
            noise,
            robust,
        } => (between_vector_from(keys, measurement, w)?, noise, robust),
        FactorJson::WalkCouplingFactor {
            keys,
            measurement,
            noise,
            robust,
        } => (walk_coupling_from(keys, measurement, w)?, noise, robust),
        FactorJson::CalibratedCouplingFactor {
            keys,
            measurement,
            noise,
            robust,
        } => (
            calibrated_coupling_from(keys, measurement, w)?,
            noise,
            robust,
        ),
        FactorJson::WallDistanceFactor {
            keys,
            measurement,
            noise,
            robust,
        } => (wall_from(keys, measurement, w)?, noise, robust),
    };
    Ok(Factor {
        kind,
        noise: noise_from(noise, w)?,
        robust: robust_from(robust),
    })
}

/// `PriorFactorPose3`: one pose key.
fn prior_pose_from(
    keys: &[String],
    measurement: &PoseJson,
    w: &str,
) -> Result<FactorKind, SmootherError> {
    arity(keys, 1, w)?;
    Ok(FactorKind::PriorPose {
        key: pose_key(&keys[0], w)?,
        measured: pose_from(measurement, w)?,
    })
}

/// `BetweenFactorPose3`: two pose keys and a known role.
fn between_pose_from(
    role: &str,
    keys: &[String],
    measurement: &PoseJson,
    w: &str,
) -> Result<FactorKind, SmootherError> {
    arity(keys, 2, w)?;
    let role = match role {
        "pcc_coupling" => BetweenRole::Coupling,
        "anchor" => BetweenRole::Anchor,
        other => return Err(SmootherError::Json(format!("{w}: unknown role {other:?}"))),
    };
    Ok(FactorKind::BetweenPose {
        role,
        from: pose_key(&keys[0], w)?,
        to: pose_key(&keys[1], w)?,
        measured: pose_from(measurement, w)?,
    })
}

/// `PoseRotationPrior`: one pose key (its `"gtsam"` stand-in is not read).
fn rotation_from(
    keys: &[String],
    measurement: &QuatJson,
    w: &str,
) -> Result<FactorKind, SmootherError> {
    arity(keys, 1, w)?;
    Ok(FactorKind::Rotation {
        key: pose_key(&keys[0], w)?,
        measured: quat(measurement.quaternion, w)?,
    })
}

/// `AhrsRotationFactor`: a pose key and a bias key.
fn ahrs_rotation_from(
    keys: &[String],
    measurement: &QuatJson,
    w: &str,
) -> Result<FactorKind, SmootherError> {
    arity(keys, 2, w)?;
    Ok(FactorKind::AhrsRotation {
        key: pose_key(&keys[0], w)?,
        bias: bias_key(&keys[1], w)?,
        measured: quat(measurement.quaternion, w)?,
    })
}

/// `GyroRotationFactor`: two pose keys and a bias key.
fn gyro_from(
    keys: &[String],
    measurement: &GyroJson,
    w: &str,
) -> Result<FactorKind, SmootherError> {
    arity(keys, 3, w)?;
    Ok(FactorKind::Gyro {
        from: pose_key(&keys[0], w)?,
        to: pose_key(&keys[1], w)?,
        bias: bias_key(&keys[2], w)?,
        omega: Vector3::from(measurement.omega),
        dt: measurement.dt,
    })
}

/// `PriorFactorVector3`: a walk's zero prior or a bias prior.
fn prior_vector_from(
    keys: &[String],
    measurement: &[f64; 3],
    w: &str,
) -> Result<FactorKind, SmootherError> {
    arity(keys, 1, w)?;
    Ok(match parse_key(&keys[0], w)? {
        Key::Walk(key) if measurement.iter().all(|v| *v == 0.0) => FactorKind::PriorWalk { key },
        Key::Calib(key) if measurement.iter().all(|v| *v == 0.0) => FactorKind::PriorCalib { key },
        Key::Walk(_) | Key::Calib(_) => {
            return Err(SmootherError::Json(format!(
                "{w}: a walk or calibration prior has a zero measurement"
            )));
        }
        _ => FactorKind::PriorBias {
            key: bias_key(&keys[0], w)?,
            measured: Vector3::from(*measurement),
        },
    })
}

/// `BetweenFactorVector3` (measured zero): a walk step or a bias random
/// walk.
fn between_vector_from(
    keys: &[String],
    measurement: &[f64; 3],
    w: &str,
) -> Result<FactorKind, SmootherError> {
    arity(keys, 2, w)?;
    if measurement.iter().any(|v| *v != 0.0) {
        return Err(SmootherError::Json(format!(
            "{w}: a bias random walk has a zero measurement"
        )));
    }
    Ok(match parse_key(&keys[0], w)? {
        Key::Walk(from) => FactorKind::WalkStep {
            from,
            to: walk_key(&keys[1], w)?,
        },
        Key::Calib(from) => FactorKind::CalibStep {
            from,
            to: calib_key(&keys[1], w)?,
        },
        _ => FactorKind::BiasWalk {
            from: bias_key(&keys[0], w)?,
            to: bias_key(&keys[1], w)?,
        },
    })
}

/// `WalkCouplingFactor`: two pose keys, then the walk of each section at
/// the bottom pose's sample, in section order.
fn walk_coupling_from(
    keys: &[String],
    measurement: &WalkCouplingJson,
    w: &str,
) -> Result<FactorKind, SmootherError> {
    let n = measurement.sections.len();
    arity(keys, 2 + n, w)?;
    if n == 0 || measurement.tendons.len() != n {
        return Err(SmootherError::Json(format!(
            "{w}: a walk coupling needs one tendon triple per section"
        )));
    }
    let from = pose_key(&keys[0], w)?;
    for (k, ks) in keys[2..].iter().enumerate() {
        let wk = walk_key(ks, w)?;
        if wk.section != k || wk.sample != from.sample {
            return Err(SmootherError::Json(format!(
                "{w}: walk key {ks} must be section {k} at sample {}",
                from.sample
            )));
        }
    }
    Ok(FactorKind::WalkCoupling {
        from,
        to: pose_key(&keys[1], w)?,
        sections: std::sync::Arc::new(measurement.sections.clone()),
        tendons: measurement.tendons.clone(),
    })
}

/// `CalibratedCouplingFactor`: two pose keys, then (with walks) the walk
/// of each section, then the calibration of each section, all at the
/// bottom pose's sample, in section order.
fn calibrated_coupling_from(
    keys: &[String],
    measurement: &WalkCouplingJson,
    w: &str,
) -> Result<FactorKind, SmootherError> {
    let n = measurement.sections.len();
    if n == 0 || measurement.tendons.len() != n {
        return Err(SmootherError::Json(format!(
            "{w}: a calibrated coupling needs one tendon triple per section"
        )));
    }
    let walk = keys.len() == 2 + 2 * n;
    if !walk {
        arity(keys, 2 + n, w)?;
    }
    let from = pose_key(&keys[0], w)?;
    let sample = from.sample;
    let extra = &keys[2..];
    let (walks, calibs) = extra.split_at(if walk { n } else { 0 });
    for (k, ks) in walks.iter().enumerate() {
        let wk = walk_key(ks, w)?;
        if wk.section != k || wk.sample != sample {
            return Err(SmootherError::Json(format!(
                "{w}: walk key {ks} must be section {k} at sample {sample}"
            )));
        }
    }
    for (k, ks) in calibs.iter().enumerate() {
        let ck = calib_key(ks, w)?;
        if ck.section != k || ck.sample != sample {
            return Err(SmootherError::Json(format!(
                "{w}: calibration key {ks} must be section {k} at sample {sample}"
            )));
        }
    }
    Ok(FactorKind::CalibratedCoupling {
        from,
        to: pose_key(&keys[1], w)?,
        sections: std::sync::Arc::new(measurement.sections.clone()),
        tendons: measurement.tendons.clone(),
        walk,
    })
}

/// `WallDistanceFactor`: one pose key.
fn wall_from(
    keys: &[String],
    measurement: &WallJson,
    w: &str,
) -> Result<FactorKind, SmootherError> {
    arity(keys, 1, w)?;
    Ok(FactorKind::Wall {
        key: pose_key(&keys[0], w)?,
        offset: nalgebra::Vector3::from(measurement.offset),
        distance: measurement.distance,
    })
}
