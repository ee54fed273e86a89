//! Gyro relative-rotation factors: `r = Log(Exp((ω − b)dt)⁻¹ R_{i−1}ᵀ
//! R_i)` over one sample interval (a GTSAM `CustomFactor`), with
//! `∂r/∂φ_{i−1} = −J_r⁻¹(r) R_iᵀ R_{i−1}`, `∂r/∂φ_i = J_r⁻¹(r)`,
//! `∂r/∂b = J_r⁻¹(r) Eᵀ J_r((ω − b)dt) dt` (Forster et al.,
//! "On-manifold preintegration", T-RO 2017, for one step).

use nalgebra::{Isometry3, Matrix3, Vector3, Vector6};

use super::jacobians::{Jacobians, pad3, pad33};
use crate::estimation::smoother::variables::{BiasKey, Key, PoseKey, Values};
use crate::geometry::lie::{exp_so3, jr_inv_so3, jr_so3, log_so3};

/// Gyro: `r = Log(Exp((ω − b)dt)⁻¹ R_iᵀ R_j)`; returns
/// `(r, ∂r/∂φ_i, ∂r/∂φ_j, ∂r/∂b)`.
pub fn gyro(
    xi: &Isometry3<f64>,
    xj: &Isometry3<f64>,
    bias: &Vector3<f64>,
    omega: &Vector3<f64>,
    dt: f64,
) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let theta = (omega - bias) * dt;
    let delta = xi.rotation.inverse() * xj.rotation;
    let e = exp_so3(&theta).inverse() * delta;
    let r = log_so3(&e);
    let jri = jr_inv_so3(&r);
    let delta_t = delta.inverse().to_rotation_matrix().into_inner();
    let e_t = e.inverse().to_rotation_matrix().into_inner();
    (r, -jri * delta_t, jri, jri * e_t * jr_so3(&theta) * dt)
}

/// [`gyro`] of `from`, `to` and `bias` at `values`: the residual, its
/// blocks into `jac`.
pub(super) fn gyro_into(
    values: &Values,
    (from, to, bias): (&PoseKey, &PoseKey, &BiasKey),
    omega: &Vector3<f64>,
    dt: f64,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let (r, ji, jj, jb) = gyro(
        values.pose(from)?,
        values.pose(to)?,
        values.bias(bias)?,
        omega,
        dt,
    );
    jac.set(0, Key::Pose(*from), pad33(&ji));
    jac.set(1, Key::Pose(*to), pad33(&jj));
    jac.set(2, Key::Bias(*bias), pad33(&jb));
    Some(pad3(&r))
}
