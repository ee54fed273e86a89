//! The `[outcome]` section: how a run's climb is judged (see
//! [`crate::output::outcome`]).
//!
//! ```toml
//! [outcome]
//! success_fraction = 0.5     # success: progress ≥ this × the reference
//! stall_samples = 2          # a cycle halted within this many samples stalled
//! reference_progress = 0.35  # m; default: the open-loop, noise-free run's progress
//! ```

use crate::config::input::{Table, num};

use super::OutcomeSpec;

/// The optional `[outcome]` table, or the defaults.
pub(super) fn read_outcome(t: &Table<'_>) -> OutcomeSpec {
    let d = OutcomeSpec::default();
    let Some(o) = t.opt_table("outcome") else {
        return d;
    };
    let success_fraction = match o.opt_f64("success_fraction") {
        Some(f) if f > 0.0 && f <= 1.0 => f,
        Some(f) => {
            o.problem("success_fraction", num(f), "must be in (0, 1]");
            d.success_fraction
        }
        None => d.success_fraction,
    };
    let stall_samples = match o.opt_usize("stall_samples") {
        Some(0) => {
            o.problem("stall_samples", "0", "must be at least 1");
            d.stall_samples
        }
        Some(n) => n,
        None => d.stall_samples,
    };
    let reference_progress = o.opt_f64("reference_progress");
    if let Some(r) = reference_progress
        && r <= 0.0
    {
        o.problem(
            "reference_progress",
            num(r),
            "must be > 0 m (a gait that does not climb open loop has no success to measure)",
        );
    }
    o.finish();
    OutcomeSpec {
        success_fraction,
        stall_samples,
        reference_progress: reference_progress.filter(|r| *r > 0.0),
    }
}
