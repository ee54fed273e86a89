//! Tests of the camera: projection, fitting and orientation.

use super::*;

#[test]
fn equal_scale_circles_stay_circles() {
    // a circle in the plane facing the camera projects to a circle
    let mut c = Camera::new(-1.2, 0.3, Projection::Orthographic, 0.5);
    let pts: Vec<Point3<f64>> = (0..64)
        .map(|i| {
            let t = i as f64 / 64.0 * std::f64::consts::TAU;
            Point3::from(c.right * t.cos() + c.up * t.sin())
        })
        .collect();
    c.fit(&pts, 0.0, 0.0, 800.0, 400.0, 10.0);
    let r: Vec<f64> = pts
        .iter()
        .map(|p| {
            let (x, y, _) = c.project(p).unwrap();
            ((x - 400.0).powi(2) + (y - 200.0).powi(2)).sqrt()
        })
        .collect();
    for x in &r {
        assert!((x - r[0]).abs() < 1e-9, "{r:?}");
    }
    // world z points up on screen
    let (_, y0, _) = c.project(&Point3::origin()).unwrap();
    let (_, y1, _) = c.project(&Point3::new(0.0, 0.0, 0.1)).unwrap();
    assert!(y1 < y0);
}
