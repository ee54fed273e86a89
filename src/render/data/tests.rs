//! Tests of reading a run folder's files (`estimates.csv` and the others).

use super::*;

const HEAD: &str =
    "sample,time,estimator,x,y,z,qw,qx,qy,qz,err_pos,err_rot_deg,sx3,sy3,sz3,srx3,sry3,srz3,nees\n";

#[test]
fn estimates_without_a_covariance_have_no_bounds_and_half_bounds_are_bad() {
    let p = Path::new("estimates.csv");
    let text = format!(
        "{HEAD}0,0,model_only,0,0,0.1,1,0,0,0,0.001,0.5,,,,,,,\n0,0,ekf,0,0,0.1,1,0,0,0,0.001,0.5,0.003,0.003,0.003,0.01,0.01,0.01,2.5\n"
    );
    let rows = parse_estimates(p, &text).unwrap();
    assert_eq!(rows[0].sigma3, None);
    assert_eq!(rows[0].nees, None);
    assert_eq!(
        rows[1].sigma3,
        Some([0.003, 0.003, 0.003, 0.01, 0.01, 0.01])
    );
    assert_eq!(rows[1].nees, Some(2.5));
    let half = format!("{HEAD}0,0,ekf,0,0,0.1,1,0,0,0,0.001,0.5,0.003,,,,,,\n");
    let e = parse_estimates(p, &half).unwrap_err().to_string();
    assert!(e.contains("all numbers or all empty"), "{e}");
}

const FHEAD: &str =
    "sample,time,body,normal,friction,slip_speed,contact,penetration,px,py,pz,fx,fy,fz\n";

#[test]
fn forces_rows_are_read_and_a_bad_cell_names_its_line_and_column() {
    let p = Path::new("run/forces.csv");
    let text = format!(
        "{FHEAD}0,0,bottom,0,0,0,0,0,0.001,0,0.002,0,0,0\n0,0,s1a2,0.25,0.06,0.0014,1,0.00002,-0.0175,-0.0009,0.0228,0.255,0.0125,0\n"
    );
    let rows = parse_forces(p, &text).unwrap();
    assert_eq!(rows.len(), 2);
    assert!(!rows[0].contact && rows[1].contact);
    assert_eq!(rows[1].body, "s1a2");
    assert_eq!(rows[1].point, Point3::new(-0.0175, -0.0009, 0.0228));
    assert_eq!(rows[1].force, Vector3::new(0.255, 0.0125, 0.0));
    assert_eq!(rows[1].slip_speed, 0.0014);

    let bad = text.replace("0.0014", "fast");
    let e = parse_forces(p, &bad).unwrap_err();
    assert!(matches!(e, RenderError::Csv { line: 3, .. }), "{e:?}");
    let e = e.to_string();
    assert!(
        e.starts_with("run/forces.csv:3:") && e.contains("`slip_speed`") && e.contains("fast"),
        "{e}"
    );
    let e = parse_forces(p, &text.replace(",1,0.00002,", ",2,0.00002,"))
        .unwrap_err()
        .to_string();
    assert!(e.contains(":3:") && e.contains("`contact`"), "{e}");
    let e = parse_forces(p, &text.replace(",fz\n", ",f_z\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(":1:") && e.contains("missing column `fz`"),
        "{e}"
    );
    let e = parse_forces(p, &format!("{FHEAD}0,0,bottom,0\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains(":2:") && e.contains("field(s)"), "{e}");
}

#[test]
fn bodies_are_grouped_by_end_as_the_dynamic_model_groups_them() {
    // bottom end: the base and section 1's chord links; top end: the last
    // section's chord links and rigid link; the rest in between
    for (id, ends) in [
        ("bottom", (true, false)),
        ("s1a1", (true, false)),
        ("s1a4", (true, false)),
        ("s1L", (false, false)),
        ("s2a3", (false, false)),
        ("s2L", (false, false)),
        ("s3a1", (false, true)),
        ("s3L", (false, true)),
        ("top", (false, false)),
        ("s12a1", (false, false)),
    ] {
        assert_eq!(body_ends(id, 3), ends, "{id}");
    }
    // one section: its chord links belong to both ends
    assert_eq!(body_ends("s1a2", 1), (true, true));
    assert_eq!(body_ends("s1L", 1), (false, true));
}
