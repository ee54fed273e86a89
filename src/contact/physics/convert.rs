//! nalgebra ↔ glam: rapier3d 0.36's math types are glam's (`DVec3`, `DQuat`,
//! `Pose3`); the rest of the crate uses nalgebra. Every conversion lives here.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Pose, Rotation, Vector};

/// nalgebra → glam point.
#[inline]
pub(super) fn to_glam(p: &Point3<f64>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// nalgebra → glam vector.
#[inline]
pub(super) fn vec_to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// glam → nalgebra vector.
#[inline]
pub(super) fn vec_from_glam(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra `[w, x, y, z]` unit quaternion → glam `DQuat` (stored x, y, z, w).
#[inline]
pub(super) fn rot_to_glam(q: &UnitQuaternion<f64>) -> Rotation {
    let q = q.quaternion();
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

/// nalgebra isometry → glam pose.
#[inline]
pub(super) fn pose_to_glam(p: &Isometry3<f64>) -> Pose {
    Pose::from_parts(vec_to_glam(&p.translation.vector), rot_to_glam(&p.rotation))
}

/// glam pose → nalgebra isometry (the quaternion renormalised).
#[inline]
pub(super) fn pose_from_glam(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(p.translation.x, p.translation.y, p.translation.z),
        UnitQuaternion::new_normalize(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}
