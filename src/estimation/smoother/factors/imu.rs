//! IMU orientation factors: `r = Log(R_Zᵀ R)` (GTSAM
//! `PoseRotationPrior<Pose3>`, `∂r/∂φ = J_r⁻¹(r)`, `∂r/∂ρ = 0`) and the
//! AHRS orientation with a world-frame bias, `r = Log(Exp(b) R R_Zᵀ)`
//! (`∂r/∂φ = J_r⁻¹(r) R_Z`, `∂r/∂b = J_r⁻¹(r) R_Z Rᵀ J_r(b)`; see the
//! derivation in [`super`]).

use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3, Vector6};

use super::jacobians::{Jacobians, pad3, pad33};
use crate::estimation::smoother::variables::{BiasKey, Key, PoseKey, Values};
use crate::geometry::lie::{exp_so3, jr_inv_so3, jr_so3, log_so3};

/// IMU orientation: `r = Log(R_Zᵀ R)`; returns `(r, ∂r/∂φ)` (`∂r/∂ρ = 0`).
pub fn rotation(x: &Isometry3<f64>, z: &UnitQuaternion<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let r = log_so3(&(z.inverse() * x.rotation));
    (r, jr_inv_so3(&r))
}

/// AHRS with bias: `r = Log(Exp(b) R R_Zᵀ)`; returns `(r, ∂r/∂φ, ∂r/∂b)`
/// (`∂r/∂ρ = 0`).
pub fn ahrs_rotation(
    x: &Isometry3<f64>,
    bias: &Vector3<f64>,
    z: &UnitQuaternion<f64>,
) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let rel = x.rotation * z.inverse();
    let r = log_so3(&(exp_so3(bias) * rel));
    let jri = jr_inv_so3(&r);
    let rz = z.to_rotation_matrix().into_inner();
    let rel_t = rel.inverse().to_rotation_matrix().into_inner();
    (r, jri * rz, jri * rel_t * jr_so3(bias))
}

/// [`rotation`] of `key` at `values`: the residual, its block into `jac`.
pub(super) fn rotation_into(
    values: &Values,
    key: &PoseKey,
    measured: &UnitQuaternion<f64>,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let (r, j) = rotation(values.pose(key)?, measured);
    jac.set(0, Key::Pose(*key), pad33(&j));
    Some(pad3(&r))
}

/// [`ahrs_rotation`] of `key` and `bias` at `values`: the residual, its
/// blocks into `jac`.
pub(super) fn ahrs_rotation_into(
    values: &Values,
    key: &PoseKey,
    bias: &BiasKey,
    measured: &UnitQuaternion<f64>,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let (r, jp, jb) = ahrs_rotation(values.pose(key)?, values.bias(bias)?, measured);
    jac.set(0, Key::Pose(*key), pad33(&jp));
    jac.set(1, Key::Bias(*bias), pad33(&jb));
    Some(pad3(&r))
}
