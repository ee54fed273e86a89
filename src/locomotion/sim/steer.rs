//! Steering a cycle's target along a known pipe centreline (`gait.steer = "centreline"`).

use nalgebra::{Isometry3, Point3};

use crate::config::model::RobotModel;
use crate::kinematics::Tendons;
use crate::locomotion::gait::End;

/// Steer a cycle's target along a known pipe centreline (`gait.steer =
/// "centreline"`): for each section k of the target shape (placed from the
/// current anchor with the nominal model), add the bending vector
/// `ω_bias = s_k (κ·x̂_k, κ·ŷ_k)`, where κ is the centreline's curvature
/// vector at the point closest to the section's mid-arc and `x̂_k, ŷ_k` are
/// the section base frame's axes; i.e. each section takes the pipe's local
/// curvature on top of the gait's own bending. Tendon changes are
/// `δlᵢ = −r(ωx cos σᵢ + ωy sin σᵢ)`, clamped to the range. Two fixed-point
/// passes. A straight pipe leaves the targets unchanged.
pub fn steer_target(
    model: &RobotModel,
    pipe: &crate::geometry::pipe::Pipe,
    anchored: End,
    anchor: &Isometry3<f64>,
    target: &[Tendons],
) -> Vec<Tendons> {
    use crate::kinematics::{self, Arc, TENDON_ANGLES};
    let mut out = target.to_vec();
    for _ in 0..2 {
        let base = match anchored {
            End::Bottom => *anchor,
            End::Top => match kinematics::tip(&model.sections, &out) {
                Ok(t) => anchor * t.inverse(),
                Err(_) => return target.to_vec(),
            },
        };
        let Ok(chain) = kinematics::forward(&model.sections, &out, &base) else {
            return target.to_vec();
        };
        let mut next = target.to_vec();
        for (k, (sec, pose)) in model.sections.iter().zip(&chain.sections).enumerate() {
            let mid = chain.arc_pose(k, 0.5).translation.vector;
            let c = pipe.closest(&Point3::from(mid));
            let kv = pipe.centreline.curvature_at(c.axial);
            let local = pose.base.rotation.inverse() * kv;
            let s = Arc::from_tendons(&target[k], sec.tendon_radius).s * sec.length_scale;
            let (wx, wy) = (s * local.x, s * local.y);
            let [lo, hi] = sec.tendon_range;
            for (i, l) in next[k].iter_mut().enumerate() {
                let (sn, cs) = TENDON_ANGLES[i].sin_cos();
                *l = (*l - sec.tendon_radius * (wx * cs + wy * sn)).clamp(lo, hi);
            }
        }
        out = next;
    }
    out
}
