//! The `fk` and `check` commands end to end: JSON contract and exit codes.

#[path = "common/cli.rs"]
mod cli;

use cli::kresling;

#[test]
fn fk_json_contract() {
    let (code, out, err) = kresling(&[
        "fk",
        "--model",
        "models/paper-rob590.toml",
        "--tendons",
        "0.06,0.08,0.10",
        "--json",
        "--samples",
        "5",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let s = &v["sections"][0];
    assert!((s["theta"].as_f64().unwrap() - 1.215474).abs() < 1e-6);
    assert!((s["phi"].as_f64().unwrap() + 30f64.to_radians()).abs() < 1e-12);
    assert!((s["arc_length"].as_f64().unwrap() - 0.08).abs() < 1e-15);
    assert!((s["kappa"].as_f64().unwrap() - 1.215474 / 0.08).abs() < 1e-4);
    let q = s["end"]["quaternion"].as_array().unwrap();
    assert_eq!(q.len(), 4);
    let tip = &v["tip"];
    let p: Vec<f64> = tip["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (p[0] - 0.0371701).abs() < 1e-7
            && (p[1] + 0.0214602).abs() < 1e-7
            && (p[2] - 0.0617066).abs() < 1e-7
    );
    assert_eq!(tip["rpy"].as_array().unwrap().len(), 3);
    assert_eq!(v["backbone"].as_array().unwrap().len(), 5);
    // the last backbone point is the arc end
    let last: Vec<f64> = v["backbone"][4]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((last[2] - p[2]).abs() < 1e-15);
}

#[test]
fn fk_without_samples_has_no_backbone() {
    let (code, out, _) = kresling(&[
        "fk",
        "--model",
        "models/paper-two-layer.toml",
        "--tendons",
        "0.06,0.08,0.10",
        "--tendons",
        "0.07,0.05,0.07",
        "--json",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v.get("backbone").is_none());
    assert_eq!(v["sections"].as_array().unwrap().len(), 2);
}

#[test]
fn fk_table_has_units() {
    let (code, out, _) = kresling(&[
        "fk",
        "--model",
        "models/kresling-3.toml",
        "--tendons",
        "0.04,0.05,0.045",
        "--tendons",
        "0.045,0.045,0.045",
        "--tendons",
        "0.03,0.05,0.04",
    ]);
    assert_eq!(code, 0);
    assert!(out.contains("[m]") && out.contains("rad"));
}

#[test]
fn wrong_group_count_is_exit_2() {
    let (code, _, err) = kresling(&[
        "fk",
        "--model",
        "models/kresling-3.toml",
        "--tendons",
        "0.04,0.05,0.045",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("3 --tendons group(s)") && err.contains("got 1"),
        "{err}"
    );
}

#[test]
fn malformed_number_is_exit_2() {
    let (code, _, err) = kresling(&[
        "fk",
        "--model",
        "models/paper-rob590.toml",
        "--tendons",
        "0.06,abc,0.1",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("\"abc\"") && err.contains("three comma-separated"),
        "{err}"
    );
    let (code, _, err) = kresling(&[
        "fk",
        "--model",
        "models/paper-rob590.toml",
        "--tendons",
        "0.06,0.1",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("expected three"), "{err}");
}

#[test]
fn out_of_range_names_section_and_tendon() {
    let (code, _, err) = kresling(&[
        "fk",
        "--model",
        "models/kresling-3.toml",
        "--tendons",
        "0.04,0.05,0.045",
        "--tendons",
        "0.045,0.09,0.045",
        "--tendons",
        "0.03,0.05,0.04",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("section 2 tendon 2") && err.contains("0.09"),
        "{err}"
    );
    let (code, _, _) = kresling(&[
        "fk",
        "--model",
        "models/kresling-3.toml",
        "--tendons",
        "0.04,0.05,0.045",
        "--tendons",
        "0.045,0.09,0.045",
        "--tendons",
        "0.03,0.05,0.04",
        "--allow-out-of-range",
    ]);
    assert_eq!(code, 0);
}

#[test]
fn bad_flag_is_exit_2() {
    let (code, _, _) = kresling(&[
        "fk",
        "--model",
        "models/paper-rob590.toml",
        "--tendons",
        "0.06,0.08,0.1",
        "--samples",
        "-3",
    ]);
    assert_eq!(code, 2);
    let (code, _, _) = kresling(&["fk", "--bogus"]);
    assert_eq!(code, 2);
}

#[test]
fn check_reports_every_problem_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, "name = \"b\"\nfoo = 1\n[[sections]]\ntendon_radius = 0\nlink_length = 0.0\nbody_radius = -2\ntendon_range = [0.05, 0.01]\nrest_lengths = [0.02, 0.02, 0.02]\nlinks = 3\n").unwrap();
    let (code, _, err) = kresling(&["check", f.to_str().unwrap()]);
    assert_eq!(code, 2);
    for needle in [
        "bad.toml",
        "foo",
        "tendon_radius",
        "body_radius",
        "tendon_range",
    ] {
        assert!(err.contains(needle), "missing {needle}: {err}");
    }
    let (code, out, _) = kresling(&["check", "models/kresling-3.toml"]);
    assert_eq!(code, 0);
    assert!(out.contains("ok"));
    let (code, _, err) = kresling(&["check", "nope.toml"]);
    assert_eq!(code, 2, "{err}");
}
