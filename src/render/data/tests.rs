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
