//! Checks on a run folder's outputs, shared by `tests/climb.rs` and
//! `tests/estimation.rs` (included by `#[path]`).

use std::path::Path;

/// Two run folders of the same scene and seed: `summary.json` is the same
/// byte for byte (it has no wall-clock field), and each folder's
/// `timing.json` holds just the wall-clock time (s). Returns the summary.
pub fn same_summary(d1: &Path, d2: &Path) -> serde_json::Value {
    let a = std::fs::read(d1.join("summary.json")).unwrap();
    let b = std::fs::read(d2.join("summary.json")).unwrap();
    assert!(a == b, "summary.json differs");
    let sum: serde_json::Value = serde_json::from_slice(&a).unwrap();
    assert!(sum.get("wall_time_s").is_none(), "a wall-clock field");
    for d in [d1, d2] {
        let t = std::fs::read(d.join("timing.json")).unwrap();
        let t: serde_json::Value = serde_json::from_slice(&t).unwrap();
        let t = t.as_object().unwrap();
        assert_eq!(t.len(), 1, "{t:?}");
        assert!(t["wall_time_s"].as_f64().unwrap() > 0.0, "{t:?}");
    }
    sum
}
