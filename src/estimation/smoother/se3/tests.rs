//! Tests of the SE(3) maps: `exp` against the matrix exponential and `log`
//! inverting it, the adjoint, the inverse right Jacobian against central
//! differences, and continuity of the series switch.

use super::*;
use nalgebra::{Matrix4, Vector4};

fn samples() -> Vec<Vector6<f64>> {
    vec![
        Vector6::new(0.3, -0.5, 0.9, 0.1, -0.2, 0.4),
        Vector6::new(1e-4, -2e-4, 3e-5, 0.02, 0.01, -0.03),
        Vector6::new(0.0, 0.0, 0.0, 0.5, 0.2, 0.1),
        Vector6::new(2.0, 1.0, -0.5, -1.0, 0.3, 0.2),
        Vector6::new(0.6, 0.6, 0.3, 0.0, 0.0, 0.1),
    ]
}

/// Independent reference: the matrix exponential of the 4 × 4 twist.
fn exp_matrix(xi: &Vector6<f64>) -> Isometry3<f64> {
    let mut m = Matrix4::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&hat(&rot(xi)));
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&trans(xi));
    let e = m.exp();
    let r = nalgebra::Rotation3::from_matrix_unchecked(e.fixed_view::<3, 3>(0, 0).into_owned());
    let p = Vector4::from(e.column(3)).xyz();
    Isometry3::from_parts(
        Translation3::from(p),
        nalgebra::UnitQuaternion::from_rotation_matrix(&r),
    )
}

#[test]
fn exp_matches_matrix_exponential_and_log_inverts_it() {
    for xi in samples() {
        let a = exp(&xi);
        let b = exp_matrix(&xi);
        assert!((a.to_homogeneous() - b.to_homogeneous()).amax() < 1e-12);
        assert!((log(&a) - xi).amax() < 1e-12, "{xi:?}");
    }
}

#[test]
fn adjoint_conjugates() {
    let t = exp(&Vector6::new(0.4, -0.1, 0.7, 0.3, -0.6, 0.2));
    for xi in samples() {
        let lhs = t * exp(&xi) * t.inverse();
        let rhs = exp(&(adjoint(&t) * xi));
        assert!((lhs.to_homogeneous() - rhs.to_homogeneous()).amax() < 1e-12);
    }
}

#[test]
fn inverse_right_jacobian_against_central_differences() {
    let h = 1e-6;
    for xi in samples() {
        let t = exp(&xi);
        let mut num = Matrix6::zeros();
        for c in 0..6 {
            let mut e = Vector6::zeros();
            e[c] = h;
            let col = (log(&(t * exp(&e))) - log(&(t * exp(&(-e))))) / (2.0 * h);
            num.set_column(c, &col);
        }
        let err = (num - jr_inv(&xi)).amax();
        assert!(err < 1e-8, "{xi:?}: {err}");
    }
}

#[test]
fn q_coefficients_are_continuous_at_the_switch() {
    let below = q_coeffs(1.0 - 1e-12);
    let above = q_coeffs(1.0 + 1e-12);
    assert!((below.0 - above.0).abs() < 1e-13);
    assert!((below.1 - above.1).abs() < 1e-13);
    assert!((below.2 - above.2).abs() < 1e-13);
    let zero = q_coeffs(0.0);
    assert_eq!(zero, (1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0));
}
