//! Tests of the body geometry drawn from a trajectory row.

use super::*;
use crate::locomotion::gait;
use nalgebra::{Translation3, UnitQuaternion};

#[test]
fn disks_sit_where_the_contact_body_puts_them() {
    let m = RobotModel::load(std::path::Path::new("models/kresling-3.toml")).unwrap();
    let u = vec![[0.05, 0.06, 0.045], [0.045; 3], [0.04, 0.05, 0.06]];
    let anchor = Isometry3::from_parts(
        Translation3::new(0.01, 0.02, 0.3),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
    );
    for profile in [Profile::Exact, Profile::Paper] {
        for end in [End::Bottom, End::Top] {
            let mut caps = Vec::new();
            let sh = gait::shape(&m, profile, end, &anchor, &u, &mut caps);
            let row = TrajRow {
                sample: 0,
                time: 0.0,
                cycle: 0,
                anchored: end,
                bottom: sh.bottom,
                top: sh.top,
                tendons: u.clone(),
                contact: false,
                halted: false,
            };
            let b = body_shape(&m, profile, &row).unwrap();
            let last = b.disks.len() - 1;
            let at = |i: usize| b.disks.iter().find(|d| d.index == i).unwrap().centre;
            let p = |x: &Isometry3<f64>| Point3::from(x.translation.vector);
            assert!((at(0) - p(&sh.bottom)).norm() < 1e-9, "{profile:?} {end:?}");
            assert!((at(last) - p(&sh.top)).norm() < 1e-9, "{profile:?} {end:?}");
            // the drawn backbone runs through every capsule's end disk sphere
            for c in [&caps[0], &caps[caps.len() - 1]] {
                assert!(b.backbone.iter().any(|q| (q - c.a).norm() < 1e-9));
            }
        }
    }
}
