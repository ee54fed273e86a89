//! Tests of the pipe geometry: exact closest points against brute force, elbow geometry, error
//! messages, wall meshes (inward, tangent faces) and OBJ round trips.

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use proptest::prelude::*;

use super::*;

fn inclined() -> Pipe {
    Pipe::straight(
        0.04,
        Point3::new(0.1, -0.2, 0.3),
        Vector3::new(1.0, 0.5, 2.0),
        1.0,
    )
    .unwrap()
}

fn elbow90() -> Pipe {
    Pipe::elbow(
        0.04,
        Point3::origin(),
        Vector3::z(),
        Vector3::x(),
        ElbowSpec {
            run_in: 0.3,
            bend_radius: 0.15,
            angle: PI / 2.0,
            run_out: 0.3,
        },
    )
    .unwrap()
}

fn general() -> Pipe {
    Pipe::from_segments(
        0.03,
        Point3::new(0.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        vec![
            Segment::Straight { length: 0.2 },
            Segment::Bend {
                radius: 0.1,
                angle: 1.0,
                plane_angle: 0.7,
            },
            Segment::Bend {
                radius: 0.2,
                angle: 2.0,
                plane_angle: -1.9,
            },
            Segment::Straight { length: 0.1 },
        ],
    )
    .unwrap()
}

/// Brute force: min distance over dense samples of [−1, L+1] (the end rays included).
fn brute(pipe: &Pipe, p: &Point3<f64>, h: f64) -> (f64, f64) {
    let l = pipe.centreline.length();
    let n = ((l + 2.0) / h).ceil() as usize;
    let mut best = (f64::INFINITY, 0.0);
    for i in 0..=n {
        let s = -1.0 + (l + 2.0) * i as f64 / n as f64;
        let d = (p - pipe.centreline.point_at(s)).norm();
        if d < best.0 {
            best = (d, s);
        }
    }
    best
}

fn check_vs_brute(pipe: &Pipe, p: Point3<f64>) {
    let h = 2e-4;
    let c = pipe.closest(&p);
    let (bd, _) = brute(pipe, &p, h);
    // The exact minimum is never above any sample, and the best sample is within h/2 of it.
    assert!(
        c.distance <= bd + 1e-12,
        "exact {} > brute {}",
        c.distance,
        bd
    );
    assert!(
        bd - c.distance <= h / 2.0,
        "exact {} vs brute {}",
        c.distance,
        bd
    );
    // Consistency: reported point is the centreline point at the reported axial coordinate,
    // at the reported distance, and (off the axis) the offset is ⊥ tangent.
    let q = pipe.centreline.point_at(c.axial);
    assert!((q - c.point).norm() < 1e-9, "{q} vs {}", c.point);
    assert!(((p - c.point).norm() - c.distance).abs() < 1e-12);
    assert!((c.tangent.norm() - 1.0).abs() < 1e-12);
    let s_in = c.axial > 1e-9 && c.axial < pipe.centreline.length() - 1e-9;
    if s_in || c.axial < 0.0 || c.axial > pipe.centreline.length() {
        assert!((p - c.point).dot(&c.tangent).abs() < 1e-9);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn straight_vertical_exact(x in -0.2..0.2f64, y in -0.2..0.2f64, z in -0.5..1.5f64) {
        let pipe = Pipe::straight(0.04, Point3::origin(), Vector3::z(), 1.0).unwrap();
        let p = Point3::new(x, y, z);
        check_vs_brute(&pipe, p);
        let c = pipe.closest(&p);
        prop_assert!((c.distance - (x * x + y * y).sqrt()).abs() < 1e-12);
        prop_assert!((c.axial - z).abs() < 1e-12);
    }

    #[test]
    fn inclined_exact(x in -0.5..1.0f64, y in -0.6..0.6f64, z in -0.3..1.5f64) {
        check_vs_brute(&inclined(), Point3::new(x, y, z));
    }

    #[test]
    fn elbow_exact(x in -0.2..0.8f64, y in -0.2..0.2f64, z in -0.2..0.8f64) {
        check_vs_brute(&elbow90(), Point3::new(x, y, z));
    }

    #[test]
    fn general_exact(x in -0.4..0.4f64, y in -0.2..0.6f64, z in -0.4..0.4f64) {
        check_vs_brute(&general(), Point3::new(x, y, z));
    }
}

#[test]
fn horizontal_and_ends() {
    let pipe = Pipe::straight(0.05, Point3::new(1.0, 2.0, 3.0), Vector3::x(), 2.0).unwrap();
    // Beyond the end: the last run extends infinitely.
    let c = pipe.closest(&Point3::new(5.0, 2.0, 3.1));
    assert!((c.distance - 0.1).abs() < 1e-12);
    assert!((c.axial - 4.0).abs() < 1e-12);
    let c = pipe.closest(&Point3::new(0.0, 2.3, 3.0));
    assert!((c.axial + 1.0).abs() < 1e-12);
    assert!((c.distance - 0.3).abs() < 1e-12);
}

#[test]
fn elbow_geometry() {
    let pipe = elbow90();
    let l = pipe.centreline.length();
    assert!((l - (0.6 + 0.15 * PI / 2.0)).abs() < 1e-12);
    let (end, f) = pipe.centreline.frame_at(l);
    // Up 0.3, bend of radius 0.15 toward +x, then 0.3 along +x.
    assert!((end - Point3::new(0.45, 0.0, 0.45)).norm() < 1e-12, "{end}");
    assert!((f.tangent - Vector3::x()).norm() < 1e-12);
    // A point at the bend centre is at distance R from every arc point.
    let c = pipe.closest(&Point3::new(0.15, 0.0, 0.3));
    assert!((c.distance - 0.15).abs() < 1e-12);
    // A point on the arc's mid radius line.
    let mid =
        Point3::new(0.15, 0.0, 0.3) + Vector3::new(-1.0, 0.0, 1.0).normalize() * (0.15 + 0.02);
    let c = pipe.closest(&mid);
    assert!((c.distance - 0.02).abs() < 1e-12);
    assert!((c.axial - (0.3 + 0.15 * PI / 4.0)).abs() < 1e-12);
}

#[test]
fn geometry_errors_name_field_and_rule() {
    let e = Pipe::straight(-1.0, Point3::origin(), Vector3::z(), 1.0).unwrap_err();
    let s = e.to_string();
    assert!(
        s.contains("radius") && s.contains("-1.0") && s.contains("> 0"),
        "{s}"
    );
    let e = Pipe::straight(0.1, Point3::origin(), Vector3::zeros(), 1.0).unwrap_err();
    assert!(e.to_string().contains("direction"), "{e}");
    let e = Pipe::straight(0.1, Point3::origin(), Vector3::z(), f64::NAN).unwrap_err();
    assert!(e.to_string().contains("segments[0].length"), "{e}");
    let e = Pipe::from_segments(
        0.1,
        Point3::origin(),
        Vector3::z(),
        vec![Segment::Bend {
            radius: 0.05,
            angle: 1.0,
            plane_angle: 0.0,
        }],
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("segments[0].radius") && e.to_string().contains("exceed"),
        "{e}"
    );
    let e = Pipe::from_segments(0.1, Point3::origin(), Vector3::z(), vec![]).unwrap_err();
    assert!(e.to_string().contains("segments"), "{e}");
    let p = Pipe::straight(0.1, Point3::origin(), Vector3::z(), 1.0).unwrap();
    assert!(p.wall_mesh(2, 0.1).is_err());
    assert!(p.wall_mesh(8, 0.0).is_err());
    assert!(p.wall_mesh(8, f64::INFINITY).is_err());
    // (straight runs are one span, so the step only subdivides bends)
    assert_eq!(p.wall_mesh(8, 1e-12).unwrap().vertices.len(), 16);
    let e = elbow90().wall_mesh(8, 1e-12).unwrap_err();
    assert!(e.to_string().contains("50,000,000"), "{e}");
    assert!(p.wall_mesh(usize::MAX, 1.0).is_err());
}

fn check_mesh_inward(pipe: &Pipe, mesh: &TriMesh) {
    mesh.validate().unwrap();
    for i in 0..mesh.indices.len() {
        let [a, b, c] = mesh.triangle(i);
        let centroid = Point3::from((a.coords + b.coords + c.coords) / 3.0);
        let n = mesh.triangle_normal(i);
        assert!(n.norm() > 0.0);
        let to_axis = pipe.closest(&centroid).point - centroid;
        assert!(n.dot(&to_axis) > 0.0, "triangle {i} faces outward");
    }
}

#[test]
fn straight_mesh_faces_tangent_and_inward() {
    for (axis, n) in [
        (Vector3::z(), 64),
        (Vector3::new(1.0, 0.5, 2.0), 7),
        (Vector3::x(), 256),
    ] {
        let r = 0.04;
        let pipe = Pipe::straight(r, Point3::new(0.1, 0.2, 0.3), axis, 1.0).unwrap();
        // A straight run is one span whatever the step.
        let mesh = pipe.wall_mesh(n, 0.25).unwrap();
        assert_eq!(mesh.vertices.len(), 2 * n);
        assert_eq!(mesh.indices.len(), 2 * n);
        check_mesh_inward(&pipe, &mesh);
        let t = axis.normalize();
        for i in 0..mesh.indices.len() {
            let [a, b, c] = mesh.triangle(i);
            // The face plane is parallel to the axis at distance r from it (tangent).
            let nn = mesh.triangle_normal(i).normalize();
            assert!(nn.dot(&t).abs() < 1e-12);
            let plane_dist = nn.dot(&(pipe.centreline.start() - a));
            assert!((plane_dist - r).abs() < 1e-12, "{plane_dist}");
            let _ = (b, c);
        }
        // Facet centres (midpoint of the two triangles' shared diagonal) are at distance r.
        for q in mesh.indices.chunks_exact(2) {
            let [a, c, _] = q[0].map(|k| mesh.vertices[k as usize]);
            let mid = Point3::from((a.coords + c.coords) / 2.0);
            assert!((pipe.distance_to_centreline(&mid) - r).abs() < 1e-12);
        }
    }
}

#[test]
fn bend_mesh_inward_and_nearly_tangent() {
    for pipe in [elbow90(), general()] {
        let step = 0.005;
        let mesh = pipe.wall_mesh(32, step).unwrap();
        check_mesh_inward(&pipe, &mesh);
        // Facet centres lie at r up to the bends' sagitta (R + r)·Δφ²/8, Δφ = step / R.
        let r = pipe.radius;
        let tol = pipe
            .centreline
            .segments()
            .iter()
            .map(|s| match *s {
                Segment::Bend { radius, .. } => (radius + r) * (step / radius).powi(2) / 8.0,
                Segment::Straight { .. } => 0.0,
            })
            .fold(1e-12, f64::max);
        for q in mesh.indices.chunks_exact(2) {
            let [a, c, _] = q[0].map(|k| mesh.vertices[k as usize]);
            let mid = Point3::from((a.coords + c.coords) / 2.0);
            let d = pipe.distance_to_centreline(&mid);
            assert!((d - r).abs() < 1.5 * tol, "{d} vs {r} (tol {tol})");
        }
    }
}

#[test]
fn obj_roundtrip_and_errors() {
    let dir = std::env::temp_dir().join(format!("kresling-pipe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pipe = elbow90();
    let mesh = pipe.wall_mesh(16, 0.05).unwrap();
    let path = dir.join("wall.obj");
    mesh.write_obj(&path).unwrap();
    let back = load_obj(&path).unwrap();
    // tobj may renumber vertices; compare triangle corners (winding kept). It is built with
    // `use_f64` and the OBJ text has 17 significant digits, so positions round-trip exactly.
    assert_eq!(back.indices.len(), mesh.indices.len());
    for i in 0..mesh.indices.len() {
        assert_eq!(back.triangle(i), mesh.triangle(i));
    }

    let missing = dir.join("missing.obj");
    let e = load_obj(&missing).unwrap_err();
    assert!(matches!(e, PipeError::Io { .. }) && e.to_string().contains("missing.obj"));

    let cases = [
        ("garbage.obj", "this is not an obj\nv 1 2\nf a b c\n"),
        ("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"),
        ("empty.obj", ""),
        ("points.obj", "v 0 0 0\nv 1 0 0\n"),
        ("nan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        ("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"),
        ("binary.obj", "\u{0}\u{1}\u{2}\u{ff}\u{fe}"),
    ];
    for (name, text) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let r = load_obj(&p);
        let e = r.expect_err(name);
        assert!(e.to_string().contains(name), "{name}: {e}");
    }
    // Errors name the file's own vertex and line numbers (tobj renumbers
    // vertices in the order the faces use them).
    let numbered = [
        (
            "fifth-nan.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 nan\nf 5 4 3\nf 1 2 3\n",
            "vertex 5 (line 5)",
        ),
        (
            "face-range.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 7\n",
            "line 5: a face uses vertex 7, but the file has 3 vertices",
        ),
        (
            "negative.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n",
            "uses vertex 0",
        ),
    ];
    for (name, text, want) in numbered {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let e = load_obj(&p).expect_err(name).to_string();
        assert!(e.contains(want), "{name}: {e}");
    }
    let ok = dir.join("negative-ok.obj");
    std::fs::write(&ok, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n").unwrap();
    assert_eq!(load_obj(&ok).unwrap().indices.len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}
