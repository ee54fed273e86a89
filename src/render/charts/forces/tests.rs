//! Tests of the per-end sums behind the force chart.

use super::*;

fn row(sample: usize, body: &str, normal: f64, friction: f64, slip: f64) -> ForceRow {
    ForceRow {
        sample,
        time: sample as f64 * 0.05,
        body: body.into(),
        normal,
        friction,
        slip_speed: slip,
        contact: normal > 0.0,
        penetration: 0.0,
        point: nalgebra::Point3::origin(),
        force: nalgebra::Vector3::x() * normal,
    }
}

#[test]
fn ends_sum_their_bodies_and_slip_is_the_largest_of_the_touching_ones() {
    let rows = [
        row(0, "bottom", 0.2, 0.05, 0.010),
        row(0, "s1a1", 0.3, 0.10, 0.030),
        row(0, "s1L", 0.7, 0.20, 0.5),
        row(0, "s2a1", 0.4, 0.10, 0.2),
        row(0, "s3a4", 0.0, 0.0, 9.0),
        row(0, "s3L", 0.0, 0.0, 0.0),
        row(1, "bottom", 0.0, 0.0, 0.0),
        row(1, "s3a2", 1.5, 0.5, 0.002),
        row(1, "s3L", 0.5, 0.1, 0.004),
    ];
    let fs = force_series(&rows, 3);
    assert_eq!(fs.samples, vec![0, 1]);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(fs.normal[0][0], 0.5) && close(fs.normal[1][0], 0.0));
    assert!(close(fs.normal[2][0], 1.1), "{:?}", fs.normal[2]);
    assert!(close(fs.friction[0][0], 0.15) && close(fs.friction[1][1], 0.6));
    assert!(close(fs.normal[1][1], 2.0) && close(fs.normal[0][1], 0.0));
    assert_eq!(fs.slip[0], vec![Some(0.030), None]);
    // a body off the wall does not slip, whatever its row says
    assert_eq!(fs.slip[1], vec![None, Some(0.004)]);
}

#[test]
fn tick_labels_are_short() {
    assert_eq!(tick(0.0, 3.0), "0");
    assert_eq!(tick(2.5, 3.0), "2.5");
    assert_eq!(tick(0.25, 0.3), "0.25");
    assert_eq!(tick(350.0, 420.0), "350");
}
