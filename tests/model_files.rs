//! Model-file validation: one failing file per rule, with the message
//! checked, and no panic on arbitrary input.

use std::path::Path;

use kresling::{InputError, RobotModel};
use proptest::prelude::*;

const GOOD_SECTION: &str = "tendon_radius = 0.012\nlink_length = 0.008\nbody_radius = 0.016\ntendon_range = [0.028, 0.063]\nrest_lengths = [0.045, 0.045, 0.045]\nlinks = 10\n";

fn model_with(section: &str) -> String {
    format!("name = \"t\"\n[[sections]]\n{section}")
}

/// Replace one `key = ...` line of the good section.
fn with_field(key: &str, line: &str) -> String {
    let sec: String = GOOD_SECTION
        .lines()
        .map(|l| {
            if l.starts_with(&format!("{key} ")) {
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    model_with(&sec)
}

fn problems(text: &str) -> Vec<String> {
    match RobotModel::from_str(Path::new("models/test.toml"), text) {
        Ok(_) => vec![],
        Err(InputError::Invalid { problems, .. }) => {
            problems.iter().map(|p| p.to_string()).collect()
        }
        Err(e) => vec![e.to_string()],
    }
}

fn assert_one(text: &str, needle: &[&str]) {
    let p = problems(text);
    assert!(
        p.iter().any(|m| needle.iter().all(|n| m.contains(n))),
        "expected a problem containing {needle:?}, got {p:#?}"
    );
}

#[test]
fn shipped_models_are_valid() {
    for f in [
        "models/paper-rob590.toml",
        "models/paper-two-layer.toml",
        "models/kresling-3.toml",
    ] {
        let m = RobotModel::load(Path::new(f)).unwrap_or_else(|e| panic!("{e}"));
        assert!(!m.sections.is_empty());
    }
    let k3 = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
    assert_eq!(k3.sections.len(), 3);
    for s in &k3.sections {
        assert!(
            s.body_radius > s.tendon_radius,
            "kresling-3 must be physically consistent"
        );
    }
    let two = RobotModel::load(Path::new("models/paper-two-layer.toml")).unwrap();
    assert!((two.sections[0].tendon_radius - 0.060 / 3f64.sqrt()).abs() < 1e-15);
    assert_eq!(two.sections[1].link_length, 0.049);
}

#[test]
fn good_model_parses() {
    assert!(problems(&model_with(GOOD_SECTION)).is_empty());
}

#[test]
fn negative_radius() {
    assert_one(
        &with_field("tendon_radius", "tendon_radius = -0.01"),
        &["sections[0].tendon_radius", "-0.01", "positive"],
    );
}

#[test]
fn zero_body_radius() {
    assert_one(
        &with_field("body_radius", "body_radius = 0.0"),
        &["sections[0].body_radius", "= 0", "positive"],
    );
}

#[test]
fn negative_link_length() {
    assert_one(
        &with_field("link_length", "link_length = -1e-3"),
        &["link_length", "-0.001", "not be negative"],
    );
}

#[test]
fn non_finite_values() {
    assert_one(
        &with_field("tendon_radius", "tendon_radius = nan"),
        &["tendon_radius", "nan", "finite"],
    );
    assert_one(
        &with_field("link_length", "link_length = inf"),
        &["link_length", "inf", "finite"],
    );
    assert_one(
        &with_field("rest_lengths", "rest_lengths = [0.045, inf, 0.045]"),
        &["rest_lengths", "finite"],
    );
}

#[test]
fn min_greater_than_max() {
    assert_one(
        &with_field("tendon_range", "tendon_range = [0.07, 0.03]"),
        &["tendon_range", "[0.07, 0.03]", "min must not exceed max"],
    );
}

#[test]
fn rest_length_outside_range() {
    assert_one(
        &with_field("rest_lengths", "rest_lengths = [0.045, 0.07, 0.045]"),
        &["rest_lengths[1]", "0.07", "inside tendon_range"],
    );
}

#[test]
fn zero_sections() {
    assert_one(
        "name = \"t\"\nsections = []\n",
        &["sections", "at least one section"],
    );
    assert_one("name = \"t\"\n", &["sections", "missing"]);
}

#[test]
fn zero_links() {
    assert_one(
        &with_field("links", "links = 0"),
        &["sections[0].links", "at least 1"],
    );
}

#[test]
fn wrong_types_and_missing_fields() {
    assert_one(
        &with_field("links", "links = \"ten\""),
        &["links", "integer"],
    );
    assert_one(&with_field("links", ""), &["sections[0].links", "missing"]);
    assert_one(
        &with_field("rest_lengths", "rest_lengths = [0.045, 0.045]"),
        &["rest_lengths", "exactly 3"],
    );
}

#[test]
fn unknown_fields_with_location() {
    let text = format!(
        "name = \"t\"\ncolour = \"red\"\n[[sections]]\n{GOOD_SECTION}\n[[sections]]\n{GOOD_SECTION}stiffness = 3\n"
    );
    let p = problems(&text);
    assert!(
        p.iter()
            .any(|m| m.starts_with("colour") && m.contains("unknown field")),
        "{p:?}"
    );
    assert!(
        p.iter()
            .any(|m| m.starts_with("sections[1].stiffness") && m.contains("unknown field")),
        "{p:?}"
    );
}

#[test]
fn every_problem_is_reported_at_once() {
    let text = "name = \"t\"\nextra = 1\n[[sections]]\ntendon_radius = -1\nlink_length = nan\nbody_radius = 0\ntendon_range = [0.1, 0.05]\nrest_lengths = [1, 2]\nlinks = 0\n";
    let p = problems(text);
    assert!(p.len() >= 7, "{p:#?}");
    let err = RobotModel::from_str(Path::new("models/bad.toml"), text).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("models/bad.toml"), "the file is named: {msg}");
}

#[test]
fn syntax_error_names_file_and_line() {
    let err = RobotModel::from_str(Path::new("m.toml"), "name = \n").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("m.toml") && msg.contains("line 1"), "{msg}");
}

#[test]
fn missing_file_is_an_error() {
    let err = RobotModel::load(Path::new("models/does-not-exist.toml")).unwrap_err();
    assert!(matches!(err, InputError::Io { .. }));
    assert!(err.to_string().contains("does-not-exist.toml"));
}

fn toml_value() -> impl Strategy<Value = toml::Value> {
    let leaf = prop_oneof![
        any::<i64>().prop_map(toml::Value::Integer),
        any::<f64>().prop_map(toml::Value::Float),
        any::<bool>().prop_map(toml::Value::Boolean),
        "[a-z_]{0,8}".prop_map(toml::Value::String),
    ];
    leaf.prop_recursive(3, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(toml::Value::Array),
            prop::collection::btree_map(
                prop_oneof![
                    Just("name".to_string()),
                    Just("sections".to_string()),
                    Just("tendon_radius".to_string()),
                    Just("tendon_range".to_string()),
                    Just("rest_lengths".to_string()),
                    Just("links".to_string()),
                    "[a-z]{1,6}"
                ],
                inner,
                0..6
            )
            .prop_map(|m| toml::Value::Table(m.into_iter().collect())),
        ]
    })
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let table = kresling::config::input::parse_toml(Path::new("fuzz.toml"), &bytes);
        if let Ok(t) = table {
            let _ = RobotModel::from_table(Path::new("fuzz.toml"), &t);
        }
    }

    #[test]
    fn arbitrary_toml_never_panics(v in toml_value(), sec in toml_value()) {
        let mut t = match v { toml::Value::Table(t) => t, other => { let mut t = toml::Table::new(); t.insert("name".into(), other); t } };
        if let toml::Value::Table(s) = sec { t.insert("sections".into(), toml::Value::Array(vec![toml::Value::Table(s)])); }
        let r = RobotModel::from_table(Path::new("fuzz.toml"), &t);
        if let Err(e) = r { prop_assert!(e.to_string().contains("fuzz.toml")); }
    }

    #[test]
    fn valid_models_round_trip(r in 0.001f64..0.1, l in 0.0f64..0.1, b in 0.001f64..0.1, lo in 0.0f64..0.05, span in 0.0f64..0.1, n in 1usize..40) {
        let hi = lo + span + 1e-6;
        let mid = 0.5 * (lo + hi);
        let text = format!("name = \"p\"\n[[sections]]\ntendon_radius = {r:?}\nlink_length = {l:?}\nbody_radius = {b:?}\ntendon_range = [{lo:?}, {hi:?}]\nrest_lengths = [{mid:?}, {mid:?}, {mid:?}]\nlinks = {n}\n");
        let m = RobotModel::from_str(Path::new("p.toml"), &text).unwrap();
        prop_assert_eq!(m.sections[0].tendon_radius, r);
        prop_assert_eq!(m.sections[0].links, n);
    }
}
