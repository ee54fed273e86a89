//! Pose priors and pose–pose between factors (the PCC coupling with a
//! fixed measurement, the anchor): `r = Log(Z⁻¹ X)`, `r = Log(Z⁻¹ X_i⁻¹
//! X_j)` (GTSAM `PriorFactorPose3`, `BetweenFactorPose3`), with
//! `∂r/∂ξ_j = J_r⁻¹(r)`, `∂r/∂ξ_i = −J_r⁻¹(r) Ad(X_j⁻¹ X_i)`.

use nalgebra::{Isometry3, Matrix6, Vector6};

use super::jacobians::Jacobians;
use crate::estimation::smoother::se3;
use crate::estimation::smoother::variables::{Key, PoseKey, Values};

/// Pose prior: `r = Log(Z⁻¹ X)`, `∂r/∂ξ = J_r⁻¹(r)`.
pub fn prior_pose(x: &Isometry3<f64>, z: &Isometry3<f64>) -> (Vector6<f64>, Matrix6<f64>) {
    let r = se3::log(&(z.inverse() * x));
    (r, se3::jr_inv(&r))
}

/// Between: `r = Log(Z⁻¹ X_i⁻¹ X_j)`; returns `(r, ∂r/∂ξ_i, ∂r/∂ξ_j)`.
pub fn between_pose(
    xi: &Isometry3<f64>,
    xj: &Isometry3<f64>,
    z: &Isometry3<f64>,
) -> (Vector6<f64>, Matrix6<f64>, Matrix6<f64>) {
    let rel = xi.inverse() * xj;
    let r = se3::log(&(z.inverse() * rel));
    let jj = se3::jr_inv(&r);
    let ji = -jj * se3::adjoint(&rel.inverse());
    (r, ji, jj)
}

/// [`prior_pose`] of `key` at `values`: the residual, its block into `jac`.
pub(super) fn prior_pose_into(
    values: &Values,
    key: &PoseKey,
    measured: &Isometry3<f64>,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let (r, j) = prior_pose(values.pose(key)?, measured);
    jac.set(0, Key::Pose(*key), j);
    Some(r)
}

/// [`between_pose`] of `from`, `to` at `values`: the residual, its blocks
/// into `jac`.
pub(super) fn between_pose_into(
    values: &Values,
    from: &PoseKey,
    to: &PoseKey,
    measured: &Isometry3<f64>,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let (r, ji, jj) = between_pose(values.pose(from)?, values.pose(to)?, measured);
    jac.set(0, Key::Pose(*from), ji);
    jac.set(1, Key::Pose(*to), jj);
    Some(r)
}
