//! Tests of the ESKF: the transition's and the measurements' Jacobians
//! against central differences, the blocked update against the dense
//! Schmidt–Joseph form, the rebase, and the covariance over a long run.

use std::path::Path;

use nalgebra::{DMatrix, DVector, Isometry3, UnitQuaternion, Vector3, Vector6};

use super::*;
use crate::RobotModel;
use crate::sensors::imu::{ImuKind, ImuModel};

fn filter<'a>(m: &'a RobotModel, spec: &ImuSpec, anchored: End) -> Eskf<'a> {
    let cfg = EskfConfig {
        walk_states: true,
        calibration: Some([0.03, 0.02, 0.001]),
        calibration_common: [0.0; 3],
        calibration_consider: true,
        model_sigma: [1e-4, 1e-5],
        use_gyro: true,
        use_orientation: true,
    };
    let asm = Assumptions {
        noise: 5e-6,
        walk: 2e-5,
        dt: 0.05,
    };
    let u = vec![
        [0.050, 0.055, 0.052],
        [0.045, 0.041, 0.047],
        [0.060, 0.058, 0.052],
    ];
    let mut f = Eskf::new(
        &m.sections,
        &cfg,
        asm,
        Some(spec),
        anchored,
        &u,
        Isometry3::identity(),
    );
    // a generic nominal state
    f.anchor = Isometry3::new(Vector3::new(0.01, -0.02, 0.3), Vector3::new(0.1, -0.2, 0.3));
    f.walk = vec![[1e-4, -2e-4, 5e-5], [3e-5, 0.0, -1e-4], [-6e-5, 2e-4, 1e-4]];
    f.calib = vec![[0.02, -0.01, 5e-4], [-0.01, 0.02, 0.0], [0.03, 0.0, -5e-4]];
    f.gyro_bias = [
        Vector3::new(1e-3, -2e-3, 5e-4),
        Vector3::new(-1e-3, 0.0, 2e-3),
    ];
    f.ahrs_bias = [
        Vector3::new(2e-3, 1e-3, -3e-3),
        Vector3::new(0.0, -1e-3, 4e-3),
    ];
    let g = f.model(&u, true);
    f.x = lie::retract(&g, &Vector6::new(0.01, -0.02, 0.005, 1e-3, -2e-3, 5e-4));
    f
}

fn setup() -> (RobotModel, ImuSpec) {
    let m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    let imu = ImuModel::load(Path::new("models/imu/bmi088.toml")).unwrap();
    let mut spec = ImuSpec::new(imu, ImuKind::Both);
    spec.top = Isometry3::new(Vector3::new(0.0, 0.0, 0.002), Vector3::new(0.0, 0.0, 0.7));
    (m, spec)
}

/// A full, generic SPD matrix `A Aᵀ` (entries of `A` ~ `scale`, its
/// diagonal 10 `scale` more).
fn generic_covariance(n: usize, scale: f64) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |i, j| {
        ((i * 7 + j * 3) % 11) as f64 * scale + if i == j { 10.0 * scale } else { 0.0 }
    });
    &a * a.transpose()
}

fn unit(n: usize, i: usize, h: f64) -> DVector<f64> {
    let mut v = DVector::zeros(n);
    v[i] = h;
    v
}

#[test]
fn transition_matches_central_differences() {
    let (m, spec) = setup();
    for (end, gyro) in [
        (End::Bottom, None),
        (End::Top, None),
        (End::Bottom, Some(Vector3::new(0.2, -0.1, 0.05))),
    ] {
        let f0 = filter(&m, &spec, end);
        let u = vec![
            [0.051, 0.054, 0.053],
            [0.046, 0.040, 0.047],
            [0.059, 0.059, 0.051],
        ];
        let mut a = f0.clone();
        let (phi, _) = a.transition(&u, gyro);
        let n = f0.layout.n;
        let h = 1e-6;
        for i in 0..n {
            let mut p = f0.clone();
            p.inject(&unit(n, i, h));
            p.transition(&u, gyro);
            let mut q = f0.clone();
            q.inject(&unit(n, i, -h));
            q.transition(&u, gyro);
            let d = (lie::local(&a.x, &p.x) - lie::local(&a.x, &q.x)) / (2.0 * h);
            for r in 0..6 {
                assert!(
                    (d[r] - phi[(r, i)]).abs() < 1e-5 * (1.0 + phi[(r, i)].abs()),
                    "{end:?} gyro {} column {i} row {r}: {} vs {}",
                    gyro.is_some(),
                    d[r],
                    phi[(r, i)]
                );
            }
        }
    }
}

fn dense(m: &Measurement, n: usize) -> DMatrix<f64> {
    let mut h = DMatrix::zeros(m.nu.len(), n);
    for (c, b) in &m.h {
        let mut v = h.view_mut((0, *c), (b.nrows(), b.ncols()));
        v += b;
    }
    h
}

#[test]
fn measurements_match_central_differences() {
    let (m, spec) = setup();
    let u = vec![
        [0.050, 0.055, 0.052],
        [0.045, 0.041, 0.047],
        [0.060, 0.058, 0.052],
    ];
    for end in [End::Bottom, End::Top] {
        let f0 = filter(&m, &spec, end);
        let n = f0.layout.n;
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.1, -0.2, 0.35));
        type Meas<'b> = Box<dyn Fn(&mut Eskf<'b>) -> Measurement + 'b>;
        let cases: Vec<(&str, Meas)> = vec![
            ("model", {
                let u = u.clone();
                Box::new(move |f: &mut Eskf| f.model_measurement(&u))
            }),
            (
                "ahrs bottom",
                Box::new(move |f: &mut Eskf| f.ahrs_measurement(0, &q).unwrap()),
            ),
            (
                "ahrs top",
                Box::new(move |f: &mut Eskf| f.ahrs_measurement(1, &q).unwrap()),
            ),
        ];
        for (name, meas) in &cases {
            let mut a = f0.clone();
            let m0 = meas(&mut a);
            let hm = dense(&m0, n);
            let h = 1e-6;
            for i in 0..n {
                let mut p = f0.clone();
                p.inject(&unit(n, i, h));
                let mut q = f0.clone();
                q.inject(&unit(n, i, -h));
                // ν(x ⊕ δ) ≈ ν(x) − H δ
                let d = -(meas(&mut p).nu - meas(&mut q).nu) / (2.0 * h);
                for r in 0..d.len() {
                    assert!(
                        (d[r] - hm[(r, i)]).abs() < 1e-5 * (1.0 + hm[(r, i)].abs()),
                        "{name} {end:?} column {i} row {r}: {} vs {}",
                        d[r],
                        hm[(r, i)]
                    );
                }
            }
        }
    }
}

#[test]
fn update_equals_the_dense_schmidt_joseph_form() {
    // P' = (I − K H) P (I − K H)ᵀ + K R Kᵀ and δx = K ν with
    // K = P Hᵀ S⁻¹, its consider rows set to zero, all dense
    let (m, spec) = setup();
    let u = vec![
        [0.051, 0.054, 0.053],
        [0.046, 0.040, 0.047],
        [0.059, 0.059, 0.051],
    ];
    let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.1, -0.2, 0.35));
    for (end, consider) in [(End::Bottom, true), (End::Top, true), (End::Bottom, false)] {
        for which in 0..3 {
            let mut f = filter(&m, &spec, end);
            f.consider = consider;
            let n = f.layout.n;
            f.p = generic_covariance(n, 1e-3);
            let meas = match which {
                0 | 1 => f.ahrs_measurement(which, &q).unwrap(),
                _ => f.model_measurement(&u),
            };
            let h = dense(&meas, n);
            let r = DMatrix::from_iterator(3, 3, meas.r.iter().copied());
            let p = f.p.clone();
            let s = &h * &p * h.transpose() + &r;
            let mut k = &p * h.transpose() * s.try_inverse().unwrap();
            let (c, cw) = (f.layout.calib.unwrap(), 3 * f.calib.len());
            if consider {
                k.rows_mut(c, cw).fill(0.0);
            }
            let ikh = DMatrix::identity(n, n) - &k * &h;
            let expect = &ikh * &p * ikh.transpose() + &k * &r * k.transpose();
            let dx = &k * DVector::from_iterator(3, meas.nu.iter().copied());
            let before = f.clone();
            assert!(f.update(&meas));
            let err = (&f.p - &expect).amax() / p.amax();
            assert!(
                err < 1e-12,
                "{end:?} {which} consider {consider}: P off by {err:e}"
            );
            assert!(
                (&f.p - f.p.transpose()).amax() == 0.0,
                "P exactly symmetric"
            );
            if consider {
                assert_eq!(
                    f.p.view((c, c), (cw, cw)),
                    p.view((c, c), (cw, cw)),
                    "the consider block keeps its value"
                );
            }
            // the nominal state moved by δx = K ν
            let mut got = DVector::zeros(n);
            got.rows_mut(0, 6)
                .copy_from(&lie::local(&before.anchor, &f.anchor));
            got.rows_mut(6, 6).copy_from(&lie::local(&before.x, &f.x));
            let (b, g) = (f.layout.ahrs.unwrap(), f.layout.gyro.unwrap());
            for d in 0..2 {
                got.rows_mut(b + 3 * d, 3)
                    .copy_from(&(f.ahrs_bias[d] - before.ahrs_bias[d]));
                got.rows_mut(g + 3 * d, 3)
                    .copy_from(&(f.gyro_bias[d] - before.gyro_bias[d]));
            }
            let w = f.layout.walk.unwrap();
            for s in 0..f.walk.len() {
                for i in 0..3 {
                    got[w + 3 * s + i] = f.walk[s][i] - before.walk[s][i];
                    got[c + 3 * s + i] = f.calib[s][i] - before.calib[s][i];
                }
            }
            let err = (&got - &dx).amax() / dx.amax();
            assert!(err < 1e-9, "{end:?} {which}: δx off by {err:e}");
            assert!(dx.amax() > 1e-6, "a correction that could be wrong");
        }
    }
}

#[test]
fn rebase_then_inverse_rebase_is_the_identity() {
    let (m, spec) = setup();
    let mut f = filter(&m, &spec, End::Bottom);
    // a full, generic covariance
    let n = f.layout.n;
    f.p = generic_covariance(n, 1e-4);
    let (x0, a0, p0) = (f.x, f.anchor, f.p.clone());
    f.rebase();
    assert!(
        (f.p.clone() - &p0).amax() > 1e-9,
        "the rebase changes the covariance"
    );
    f.rebase();
    assert!(lie::local(&x0, &f.x).amax() < 1e-12);
    assert!(lie::local(&a0, &f.anchor).amax() < 1e-12);
    assert!(
        (f.p.clone() - p0).amax() < 1e-15,
        "{}",
        (f.p.clone() - &f.p).amax()
    );
    assert_eq!(f.anchored, End::Bottom);
}

#[test]
fn covariance_stays_symmetric_positive_definite_over_a_million_steps() {
    // every block (42 states), every update, a rebase every 100 steps and
    // the gyro on every other one
    let (m, spec) = setup();
    let mut f = filter(&m, &spec, End::Bottom);
    assert_eq!(f.layout.n, 42);
    let q = UnitQuaternion::from_scaled_axis(Vector3::new(1e-3, -2e-3, 5e-4));
    for k in 0..1_000_000usize {
        let t = k as f64 * 0.05;
        let u: Vec<Tendons> = (0..3)
            .map(|s| {
                let mut l = [0.0; 3];
                for (i, x) in l.iter_mut().enumerate() {
                    *x = 0.045 + 0.01 * (0.3 * t * (1.0 + 0.2 * s as f64) + 2.1 * i as f64).sin();
                }
                l
            })
            .collect();
        if k % 100 == 99 {
            f.rebase();
        }
        let gyro = (k % 2 == 0).then_some(Vector3::new(1e-3, 0.0, -2e-3));
        f.predict(&u, gyro);
        f.update_model(&u);
        f.update_ahrs(0, &q);
        f.update_ahrs(1, &q);
        f.update_zupt(&Vector3::new(0.0, 1e-3, 0.0));
        if k % 1000 == 999 {
            let p = f.p.clone();
            assert!((&p - p.transpose()).amax() == 0.0, "step {k}");
            assert!(p.cholesky().is_some(), "step {k}: not positive definite");
            let (a, b) = f.world();
            assert!(a.cov.unwrap().cholesky().is_some() && b.cov.unwrap().cholesky().is_some());
        }
    }
}

#[test]
fn rebase_jacobian_matches_central_differences() {
    let a = Isometry3::new(Vector3::new(0.01, -0.02, 0.3), Vector3::new(0.1, -0.2, 0.3));
    let x = Isometry3::new(Vector3::new(0.02, 0.01, 0.15), Vector3::new(-0.3, 0.2, 0.1));
    let g = rebase_jacobian(&x);
    let h = 1e-6;
    for i in 0..12 {
        let mut e = Vector6::zeros();
        e[i % 6] = h;
        let f = |s: f64| {
            let (aa, xx) = if i < 6 {
                (lie::retract(&a, &(e * s)), x)
            } else {
                (a, lie::retract(&x, &(e * s)))
            };
            (aa * xx, xx.inverse())
        };
        let (ap, xp) = f(1.0);
        let (am, xm) = f(-1.0);
        let da = (lie::local(&(a * x), &ap) - lie::local(&(a * x), &am)) / (2.0 * h);
        let dx = (lie::local(&x.inverse(), &xp) - lie::local(&x.inverse(), &xm)) / (2.0 * h);
        for r in 0..6 {
            assert!((da[r] - g[(r, i)]).abs() < 1e-7);
            assert!((dx[r] - g[(6 + r, i)]).abs() < 1e-7);
        }
    }
}

#[test]
fn live_rows_are_the_nonzero_runs_split_at_the_consider_bounds() {
    // rows 1-2, 4-8 and 10 are nonzero (in one column or another)
    let mut w = [vec![0.0; 11], vec![0.0; 11], vec![0.0; 11]];
    for (k, i) in [1, 2, 4, 5, 6, 7, 8, 10].into_iter().enumerate() {
        w[k % 3][i] = 1.0 + i as f64;
    }
    let mut live = Vec::new();
    Eskf::live_rows(&w[0], &w[1], &w[2], &(5..7), &mut live);
    let want = [
        (1..3, false),
        (4..5, false),
        (5..7, true),
        (7..9, false),
        (10..11, false),
    ];
    assert_eq!(live, want);
    // no consider block; a run reaching the last row
    Eskf::live_rows(&w[0], &w[1], &w[2], &(11..11), &mut live);
    assert_eq!(live, [(1..3, false), (4..9, false), (10..11, false)]);
    // a consider block covering a whole run and cutting another
    Eskf::live_rows(&w[0], &w[1], &w[2], &(0..5), &mut live);
    assert_eq!(
        live,
        [(1..3, true), (4..5, true), (5..9, false), (10..11, false)]
    );
}
