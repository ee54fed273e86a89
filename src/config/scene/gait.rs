//! The `[gait]` section (profile, sampling, steering, `[[gait.cycles]]`) and the tendon lists
//! it shares with `[initial]`.

use crate::config::input::{Table, num};
use crate::config::limits::{MAX_SAMPLES, thousands};
use crate::config::model::RobotModel;
use crate::kinematics::Tendons;
use crate::locomotion::gait::{Cycle, Gait, Profile};

/// The required `[gait]` table.
pub(super) fn read_gait(t: &Table<'_>, model: Option<&RobotModel>) -> Option<Gait> {
    let gait = t.opt_table("gait");
    if gait.is_none() {
        t.problem("gait", "", "missing required table [gait]");
    }
    gait.and_then(|g| read_gait_table(&g, model))
}

/// The gait of a `[gait]` table; its cycle list is run `repeat` times.
fn read_gait_table(g: &Table<'_>, model: Option<&RobotModel>) -> Option<Gait> {
    let profile = match g.opt_choice("profile", &["exact", "paper"]) {
        Some("paper") => Profile::Paper,
        _ => Profile::Exact,
    };
    let spc = g.usize_min("samples_per_cycle", 1);
    let steer = g.opt_choice("steer", &["none", "centreline"]) == Some("centreline");
    let dt = g.f64_min("sample_period", true);
    let repeat = match g.opt_usize("repeat") {
        Some(0) => {
            g.problem("repeat", "0", "must be at least 1");
            1
        }
        Some(n) => n,
        None => 1,
    };
    let mut cycles = Vec::new();
    let list = g.tables("cycles").unwrap_or_default();
    if list.is_empty() && g.has("cycles") {
        g.problem("cycles", "[]", "a gait needs at least one cycle");
    }
    let mut ok = true;
    for c in &list {
        match read_cycle(c, model, spc) {
            Some(cycle) => cycles.push(cycle),
            None => ok = false,
        }
    }
    g.finish();
    if !ok || cycles.is_empty() || spc.is_none() {
        return None;
    }
    // The budget first, then the copies: `repeat` may be anything. Every
    // cycle has at least one sample, so within the budget the copies hold
    // at most MAX_SAMPLES cycles.
    if !within_sample_budget(g, &cycles, &list, spc, repeat) {
        return None;
    }
    let base = cycles.clone();
    for _ in 1..repeat {
        cycles.extend(base.iter().cloned());
    }
    Some(Gait {
        profile,
        sample_period: dt?,
        cycles,
        steer,
    })
}

/// Samples a run of this gait records: the initial state plus `repeat`
/// passes over the cycle list (saturating, so that any `repeat` counts).
pub(super) fn recorded_samples(cycles: &[Cycle], repeat: usize) -> u128 {
    let pass: u128 = cycles.iter().map(|c| c.samples as u128).sum();
    1u128.saturating_add(pass.saturating_mul(repeat as u128))
}

/// Whether the gait records at most [`MAX_SAMPLES`] samples; if not, a
/// problem at the field that makes it too long: `gait.repeat` when one pass
/// fits, else the largest cycle's `samples` (or `samples_per_cycle`, which
/// it defaults to).
fn within_sample_budget(
    g: &Table<'_>,
    cycles: &[Cycle],
    tables: &[Table<'_>],
    spc: Option<usize>,
    repeat: usize,
) -> bool {
    let total = recorded_samples(cycles, repeat);
    if total <= MAX_SAMPLES as u128 {
        return true;
    }
    let pass = recorded_samples(cycles, 1) - 1;
    let rule = format!(
        "the run would record {} samples (1 + repeat {repeat} × {} per pass of gait.cycles), over the limit of {} samples per run",
        thousands(total),
        thousands(pass),
        thousands(MAX_SAMPLES as u128)
    );
    if repeat > 1 && pass < MAX_SAMPLES as u128 {
        g.problem("repeat", repeat.to_string(), rule);
        return false;
    }
    let (i, big) = cycles
        .iter()
        .enumerate()
        .max_by_key(|(_, c)| c.samples)
        .expect("at least one cycle");
    match tables.get(i).filter(|c| c.has("samples")) {
        Some(c) => c.problem("samples", big.samples.to_string(), rule),
        None => g.problem(
            "samples_per_cycle",
            spc.unwrap_or(big.samples).to_string(),
            rule,
        ),
    }
    false
}

/// One `[[gait.cycles]]` table: its target tendons and sample count (default
/// `samples_per_cycle`, `spc`).
fn read_cycle(c: &Table<'_>, model: Option<&RobotModel>, spc: Option<usize>) -> Option<Cycle> {
    if !c.has("tendons") {
        c.problem(
            "tendons",
            "",
            "missing required field (one [l1, l2, l3] triple per section)",
        );
    }
    let tendons = read_tendon_list(c, "tendons", model);
    let samples = match c.opt_usize("samples") {
        Some(0) => {
            c.problem("samples", "0", "must be at least 1");
            None
        }
        s => s,
    };
    c.finish();
    match (tendons, spc) {
        (Some(tendons), Some(n)) => Some(Cycle {
            tendons,
            samples: samples.unwrap_or(n),
        }),
        _ => None,
    }
}

/// A list of tendon triples, one per section of `model`, each within the section's
/// `tendon_range`.
pub(super) fn read_tendon_list(
    t: &Table<'_>,
    key: &'static str,
    model: Option<&RobotModel>,
) -> Option<Vec<Tendons>> {
    let v = t.raw(key)?;
    let path = t.path(key);
    let toml::Value::Array(items) = v else {
        t.problems().push(
            path,
            crate::config::input::show(v),
            "must be an array of [l1, l2, l3] triples, one per section",
        );
        return None;
    };
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        out.push(t.f64_array_value::<3>(&format!("{path}[{i}]"), item)?);
    }
    if let Some(m) = model {
        if out.len() != m.sections.len() {
            t.problems().push(
                path,
                crate::config::input::show(v),
                format!(
                    "needs one [l1, l2, l3] triple per section: the robot has {}, got {}",
                    m.sections.len(),
                    out.len()
                ),
            );
            return None;
        }
        let mut ok = true;
        for (k, (sec, l)) in m.sections.iter().zip(&out).enumerate() {
            for (i, x) in l.iter().enumerate() {
                if *x < sec.tendon_range[0] || *x > sec.tendon_range[1] {
                    t.problems().push(
                        format!("{}[{k}][{i}]", t.path(key)),
                        num(*x),
                        format!(
                            "section {} tendon {} is outside the robot's tendon_range [{}, {}] m",
                            k + 1,
                            i + 1,
                            num(sec.tendon_range[0]),
                            num(sec.tendon_range[1])
                        ),
                    );
                    ok = false;
                }
            }
        }
        if !ok {
            return None;
        }
    }
    Some(out)
}
