//! The `[world]` section: gravity and the payload on the top disk (the
//! dynamic contact model uses them; the kinematic models have no forces).

use crate::config::input::{Table, num};

use super::WorldSpec;

/// The optional `[world]` table, or the defaults (Earth's standard gravity
/// along −z, no payload).
pub(super) fn read_world(t: &Table<'_>) -> WorldSpec {
    let d = WorldSpec::default();
    let Some(w) = t.opt_table("world") else {
        return d;
    };
    let gravity = w
        .opt_f64_array::<3>("gravity")
        .map(nalgebra::Vector3::from)
        .unwrap_or(d.gravity);
    if gravity.norm() > 1000.0 {
        w.problem(
            "gravity",
            format!(
                "[{}, {}, {}]",
                num(gravity.x),
                num(gravity.y),
                num(gravity.z)
            ),
            "must be at most 1000 m/s² in magnitude",
        );
    }
    let payload = if w.has("payload") {
        w.opt_f64_min("payload", false).unwrap_or(0.0)
    } else {
        0.0
    };
    w.finish();
    WorldSpec { gravity, payload }
}
