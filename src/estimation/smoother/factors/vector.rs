//! Factors on vector variables (the bias, tendon-walk and calibration
//! variables):
//! priors `r = b − b̄` (a walk's or a calibration's prior is measured 0:
//! `r = w`, `r = c`) and random
//! walks `r = b_i − b_{i−1}` (GTSAM `PriorFactor<Vector3>`,
//! `BetweenFactor<Vector3>` with `Z = 0`); their Jacobians are `±I`.

use nalgebra::{Matrix3, Vector3, Vector6};

use super::jacobians::{Jacobians, pad3, pad33};
use crate::estimation::smoother::variables::{BiasKey, CalibKey, Key, Values, WalkKey};

/// A walk's prior `r = w` at `values`; its block into `jac`.
pub(super) fn prior_walk_into(
    values: &Values,
    key: &WalkKey,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let r = *values.walk(key)?;
    jac.set(0, Key::Walk(*key), pad33(&Matrix3::identity()));
    Some(pad3(&r))
}

/// A walk's step `r = w_to − w_from` at `values`; its blocks into `jac`.
pub(super) fn walk_step_into(
    values: &Values,
    from: &WalkKey,
    to: &WalkKey,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let r = values.walk(to)? - values.walk(from)?;
    jac.set(0, Key::Walk(*from), pad33(&-Matrix3::identity()));
    jac.set(1, Key::Walk(*to), pad33(&Matrix3::identity()));
    Some(pad3(&r))
}

/// A bias prior `r = b − b̄` at `values`; its block into `jac`.
pub(super) fn prior_bias_into(
    values: &Values,
    key: &BiasKey,
    measured: &Vector3<f64>,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let r = values.bias(key)? - measured;
    jac.set(0, Key::Bias(*key), pad33(&Matrix3::identity()));
    Some(pad3(&r))
}

/// A bias random walk `r = b_to − b_from` at `values`; its blocks into
/// `jac`.
pub(super) fn bias_walk_into(
    values: &Values,
    from: &BiasKey,
    to: &BiasKey,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let r = values.bias(to)? - values.bias(from)?;
    jac.set(0, Key::Bias(*from), pad33(&-Matrix3::identity()));
    jac.set(1, Key::Bias(*to), pad33(&Matrix3::identity()));
    Some(pad3(&r))
}

/// A calibration's prior `r = c` (measured 0: the nominal model) at
/// `values`; its block into `jac`.
pub(super) fn prior_calib_into(
    values: &Values,
    key: &CalibKey,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let r = *values.calib(key)?;
    jac.set(0, Key::Calib(*key), pad33(&Matrix3::identity()));
    Some(pad3(&r))
}

/// A calibration's step `r = c_to − c_from` at `values`; its blocks into
/// `jac`.
pub(super) fn calib_step_into(
    values: &Values,
    from: &CalibKey,
    to: &CalibKey,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let r = values.calib(to)? - values.calib(from)?;
    jac.set(0, Key::Calib(*from), pad33(&-Matrix3::identity()));
    jac.set(1, Key::Calib(*to), pad33(&Matrix3::identity()));
    Some(pad3(&r))
}
