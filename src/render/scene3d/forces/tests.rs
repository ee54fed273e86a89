//! Tests of the 3D force view's choices: the sample, the scale and the
//! body along the simulated chain.

use nalgebra::{Isometry3, Vector3};

use super::*;
use crate::locomotion::gait::End;

fn row(sample: usize, body: &str, normal: f64, point: [f64; 3], force: [f64; 3]) -> ForceRow {
    ForceRow {
        sample,
        time: 0.0,
        body: body.into(),
        normal,
        friction: 0.0,
        slip_speed: 0.0,
        contact: normal > 0.0,
        penetration: 0.0,
        point: Point3::from(point),
        force: Vector3::from(force),
    }
}

#[test]
fn the_peak_sample_has_the_largest_total_normal_force() {
    let rows = [
        row(0, "a", 1.0, [0.0; 3], [0.0; 3]),
        row(0, "b", 1.0, [0.0; 3], [0.0; 3]),
        row(1, "a", 1.5, [0.0; 3], [0.0; 3]),
        row(2, "a", 1.0, [0.0; 3], [0.0; 3]),
        row(2, "b", 1.0, [0.0; 3], [0.0; 3]),
    ];
    assert_eq!(peak_force_sample(&rows), Some((0, 2.0)));
    assert_eq!(peak_force_sample(&[]), None);
}

#[test]
fn the_largest_arrow_is_a_third_of_the_body() {
    let rows = [
        row(0, "a", 1.0, [0.0; 3], [2.0, 0.0, 0.0]),
        row(0, "b", 0.5, [0.0; 3], [0.0, 0.5, 0.0]),
    ];
    let refs: Vec<&ForceRow> = rows.iter().collect();
    let (m_per_n, f_ref) = arrow_scale(&refs, 0.15);
    assert!((2.0 * m_per_n - 0.05).abs() < 1e-12);
    assert_eq!(f_ref, 1.0);
}

#[test]
fn the_chain_body_runs_through_the_body_origins_and_touching_bodies_axes() {
    let model = crate::config::model::RobotModel::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/kresling-3.toml"
    )))
    .unwrap();
    let traj = TrajRow {
        sample: 0,
        time: 0.0,
        cycle: 0,
        anchored: End::Bottom,
        bottom: Isometry3::identity(),
        top: Isometry3::translation(0.0, 0.0, 0.159),
        tendons: vec![[0.045; 3]; 3],
        contact: true,
        halted: false,
    };
    let at = [
        row(0, "bottom", 0.0, [0.0, 0.0, 0.0], [0.0; 3]),
        row(0, "s1a1", 0.0, [0.0, 0.0, 0.0], [0.0; 3]),
        // touching at the wall, 17.5 mm out: its axis 16 mm inward
        row(0, "s1a2", 0.3, [0.0175, 0.0, 0.02], [-0.3, 0.0, 0.0]),
        row(0, "s1L", 0.0, [0.0, 0.0, 0.045], [0.0; 3]),
        row(0, "s2a1", 0.0, [0.0, 0.0, 0.053], [0.0; 3]),
        row(0, "s2L", 0.0, [0.0, 0.0, 0.098], [0.0; 3]),
        row(0, "s3a1", 0.0, [0.0, 0.0, 0.106], [0.0; 3]),
        row(0, "s3L", 0.0, [0.0, 0.0, 0.151], [0.0; 3]),
    ];
    let refs: Vec<&ForceRow> = at.iter().collect();
    let b = chain_body(&model, &traj, &refs);
    let z: Vec<f64> = b.backbone.iter().map(|p| p.z).collect();
    assert_eq!(z, vec![0.0, 0.02, 0.045, 0.053, 0.098, 0.106, 0.151, 0.159]);
    assert!((b.backbone[1].x - 0.0015).abs() < 1e-12);
    let disks: Vec<(usize, f64)> = b.disks.iter().map(|d| (d.index, d.centre.z)).collect();
    assert_eq!(disks, vec![(0, 0.0), (1, 0.053), (2, 0.106), (3, 0.159)]);
    assert!((backbone_length(&b) - 0.159).abs() < 1e-3);
}
