//! Wall contact of a disk pressing on the pipe: `r = d(p) − (R_pipe −
//! r_body)`, `d(p)` the distance of the disk centre from the pipe
//! centreline (a GTSAM `CustomFactor`), with `∂r/∂ρ = nᵀ R`, `n = (p −
//! c)/‖p − c‖`, `c` the closest centreline point (zero on the centreline
//! itself), and `∂r/∂φ = 0`.

use nalgebra::{Isometry3, Matrix6, Point3, Vector3, Vector6};

use super::jacobians::Jacobians;
use crate::estimation::smoother::variables::{Key, PoseKey, Values};
use crate::geometry::pipe::Pipe;

/// Wall contact: `r = d(p) − distance`; returns `(r, ∂r/∂ρ)` (`∂r/∂φ = 0`).
pub fn wall(x: &Isometry3<f64>, pipe: &Pipe, distance: f64) -> (f64, Vector3<f64>) {
    let p = Point3::from(x.translation.vector);
    let c = pipe.closest(&p);
    let n = if c.distance > 0.0 {
        (p - c.point) / c.distance
    } else {
        Vector3::zeros()
    };
    (
        c.distance - distance,
        x.rotation.to_rotation_matrix().into_inner().transpose() * n,
    )
}

/// [`wall`] of `key` at `values`: the residual, its block (position
/// columns) into `jac`.
pub(super) fn wall_into(
    values: &Values,
    key: &PoseKey,
    pipe: Option<&Pipe>,
    distance: f64,
    jac: &mut Jacobians,
) -> Option<Vector6<f64>> {
    let (r, j) = wall(values.pose(key)?, pipe?, distance);
    let mut jm = Matrix6::zeros();
    for c in 0..3 {
        jm[(0, 3 + c)] = j[c];
    }
    jac.set(0, Key::Pose(*key), jm);
    Some(Vector6::new(r, 0.0, 0.0, 0.0, 0.0, 0.0))
}
