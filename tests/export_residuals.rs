//! The exported factor graph rebuilt from its documented residuals only
//! (the table in `estimation::smoother::export`'s module docs), independent
//! of the solver's factor code: poses' errors with GTSAM's `Pose3::Logmap`
//! and `Rot3::Logmap` written here with nalgebra, the whitening from the
//! exported sigmas or covariance, the Huber and Cauchy losses from their
//! formulas, the PCC forward kinematics of the exported sections. Its cost
//! `Σ ρ(‖e‖)` at the exported initial and optimised values must equal the
//! smoother's reported `initial_cost` and `final_cost`.

#[path = "common/cli.rs"]
mod cli;

use std::collections::HashMap;

use kresling::config::model::SectionModel;
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3,
    Vector6,
};
use serde_json::Value;

#[derive(Debug, Clone, Copy)]
enum Var {
    Pose(Isometry3<f64>),
    Vec3(Vector3<f64>),
}

fn v3(v: &Value) -> Vector3<f64> {
    let a: Vec<f64> = serde_json::from_value(v.clone()).expect("[x, y, z]");
    Vector3::new(a[0], a[1], a[2])
}

fn quat(v: &Value) -> UnitQuaternion<f64> {
    let q: Vec<f64> = serde_json::from_value(v.clone()).expect("[w, x, y, z]");
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

fn pose(v: &Value) -> Isometry3<f64> {
    let p = v3(&v["position"]);
    Isometry3::from_parts(Translation3::from(p), quat(&v["quaternion"]))
}

fn var(ty: &str, v: &Value) -> Var {
    if ty == "Pose3" || v.get("quaternion").is_some() {
        Var::Pose(pose(v))
    } else {
        Var::Vec3(v3(v))
    }
}

fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// `Rot3::Logmap`.
fn rot_log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    q.scaled_axis()
}

/// `Pose3::Logmap` (Expmap chart): `[ω; V(ω)⁻¹ t]`, rotation first.
fn pose_log(x: &Isometry3<f64>) -> Vector6<f64> {
    let w = rot_log(&x.rotation);
    let t = x.translation.vector;
    let th = w.norm();
    let u = if th < 1e-9 {
        t - 0.5 * w.cross(&t)
    } else {
        let wx = skew(&w);
        let c = 1.0 / (th * th) - (1.0 + th.cos()) / (2.0 * th * th.sin());
        (Matrix3::identity() - 0.5 * wx + c * wx * wx) * t
    };
    Vector6::new(w.x, w.y, w.z, u.x, u.y, u.z)
}

/// `ρ(‖L⁻¹ r‖)` of one factor (its `"noise"` and `"robust"`).
fn loss(f: &Value, r: &[f64]) -> f64 {
    let n = &f["noise"];
    let e2 = if n["type"] == "diagonal" {
        let s: Vec<f64> = serde_json::from_value(n["sigmas"].clone()).unwrap();
        assert_eq!(s.len(), r.len(), "{f}");
        r.iter()
            .zip(&s)
            .map(|(ri, si)| (ri / si).powi(2))
            .sum::<f64>()
    } else {
        let rows: Vec<Vec<f64>> = serde_json::from_value(n["covariance"].clone()).unwrap();
        let m = r.len();
        let cov = DMatrix::from_fn(m, m, |i, j| rows[i][j]);
        let rv = DVector::from_column_slice(r);
        let l = cov.cholesky().expect("covariance positive definite");
        let e = l.l().solve_lower_triangular(&rv).unwrap();
        e.norm_squared()
    };
    let e = e2.sqrt();
    match f["robust"]["type"].as_str() {
        None => 0.5 * e2,
        Some("huber") => {
            let k = f["robust"]["k"].as_f64().unwrap();
            if e <= k { 0.5 * e2 } else { k * (e - 0.5 * k) }
        }
        Some("cauchy") => {
            let k = f["robust"]["k"].as_f64().unwrap();
            0.5 * k * k * (e2 / (k * k)).ln_1p()
        }
        Some(other) => panic!("kernel {other}"),
    }
}

/// The residual of one factor from the documented table (`pipe`: the
/// document's, for the wall factors; straight pipes only).
fn residual(f: &Value, x: &HashMap<String, Var>, pipe: &Value) -> Vec<f64> {
    let keys: Vec<&str> = f["keys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    let p = |i: usize| match x[keys[i]] {
        Var::Pose(p) => p,
        Var::Vec3(_) => panic!("{} is not a pose", keys[i]),
    };
    let v = |i: usize| match x[keys[i]] {
        Var::Vec3(v) => v,
        Var::Pose(_) => panic!("{} is not a vector", keys[i]),
    };
    let m = &f["measurement"];
    match f["type"].as_str().unwrap() {
        "PriorFactorPose3" => pose_log(&(pose(m).inverse() * p(0))).as_slice().to_vec(),
        "BetweenFactorPose3" => pose_log(&(pose(m).inverse() * p(0).inverse() * p(1)))
            .as_slice()
            .to_vec(),
        "PoseRotationPrior" => rot_log(&(quat(&m["quaternion"]).inverse() * p(0).rotation))
            .as_slice()
            .to_vec(),
        "AhrsRotationFactor" => {
            let b = UnitQuaternion::from_scaled_axis(v(1));
            rot_log(&(b * p(0).rotation * quat(&m["quaternion"]).inverse()))
                .as_slice()
                .to_vec()
        }
        "GyroRotationFactor" => {
            let dt = m["dt"].as_f64().unwrap();
            let inc = UnitQuaternion::from_scaled_axis((v3(&m["omega"]) - v(2)) * dt);
            rot_log(&(inc.inverse() * p(0).rotation.inverse() * p(1).rotation))
                .as_slice()
                .to_vec()
        }
        "PriorFactorVector3" => (v(0) - v3(m)).as_slice().to_vec(),
        "BetweenFactorVector3" => (v(1) - v(0) - v3(m)).as_slice().to_vec(),
        ty @ ("WalkCouplingFactor" | "CalibratedCouplingFactor") => {
            // keys: B, T, then (with walks) a walk per section, then (the
            // calibrated coupling) a calibration [dr, ds, dL] per section
            let mut sections: Vec<SectionModel> =
                serde_json::from_value(m["sections"].clone()).unwrap();
            let tendons: Vec<Vec<f64>> = serde_json::from_value(m["tendons"].clone()).unwrap();
            let n = sections.len();
            let calibrated = ty == "CalibratedCouplingFactor";
            let walks = !calibrated || keys.len() == 2 + 2 * n;
            if calibrated {
                for (k, s) in sections.iter_mut().enumerate() {
                    let c = v(2 + if walks { n } else { 0 } + k);
                    s.tendon_radius *= 1.0 + c.x;
                    s.length_scale *= 1.0 + c.y;
                    s.link_length += c.z;
                }
            }
            let lengths: Vec<[f64; 3]> = tendons
                .iter()
                .enumerate()
                .map(|(k, u)| {
                    let w = if walks { v(2 + k) } else { Vector3::zeros() };
                    [u[0] + w.x, u[1] + w.y, u[2] + w.z]
                })
                .collect();
            let fk = kresling::kinematics::forward(&sections, &lengths, &Isometry3::identity())
                .unwrap()
                .tip();
            pose_log(&(fk.inverse() * p(0).inverse() * p(1)))
                .as_slice()
                .to_vec()
        }
        "WallDistanceFactor" => {
            // a straight pipe: the distance from the line start + s·tangent
            let segments = pipe["segments"].as_array().unwrap();
            assert!(
                segments.iter().all(|s| s["type"] == "straight"),
                "this test rebuilds straight pipes only"
            );
            let (start, t) = (v3(&pipe["start"]), v3(&pipe["tangent"]).normalize());
            let q = p(0).translation.vector + p(0).rotation * v3(&m["offset"]);
            let d = q - start;
            vec![(d - t * d.dot(&t)).norm() - m["distance"].as_f64().unwrap()]
        }
        other => panic!("factor type {other} not covered by this test"),
    }
}

fn cost(doc: &Value, x: &HashMap<String, Var>) -> f64 {
    doc["factors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| loss(f, &residual(f, x, &doc["pipe"])))
        .sum()
}

/// The batch smoother's exported graph of `scene` with `extra` lines in
/// `[estimators.smoother]` (replacing the scene's keys of the same name).
fn export(scene: &str, extra: &str) -> Value {
    let d = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/scenes/{scene}.toml"))
        .unwrap()
        .replace("../models/", &format!("{root}/models/"));
    // the extra lines replace the scene's own keys of the same name
    let keys: Vec<String> = extra
        .lines()
        .filter_map(|l| l.split('=').next())
        .map(|k| format!("{} =", k.trim()))
        .collect();
    let text: String = text
        .lines()
        .filter(|l| !keys.iter().any(|k| l.starts_with(k.as_str())))
        .map(|l| format!("{l}\n"))
        .collect();
    let head = "[estimators.smoother]\n";
    let text = if text.contains(head) {
        text.replace(head, &format!("{head}{extra}"))
    } else {
        text + head + extra
    };
    let f = d.path().join("s.toml");
    std::fs::write(&f, text).unwrap();
    let g = d.path().join("g.json");
    let out = d.path().join("out");
    cli::ok(&[
        "run",
        f.to_str().unwrap(),
        "--estimators",
        "smoother",
        "--no-render",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--export-graph",
        g.to_str().unwrap(),
    ]);
    serde_json::from_str(&std::fs::read_to_string(&g).unwrap()).unwrap()
}

/// Export `scene` (with `extra` lines in `[estimators.smoother]`) and check
/// both costs; returns the factor types seen.
fn check(scene: &str, extra: &str) -> Vec<String> {
    let doc = export(scene, extra);
    let types: HashMap<&str, &str> = doc["variables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| (v["key"].as_str().unwrap(), v["type"].as_str().unwrap()))
        .collect();
    let initial: HashMap<String, Var> = doc["variables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| {
            let k = v["key"].as_str().unwrap();
            (k.to_string(), var(types[k], &v["initial"]))
        })
        .collect();
    let opt = &doc["optimized"];
    assert!(opt.is_object(), "{scene} {extra}: the solve converged");
    let optimized: HashMap<String, Var> = opt["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| {
            let k = v["key"].as_str().unwrap();
            (k.to_string(), var(types[k], &v["value"]))
        })
        .collect();
    for (values, reported) in [(&initial, "initial_cost"), (&optimized, "final_cost")] {
        let want = opt[reported].as_f64().unwrap();
        let got = cost(&doc, values);
        assert!(
            (got - want).abs() <= 1e-8 * want.abs(),
            "{scene} {extra}: {reported} {want} reported, {got} from the documented residuals"
        );
    }
    let mut seen: Vec<String> = doc["factors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["type"].as_str().unwrap().to_string())
        .collect();
    seen.sort();
    seen.dedup();
    seen
}

#[test]
fn exported_costs_equal_the_documented_residuals() {
    let mut all: Vec<String> = Vec::new();
    for (scene, extra) in [
        // calibrated coupling with walks, AHRS-bias factors, vector priors
        // and steps (walks, calibrations, biases), anchors
        ("estimate-free", ""),
        // calibrated coupling without walks
        ("estimate-free", "walk_states = false\n"),
        // walk coupling
        ("estimate-free", "calibration_states = false\n"),
        // gyro factors on raw IMU output
        ("estimate-climb-raw", ""),
        // wall-contact factors at the contact halts
        ("estimate-climb-wall", ""),
        // PCC coupling as a between factor, rotation-only priors, Cauchy
        (
            "estimate-free",
            "calibration_states = false\nwalk_states = false\nahrs_bias = false\nkernel = \"cauchy\"\n",
        ),
    ] {
        all.extend(check(scene, extra));
    }
    all.sort();
    all.dedup();
    assert_eq!(
        all,
        [
            "AhrsRotationFactor",
            "BetweenFactorPose3",
            "BetweenFactorVector3",
            "CalibratedCouplingFactor",
            "GyroRotationFactor",
            "PoseRotationPrior",
            "PriorFactorPose3",
            "PriorFactorVector3",
            "WalkCouplingFactor",
            "WallDistanceFactor",
        ],
        "every factor type is exercised"
    );
}

/// Issue 18, part 3: every IMU kind and smoother option converges on the
/// shipped estimation scenes and their wall variant (`"optimized"` is
/// written, and its termination is a converged one): among them the
/// configurations that used to stop at the 100-iteration cap (walk
/// variables without AHRS-bias variables, Huber or Cauchy), which the
/// extrapolated step of `smoother::solver` now ends in about 20.
#[test]
fn every_smoother_option_converges() {
    let options = [
        "",
        "ahrs_bias = false\n",
        "ahrs_bias = false\nkernel = \"cauchy\"\n",
        "ahrs_bias = false\nkernel = \"none\"\n",
        "walk_states = false\n",
        "consider = false\n",
    ];
    let mut runs: Vec<(&str, String)> = Vec::new();
    for scene in ["estimate-free", "estimate-climb"] {
        for o in options {
            runs.push((scene, o.to_string()));
        }
    }
    runs.push(("estimate-climb-wall", String::new()));
    runs.push(("estimate-climb-wall", "ahrs_bias = false\n".into()));
    runs.push(("estimate-climb-raw", String::new()));
    runs.push(("estimate-climb-raw", "kernel = \"cauchy\"\n".into()));
    runs.push(("estimate-climb-tactical", String::new()));
    use rayon::prelude::*;
    let docs: Vec<Value> = runs.par_iter().map(|(s, e)| export(s, e)).collect();
    for ((scene, extra), doc) in runs.iter().zip(&docs) {
        let opt = &doc["optimized"];
        assert!(
            opt.is_object() && doc["unconverged"].is_null(),
            "{scene} [{extra}]: stopped unconverged: {}",
            doc["unconverged"]["termination"]
        );
        let t = opt["termination"].as_str().unwrap();
        assert!(
            [
                "CostConverged",
                "StepConverged",
                "LambdaLimit",
                "ZeroGradient"
            ]
            .contains(&t),
            "{scene} [{extra}]: {t}"
        );
    }
}
