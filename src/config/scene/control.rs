//! The `[control]` section: a closed-loop gait controller
//! ([`crate::control`]); without it the open-loop gait runs.
//!
//! ```toml
//! [control]
//! law = "retreat"      # the one law so far: halt recovery + estimated steering
//! retreat = 0.5        # fraction of the bend given up after a stalled cycle (0-1)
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
    // one law so far; opt_choice reports any other name
    let _ = c.opt_choice("law", &["retreat"]);
    let law = Law::Retreat;
    let retreat = match c.opt_f64("retreat") {
        Some(r) if (0.0..=1.0).contains(&r) => r,
        Some(r) => {
            c.problem("retreat", num(r), "must be in [0, 1]");
            0.5
        }
        None => 0.5,
    };
    let steer = c.opt_choice("steer", &["estimate", "none"]) != Some("none");
    if let Some(g) = gait {
        if g.profile != Profile::Exact {
            c.problem(
                "law",
                "\"retreat\"",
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
        steer,
    })
}
