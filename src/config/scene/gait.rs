//! The `[gait]` section (profile, sampling, steering, `[[gait.cycles]]`) and the tendon lists
//! it shares with `[initial]`.

use crate::config::input::Table;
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
    let base = cycles.clone();
    for _ in 1..repeat {
        cycles.extend(base.iter().cloned());
    }
    (ok && !cycles.is_empty() && spc.is_some()).then_some(Gait {
        profile,
        sample_period: dt?,
        cycles,
        steer,
    })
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
                        x.to_string(),
                        format!(
                            "section {} tendon {} is outside the robot's tendon_range [{}, {}] m",
                            k + 1,
                            i + 1,
                            sec.tendon_range[0],
                            sec.tendon_range[1]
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
