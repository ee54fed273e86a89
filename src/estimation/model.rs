//! The PCC model seen from the anchored disk, with its Jacobians.
//!
//! The estimators track `X`, the pose of the free disk in the anchored
//! disk's frame: `g(u) = FK(u)` with the bottom anchored, `g(u) = FK(u)⁻¹`
//! with the top anchored ([`crate::gait`]). Jacobians are body-frame (right
//! perturbations `X ⊕ ξ`, tangent `ξ = [φ; ρ]`, [`crate::lie`]):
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

use nalgebra::{Dyn, Isometry3, OMatrix, U6, Vector3};

use crate::gait::End;
use crate::kinematics::{self, Tendons};
use crate::lie;
use crate::model::SectionModel;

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
    let n = sections.len();
    let Ok((tip, j)) = kinematics::tip_jacobian(sections, u, &Isometry3::identity()) else {
        *jt = TangentJac::zeros(3 * n);
        return Isometry3::identity();
    };
    let rt = tip.rotation.inverse().to_rotation_matrix().into_inner();
    if jt.ncols() != 3 * n {
        *jt = TangentJac::zeros(3 * n);
    }
    for c in 0..3 * n {
        let w = rt * j.fixed_view::<3, 1>(3, c);
        let v = rt * j.fixed_view::<3, 1>(0, c);
        jt.fixed_view_mut::<3, 1>(0, c).copy_from(&w);
        jt.fixed_view_mut::<3, 1>(3, c).copy_from(&v);
    }
    let mut jp = jp;
    if let Some(jp) = jp.as_deref_mut() {
        if jp.ncols() != 3 * n {
            *jp = TangentJac::zeros(3 * n);
        }
        jp.fill(0.0);
        let chain = kinematics::forward(sections, u, &Isometry3::identity())
            .expect("sizes were checked by tip_jacobian");
        for (k, (sp, l)) in chain.sections.iter().zip(u).enumerate() {
            let c = calib.get(k).copied().unwrap_or([0.0; 3]);
            // δr: tendon direction −(l − l̄)/(1 + δr)
            let mean = (l[0] + l[1] + l[2]) / 3.0;
            let mut col = nalgebra::Vector6::zeros();
            for i in 0..3 {
                col += jt.column(3 * k + i) * (-(l[i] - mean) / (1.0 + c[0]));
            }
            jp.set_column(3 * k, &col);
            // δs: translation of the arc end, p_arc/(1 + δs), in the section base frame
            let p_arc = sp.base.rotation * sp.arc.end_pose().translation.vector / (1.0 + c[1]);
            let v = rt * p_arc;
            jp.fixed_view_mut::<3, 1>(3, 3 * k + 1).copy_from(&v);
            // δL: along the arc's end tangent
            let v = rt * (sp.arc_end.rotation * Vector3::z());
            jp.fixed_view_mut::<3, 1>(3, 3 * k + 2).copy_from(&v);
        }
    }
    match anchored {
        End::Bottom => tip,
        End::Top => {
            let ji = lie::inverse_jac(&tip);
            *jt = ji * &*jt;
            if let Some(jp) = jp {
                *jp = ji * &*jp;
            }
            tip.inverse()
        }
    }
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
