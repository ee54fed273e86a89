//! Tests of the block-tridiagonal Cholesky: solves against a dense solve,
//! the fixed-size kernels against the slice path, damping, and the report
//! of an indefinite block.

use super::*;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random SPD block-tridiagonal system `JᵀJ + I` from a random banded `J`.
fn random_system(n: usize, d: usize, seed: u64) -> BlockSystem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = BlockSystem::zeros(n, d);
    for i in 0..n {
        // a factor on samples (i−1, i) with a d × 2d Jacobian, plus a unary one
        let width = if i > 0 { 2 * d } else { d };
        let j = DMatrix::from_fn(d, width, |_, _| rng.random_range(-1.0..1.0));
        let h = j.transpose() * &j;
        let base = if i > 0 { (i - 1) * d } else { 0 };
        for c in 0..width {
            for r in 0..width {
                let (gi, gj) = (base + r, base + c);
                let (bi, bj) = (gi / d, gj / d);
                if bi == bj {
                    s.diag[bi * d * d + (gj % d) * d + gi % d] += h[(r, c)];
                } else if bi + 1 == bj {
                    s.upper[bj * d * d + (gj % d) * d + gi % d] += h[(r, c)];
                }
            }
        }
        for k in 0..d {
            s.diag[i * d * d + k * d + k] += 1.0;
        }
        for k in 0..d {
            s.rhs[i * d + k] = rng.random_range(-1.0..1.0);
        }
    }
    s
}

#[test]
fn solve_equals_dense_solve() {
    for (n, d) in [(1, 3), (2, 4), (7, 12), (5, 18)] {
        let s = random_system(n, d, 7 + n as u64);
        let dense = s.to_dense();
        let want = dense
            .clone()
            .cholesky()
            .unwrap()
            .solve(&DVector::from_column_slice(&s.rhs));
        let mut x = s.rhs.clone();
        let f = s.factor(0.0).unwrap();
        f.solve_in_place(&mut x);
        let err = (DVector::from_column_slice(&x) - &want).amax();
        assert!(err < 1e-10 * want.amax().max(1.0), "n {n} d {d}: {err}");
        let ld = dense
            .cholesky()
            .unwrap()
            .l()
            .diagonal()
            .map(|v| v.ln())
            .sum()
            * 2.0;
        assert!((f.log_det() - ld).abs() < 1e-9);
    }
}

#[test]
fn fixed_size_and_slice_kernels_agree() {
    // every layout's size (12 to 27 in steps of 3)
    for d in (12..=27).step_by(3) {
        let s = random_system(6, d, 40 + d as u64);
        let mut fast = BlockCholesky::empty();
        s.factor_into(0.1, &mut fast).unwrap();
        let mut slow = BlockCholesky {
            n: 6,
            d,
            linv: vec![0.0; 6 * d * d],
            u: vec![0.0; 6 * d * d],
        };
        s.factor_slices(0.1, &mut slow).unwrap();
        assert!(
            fast.linv
                .iter()
                .zip(&slow.linv)
                .all(|(a, b)| (a - b).abs() < 1e-10)
        );
        assert!(
            fast.u[d * d..]
                .iter()
                .zip(&slow.u[d * d..])
                .all(|(a, b)| (a - b).abs() < 1e-10)
        );
        let (mut x, mut y) = (s.rhs.clone(), s.rhs.clone());
        fast.solve_in_place(&mut x);
        slow.solve_slices(&mut y);
        assert!(x.iter().zip(&y).all(|(a, b)| (a - b).abs() < 1e-10));
    }
}

#[test]
fn damping_adds_scaled_diagonal() {
    let s = random_system(4, 5, 3);
    let lambda = 0.3;
    let mut dense = s.to_dense();
    for j in 0..dense.nrows() {
        dense[(j, j)] *= 1.0 + lambda;
    }
    let want = dense
        .cholesky()
        .unwrap()
        .solve(&DVector::from_column_slice(&s.rhs));
    let mut x = s.rhs.clone();
    s.factor(lambda).unwrap().solve_in_place(&mut x);
    assert!((DVector::from_column_slice(&x) - want).amax() < 1e-10);
}

#[test]
fn indefinite_block_is_reported() {
    let mut s = random_system(3, 2, 1);
    // make block 2 indefinite
    s.diag[2 * 4] = -100.0;
    assert_eq!(s.factor(0.0).unwrap_err(), 2);
}
