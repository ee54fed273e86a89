//! The `[control]` section: a closed-loop gait controller
//! ([`crate::control`]); without it the open-loop gait runs.
//!
//! ```toml
//! [control]
//! law = "reach"        # "reach" (adaptive bend gains, then retreat) or "retreat"
//! retreat = 0.0        # fraction of the bend given up after a stalled cycle (0-1;
//!                      # default 0.5 for retreat, 0 for reach)
//! reach_step = 0.5     # reach: gain increase after a cycle that did not touch, (0, 1]
//! aim = 0.7            # reach: stroke fraction at which the free disk should touch, (0, 1]
//! max_gain = 2.0       # reach: gains stay in [1/max_gain, max_gain]; max_gain in [1, 10]
//! steer = "estimate"   # steer along the pipe map from the estimated pose, or "none"
//! ```

use crate::config::input::{Table, num};
use crate::control::{ControlSpec, Law};
use crate::locomotion::gait::{Gait, Profile};

/// The optional `[control]` table; `stall_samples` comes from `[outcome]`.
pub(super) fn read_control(
    t: &Table<'_>,
    gait: Option<&Gait>,
    stall_samples: usize,
) -> Option<ControlSpec> {
    let c = t.opt_table("control")?;
    // opt_choice reports any other name
    let law = match c.opt_choice("law", &["retreat", "reach"]) {
        Some("reach") => Law::Reach,
        _ => Law::Retreat,
    };
    // each field: its default, whether a value is allowed, the rule
    let ranged =
        |name: &'static str, default: f64, ok: fn(f64) -> bool, rule: &str| match c.opt_f64(name) {
            Some(v) if ok(v) => v,
            Some(v) => {
                c.problem(name, num(v), rule);
                default
            }
            None => default,
        };
    let reach_step = ranged(
        "reach_step",
        0.5,
        |v| v > 0.0 && v <= 1.0,
        "must be in (0, 1]",
    );
    let max_gain = ranged(
        "max_gain",
        2.0,
        |v| (1.0..=10.0).contains(&v),
        "must be in [1, 10]",
    );
    let aim = ranged("aim", 0.7, |v| v > 0.0 && v <= 1.0, "must be in (0, 1]");
    let lift = ranged(
        "lift",
        0.003,
        |v| (0.0..=0.02).contains(&v),
        "must be in [0, 0.02] m",
    );
    // the reach law recovers by reaching; its retreat is opt-in
    let retreat = ranged(
        "retreat",
        if law == Law::Reach { 0.0 } else { 0.5 },
        |v| (0.0..=1.0).contains(&v),
        "must be in [0, 1]",
    );
    let steer = c.opt_choice("steer", &["estimate", "none"]) != Some("none");
    if let Some(g) = gait {
        if g.profile != Profile::Exact {
            c.problem(
                "law",
                if law == Law::Reach {
                    "\"reach\""
                } else {
                    "\"retreat\""
                },
                "a controller needs gait.profile = \"exact\" (the paper profile rebases by translation only)",
            );
        }
        if g.steer {
            c.problem(
                "steer",
                if steer { "\"estimate\"" } else { "\"none\"" },
                "gait.steer = \"centreline\" steers from the simulated pose; with a controller, steer from the estimate ([control] steer) and drop gait.steer",
            );
        }
    }
    c.finish();
    Some(ControlSpec {
        law,
        retreat,
        stall_samples,
        reach_step,
        max_gain,
        aim,
        lift,
        steer,
    })
}
