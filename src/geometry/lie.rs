//! SO(3) and SE(3) helpers shared by the estimators.
//!
//! Conventions (used everywhere in `kresling`):
//! * tangent vectors of SE(3) are ordered **rotation first**: `ξ = [φ; ρ]`
//!   (φ ∈ ℝ³ rotation, ρ ∈ ℝ³ translation), as in GTSAM's `Pose3`;
//! * the retraction is the product form `T ⊕ ξ = (R Exp(φ), p + R ρ)`, the
//!   one GTSAM's `Pose3` uses by default (`Pose3::Retract` with its default
//!   chart is Expmap; here translation is decoupled, which keeps the
//!   Jacobians simple and is a valid retraction), and the local coordinates
//!   are its inverse `T₂ ⊖ T₁ = [Log(R₁ᵀ R₂); R₁ᵀ (p₂ − p₁)]`;
//! * perturbations are on the right (body frame).
//!
//! `Exp`/`Log` of SO(3) and the right Jacobian
//! `J_r(φ) = I − (1 − cos θ)/θ² [φ]× + (θ − sin θ)/θ³ [φ]×²` use the
//! smooth series of [`crate::kinematics::series`] near θ = 0.

use nalgebra::{Isometry3, Matrix3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};

use crate::kinematics::series::ArcCoeffs;

/// `[a]×`.
#[inline]
pub fn hat(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// SO(3) exponential as a unit quaternion.
#[inline]
pub fn exp_so3(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*phi)
}

/// SO(3) logarithm (rotation vector, |φ| ≤ π).
#[inline]
pub fn log_so3(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    q.scaled_axis()
}

/// Right Jacobian of SO(3): `Exp(φ + δ) ≈ Exp(φ) Exp(J_r(φ) δ)`.
pub fn jr_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
    let k = ArcCoeffs::new(phi.norm_squared());
    let h = hat(phi);
    Matrix3::identity() - h * k.b + h * h * k.c
}

/// Inverse right Jacobian of SO(3):
/// `J_r⁻¹(φ) = I + ½[φ]× + (1/θ² − (1 + cos θ)/(2θ sin θ)) [φ]×²`.
pub fn jr_inv_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t = phi.norm_squared();
    let h = hat(phi);
    // c(θ) = 1/θ² − (1 + cos θ)/(2θ sin θ) = 1/12 + θ²/720 + θ⁴/30240 + …
    let c = if t < 0.0625 {
        1.0 / 12.0 + t / 720.0 + t * t / 30240.0 + t * t * t / 1_209_600.0
    } else {
        let th = t.sqrt();
        1.0 / t - (1.0 + th.cos()) / (2.0 * th * th.sin())
    };
    Matrix3::identity() + 0.5 * h + c * h * h
}

/// `T ⊕ ξ = (R Exp(φ), p + R ρ)`, `ξ = [φ; ρ]`.
pub fn retract(t: &Isometry3<f64>, xi: &Vector6<f64>) -> Isometry3<f64> {
    let phi = Vector3::new(xi[0], xi[1], xi[2]);
    let rho = Vector3::new(xi[3], xi[4], xi[5]);
    Isometry3::from_parts(
        Translation3::from(t.translation.vector + t.rotation * rho),
        t.rotation * exp_so3(&phi),
    )
}

/// `T₂ ⊖ T₁ = [Log(R₁ᵀR₂); R₁ᵀ(p₂ − p₁)]`, the inverse of [`retract`].
pub fn local(t1: &Isometry3<f64>, t2: &Isometry3<f64>) -> Vector6<f64> {
    let phi = log_so3(&(t1.rotation.inverse() * t2.rotation));
    let rho = t1.rotation.inverse() * (t2.translation.vector - t1.translation.vector);
    Vector6::new(phi.x, phi.y, phi.z, rho.x, rho.y, rho.z)
}

/// Geodesic angle between two rotations (rad).
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    (a.inverse() * b).angle()
}

/// Wrap an angle to (−π, π].
pub fn wrap(a: f64) -> f64 {
    if a > -std::f64::consts::PI && a <= std::f64::consts::PI {
        return a; // already wrapped (the common case: no `fmod`)
    }
    let t = std::f64::consts::TAU;
    let mut x = a % t;
    if x <= -std::f64::consts::PI {
        x += t;
    } else if x > std::f64::consts::PI {
        x -= t;
    }
    x
}

/// The 6 × 6 matrix mapping a right perturbation of `a` into a right
/// perturbation of `a · b` (`b` fixed), in the product retraction:
/// `[[R_bᵀ, 0], [−R_bᵀ [p_b]×, R_bᵀ]]`.
pub fn compose_jac_left(b: &Isometry3<f64>) -> Matrix6<f64> {
    let rbt = b.rotation.to_rotation_matrix().into_inner().transpose();
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&rbt);
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&rbt);
    j.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(-rbt * hat(&b.translation.vector)));
    j
}

/// The 6 × 6 matrix mapping a right perturbation of `b` into a right
/// perturbation of `a · b`: the identity in the product retraction.
pub fn compose_jac_right() -> Matrix6<f64> {
    Matrix6::identity()
}

/// The 6 × 6 matrix mapping a right perturbation of `t = (R, p)` into a
/// right perturbation of `t⁻¹`: `δφ' = −R δφ`, `δρ' = −R δρ − R [Rᵀp]× δφ`.
pub fn inverse_jac(t: &Isometry3<f64>) -> Matrix6<f64> {
    // (R Exp(δφ), p + R δρ)⁻¹ = (Exp(−δφ) Rᵀ, −Exp(−δφ)Rᵀ(p + R δρ))
    // = t⁻¹ ⊕ ξ' with φ' = −R δφ and
    // ρ' = R (−Exp(−δφ)Rᵀ(p + Rδρ) + Rᵀp) ≈ R(−Rᵀ R δρ + [δφ]× Rᵀ p) = −R δρ − R [Rᵀp]× δφ
    let r = t.rotation.to_rotation_matrix().into_inner();
    let q = r.transpose() * t.translation.vector;
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-r));
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-r));
    j.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-r * hat(&q)));
    j
}

/// Jacobians of [`local`]`(a, b)` with respect to right perturbations of `a`
/// and of `b` (product retraction): with `φ = Log(R_aᵀR_b)` and
/// `d = R_aᵀ(p_b − p_a)`,
/// `D_a = [[−J_r⁻¹(−φ), 0], [[d]×, −I]]`, `D_b = [[J_r⁻¹(φ), 0], [0, R_aᵀR_b]]`.
pub fn local_jacobians(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (Matrix6<f64>, Matrix6<f64>) {
    let rab = a.rotation.inverse() * b.rotation;
    let phi = log_so3(&rab);
    let d = a.rotation.inverse() * (b.translation.vector - a.translation.vector);
    let mut da = Matrix6::zeros();
    da.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-jr_inv_so3(&(-phi))));
    da.fixed_view_mut::<3, 3>(3, 0).copy_from(&hat(&d));
    da.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(-Matrix3::identity()));
    let mut db = Matrix6::zeros();
    db.fixed_view_mut::<3, 3>(0, 0).copy_from(&jr_inv_so3(&phi));
    db.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&rab.to_rotation_matrix().into_inner());
    (da, db)
}

/// Roll, pitch, yaw (ZYX, `R = Rz(yaw) Ry(pitch) Rx(roll)`) of a rotation.
#[inline]
pub fn rpy(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (r, p, y) = q.euler_angles();
    Vector3::new(r, p, y)
}

/// The rotation `Rz(yaw) Ry(pitch) Rx(roll)` of ZYX angles `[roll, pitch, yaw]`.
#[inline]
pub fn from_rpy(a: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(a.x, a.y, a.z)
}

/// ZYX Euler-rate matrix `E(rpy)`: the world angular velocity is
/// `ω = E · d[roll, pitch, yaw]/dt`, columns `Rz Ry x̂`, `Rz ŷ`, `ẑ`:
/// `E = [[cψcθ, −sψ, 0], [sψcθ, cψ, 0], [−sθ, 0, 1]]` (θ pitch, ψ yaw).
pub fn euler_rate(a: &Vector3<f64>) -> Matrix3<f64> {
    let (st, ct) = a.y.sin_cos();
    let (sp, cp) = a.z.sin_cos();
    Matrix3::new(cp * ct, -sp, 0.0, sp * ct, cp, 0.0, -st, 0.0, 1.0)
}

/// `E(rpy)⁻¹ = (1/cθ) [[cψ, sψ, 0], [−sψcθ, cψcθ, 0], [cψsθ, sψsθ, cθ]]`,
/// singular at pitch = ±90° (the Euler-angle singularity the ESKF avoids).
pub fn euler_rate_inv(a: &Vector3<f64>) -> Matrix3<f64> {
    let (st, ct) = a.y.sin_cos();
    let (sp, cp) = a.z.sin_cos();
    Matrix3::new(
        cp / ct,
        sp / ct,
        0.0,
        -sp,
        cp,
        0.0,
        cp * st / ct,
        sp * st / ct,
        1.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(a: [f64; 6]) -> Isometry3<f64> {
        Isometry3::new(
            Vector3::new(a[3], a[4], a[5]),
            Vector3::new(a[0], a[1], a[2]),
        )
    }

    fn num_jac(f: impl Fn(&Vector6<f64>) -> Vector6<f64>) -> Matrix6<f64> {
        let h = 1e-6;
        let mut j = Matrix6::zeros();
        for c in 0..6 {
            let mut e = Vector6::zeros();
            e[c] = h;
            j.set_column(c, &((f(&e) - f(&(-e))) / (2.0 * h)));
        }
        j
    }

    #[test]
    fn retract_local_round_trip() {
        let t = pose([0.3, -0.2, 1.1, 0.5, -1.0, 2.0]);
        let xi = Vector6::new(0.1, -0.3, 0.2, 0.05, 0.4, -0.2);
        let t2 = retract(&t, &xi);
        assert!((local(&t, &t2) - xi).amax() < 1e-12);
    }

    #[test]
    fn composition_and_inverse_jacobians() {
        let a = pose([0.3, -0.2, 1.1, 0.5, -1.0, 2.0]);
        let b = pose([-0.7, 0.4, 0.2, 0.1, 0.3, -0.6]);
        let ab = a * b;
        let jl = num_jac(|e| local(&ab, &(retract(&a, e) * b)));
        assert!((jl - compose_jac_left(&b)).amax() < 1e-8);
        let jr = num_jac(|e| local(&ab, &(a * retract(&b, e))));
        assert!((jr - compose_jac_right()).amax() < 1e-8);
        let ji = num_jac(|e| local(&a.inverse(), &retract(&a, e).inverse()));
        assert!((ji - inverse_jac(&a)).amax() < 1e-8);
    }

    #[test]
    fn right_jacobian_and_inverse() {
        for phi in [
            Vector3::new(0.3, -0.5, 0.9),
            Vector3::new(1e-5, 2e-5, 0.0),
            Vector3::zeros(),
        ] {
            let jr = jr_so3(&phi);
            assert!((jr * jr_inv_so3(&phi) - Matrix3::identity()).amax() < 1e-12);
            let h = 1e-6;
            for c in 0..3 {
                let mut e = Vector3::zeros();
                e[c] = h;
                let d = log_so3(&(exp_so3(&phi).inverse() * exp_so3(&(phi + e))));
                let dm = log_so3(&(exp_so3(&phi).inverse() * exp_so3(&(phi - e))));
                let col = (d - dm) / (2.0 * h);
                assert!((col - jr.column(c)).amax() < 1e-8);
            }
        }
    }

    #[test]
    fn wrapping() {
        assert!((wrap(3.5) - (3.5 - std::f64::consts::TAU)).abs() < 1e-15);
        assert!((wrap(-3.5) - (-3.5 + std::f64::consts::TAU)).abs() < 1e-15);
        assert_eq!(wrap(0.25), 0.25);
        assert!((wrap(std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-15);
    }

    #[test]
    fn local_jacobians_match_differences() {
        let a = pose([0.3, -0.2, 1.1, 0.5, -1.0, 2.0]);
        let b = pose([-0.7, 0.4, 0.2, 0.1, 0.3, -0.6]);
        let (da, db) = local_jacobians(&a, &b);
        let l0 = local(&a, &b);
        let na = num_jac(|e| local(&retract(&a, e), &b) - l0);
        let nb = num_jac(|e| local(&a, &retract(&b, e)) - l0);
        assert!((na - da).amax() < 1e-8, "{na} {da}");
        assert!((nb - db).amax() < 1e-8, "{nb} {db}");
    }

    #[test]
    fn euler_rates() {
        let a = Vector3::new(0.3, -0.4, 2.9);
        let e = euler_rate(&a);
        assert!((e * euler_rate_inv(&a) - Matrix3::identity()).amax() < 1e-12);
        // world angular velocity of a small Euler change: Exp(E δ) R ≈ R(rpy + δ)
        let h = 1e-6;
        for c in 0..3 {
            let mut d = Vector3::zeros();
            d[c] = h;
            let w = log_so3(&(from_rpy(&(a + d)) * from_rpy(&(a - d)).inverse())) / (2.0 * h);
            assert!((w - e.column(c)).amax() < 1e-8);
        }
        assert!((rpy(&from_rpy(&a)) - a).amax() < 1e-12);
    }
}
