//! Tests of the marginal covariances: the recursion against the dense
//! inverse, and the fixed-size kernels against the slice path.

use super::*;
use crate::estimation::smoother::block::BlockSystem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn fixed_and_slice_recursions_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    // every layout's size (12 to 27 in steps of 3)
    for d in (12..=27).step_by(3) {
        let n = 5;
        let mut s = BlockSystem::zeros(n, d);
        for v in s.diag.iter_mut().chain(s.upper.iter_mut()) {
            *v = rng.random_range(-0.1..0.1);
        }
        for i in 0..n {
            for c in 0..d {
                for r in 0..c {
                    s.diag[i * d * d + c * d + r] = s.diag[i * d * d + r * d + c];
                }
                s.diag[i * d * d + c * d + c] += 10.0;
            }
        }
        let f = s.factor(0.0).unwrap();
        // the dispatch of from_factor (the fixed kernels for these sizes)
        let a = Marginals::from_factor(Layout::POSES, &f).blocks;
        let b = recursion_slices(&f);
        assert!(
            a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12),
            "d {d}"
        );
    }
}

#[test]
fn recursion_equals_dense_inverse() {
    let d = 12;
    let n = 6;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut s = BlockSystem::zeros(n, d);
    // random SPD band: H = AᵀA + I with A banded
    let a = DMatrix::from_fn(n * d, n * d, |r, c| {
        if (r / d).abs_diff(c / d) <= 1 && r / d >= c / d {
            rng.random_range(-1.0..1.0)
        } else {
            0.0
        }
    });
    // AᵀA for lower block-bidiagonal A is block-tridiagonal
    let h = a.transpose() * &a + DMatrix::identity(n * d, n * d);
    for i in 0..n {
        for c in 0..d {
            for r in 0..d {
                s.diag[i * d * d + c * d + r] = h[(i * d + r, i * d + c)];
                if i > 0 {
                    s.upper[i * d * d + c * d + r] = h[((i - 1) * d + r, i * d + c)];
                }
            }
        }
    }
    assert!((s.to_dense() - &h).amax() < 1e-14);
    let m = Marginals::from_factor(
        Layout {
            bias: false,
            walk: 0,
            calib: 0,
        },
        &s.factor(0.0).unwrap(),
    );
    let inv = h.try_inverse().unwrap();
    for i in 0..n {
        let want = inv.view((i * d, i * d), (d, d));
        let got = m.sample(i).unwrap();
        assert!((got - want).amax() < 1e-12 * want.amax(), "block {i}");
        let b = m.bottom(i).unwrap();
        assert!((b - want.view((0, 0), (6, 6))).amax() < 1e-12 * want.amax());
        let t = m.top(i).unwrap();
        assert!((t - want.view((6, 6), (6, 6))).amax() < 1e-12 * want.amax());
    }
    assert!(m.sample(n).is_none());
}
