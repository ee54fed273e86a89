//! The checks of [`super::FactorGraph::new`]: finite initial values and
//! sample period; per factor, keys inside the layout and sample range and
//! on one sample or two consecutive ones, noise dimension equal to the
//! residual's, a valid robust kernel, a finite measurement (and a pipe for
//! wall factors); a marginal prior of the block size, finite.

use nalgebra::Isometry3;

use super::marginal_prior::MarginalPrior;
use crate::estimation::smoother::error::SmootherError;
use crate::estimation::smoother::factors::{Factor, FactorKind, residual_dim};
use crate::estimation::smoother::variables::{Key, Layout, Values};

/// An [`SmootherError::InvalidInput`].
pub(super) fn bad(
    what: impl Into<String>,
    value: impl std::fmt::Debug,
    rule: &str,
) -> SmootherError {
    SmootherError::InvalidInput {
        what: what.into(),
        value: format!("{value:?}"),
        rule: rule.to_string(),
    }
}

/// Every coordinate of `x` finite.
pub(super) fn iso_finite(x: &Isometry3<f64>) -> bool {
    x.translation.vector.iter().all(|v| v.is_finite())
        && x.rotation.coords.iter().all(|v| v.is_finite())
}

/// At least one sample, `dt` finite and > 0, every initial value finite.
pub(super) fn check_initial(initial: &Values, dt: f64) -> Result<(), SmootherError> {
    if initial.is_empty() {
        return Err(SmootherError::Empty);
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(bad("dt", dt, "must be finite and > 0"));
    }
    for (i, s) in initial.samples.iter().enumerate() {
        if !(iso_finite(&s.bottom)
            && iso_finite(&s.top)
            && s.bias_bottom
                .iter()
                .chain(s.bias_top.iter())
                .all(|v| v.is_finite()))
        {
            return Err(bad(
                format!("initial values of sample {i}"),
                s,
                "must be finite",
            ));
        }
    }
    Ok(())
}

/// Factor `fi` fits `initial` (its keys, noise, kernel and measurement;
/// `has_pipe`: the graph has a pipe for wall factors).
pub(super) fn check_factor(
    fi: usize,
    f: &Factor,
    initial: &Values,
    has_pipe: bool,
) -> Result<(), SmootherError> {
    check_keys(fi, f, initial)?;
    if f.noise.dim() != residual_dim(&f.kind) {
        return Err(bad(
            format!("factor {fi} noise"),
            f.noise.dim(),
            "noise dimension must equal the residual dimension",
        ));
    }
    if !f.robust.is_valid() {
        return Err(bad(
            format!("factor {fi} robust"),
            f.robust,
            "parameter must be finite and > 0",
        ));
    }
    if !measurement_finite(fi, &f.kind, has_pipe)? {
        return Err(bad(
            format!("factor {fi} measurement"),
            &f.kind,
            "must be finite",
        ));
    }
    Ok(())
}

/// Every key of factor `fi` inside `initial`'s sample range and layout, all
/// on one sample or two consecutive ones.
fn check_keys(fi: usize, f: &Factor, initial: &Values) -> Result<(), SmootherError> {
    let n = initial.len();
    let keys = f.keys();
    let lo = keys.iter().map(Key::sample).min().unwrap_or(0);
    let hi = keys.iter().map(Key::sample).max().unwrap_or(0);
    for k in &keys {
        if k.sample() >= n {
            return Err(SmootherError::BadKey {
                factor: fi,
                key: k.to_string(),
                reason: format!("the graph has {n} sample(s)"),
            });
        }
        if initial.layout.offset(k).is_none() {
            return Err(SmootherError::BadKey {
                factor: fi,
                key: k.to_string(),
                reason: match k {
                    Key::Walk(_) => "the graph has no walk variable of that section",
                    Key::Calib(_) => "the graph has no calibration variable of that section",
                    _ => "the graph has no gyro-bias variables",
                }
                .into(),
            });
        }
    }
    if hi - lo > 1 {
        return Err(SmootherError::BadKey {
            factor: fi,
            key: keys
                .iter()
                .map(Key::to_string)
                .collect::<Vec<_>>()
                .join(","),
            reason: "a factor may only join one sample or two consecutive ones".into(),
        });
    }
    Ok(())
}

/// Whether the measurement of factor `fi` is finite; a wall factor without
/// a pipe is an error.
fn measurement_finite(fi: usize, kind: &FactorKind, has_pipe: bool) -> Result<bool, SmootherError> {
    Ok(match kind {
        FactorKind::PriorPose { measured, .. } | FactorKind::BetweenPose { measured, .. } => {
            iso_finite(measured)
        }
        FactorKind::Rotation { measured, .. } | FactorKind::AhrsRotation { measured, .. } => {
            measured.coords.iter().all(|v| v.is_finite())
        }
        FactorKind::Gyro { omega, dt, .. } => {
            omega.iter().all(|v| v.is_finite()) && dt.is_finite() && *dt > 0.0
        }
        FactorKind::PriorBias { measured, .. } => measured.iter().all(|v| v.is_finite()),
        FactorKind::BiasWalk { .. }
        | FactorKind::PriorWalk { .. }
        | FactorKind::WalkStep { .. }
        | FactorKind::PriorCalib { .. }
        | FactorKind::CalibStep { .. } => true,
        FactorKind::WalkCoupling {
            tendons, sections, ..
        }
        | FactorKind::CalibratedCoupling {
            tendons, sections, ..
        } => tendons.len() == sections.len() && tendons.iter().flatten().all(|v| v.is_finite()),
        FactorKind::Wall {
            distance, offset, ..
        } => {
            if !has_pipe {
                return Err(bad(
                    format!("factor {fi}"),
                    "wall",
                    "a wall factor needs a pipe",
                ));
            }
            distance.is_finite() && offset.iter().all(|v| v.is_finite())
        }
    })
}

/// A marginal prior of the block size `layout.dim()`, finite.
pub(super) fn check_marginal(m: &MarginalPrior, layout: Layout) -> Result<(), SmootherError> {
    let d = layout.dim();
    if m.h.nrows() != d || m.h.ncols() != d || m.g.len() != d {
        return Err(bad(
            "marginal prior",
            (m.h.shape(), m.g.len()),
            "must match the block size",
        ));
    }
    if !(m.h.iter().chain(m.g.iter()).all(|v| v.is_finite())
        && iso_finite(&m.lin.bottom)
        && iso_finite(&m.lin.top))
    {
        return Err(bad("marginal prior", "", "must be finite"));
    }
    Ok(())
}
