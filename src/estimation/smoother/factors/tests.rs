//! Tests of the factors: every analytic Jacobian against central
//! differences, residuals against their definitions, and the whitened,
//! robust-weighted linearisation.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3, Vector6};

use super::*;
use crate::estimation::smoother::noise::Gaussian;
use crate::estimation::smoother::robust::Robust;
use crate::estimation::smoother::se3;
use crate::estimation::smoother::variables::{BiasKey, Key, Layout, PoseKey, SampleState, Values};
use crate::geometry::lie::{exp_so3, retract};
use crate::geometry::pipe::Pipe;
use crate::locomotion::gait::End;

fn pose(a: [f64; 6]) -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(a[3], a[4], a[5]),
        Vector3::new(a[0], a[1], a[2]),
    )
}

const H: f64 = 1e-6;

fn e6(c: usize) -> Vector6<f64> {
    let mut e = Vector6::zeros();
    e[c] = H;
    e
}

/// Central differences of `f` under right perturbations `x ⊕ ξ`.
fn num_pose<const R: usize>(
    x: &Isometry3<f64>,
    f: impl Fn(&Isometry3<f64>) -> nalgebra::SVector<f64, R>,
) -> nalgebra::SMatrix<f64, R, 6> {
    let mut j = nalgebra::SMatrix::<f64, R, 6>::zeros();
    for c in 0..6 {
        let d = (f(&retract(x, &e6(c))) - f(&retract(x, &(-e6(c))))) / (2.0 * H);
        j.set_column(c, &d);
    }
    j
}

fn num_vec(b: &Vector3<f64>, f: impl Fn(&Vector3<f64>) -> Vector3<f64>) -> Matrix3<f64> {
    let mut j = Matrix3::zeros();
    for c in 0..3 {
        let mut e = Vector3::zeros();
        e[c] = H;
        j.set_column(c, &((f(&(b + e)) - f(&(b - e))) / (2.0 * H)));
    }
    j
}

fn poses() -> Vec<(Isometry3<f64>, Isometry3<f64>, Isometry3<f64>)> {
    vec![
        (
            pose([0.3, -0.2, 1.1, 0.5, -1.0, 2.0]),
            pose([-0.7, 0.4, 0.2, 0.1, 0.3, -0.6]),
            pose([0.1, 0.9, -0.3, 0.2, 0.2, 0.1]),
        ),
        // nearly consistent (small residual, the usual case)
        {
            let a = pose([0.2, 0.1, -0.4, 0.01, 0.02, 0.1]);
            let z = pose([0.05, -0.1, 0.02, 0.003, -0.002, 0.06]);
            (a, a * z * pose([1e-5, -2e-5, 1e-5, 1e-6, 0.0, -2e-6]), z)
        },
        // exactly consistent (zero residual)
        {
            let a = pose([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
            let z = pose([0.3, 0.0, 0.0, 0.0, 0.0, 0.05]);
            (a, a * z, z)
        },
    ]
}

#[test]
fn prior_pose_jacobian() {
    for (x, _, z) in poses() {
        let (_, j) = prior_pose(&x, &z);
        let n = num_pose(&x, |x| prior_pose(x, &z).0);
        assert!((j - n).amax() < 1e-8, "{}", (j - n).amax());
    }
}

#[test]
fn between_pose_jacobians() {
    for (xi, xj, z) in poses() {
        let (_, ji, jj) = between_pose(&xi, &xj, &z);
        let ni = num_pose(&xi, |x| between_pose(x, &xj, &z).0);
        let nj = num_pose(&xj, |x| between_pose(&xi, x, &z).0);
        assert!((ji - ni).amax() < 1e-8, "{}", (ji - ni).amax());
        assert!((jj - nj).amax() < 1e-8, "{}", (jj - nj).amax());
    }
}

#[test]
fn between_matches_gtsam_definition() {
    // Independent: log of meas⁻¹·(Xi⁻¹ Xj) via the matrix exponential test of se3.
    let (xi, xj, z) = poses().remove(0);
    let (r, _, _) = between_pose(&xi, &xj, &z);
    let back = se3::exp(&r);
    let want = z.inverse() * xi.inverse() * xj;
    assert!((back.to_homogeneous() - want.to_homogeneous()).amax() < 1e-12);
}

#[test]
fn rotation_jacobian() {
    for (x, _, z) in poses() {
        let q = z.rotation;
        let (_, j) = rotation(&x, &q);
        let n = num_pose(&x, |x| rotation(x, &q).0);
        assert!((n.fixed_view::<3, 3>(0, 0) - j).amax() < 1e-8);
        assert!(n.fixed_view::<3, 3>(0, 3).amax() < 1e-9);
    }
}

#[test]
fn gyro_jacobians() {
    let omega = Vector3::new(0.4, -1.2, 0.7);
    let dt = 0.05;
    for (xi, xj, _) in poses() {
        for bias in [Vector3::new(0.01, 0.02, -0.03), Vector3::zeros()] {
            let (_, ji, jj, jb) = gyro(&xi, &xj, &bias, &omega, dt);
            let ni = num_pose(&xi, |x| gyro(x, &xj, &bias, &omega, dt).0);
            let nj = num_pose(&xj, |x| gyro(&xi, x, &bias, &omega, dt).0);
            let nb = num_vec(&bias, |b| gyro(&xi, &xj, b, &omega, dt).0);
            assert!((ni.fixed_view::<3, 3>(0, 0) - ji).amax() < 1e-8);
            assert!((nj.fixed_view::<3, 3>(0, 0) - jj).amax() < 1e-8);
            assert!(ni.fixed_view::<3, 3>(0, 3).amax() < 1e-9);
            assert!(nj.fixed_view::<3, 3>(0, 3).amax() < 1e-9);
            assert!((nb - jb).amax() < 1e-8, "{}", (nb - jb).amax());
        }
    }
}

#[test]
fn walk_coupling_jacobians() {
    let m = crate::RobotModel::load(std::path::Path::new("models/kresling-3.toml")).unwrap();
    let u = [
        [0.05, 0.06, 0.045],
        [0.045, 0.046, 0.044],
        [0.04, 0.05, 0.06],
    ];
    let w0 = [
        Vector3::new(1e-4, -2e-4, 5e-5),
        Vector3::new(0.0, 3e-4, -1e-4),
        Vector3::new(-2e-4, 0.0, 1e-4),
    ];
    for (b, t, _) in poses() {
        let (_, jb, jt, jw) = walk_coupling(&b, &t, &m.sections, &u, &w0).unwrap();
        let f = |b: &Isometry3<f64>, t: &Isometry3<f64>, w: &[Vector3<f64>]| {
            walk_coupling(b, t, &m.sections, &u, w).unwrap().0
        };
        let nb = num_pose(&b, |x| f(x, &t, &w0));
        let nt = num_pose(&t, |x| f(&b, x, &w0));
        assert!((nb - jb).amax() < 1e-7, "{}", (nb - jb).amax());
        assert!((nt - jt).amax() < 1e-7, "{}", (nt - jt).amax());
        for (k, j) in jw.iter().enumerate() {
            for c in 0..3 {
                let mut wp = w0;
                let mut wm = w0;
                wp[k][c] += H;
                wm[k][c] -= H;
                let d = (f(&b, &t, &wp) - f(&b, &t, &wm)) / (2.0 * H);
                let err = (d - j.column(c)).amax();
                assert!(
                    err < 1e-6 * (1.0 + d.amax()),
                    "section {k} tendon {c}: {err}"
                );
            }
        }
    }
}

#[test]
fn ahrs_rotation_jacobians() {
    for (x, _, z) in poses() {
        for bias in [Vector3::new(0.01, 0.02, -0.03), Vector3::zeros()] {
            let (_, jp, jb) = ahrs_rotation(&x, &bias, &z.rotation);
            let np = num_pose(&x, |x| ahrs_rotation(x, &bias, &z.rotation).0);
            let nb = num_vec(&bias, |b| ahrs_rotation(&x, b, &z.rotation).0);
            assert!((np.fixed_view::<3, 3>(0, 0) - jp).amax() < 1e-8);
            assert!(np.fixed_view::<3, 3>(0, 3).amax() < 1e-9);
            assert!((nb - jb).amax() < 1e-8, "{}", (nb - jb).amax());
        }
    }
}

#[test]
fn ahrs_residual_is_minus_the_noise_at_the_true_bias() {
    // R̃ = Exp(b + n) R: at the true pose and bias the residual is −n,
    // up to the BCH term ½ b × n (~1e-6 here)
    let x = pose([0.2, -0.1, 0.3, 0.0, 0.0, 0.0]);
    let b = Vector3::new(0.002, -0.001, 0.004);
    let n = Vector3::new(1e-4, 2e-4, -3e-4);
    let z = exp_so3(&(b + n)) * x.rotation;
    let (r, _, _) = ahrs_rotation(&x, &b, &z);
    assert!((r + n).amax() < 2e-6, "{r:?}");
    assert!(
        (r + n).amax() > 1e-9,
        "the BCH term is there: not a tautology"
    );
}

#[test]
fn gyro_residual_is_zero_for_consistent_rates() {
    let xi = pose([0.2, -0.1, 0.3, 0.0, 0.0, 0.0]);
    let omega = Vector3::new(0.5, 0.1, -0.2);
    let bias = Vector3::new(0.01, -0.02, 0.005);
    let dt = 0.02;
    let xj = Isometry3::from_parts(
        xi.translation,
        xi.rotation * exp_so3(&((omega - bias) * dt)),
    );
    assert!(gyro(&xi, &xj, &bias, &omega, dt).0.amax() < 1e-15);
}

fn pipes() -> Vec<Pipe> {
    vec![
        Pipe::straight(
            0.05,
            Point3::new(0.01, -0.02, 0.0),
            Vector3::new(0.1, 0.0, 1.0),
            2.0,
        )
        .unwrap(),
        Pipe::elbow(
            0.05,
            Point3::origin(),
            Vector3::z(),
            Vector3::x(),
            crate::geometry::pipe::ElbowSpec {
                run_in: 0.3,
                bend_radius: 0.2,
                angle: std::f64::consts::FRAC_PI_2,
                run_out: 0.3,
            },
        )
        .unwrap(),
    ]
}

#[test]
fn wall_jacobian() {
    for pipe in pipes() {
        for x in [
            pose([0.3, -0.2, 1.1, 0.02, -0.01, 0.1]),
            pose([-0.5, 0.1, 0.2, 0.1, 0.03, 0.45]),
        ] {
            for o in [Vector3::zeros(), Vector3::new(0.004, -0.002, 0.03)] {
                let (r, jphi, jrho) = wall(&x, &o, &pipe, 0.03);
                let n = num_pose(&x, |x| {
                    nalgebra::SVector::<f64, 1>::new(wall(x, &o, &pipe, 0.03).0)
                });
                for c in 0..3 {
                    assert!((n[(0, c)] - jphi[c]).abs() < 1e-7, "{n:?} {jphi:?}");
                    assert!((n[(0, 3 + c)] - jrho[c]).abs() < 1e-7, "{n:?} {jrho:?}");
                }
                // the residual is the contact point's distance from the
                // centreline less the wanted one
                let q = Point3::from(x.translation.vector + x.rotation * o);
                assert!((r - (pipe.closest(&q).distance - 0.03)).abs() < 1e-15);
            }
        }
    }
}

/// On the centreline itself the wall residual has a kink; its Jacobian is
/// then a subgradient (a unit normal of the tangent), not zero, so that a
/// point started on the axis can move off it.
#[test]
fn wall_jacobian_on_the_centreline_is_a_unit_normal() {
    for pipe in pipes() {
        let c = pipe.centreline.start();
        let x = Isometry3::translation(c.x, c.y, c.z);
        let (r, jphi, jrho) = wall(&x, &Vector3::zeros(), &pipe, 0.02);
        assert!((r + 0.02).abs() < 1e-12);
        assert!(jphi.amax() == 0.0);
        assert!((jrho.norm() - 1.0).abs() < 1e-12);
        let t = pipe.closest(&c).tangent;
        assert!(jrho.dot(&t).abs() < 1e-12);
    }
}

#[test]
fn residual_alone_equals_the_linearised_residual() {
    let (xi, xj, z) = poses().remove(0);
    let mut st = SampleState::new(xi, xj);
    st.bias_bottom = Vector3::new(0.01, -0.02, 0.03);
    let v = Values {
        layout: Layout {
            bias: true,
            walk: 0,
            calib: 0,
        },
        samples: vec![st, SampleState::new(xj, xi)],
    };
    let pipe = pipes().remove(1);
    let kinds = vec![
        FactorKind::PriorPose {
            key: PoseKey::new(End::Top, 1),
            measured: z,
        },
        FactorKind::BetweenPose {
            role: BetweenRole::Anchor,
            from: PoseKey::new(End::Bottom, 0),
            to: PoseKey::new(End::Bottom, 1),
            measured: z,
        },
        FactorKind::Rotation {
            key: PoseKey::new(End::Bottom, 0),
            measured: z.rotation,
        },
        FactorKind::Gyro {
            from: PoseKey::new(End::Bottom, 0),
            to: PoseKey::new(End::Bottom, 1),
            bias: BiasKey {
                disk: End::Bottom,
                sample: 0,
            },
            omega: Vector3::new(0.3, 0.1, -0.2),
            dt: 0.1,
        },
        FactorKind::PriorBias {
            key: BiasKey {
                disk: End::Bottom,
                sample: 0,
            },
            measured: Vector3::new(0.1, 0.0, 0.0),
        },
        FactorKind::BiasWalk {
            from: BiasKey {
                disk: End::Bottom,
                sample: 0,
            },
            to: BiasKey {
                disk: End::Top,
                sample: 1,
            },
        },
        FactorKind::Wall {
            key: PoseKey::new(End::Top, 0),
            offset: Vector3::new(0.001, 0.002, 0.03),
            distance: 0.02,
        },
    ];
    for kind in kinds {
        let m = residual_dim(&kind);
        let f = Factor {
            kind,
            noise: Gaussian::isotropic(m, 0.1).unwrap(),
            robust: Robust::None,
        };
        let a = f.residual(&v, Some(&pipe)).unwrap();
        let b = f.raw(&v, Some(&pipe)).unwrap().0;
        assert!((a - b).amax() < 1e-15, "{:?}", f.kind);
        assert!(a.amax() > 0.0);
    }
}

/// Every factor kind through the [`Factor`] interface: each Jacobian
/// block against central differences of the residual under the
/// variable's own perturbation (pose: `x ⊕ ξ`; bias: `b + δ`).
#[test]
fn every_factor_kind_jacobian_through_the_factor_interface() {
    let (xi, xj, z) = poses().remove(0);
    let layout = Layout {
        bias: true,
        walk: 0,
        calib: 0,
    };
    let mut s0 = SampleState::new(xi, xj);
    s0.bias_bottom = Vector3::new(0.01, -0.02, 0.03);
    s0.bias_top = Vector3::new(-0.03, 0.01, 0.02);
    let mut s1 = SampleState::new(xj * z, xi * z.inverse());
    s1.bias_bottom = Vector3::new(0.02, 0.0, -0.01);
    s1.bias_top = Vector3::new(0.0, 0.04, 0.01);
    let v = Values {
        layout,
        samples: vec![s0, s1],
    };
    let pipe = pipes().remove(1);
    let bb = |i| BiasKey {
        disk: End::Bottom,
        sample: i,
    };
    let kinds = vec![
        FactorKind::PriorPose {
            key: PoseKey::new(End::Bottom, 0),
            measured: z,
        },
        FactorKind::BetweenPose {
            role: BetweenRole::Coupling,
            from: PoseKey::new(End::Bottom, 1),
            to: PoseKey::new(End::Top, 1),
            measured: z,
        },
        FactorKind::BetweenPose {
            role: BetweenRole::Anchor,
            from: PoseKey::new(End::Top, 0),
            to: PoseKey::new(End::Top, 1),
            measured: Isometry3::identity(),
        },
        FactorKind::Rotation {
            key: PoseKey::new(End::Top, 1),
            measured: z.rotation,
        },
        FactorKind::Gyro {
            from: PoseKey::new(End::Bottom, 0),
            to: PoseKey::new(End::Bottom, 1),
            bias: bb(0),
            omega: Vector3::new(0.3, 0.1, -0.2),
            dt: 0.1,
        },
        FactorKind::PriorBias {
            key: bb(1),
            measured: Vector3::new(0.1, 0.0, 0.0),
        },
        FactorKind::BiasWalk {
            from: bb(0),
            to: bb(1),
        },
        FactorKind::Wall {
            key: PoseKey::new(End::Top, 0),
            offset: Vector3::new(0.001, 0.002, 0.03),
            distance: 0.02,
        },
    ];
    for kind in kinds {
        let m = residual_dim(&kind);
        let f = Factor {
            kind,
            noise: Gaussian::isotropic(m, 0.1).unwrap(),
            robust: Robust::None,
        };
        let (_, blocks) = f.raw(&v, Some(&pipe)).unwrap();
        assert_eq!(blocks.iter().flatten().count(), f.keys().len());
        for ((key, j), k2) in blocks.iter().flatten().zip(f.keys()) {
            assert_eq!(*key, k2);
            let o = layout.offset(key).unwrap();
            for c in 0..key.dim() {
                let at = |h: f64| {
                    let mut delta = vec![0.0; 18];
                    delta[o + c] = h;
                    let mut w = v.clone();
                    let i = key.sample();
                    w.samples[i] = w.samples[i].retract(layout, &delta);
                    f.residual(&w, Some(&pipe)).unwrap()
                };
                let num = (at(H) - at(-H)) / (2.0 * H);
                let err = (num - j.column(c)).amax();
                assert!(err < 1e-8, "{:?} key {key} column {c}: {err}", f.kind);
            }
            for c in key.dim()..6 {
                assert_eq!(j.column(c).amax(), 0.0);
            }
        }
    }
}

/// The calibrated coupling, with and without walks, and the calibration's
/// prior and step, through the [`Factor`] interface: each Jacobian block
/// against central differences of the residual; the residual at zero
/// calibration equals the walk coupling's (or the between factor's), and
/// at a non-zero one the between factor of the calibrated model's FK.
#[test]
fn calibrated_coupling_jacobians_and_residual() {
    use crate::estimation::smoother::variables::CalibKey;
    let m = crate::RobotModel::load(std::path::Path::new("models/kresling-3.toml")).unwrap();
    let u = vec![
        [0.05, 0.06, 0.045],
        [0.045, 0.046, 0.044],
        [0.04, 0.05, 0.06],
    ];
    let sections = std::sync::Arc::new(m.sections.clone());
    let (xi, xj, _) = poses().remove(0);
    for walk in [false, true] {
        let layout = Layout {
            bias: false,
            walk: if walk { 3 } else { 0 },
            calib: 3,
        };
        let mut s0 = SampleState::new(xi, xj);
        s0.walk = [
            Vector3::new(1e-4, -2e-4, 5e-5),
            Vector3::new(0.0, 3e-4, -1e-4),
            Vector3::new(-2e-4, 0.0, 1e-4),
        ];
        s0.calib = [
            Vector3::new(0.03, -0.02, 1e-3),
            Vector3::new(-0.01, 0.01, -5e-4),
            Vector3::new(0.02, 0.015, 2e-3),
        ];
        let mut s1 = s0;
        s1.calib[1] += Vector3::new(1e-3, -2e-3, 1e-4);
        let v = Values {
            layout,
            samples: vec![s0, s1],
        };
        let ck = |section, sample| CalibKey { section, sample };
        let coupling = FactorKind::CalibratedCoupling {
            from: PoseKey::new(End::Bottom, 1),
            to: PoseKey::new(End::Top, 1),
            sections: sections.clone(),
            tendons: u.clone(),
            walk,
        };
        let kinds = vec![
            coupling.clone(),
            FactorKind::PriorCalib { key: ck(2, 0) },
            FactorKind::CalibStep {
                from: ck(1, 0),
                to: ck(1, 1),
            },
        ];
        for kind in kinds {
            let dim = residual_dim(&kind);
            let f = Factor {
                kind,
                noise: Gaussian::isotropic(dim, 0.1).unwrap(),
                robust: Robust::None,
            };
            let (r, blocks) = f.raw(&v, None).unwrap();
            assert!((r - f.residual(&v, None).unwrap()).amax() < 1e-15);
            assert_eq!(blocks.iter().flatten().count(), f.keys().len());
            for ((key, j), k2) in blocks.iter().flatten().zip(f.keys()) {
                assert_eq!(*key, k2);
                let o = layout.offset(key).unwrap();
                for c in 0..key.dim() {
                    let at = |h: f64| {
                        let mut delta = vec![0.0; layout.dim()];
                        delta[o + c] = h;
                        let mut w = v.clone();
                        let i = key.sample();
                        w.samples[i] = w.samples[i].retract(layout, &delta);
                        f.residual(&w, None).unwrap()
                    };
                    let num = (at(H) - at(-H)) / (2.0 * H);
                    let err = (num - j.column(c)).amax();
                    assert!(
                        err < 1e-6 * (1.0 + num.amax()),
                        "walk {walk} {:?} key {key} column {c}: {err}",
                        f.kind
                    );
                }
            }
        }
        // the residual is the between factor of the calibrated model's FK
        let mut cal = Vec::new();
        let c: Vec<[f64; 3]> = s1.calib.iter().map(|c| [c.x, c.y, c.z]).collect();
        crate::estimation::model::calibrated(&m.sections, &c, &mut cal);
        let lengths: Vec<[f64; 3]> = (0..3)
            .map(|k| {
                let w = if walk { s1.walk[k] } else { Vector3::zeros() };
                [u[k][0] + w.x, u[k][1] + w.y, u[k][2] + w.z]
            })
            .collect();
        let z = crate::kinematics::tip(&cal, &lengths).unwrap();
        let want = se3::log(&(z.inverse() * xi.inverse() * xj));
        let f = Factor {
            kind: coupling,
            noise: Gaussian::isotropic(6, 0.1).unwrap(),
            robust: Robust::None,
        };
        let got = f.residual(&v, None).unwrap();
        assert!((got - want).amax() < 1e-12, "walk {walk}: {got} vs {want}");
        // and at zero calibration, the walk coupling's residual
        let mut v0 = v.clone();
        v0.samples[1].calib = [Vector3::zeros(); 3];
        let w: Vec<Vector3<f64>> = if walk {
            s1.walk.to_vec()
        } else {
            vec![Vector3::zeros(); 3]
        };
        let plain = walk_coupling(&xi, &xj, &m.sections, &u, &w).unwrap().0;
        assert!((f.residual(&v0, None).unwrap() - plain).amax() < 1e-12);
    }
}

#[test]
fn linearize_whitens_weights_and_keeps_keys() {
    let (xi, xj, z) = poses().remove(0);
    let mut v = Values {
        layout: Layout {
            bias: false,
            walk: 0,
            calib: 0,
        },
        samples: vec![SampleState::new(xi, xj)],
    };
    v.samples[0].top = xj;
    let f = Factor {
        kind: FactorKind::BetweenPose {
            role: BetweenRole::Coupling,
            from: PoseKey::new(End::Bottom, 0),
            to: PoseKey::new(End::Top, 0),
            measured: z,
        },
        noise: Gaussian::isotropic(6, 0.5).unwrap(),
        robust: Robust::Huber(1.0),
    };
    let lin = f.linearize(&v, None).unwrap();
    let (r, ji, jj) = between_pose(&xi, &xj, &z);
    let e = (r / 0.5).norm();
    assert!(e > 1.0, "the test needs the Huber branch");
    let s = (1.0 / e).sqrt();
    assert!((lin.r - r / 0.5 * s).amax() < 1e-12);
    assert!((lin.blocks[0].unwrap().1 - ji / 0.5 * s).amax() < 1e-12);
    assert!((lin.blocks[1].unwrap().1 - jj / 0.5 * s).amax() < 1e-12);
    assert!((lin.loss - (e - 0.5)).abs() < 1e-12);
    assert_eq!(
        f.keys(),
        vec![
            Key::Pose(PoseKey::new(End::Bottom, 0)),
            Key::Pose(PoseKey::new(End::Top, 0))
        ]
    );
}
