//! The PCC model seen from the anchored disk, with its Jacobians.
//!
//! The estimators track `X`, the pose of the free disk in the anchored
//! disk's frame: `g(u) = FK(u)` with the bottom anchored, `g(u) = FK(u)⁻¹`
//! with the top anchored ([`crate::locomotion::gait`]). Jacobians are body-frame (right
//! perturbations `X ⊕ ξ`, tangent `ξ = [φ; ρ]`, [`crate::geometry::lie`]):
//!
//! * tendons: `J = [R_tipᵀ J_ω; R_tipᵀ J_v]` from
//!   [`kinematics::tip_jacobian`] (bottom anchored), and
//!   `lie::inverse_jac(FK) · J` for the inverse (top anchored);
//! * calibration ([`Calib`], per section `[δr, δs, δL]` with
//!   `r = r₀(1 + δr)`, `length_scale = k₀(1 + δs)`, `L = L₀ + δL`):
//!   `∂/∂δL` translates everything after section k's arc along its end
//!   tangent; `∂/∂δs` along the arc's end position `p_arc/(1 + δs)` in the
//!   section base frame (the arc end is linear in s at fixed θ, φ);
//!   `∂/∂δr` is the tendon direction `δl_j = −(l_j − l̄)/(1 + δr)`
//!   (the bending vector ω is ∝ 1/r and linear in `l − l̄`).

use nalgebra::{Dyn, Isometry3, Matrix3, OMatrix, U6, Vector3};

use crate::config::model::SectionModel;
use crate::geometry::lie;
use crate::kinematics::{self, Tendons};
use crate::locomotion::gait::End;

/// A 6 × k body-frame Jacobian (rows `[φ; ρ]`).
pub type TangentJac = OMatrix<f64, U6, Dyn>;

/// Calibration of one section: `[δr, δs, δL]` (relative tendon-radius
/// error, relative arc-length error, link offset in m).
pub type Calib = [f64; 3];

/// Sections with a calibration applied, into `out`.
pub fn calibrated(nominal: &[SectionModel], calib: &[Calib], out: &mut Vec<SectionModel>) {
    out.clear();
    out.extend(nominal.iter().zip(calib).map(|(s, c)| {
        let mut s = s.clone();
        s.tendon_radius *= 1.0 + c[0];
        s.length_scale *= 1.0 + c[1];
        s.link_length += c[2];
        s
    }));
}

/// Relative pose of the free disk in the anchored disk's frame.
pub fn relative(sections: &[SectionModel], anchored: End, u: &[Tendons]) -> Isometry3<f64> {
    let t = kinematics::tip(sections, u).unwrap_or_else(|_| Isometry3::identity());
    match anchored {
        End::Bottom => t,
        End::Top => t.inverse(),
    }
}

/// Per-section scratch of the Jacobians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Rotation of the section's base.
    pub base: Matrix3<f64>,
    /// Rotation at the arc's end.
    pub arc_end: Matrix3<f64>,
    /// Position of the arc's end.
    pub arc_end_p: Vector3<f64>,
    /// Arc end position in the section's base frame.
    pub arc_local: Vector3<f64>,
    /// `∂p/∂l` of the arc end, base frame.
    pub dp: Matrix3<f64>,
    /// Angular columns of the arc end, base frame.
    pub dw: Matrix3<f64>,
}

/// Scratch of [`relative_tendon_jacobian`] (reuse it to avoid allocating).
pub type Frames = Vec<Frame>;

/// Relative pose and its body-frame tendon Jacobian (6 × 3N) in `jt`; with
/// `jp`, also the calibration Jacobian (6 × 3N, per section δr, δs, δL) at
/// calibration `calib` (the sections passed are already calibrated).
pub fn relative_jacobians(
    sections: &[SectionModel],
    anchored: End,
    u: &[Tendons],
    calib: &[Calib],
    jt: &mut TangentJac,
    jp: Option<&mut TangentJac>,
) -> Isometry3<f64> {
    let mut frames = Vec::with_capacity(sections.len());
    jacobians_into(sections, anchored, u, calib, jt, jp, &mut frames)
}

/// [`relative_jacobians`] without the calibration, allocation-free once
/// `jt` and `frames` have their sizes.
pub fn relative_tendon_jacobian(
    sections: &[SectionModel],
    anchored: End,
    u: &[Tendons],
    jt: &mut TangentJac,
    frames: &mut Frames,
) -> Isometry3<f64> {
    jacobians_into(sections, anchored, u, &[], jt, None, frames)
}

/// The Jacobians: the [`kinematics::tip_jacobian`] columns (`ω = R_k w_j`,
/// `ṗ = R_k ∂p_j + ω × (p_tip − p_arc_end,k)`) rotated into the tip frame,
/// the calibration columns of the module docs, then everything through
/// [`lie::inverse_jac`] when the top is anchored.
pub fn jacobians_into(
    sections: &[SectionModel],
    anchored: End,
    u: &[Tendons],
    calib: &[Calib],
    jt: &mut TangentJac,
    jp: Option<&mut TangentJac>,
    frames: &mut Frames,
) -> Isometry3<f64> {
    let n = sections.len().min(u.len());
    if jt.ncols() != 3 * n {
        *jt = TangentJac::zeros(3 * n);
    }
    frames.clear();
    let mut frame = Isometry3::identity();
    for (sec, l) in sections.iter().zip(u) {
        let arc = kinematics::chain::section_arc(sec, l);
        let local = arc.end_pose();
        let arc_end = frame * local;
        let (dp, dw) =
            kinematics::chain::arc_derivatives(&arc, sec.tendon_radius, sec.length_scale);
        frames.push(Frame {
            base: frame.rotation.to_rotation_matrix().into_inner(),
            arc_end: arc_end.rotation.to_rotation_matrix().into_inner(),
            arc_end_p: arc_end.translation.vector,
            arc_local: local.translation.vector,
            dp,
            dw,
        });
        frame = arc_end * nalgebra::Translation3::new(0.0, 0.0, sec.link_length);
    }
    let tip = frame;
    let rt = tip.rotation.inverse().to_rotation_matrix().into_inner();
    let p_tip = tip.translation.vector;
    for (k, f) in frames.iter().enumerate() {
        // In the tip frame: R_tᵀ R_k (w, ∂p) and the lever R_tᵀ (p_tip − p_arc_end,k).
        let rb = rt * f.base;
        let (w, p) = (rb * f.dw, rb * f.dp);
        let lever = rt * (p_tip - f.arc_end_p);
        let mut v = p;
        for j in 0..3 {
            let c = w.column(j).cross(&lever);
            let mut col = v.column_mut(j);
            col += c;
        }
        jt.fixed_view_mut::<3, 3>(0, 3 * k).copy_from(&w);
        jt.fixed_view_mut::<3, 3>(3, 3 * k).copy_from(&v);
    }
    let mut jp = jp;
    if let Some(jp) = jp.as_deref_mut() {
        if jp.ncols() != 3 * n {
            *jp = TangentJac::zeros(3 * n);
        }
        jp.fill(0.0);
        for (k, (f, l)) in frames.iter().zip(u).enumerate() {
            let c = calib.get(k).copied().unwrap_or([0.0; 3]);
            // δr: tendon direction −(l − l̄)/(1 + δr)
            let mean = (l[0] + l[1] + l[2]) / 3.0;
            let mut col = nalgebra::Vector6::zeros();
            for (i, li) in l.iter().enumerate() {
                col += jt.fixed_view::<6, 1>(0, 3 * k + i) * (-(li - mean) / (1.0 + c[0]));
            }
            jp.fixed_view_mut::<6, 1>(0, 3 * k).copy_from(&col);
            // δs: translation of the arc end, p_arc/(1 + δs), in the section base frame
            let v = rt * (f.base * f.arc_local) / (1.0 + c[1]);
            jp.fixed_view_mut::<3, 1>(3, 3 * k + 1).copy_from(&v);
            // δL: along the arc's end tangent
            let v = rt * f.arc_end.column(2);
            jp.fixed_view_mut::<3, 1>(3, 3 * k + 2).copy_from(&v);
        }
    }
    match anchored {
        End::Bottom => tip,
        End::Top => {
            let ji = lie::inverse_jac(&tip);
            for c in 0..3 * n {
                let col = ji * jt.fixed_view::<6, 1>(0, c);
                jt.fixed_view_mut::<6, 1>(0, c).copy_from(&col);
            }
            if let Some(jp) = jp {
                for c in 0..3 * n {
                    let col = ji * jp.fixed_view::<6, 1>(0, c);
                    jp.fixed_view_mut::<6, 1>(0, c).copy_from(&col);
                }
            }
            tip.inverse()
        }
    }
}

/// `J Jᵀ` of a 6 × k Jacobian, without allocating.
pub fn gram(j: &TangentJac) -> nalgebra::Matrix6<f64> {
    let mut g = nalgebra::Matrix6::zeros();
    // 6 × 3 blocks (one per section) as fixed-size products, then the rest.
    let blocks = j.ncols() / 3;
    for k in 0..blocks {
        let b = j.fixed_view::<6, 3>(0, 3 * k);
        g += b * b.transpose();
    }
    for c in 3 * blocks..j.ncols() {
        let col = j.fixed_view::<6, 1>(0, c);
        g += col * col.transpose();
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotModel;
    use std::path::Path;

    fn model() -> RobotModel {
        RobotModel::load(Path::new("models/kresling-3.toml")).unwrap()
    }

    #[test]
    fn jacobians_match_central_differences() {
        let m = model();
        let u = vec![
            [0.040, 0.050, 0.045],
            [0.045, 0.035, 0.055],
            [0.030, 0.050, 0.042],
        ];
        let calib = vec![[0.02, -0.01, 0.0005], [0.0; 3], [-0.03, 0.02, -0.001]];
        let mut secs = Vec::new();
        calibrated(&m.sections, &calib, &mut secs);
        for end in [End::Bottom, End::Top] {
            let mut jt = TangentJac::zeros(9);
            let mut jp = TangentJac::zeros(9);
            let g = relative_jacobians(&secs, end, &u, &calib, &mut jt, Some(&mut jp));
            let mut jf = TangentJac::zeros(9);
            let gf = relative_tendon_jacobian(&secs, end, &u, &mut jf, &mut Vec::new());
            assert!(lie::local(&g, &gf).amax() < 1e-15 && (&jf - &jt).amax() < 1e-12);
            assert!((gram(&jt) - &jt * jt.transpose()).amax() < 1e-9);
            let h = 1e-7;
            for c in 0..9 {
                let (mut up, mut um) = (u.clone(), u.clone());
                up[c / 3][c % 3] += h;
                um[c / 3][c % 3] -= h;
                let d = (lie::local(&g, &relative(&secs, end, &up))
                    - lie::local(&g, &relative(&secs, end, &um)))
                    / (2.0 * h);
                assert!((d - jt.column(c)).amax() < 1e-6, "tendon {c} {end:?}");
                let (mut cp, mut cm) = (calib.clone(), calib.clone());
                cp[c / 3][c % 3] += h;
                cm[c / 3][c % 3] -= h;
                let (mut sp, mut sm) = (Vec::new(), Vec::new());
                calibrated(&m.sections, &cp, &mut sp);
                calibrated(&m.sections, &cm, &mut sm);
                let d = (lie::local(&g, &relative(&sp, end, &u))
                    - lie::local(&g, &relative(&sm, end, &u)))
                    / (2.0 * h);
                assert!(
                    (d - jp.column(c)).amax() < 1e-6,
                    "calib {c} {end:?}: {d} vs {}",
                    jp.column(c)
                );
            }
        }
    }
}
