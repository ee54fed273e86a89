//! The PCC coupling with tendon-walk variables: `r = Log(FK(u + w)⁻¹ B⁻¹
//! T)`, a between factor whose measurement follows the walks `W_k(i)` of
//! every section (a GTSAM `CustomFactor`).

use nalgebra::{Isometry3, Matrix6, Vector3, Vector6};

use super::jacobians::Jacobians;
use super::pose::between_pose;
use crate::config::model::SectionModel;
use crate::estimation::smoother::se3;
use crate::estimation::smoother::variables::{Key, PoseKey, Values, WalkKey};

/// `(r, ∂r/∂ξ_B, ∂r/∂ξ_T, ∂r/∂w per section)` of [`walk_coupling`].
pub type WalkCouplingLin = (
    Vector6<f64>,
    Matrix6<f64>,
    Matrix6<f64>,
    Vec<nalgebra::SMatrix<f64, 6, 3>>,
);

/// Walk coupling: `r = Log(Z⁻¹ B⁻¹ T)` with `Z = FK(u + w)`; returns `(r,
/// ∂r/∂ξ_B, ∂r/∂ξ_T, ∂r/∂w)` with `∂r/∂w = −J_l⁻¹(r) J_u` (6 × 3 per
/// section, `J_u = [Rᵀ J_ω; Rᵀ J_v]` the body-frame tendon Jacobian of
/// `Z`: `FK(u + w + δ) = Z Exp(J_u δ)`, and `Log(Exp(−a) Exp(r)) ≈ r −
/// J_l⁻¹(r) a`); `None` when the lengths do not fit the sections.
pub fn walk_coupling(
    b: &Isometry3<f64>,
    t: &Isometry3<f64>,
    sections: &[SectionModel],
    u: &[[f64; 3]],
    w: &[Vector3<f64>],
) -> Option<WalkCouplingLin> {
    let lengths: Vec<[f64; 3]> = u
        .iter()
        .zip(w)
        .map(|(l, d)| [l[0] + d.x, l[1] + d.y, l[2] + d.z])
        .collect();
    let (z, j) =
        crate::kinematics::tip_jacobian(sections, &lengths, &Isometry3::identity()).ok()?;
    let (r, jb, jt) = between_pose(b, t, &z);
    let rt = z.rotation.inverse().to_rotation_matrix().into_inner();
    let jl_inv = se3::jr_inv(&(-r));
    let mut jw = Vec::with_capacity(sections.len());
    for k in 0..sections.len() {
        let mut ju = nalgebra::SMatrix::<f64, 6, 3>::zeros();
        for c in 0..3 {
            let col = 3 * k + c;
            let v = Vector3::new(j[(0, col)], j[(1, col)], j[(2, col)]);
            let om = Vector3::new(j[(3, col)], j[(4, col)], j[(5, col)]);
            ju.fixed_view_mut::<3, 1>(0, c).copy_from(&(rt * om));
            ju.fixed_view_mut::<3, 1>(3, c).copy_from(&(rt * v));
        }
        jw.push(-jl_inv * ju);
    }
    Some((r, jb, jt, jw))
}

/// The walks `W_0(i) … W_{n−1}(i)` of sample `i` (`None` when one is missing).
pub(super) fn walks_at(values: &Values, i: usize, n: usize) -> Option<Vec<Vector3<f64>>> {
    (0..n)
        .map(|section| values.walk(&WalkKey { section, sample: i }).copied())
        .collect()
}

/// [`walk_coupling`] of `B = from`, `T = to` and the walks of their sample
/// at `values`: the residual, its blocks into `jac` (poses, then a walk per
/// section).
pub(super) fn walk_coupling_into(
    values: &Values,
    from: &PoseKey,
    to: &PoseKey,
    sections: &[SectionModel],
    tendons: &[[f64; 3]],
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let w = walks_at(values, from.sample, sections.len())?;
    let (r, jb, jt, jw) =
        walk_coupling(values.pose(from)?, values.pose(to)?, sections, tendons, &w)?;
    jac.set(0, Key::Pose(*from), jb);
    jac.set(1, Key::Pose(*to), jt);
    for (section, j) in jw.iter().enumerate() {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<6, 3>(0, 0).copy_from(j);
        jac.set(
            2 + section,
            Key::Walk(WalkKey {
                section,
                sample: from.sample,
            }),
            m,
        );
    }
    Some(r)
}
