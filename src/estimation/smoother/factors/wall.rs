//! Wall contact of a body point pressing on the pipe: `r = d(X·o) −
//! (R_pipe − r_body)`, `d(q)` the distance of the point `q = p + R o` (`o`
//! the contact point in the disk's frame: 0 for the disk centre) from the
//! pipe centreline (a GTSAM `CustomFactor`). With `n = (q − c)/‖q − c‖`,
//! `c` the closest centreline point, and the retraction
//! `(R Exp φ, p + R ρ)`: `∂r/∂ρ = nᵀ R` and `∂r/∂φ = −nᵀ R [o]×`.
//!
//! On the centreline itself `d` has a kink and no gradient; there `n` is
//! taken as a unit vector normal to the centreline's tangent (a
//! subgradient), so that a point started on the axis still has a slope to
//! move along instead of staying stuck at `r = −(R_pipe − r_body)`.

use nalgebra::{Isometry3, Matrix6, Point3, Vector3, Vector6};

use super::jacobians::Jacobians;
use crate::estimation::smoother::variables::{Key, PoseKey, Values};
use crate::geometry::pipe::Pipe;

/// Wall contact of the point `o` (disk frame) of the pose `x`:
/// `r = d(x·o) − distance`; returns `(r, ∂r/∂φ, ∂r/∂ρ)`.
pub fn wall(
    x: &Isometry3<f64>,
    offset: &Vector3<f64>,
    pipe: &Pipe,
    distance: f64,
) -> (f64, Vector3<f64>, Vector3<f64>) {
    let q = Point3::from(x.translation.vector + x.rotation * offset);
    let c = pipe.closest(&q);
    let n = if c.distance > 0.0 {
        (q - c.point) / c.distance
    } else {
        // a subgradient: any unit normal of the tangent
        let t = c.tangent;
        let a = if t.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        t.cross(&a).normalize()
    };
    let rt_n = x.rotation.to_rotation_matrix().into_inner().transpose() * n;
    // ∂/∂φ of nᵀ R Exp(φ) o = nᵀ R (φ × o) = −nᵀ R [o]× φ = (o × Rᵀn)ᵀ φ
    (c.distance - distance, offset.cross(&rt_n), rt_n)
}

/// [`wall`] of `key` at `values`: the residual, its block into `jac`.
pub(super) fn wall_into(
    values: &Values,
    key: &PoseKey,
    offset: &Vector3<f64>,
    pipe: Option<&Pipe>,
    distance: f64,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let (r, jphi, jrho) = wall(values.pose(key)?, offset, pipe?, distance);
    let mut jm = Matrix6::zeros();
    for c in 0..3 {
        jm[(0, c)] = jphi[c];
        jm[(0, 3 + c)] = jrho[c];
    }
    jac.set(0, Key::Pose(*key), jm);
    Some(Vector6::new(r, 0.0, 0.0, 0.0, 0.0, 0.0))
}
