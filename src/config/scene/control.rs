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
    let reach_step = match c.opt_f64("reach_step") {
        Some(r) if r > 0.0 && r <= 1.0 => r,
        Some(r) => {
            c.problem("reach_step", num(r), "must be in (0, 1]");
            0.5
        }
        None => 0.5,
    };
    let max_gain = match c.opt_f64("max_gain") {
        Some(g) if (1.0..=10.0).contains(&g) => g,
        Some(g) => {
            c.problem("max_gain", num(g), "must be in [1, 10]");
            2.0
        }
        None => 2.0,
    };
    let aim = match c.opt_f64("aim") {
        Some(a) if a > 0.0 && a <= 1.0 => a,
        Some(a) => {
            c.problem("aim", num(a), "must be in (0, 1]");
            0.7
        }
        None => 0.7,
    };
    let lift = match c.opt_f64("lift") {
        Some(l) if (0.0..=0.02).contains(&l) => l,
        Some(l) => {
            c.problem("lift", num(l), "must be in [0, 0.02] m");
            0.0
        }
        None => 0.003,
    };
    let retreat = match c.opt_f64("retreat") {
        Some(r) if (0.0..=1.0).contains(&r) => r,
        Some(r) => {
            c.problem("retreat", num(r), "must be in [0, 1]");
            0.5
        }
        // the reach law recovers by reaching; its retreat is opt-in
        None if law == Law::Reach => 0.0,
        None => 0.5,
    };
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
