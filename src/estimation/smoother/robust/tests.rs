//! Tests of the robust kernels: the weight is `ρ'(e)/e`, and the kernels
//! match least squares near zero and grow more slowly beyond.

use super::*;

#[test]
fn weight_is_the_derivative_of_the_loss_over_e() {
    for kernel in [Robust::None, Robust::Huber(1.345), Robust::Cauchy(2.385)] {
        for e in [0.1, 0.9, 1.3, 1.5, 3.0, 30.0] {
            let h = 1e-6;
            let d = (kernel.loss(e + h) - kernel.loss(e - h)) / (2.0 * h);
            assert!((d / e - kernel.weight(e)).abs() < 1e-8, "{kernel:?} at {e}");
        }
    }
}

#[test]
fn kernels_agree_with_least_squares_near_zero_and_grow_slower_beyond() {
    let e = 0.01;
    for kernel in [Robust::Huber(1.345), Robust::Cauchy(2.385)] {
        assert!((kernel.loss(e) - 0.5 * e * e).abs() < 1e-8);
        assert!(kernel.loss(10.0) < 0.5 * 100.0);
    }
    assert_eq!(Robust::Huber(1.0).loss(3.0), 2.5);
    assert!((Robust::Cauchy(1.0).loss(1.0) - 0.5 * 2f64.ln()).abs() < 1e-15);
    assert!(!Robust::Huber(0.0).is_valid());
    assert!(Robust::None.is_valid());
}
