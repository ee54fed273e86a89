//! Tests of the EKF: the Euler frame and the matrix prediction against the
//! quaternion forms, the Jacobians against central differences, the
//! blocked products against the dense ones, the rebase, the update (the
//! cross-covariance, angle wrapping) and the covariance over a long run.

use super::*;
use crate::RobotModel;
use crate::estimation::model::relative;
use std::path::Path;

fn num6(f: impl Fn(&Vector6<f64>) -> Vector6<f64>) -> Matrix6<f64> {
    let h = 1e-7;
    let mut j = Matrix6::zeros();
    for c in 0..6 {
        let mut e = Vector6::zeros();
        e[c] = h;
        j.set_column(c, &((f(&e) - f(&(-e))) / (2.0 * h)));
    }
    j
}

fn state() -> Vector6<f64> {
    Vector6::new(0.012, -0.004, 0.15, 0.2, -0.3, 2.5)
}

#[test]
fn euler_frame_and_the_matrix_prediction_match_the_quaternion_forms() {
    for mu in [
        state(),
        Vector6::new(0.1, -0.2, 0.3, -3.1, 1.4, 2.9),
        Vector6::new(0.0, 0.0, 0.0, 0.0, -1.5, -3.1),
    ] {
        let fr = EulerFrame::of(&mu);
        assert!((fr.r - rot(&mu)).amax() < 1e-15);
        assert!((fr.e - lie::euler_rate(&rpy_of(&mu))).amax() < 1e-15);
        assert!((fr.ei - lie::euler_rate_inv(&rpy_of(&mu))).amax() < 1e-12);
        let delta = Isometry3::new(
            Vector3::new(0.001, 0.002, -0.003),
            Vector3::new(0.01, -0.02, 0.03),
        );
        let (m0, f0) = predict_state(&mu, &delta);
        let (m1, f1, fr1) = predict_state_in(&mu, &fr, &delta);
        let mut d = m1 - m0;
        for i in 3..6 {
            d[i] = lie::wrap(d[i]);
        }
        assert!(d.amax() < 1e-13, "{d}");
        assert!((f1 - f0).amax() < 1e-10, "{f1}\n{f0}");
        assert_eq!(fr1, EulerFrame::of(&m1));
        let g = Matrix6::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 * 0.1 + (i == j) as u8 as f64);
        let (a, b) = (tangent_to_state_in(&fr, &g), tangent_to_state(&mu, &g));
        assert!((a - b).amax() < 1e-12 * b.amax(), "{a}\n{b}");
    }
}

#[test]
fn prediction_rebase_and_tangent_jacobians_match_central_differences() {
    let mu = state();
    let delta = Isometry3::new(
        Vector3::new(0.001, 0.002, -0.003),
        Vector3::new(0.01, -0.02, 0.03),
    );
    let (m0, f) = predict_state(&mu, &delta);
    let nf = num6(|e| {
        let (m, _) = predict_state(&(mu + e), &delta);
        let mut d = m - m0;
        for i in 3..6 {
            d[i] = lie::wrap(d[i]);
        }
        d
    });
    assert!((nf - f).amax() < 1e-6, "F\n{nf}\n{f}");
    let (r0, g) = rebase_state(&mu);
    let ng = num6(|e| {
        let (m, _) = rebase_state(&(mu + e));
        let mut d = m - r0;
        for i in 3..6 {
            d[i] = lie::wrap(d[i]);
        }
        d
    });
    assert!((ng - g).amax() < 1e-6, "G\n{ng}\n{g}");
    // J_μ: Euler perturbation → tangent
    let x = pose_of(&mu);
    let nt = num6(|e| lie::local(&x, &pose_of(&(mu + e))));
    assert!((nt - to_tangent(&mu)).amax() < 1e-6);
    assert!((to_tangent(&mu) * from_tangent(&mu) - Matrix6::identity()).amax() < 1e-12);
    // W: a tendon error at u_k, through the Jacobian
    let m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    let u = vec![
        [0.050, 0.055, 0.052],
        [0.045, 0.041, 0.047],
        [0.060, 0.058, 0.052],
    ];
    for end in [End::Bottom, End::Top] {
        let mut jt = TangentJac::zeros(9);
        let g1 = relative_jacobians(&m.sections, end, &u, &[], &mut jt, None);
        let g0 = relative(
            &m.sections,
            end,
            &[
                [0.050, 0.054, 0.052],
                [0.045, 0.042, 0.047],
                [0.060, 0.058, 0.051],
            ],
        );
        let (mm, _) = predict_state(&mu, &(g0.inverse() * g1));
        let w = from_tangent(&mm) * &jt;
        let h = 1e-7;
        for c in 0..9 {
            let (mut up, mut um) = (u.clone(), u.clone());
            up[c / 3][c % 3] += h;
            um[c / 3][c % 3] -= h;
            let f = |uu: &Vec<Tendons>| {
                predict_state(&mu, &(g0.inverse() * relative(&m.sections, end, uu))).0
            };
            let mut d = (f(&up) - f(&um)) / (2.0 * h);
            for i in 3..6 {
                d[i] = lie::wrap(d[i] * 2.0 * h) / (2.0 * h);
            }
            assert!((d - w.column(c)).amax() < 1e-5, "W {end:?} {c}");
        }
    }
}

fn ekf(m: &RobotModel) -> Ekf<'_> {
    let u = vec![[0.045; 3]; 3];
    Ekf::new(
        &m.sections,
        End::Bottom,
        &u,
        Isometry3::identity(),
        5e-6,
        2e-5,
        0.05,
        &EkfConfig {
            prediction: Prediction::Increment,
            q_scale: 1.0,
            r_scale: 1.0,
        },
    )
}

#[test]
fn block_products_match_the_dense_ones() {
    let p = Matrix6::from_fn(|i, j| ((i * 5 + j * 3) % 7) as f64 + if i == j { 9.0 } else { 0.0 });
    let p = p * p.transpose();
    let a = Matrix3::from_fn(|i, j| (i as f64 - j as f64) * 0.3 + 0.1);
    let b = Matrix3::from_fn(|i, j| (i * j) as f64 * 0.2 + if i == j { 1.0 } else { 0.0 });
    let mut m = Matrix6::identity();
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&a);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&b);
    assert!((sandwich(&p, &a, &b) - m * p * m.transpose()).amax() < 1e-9);
    let mu = state();
    let ti = from_tangent(&mu);
    assert!((tangent_to_state(&mu, &p) - ti * p * ti.transpose()).amax() < 1e-9);
}

#[test]
fn rebase_then_inverse_rebase_is_the_identity() {
    let m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    let mut f = ekf(&m);
    f.mu = state();
    let a = Matrix6::from_fn(|i, j| {
        ((i * 5 + j * 3) % 7) as f64 * 1e-3 + if i == j { 1e-2 } else { 0.0 }
    });
    f.p = a * a.transpose();
    let (mu0, p0) = (f.mu, f.p);
    let (new, g) = rebase_state(&mu0);
    let (back, g2) = rebase_state(&new);
    assert!((back - mu0).amax() < 1e-12);
    let p1 = g * p0 * g.transpose();
    assert!((p1 - p0).amax() > 1e-6);
    assert!((g2 * p1 * g2.transpose() - p0).amax() < 1e-12);
    assert!((g2 * g - Matrix6::identity()).amax() < 1e-12);
    // and through the filter (state and covariance; the anchor moves on)
    f.rebase();
    f.rebase();
    assert!((f.mu - mu0).amax() < 1e-12);
    assert!((f.p - p0).amax() < 1e-12);
}

#[test]
fn an_orientation_innovation_moves_the_position_through_the_cross_covariance() {
    let m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    let mut f = ekf(&m);
    // bend the robot (S-shape) so tendon errors tilt and shift the top together
    for k in 1..=50 {
        let a = k as f64 / 50.0;
        let u = vec![
            [0.045 - 0.002 * a, 0.045 + 0.001 * a, 0.045 + 0.001 * a],
            [0.045; 3],
            [0.045 + 0.002 * a, 0.045 - 0.001 * a, 0.045 - 0.001 * a],
        ];
        f.predict(&u);
    }
    let cross = f.p.fixed_view::<3, 3>(0, 3).amax();
    assert!(cross > 0.0, "position–orientation cross-covariance");
    let p0 = f.mu.fixed_rows::<3>(0).into_owned();
    let z = Vector3::new(f.mu[3] + 2e-3, f.mu[4] - 1e-3, f.mu[5]);
    f.update(&z, &(Matrix3::identity() * 1e-6));
    let moved = (f.mu.fixed_rows::<3>(0) - p0).norm();
    assert!(moved > 1e-6, "the position moved by {moved} m");
}

#[test]
fn innovations_wrap_across_pi() {
    let m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    let mut f = ekf(&m);
    f.mu[5] = std::f64::consts::PI - 0.01;
    f.p = Matrix6::identity() * 1e-4;
    // measured yaw just across −π: the innovation is +0.02, not −2π + 0.02
    let z = Vector3::new(f.mu[3], f.mu[4], -std::f64::consts::PI + 0.01);
    f.update(&z, &(Matrix3::identity() * 1e-4));
    let yaw = f.mu[5];
    assert!(yaw.abs() > 3.13, "yaw jumped to {yaw}");
    // halfway between the two, i.e. at ±π
    assert!(
        (lie::wrap(yaw - std::f64::consts::PI)).abs() < 1e-6,
        "{yaw}"
    );
    assert!(f.mu.iter().all(|x| x.is_finite()));
}

#[test]
fn covariance_stays_symmetric_positive_definite_over_a_million_steps() {
    let m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    let mut f = ekf(&m);
    let sigma = Matrix3::identity() * 1e-6;
    let mut u = vec![[0.045; 3]; 3];
    for k in 0..1_000_000usize {
        let t = k as f64 * 1e-3;
        for (s, l) in u.iter_mut().enumerate() {
            for (i, x) in l.iter_mut().enumerate() {
                *x = 0.045 + 0.012 * (t * (1.0 + 0.3 * s as f64) + 2.1 * i as f64).sin();
            }
        }
        if k % 5000 == 4999 {
            f.rebase();
        }
        f.predict(&u);
        let z = Vector3::new(f.mu[3] + 1e-4, f.mu[4] - 1e-4, f.mu[5]);
        f.update(&z, &sigma);
        if k % 10_000 == 0 || k == 999_999 {
            assert!(
                (f.p - f.p.transpose()).amax() == 0.0,
                "step {k}: not symmetric"
            );
            assert!(
                f.p.cholesky().is_some(),
                "step {k}: not positive definite\n{}",
                f.p
            );
            let (_, e) = f.world();
            assert!(
                e.cov.unwrap().cholesky().is_some(),
                "step {k}: world covariance"
            );
        }
    }
}
