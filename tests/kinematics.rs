//! PCC kinematics against independent computations, limits and invariants.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::PI;
use std::path::Path;

use kresling::kinematics::{self, Arc, Tendons};
use kresling::{RobotModel, SectionModel};
use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

fn section(r: f64, l: f64) -> SectionModel {
    SectionModel {
        tendon_radius: r,
        link_length: l,
        body_radius: 0.01,
        tendon_range: [0.0, 1.0],
        rest_lengths: [0.05; 3],
        links: 4,
        length_scale: 1.0,
        dynamics: Default::default(),
    }
}

/// The brief's formulas written out literally (θ from g, φ by atan2,
/// R = Rz(φ)Ry(θ)Rz(−φ), position with 1/κ), valid away from θ = 0.
fn reference_pose(l: &Tendons, r: f64) -> (f64, f64, Matrix3<f64>, Vector3<f64>) {
    let s = (l[0] + l[1] + l[2]) / 3.0;
    let g = l[0] * l[0] + l[1] * l[1] + l[2] * l[2] - l[0] * l[1] - l[0] * l[2] - l[1] * l[2];
    let theta = 2.0 * g.sqrt() / (3.0 * r);
    let phi = (3.0 * (l[1] - l[2])).atan2(3f64.sqrt() * (l[1] + l[2] - 2.0 * l[0]));
    let kappa = theta / s;
    let rz = |a: f64| Rotation3::from_axis_angle(&Vector3::z_axis(), a);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), theta);
    let rot = (rz(phi) * ry * rz(-phi)).into_inner();
    let p = Vector3::new(
        (1.0 - theta.cos()) / kappa * phi.cos(),
        (1.0 - theta.cos()) / kappa * phi.sin(),
        theta.sin() / kappa,
    );
    (theta, phi, rot, p)
}

#[test]
fn errata_check_numbers() {
    // one section, r = 0.019 m, L = 0, tendons (0.060, 0.080, 0.100) m
    let arc = Arc::from_tendons(&[0.060, 0.080, 0.100], 0.019);
    assert!(
        (arc.theta() - 1.215474).abs() < 5e-7,
        "theta {}",
        arc.theta()
    );
    assert!(
        (arc.phi() - (-30f64).to_radians()).abs() < 1e-12,
        "phi {}",
        arc.phi()
    );
    let p = arc.end_pose().translation.vector;
    let want = Vector3::new(0.0371701, -0.0214602, 0.0617066);
    assert!((p - want).amax() < 5e-8, "tip {p:?}");
    // and through the model file and the chain
    let m = RobotModel::load(Path::new("models/paper-rob590.toml")).unwrap();
    let tip = kinematics::tip(&m.sections, &[[0.060, 0.080, 0.100]]).unwrap();
    assert!((tip.translation.vector - want).amax() < 5e-8);
}

#[test]
fn straight_case_is_a_plain_translation() {
    let sec = section(0.019, 0.01);
    let tip = kinematics::tip(&[sec], &[[0.06, 0.06, 0.06]]).unwrap();
    assert!((tip.translation.vector - Vector3::new(0.0, 0.0, 0.07)).norm() < 1e-15);
    assert!(tip.rotation.angle() < 1e-15);
    let arc = Arc::from_tendons(&[0.06; 3], 0.019);
    assert_eq!(arc.theta(), 0.0);
    assert_eq!(arc.phi(), 0.0);
    assert_eq!(arc.kappa(), 0.0);
}

#[test]
fn matches_literal_formulas_and_rotation_convention() {
    let cases: [Tendons; 5] = [
        [0.06, 0.08, 0.10],
        [0.02, 0.04, 0.06],
        [0.08, 0.01, 0.09],
        [0.045, 0.075, 0.12],
        [0.05, 0.05, 0.03],
    ];
    for l in cases {
        let (theta, phi, rot, p) = reference_pose(&l, 0.019);
        let arc = Arc::from_tendons(&l, 0.019);
        assert!((arc.theta() - theta).abs() < 1e-12);
        assert!((arc.phi() - phi).abs() < 1e-12);
        let (r2, p2) = arc.end_frame();
        assert!((r2 - rot).amax() < 1e-12);
        assert!((p2 - p).amax() < 1e-12);
        let iso = arc.end_pose();
        assert!((iso.rotation.to_rotation_matrix().into_inner() - rot).amax() < 1e-12);
        assert!((iso.translation.vector - p).amax() < 1e-12);
        assert!((iso.rotation.norm() - 1.0).abs() < 1e-14);
    }
}

#[test]
fn end_tangent_is_rotation_z_axis() {
    for l in [[0.06, 0.08, 0.10], [0.03, 0.05, 0.04], [0.1, 0.02, 0.07]] {
        let arc = Arc::from_tendons(&l, 0.015);
        let h = 1e-6;
        let t = (arc.fraction(1.0 + h).end_point() - arc.fraction(1.0 - h).end_point())
            / (2.0 * h * arc.s);
        let z = arc.end_pose().rotation * Vector3::z();
        assert!((t - z).norm() < 1e-8, "{t:?} vs {z:?}");
        assert!((t.norm() - 1.0).abs() < 1e-8, "unit speed");
    }
}

#[test]
fn sampled_backbone_length_converges_to_arc_length() {
    let m = RobotModel::from_str(
        Path::new("inline.toml"),
        "name='x'\n[[sections]]\ntendon_radius=0.019\nlink_length=0.0\nbody_radius=0.01\ntendon_range=[0,0.2]\nrest_lengths=[0.06,0.06,0.06]\nlinks=3\n",
    )
    .unwrap();
    let l = [[0.06, 0.08, 0.10]];
    let chain = kinematics::forward(&m.sections, &l, &Isometry3::identity()).unwrap();
    let mut prev_err = f64::INFINITY;
    for k in [4, 8, 16, 64, 256] {
        let pts = chain.backbone(k);
        let len: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let err = 0.08 - len;
        assert!(err > 0.0, "a chord polygon is shorter than the arc");
        assert!(
            err < prev_err / 3.0,
            "error must shrink (quadratically) with k"
        );
        prev_err = err;
    }
    assert!(prev_err < 1e-6);
}

#[test]
fn continuity_through_straight() {
    // pose and Jacobian are continuous at θ = 0: compare ε-bent to straight
    let secs = [section(0.012, 0.008), section(0.012, 0.008)];
    let base = [[0.045; 3], [0.05, 0.04, 0.045]];
    let (t0, j0) = kinematics::tip_jacobian(&secs, &base, &Isometry3::identity()).unwrap();
    for eps in [1e-4, 1e-7, 1e-10, 1e-13] {
        for dir in [[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [0.3, -0.7, 0.2]] {
            let mut l = base;
            for i in 0..3 {
                l[0][i] += eps * dir[i];
            }
            let (t, j) = kinematics::tip_jacobian(&secs, &l, &Isometry3::identity()).unwrap();
            let dp = (t.translation.vector - t0.translation.vector).norm();
            let dr = (t.rotation.inverse() * t0.rotation).angle();
            // Lipschitz: changes scale with ε (|J| is O(100) here)
            assert!(dp < 1e2 * eps && dr < 1e3 * eps, "eps {eps}: {dp} {dr}");
            assert!(
                (j - &j0).amax() < 1e4 * eps + 1e-9,
                "jacobian jump at eps {eps}"
            );
        }
    }
    // the series/closed-form switch (θ = 0.5) is seamless too
    let r = 0.012;
    let arc = |th: f64| Arc::from_params(0.05, th, 0.3);
    let a = arc(0.5 - 1e-12).end_pose();
    let b = arc(0.5 + 1e-12).end_pose();
    assert!((a.translation.vector - b.translation.vector).norm() < 1e-13);
    let la = arc(0.5 - 1e-12).tendons(r);
    let lb = arc(0.5 + 1e-12).tendons(r);
    let s = [section(r, 0.0)];
    let (_, ja) = kinematics::tip_jacobian(&s, &[la], &Isometry3::identity()).unwrap();
    let (_, jb) = kinematics::tip_jacobian(&s, &[lb], &Isometry3::identity()).unwrap();
    assert!((ja - jb).amax() < 1e-9);
}

#[test]
fn two_sections_equal_product_of_single_transforms() {
    let s1 = section(0.019, 0.049);
    let s2 = section(0.017, 0.02);
    let l1 = [0.06, 0.08, 0.10];
    let l2 = [0.07, 0.05, 0.07];
    let t1 = kinematics::tip(std::slice::from_ref(&s1), &[l1]).unwrap();
    let t2 = kinematics::tip(std::slice::from_ref(&s2), &[l2]).unwrap();
    let both = kinematics::tip(&[s1.clone(), s2.clone()], &[l1, l2]).unwrap();
    let prod = t1 * t2;
    assert!((both.translation.vector - prod.translation.vector).norm() < 1e-15);
    assert!((both.rotation.inverse() * prod.rotation).angle() < 1e-14);
    // independent: T1 from the literal formulas, link along the end tangent
    let (_, _, r1, p1) = reference_pose(&l1, 0.019);
    let p_link = p1 + r1 * Vector3::new(0.0, 0.0, 0.049);
    let (_, _, r2, p2) = reference_pose(&l2, 0.017);
    let p_tip = p_link + r1 * (p2 + r2 * Vector3::new(0.0, 0.0, 0.02));
    assert!((both.translation.vector - p_tip).norm() < 1e-14);
    // the paper's p_k formula (no rotation composition) differs
    let paper = p_link + r2 * Vector3::new(0.0, 0.0, 0.02) + p2;
    assert!((paper - p_tip).norm() > 1e-3);
    // and the chain reports every disk
    let chain = kinematics::forward(&[s1, s2], &[l1, l2], &Isometry3::identity()).unwrap();
    assert!((chain.sections[1].base.translation.vector - p_link).norm() < 1e-15);
    assert!((chain.tip().translation.vector - both.translation.vector).norm() < 1e-15);
}

#[test]
fn section_count_is_checked() {
    let s = [section(0.019, 0.0)];
    assert!(kinematics::tip(&s, &[]).is_err());
    assert!(kinematics::forward(&s, &[[0.05; 3]; 2], &Isometry3::identity()).is_err());
}

fn numeric_jacobian(
    secs: &[SectionModel],
    l: &[Tendons],
    base: &Isometry3<f64>,
) -> nalgebra::DMatrix<f64> {
    let n = 3 * secs.len();
    let h = 1e-6;
    let mut out = nalgebra::DMatrix::zeros(6, n);
    for c in 0..n {
        let mut lp = l.to_vec();
        let mut lm = l.to_vec();
        lp[c / 3][c % 3] += h;
        lm[c / 3][c % 3] -= h;
        let tp = base * kinematics::tip(secs, &lp).unwrap();
        let tm = base * kinematics::tip(secs, &lm).unwrap();
        let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
        // ω from R(l+h) R(l−h)ᵀ = exp([2hω]×)
        let w = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
        for r in 0..3 {
            out[(r, c)] = v[r];
            out[(r + 3, c)] = w[r];
        }
    }
    out
}

fn tendons_strategy(n: usize) -> impl Strategy<Value = Vec<Tendons>> {
    prop::collection::vec(prop::array::uniform3(0.02f64..0.09), n)
}

proptest! {
    #[test]
    fn inverse_of_forward_is_identity(l in prop::array::uniform3(0.0f64..0.2), r in 0.005f64..0.05) {
        let arc = Arc::from_tendons(&l, r);
        let back = arc.tendons(r);
        for i in 0..3 {
            prop_assert!((back[i] - l[i]).abs() < 1e-14);
        }
        // and via (s, θ, φ)
        let again = Arc::from_params(arc.s, arc.theta(), arc.phi());
        prop_assert!((again.wx - arc.wx).abs() < 1e-12 && (again.wy - arc.wy).abs() < 1e-12);
        // position inverse (valid for θ < π)
        if arc.theta() < 3.0 && arc.s > 1e-3 {
            let p = arc.end_point().coords;
            let a2 = Arc::from_end_position(&p).unwrap();
            prop_assert!((a2.s - arc.s).abs() < 1e-10);
            prop_assert!((a2.wx - arc.wx).abs() < 1e-8 && (a2.wy - arc.wy).abs() < 1e-8);
        }
    }

    #[test]
    fn inverse_formula_with_tendon_angles(s in 0.02f64..0.1, th in 0.0f64..2.5, phi in -PI..PI, r in 0.005f64..0.03) {
        let l = Arc::from_params(s, th, phi).tendons(r);
        for i in 0..3 {
            let want = s - r * th * (kinematics::TENDON_ANGLES[i] - phi).cos();
            prop_assert!((l[i] - want).abs() < 1e-14);
        }
    }

    #[test]
    fn jacobian_matches_central_differences(l in tendons_strategy(3), yaw in -PI..PI, x in -1.0f64..1.0) {
        let mut secs = [section(0.012, 0.008), section(0.015, 0.0), section(0.01, 0.02)];
        secs[1].length_scale = 0.97; // a truth model's scaled arc length
        let base = Isometry3::new(Vector3::new(x, 0.2, -0.3), Vector3::new(0.1, -0.4, yaw));
        let (tip, j) = kinematics::tip_jacobian(&secs, &l, &base).unwrap();
        let want_tip = base * kinematics::tip(&secs, &l).unwrap();
        prop_assert!((tip.translation.vector - want_tip.translation.vector).norm() < 1e-14);
        let num = numeric_jacobian(&secs, &l, &base);
        let err = (j.clone_owned().resize(6, 9, 0.0) - num).amax();
        prop_assert!(err < 2e-6, "jacobian error {}", err);
    }

    #[test]
    fn rotation_is_orthonormal_with_unit_speed_arc(l in prop::array::uniform3(0.0f64..0.2), r in 0.005f64..0.05) {
        let arc = Arc::from_tendons(&l, r);
        let (rot, _) = arc.end_frame();
        prop_assert!((rot.transpose() * rot - Matrix3::identity()).amax() < 1e-13);
        prop_assert!((rot.determinant() - 1.0).abs() < 1e-13);
    }
}
