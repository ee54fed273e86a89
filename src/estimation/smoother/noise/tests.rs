//! Tests of the noise models: whitening gives the Mahalanobis distance,
//! diagonal models, and bad models rejected.

use super::*;

#[test]
fn whitened_norm_is_the_mahalanobis_distance() {
    let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0]);
    let n = Gaussian::from_covariance(&a).unwrap();
    let r = Vector6::new(0.3, -1.0, 0.7, 0.0, 0.0, 0.0);
    let r3 = nalgebra::DVector::from_column_slice(&r.as_slice()[..3]);
    let want = (r3.transpose() * a.clone().try_inverse().unwrap() * &r3)[0];
    assert!((n.whiten(&r).norm_squared() - want).abs() < 1e-12);
    assert_eq!(n.whiten(&r).rows(3, 3).amax(), 0.0);
    assert!((n.covariance() - DMatrix::from_row_slice(3, 3, a.as_slice())).amax() < 1e-15);
}

#[test]
fn diagonal_model() {
    let n = Gaussian::from_sigmas(&[0.1, 2.0]).unwrap();
    let r = Vector6::new(0.1, 2.0, 0.0, 0.0, 0.0, 0.0);
    assert!((n.whiten(&r).norm_squared() - 2.0).abs() < 1e-14);
    assert_eq!(n.sigmas(), Some(&[0.1, 2.0][..]));
    // the diagonal fast path equals the matrix product
    let j = Matrix6::from_fn(|r, c| if r < 2 { (r * 6 + c) as f64 } else { 0.0 });
    assert!((n.whiten_jacobian(&j) - n.whitening() * j).amax() < 1e-12);
    assert!((n.whiten(&r) - n.whitening() * r).amax() < 1e-15);
}

#[test]
fn bad_models_are_rejected() {
    assert!(Gaussian::from_sigmas(&[]).is_err());
    assert!(Gaussian::from_sigmas(&[1.0, 0.0]).is_err());
    assert!(Gaussian::from_sigmas(&[1.0, f64::NAN]).is_err());
    assert!(Gaussian::from_sigmas(&[1.0; 7]).is_err());
    let indefinite = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    assert!(Gaussian::from_covariance(&indefinite).is_err());
    let asym = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
    assert!(Gaussian::from_covariance(&asym).is_err());
}
