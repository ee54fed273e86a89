//! The PCC coupling with calibration variables: `r = Log(FK_c(u + w)⁻¹
//! B⁻¹ T)`, where `FK_c` is the forward kinematics of the sections with
//! calibration `C_k(i) = [δr, δs, δL]` applied (`r = r₀(1 + δr)`,
//! `length_scale = k₀(1 + δs)`, `L = L₀ + δL`,
//! [`crate::estimation::model::calibrated`]) and `w` the tendon walks
//! when the graph has them (a GTSAM `CustomFactor`). The calibration
//! variables' own priors and steps are vector factors
//! ([`super::vector`]).
//!
//! Jacobians, with `Z = FK_c(u + w)` and the body-frame Jacobians of
//! [`crate::estimation::model::relative_jacobians`]
//! (`FK_c(u + w + δ) ≈ Z Exp(J_u δ)`, `FK_{c+δc} ≈ Z Exp(J_c δc)`):
//! `∂r/∂w = −J_l⁻¹(r) J_u` and `∂r/∂c = −J_l⁻¹(r) J_c` (the walk
//! coupling's rule, [`super::walk`]); the pose blocks are a between
//! factor's.

use nalgebra::{Isometry3, Matrix6, SMatrix, Vector3, Vector6};

use super::jacobians::Jacobians;
use super::pose::between_pose;
use super::walk::walks_at;
use crate::config::model::SectionModel;
use crate::estimation::model::{Calib, TangentJac, calibrated, relative_jacobians};
use crate::estimation::smoother::se3;
use crate::estimation::smoother::variables::{CalibKey, Key, PoseKey, Values, WalkKey};
use crate::locomotion::gait::End;

/// `(r, ∂r/∂ξ_B, ∂r/∂ξ_T, ∂r/∂w per section, ∂r/∂c per section)` of
/// [`calibrated_coupling`].
pub struct CalibCouplingLin {
    /// The residual.
    pub r: Vector6<f64>,
    /// `∂r/∂ξ_B`.
    pub jb: Matrix6<f64>,
    /// `∂r/∂ξ_T`.
    pub jt: Matrix6<f64>,
    /// `∂r/∂w_k` (6 × 3 per section).
    pub jw: Vec<SMatrix<f64, 6, 3>>,
    /// `∂r/∂c_k` (6 × 3 per section).
    pub jc: Vec<SMatrix<f64, 6, 3>>,
}

/// Calibrated coupling (module docs) of `B = b`, `T = t` with commanded
/// lengths `u`, walks `w` (empty: none) and calibrations `c` (one per
/// section); `None` when the counts disagree or the model is not finite
/// there.
pub fn calibrated_coupling(
    b: &Isometry3<f64>,
    t: &Isometry3<f64>,
    sections: &[SectionModel],
    u: &[[f64; 3]],
    w: &[Vector3<f64>],
    c: &[Vector3<f64>],
) -> Option<CalibCouplingLin> {
    let n = sections.len();
    if u.len() != n || c.len() != n || !(w.is_empty() || w.len() == n) {
        return None;
    }
    let lengths: Vec<[f64; 3]> = (0..n)
        .map(|k| {
            let d = w.get(k).copied().unwrap_or_else(Vector3::zeros);
            [u[k][0] + d.x, u[k][1] + d.y, u[k][2] + d.z]
        })
        .collect();
    let calib: Vec<Calib> = c.iter().map(|v| [v.x, v.y, v.z]).collect();
    let mut cal = Vec::with_capacity(n);
    calibrated(sections, &calib, &mut cal);
    let mut ju = TangentJac::zeros(3 * n);
    let mut jp = TangentJac::zeros(3 * n);
    let z = relative_jacobians(&cal, End::Bottom, &lengths, &calib, &mut ju, Some(&mut jp));
    let finite = |m: &TangentJac| m.iter().all(|v| v.is_finite());
    if !(finite(&ju) && finite(&jp) && z.translation.vector.iter().all(|v| v.is_finite())) {
        return None;
    }
    let (r, jb, jt) = between_pose(b, t, &z);
    let jl_inv = se3::jr_inv(&(-r));
    let block = |m: &TangentJac, k: usize| -> SMatrix<f64, 6, 3> {
        -jl_inv * m.fixed_view::<6, 3>(0, 3 * k)
    };
    let jw = if w.is_empty() {
        Vec::new()
    } else {
        (0..n).map(|k| block(&ju, k)).collect()
    };
    let jc = (0..n).map(|k| block(&jp, k)).collect();
    Some(CalibCouplingLin { r, jb, jt, jw, jc })
}

/// The calibrations `C_0(i) … C_{n−1}(i)` of sample `i` (`None` when one
/// is missing).
pub(super) fn calibs_at(values: &Values, i: usize, n: usize) -> Option<Vec<Vector3<f64>>> {
    (0..n)
        .map(|section| values.calib(&CalibKey { section, sample: i }).copied())
        .collect()
}

/// [`calibrated_coupling`] of `B = from`, `T = to` and the walks (when
/// `walk`) and calibrations of their sample at `values`.
pub(super) fn calibrated_coupling_at(
    values: &Values,
    from: &PoseKey,
    to: &PoseKey,
    sections: &[SectionModel],
    tendons: &[[f64; 3]],
    walk: bool,
) -> Option<CalibCouplingLin> {
    let (n, i) = (sections.len(), from.sample);
    let w = if walk {
        walks_at(values, i, n)?
    } else {
        Vec::new()
    };
    let c = calibs_at(values, i, n)?;
    calibrated_coupling(
        values.pose(from)?,
        values.pose(to)?,
        sections,
        tendons,
        &w,
        &c,
    )
}

/// [`calibrated_coupling_at`] with its blocks into `jac` (poses, then a
/// walk per section when `walk`, then a calibration per section).
pub(super) fn calibrated_coupling_into(
    values: &Values,
    from: &PoseKey,
    to: &PoseKey,
    sections: &[SectionModel],
    tendons: &[[f64; 3]],
    walk: bool,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let lin = calibrated_coupling_at(values, from, to, sections, tendons, walk)?;
    jac.set(0, Key::Pose(*from), lin.jb);
    jac.set(1, Key::Pose(*to), lin.jt);
    let widen = |j: &SMatrix<f64, 6, 3>| {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<6, 3>(0, 0).copy_from(j);
        m
    };
    let sample = from.sample;
    for (section, j) in lin.jw.iter().enumerate() {
        jac.set(
            2 + section,
            Key::Walk(WalkKey { section, sample }),
            widen(j),
        );
    }
    let o = 2 + lin.jw.len();
    for (section, j) in lin.jc.iter().enumerate() {
        jac.set(
            o + section,
            Key::Calib(CalibKey { section, sample }),
            widen(j),
        );
    }
    Some(lin.r)
}
