//! The `[contact]` section: the contact model, the halting rule and the wall mesh options
//! (defaults when absent), and the check that a mesh pipe gets the physics model.

use crate::config::input::{Table, num};
use crate::contact::ModelKind;
use crate::locomotion::gait::Bodies;
use crate::locomotion::sim::Rule;

use super::{ContactSpec, DynamicSpec, ScenePipe};

/// The optional `[contact]` table, or the defaults.
pub(super) fn read_contact(t: &Table<'_>) -> ContactSpec {
    let ct = t.opt_table("contact");
    let spec = ct.as_ref().map(read_contact_table);
    spec.unwrap_or(ContactSpec {
        model: ModelKind::Analytic,
        rule: Rule {
            bodies: Bodies::Tip,
            refine: true,
            tolerance: 4e-5,
            rearm: 5e-5,
        },
        facets: 64,
        axial_step: 0.005,
        prediction_distance: 1e-4,
        dynamic: DynamicSpec::default(),
    })
}

/// The contact options of a `[contact]` table (defaults for the fields it omits).
fn read_contact_table(c: &Table<'_>) -> ContactSpec {
    let model_kind = match c.opt_choice("model", &["analytic", "physics", "dynamic"]) {
        Some("physics") => ModelKind::Physics,
        Some("dynamic") => ModelKind::Dynamic,
        _ => ModelKind::Analytic,
    };
    let bodies = match c.opt_choice("bodies", &["tip", "whole"]) {
        Some("whole") => Bodies::Whole,
        _ => Bodies::Tip,
    };
    let refine = match c.raw("refine") {
        None => true,
        Some(toml::Value::Boolean(b)) => *b,
        Some(v) => {
            c.problem(
                "refine",
                crate::config::input::show(v),
                "must be true or false",
            );
            true
        }
    };
    let tolerance = c.opt_f64_min("tolerance", false).unwrap_or(4e-5);
    let rearm = c.opt_f64_min("rearm", false).unwrap_or(5e-5);
    let facets = c.opt_usize("facets").unwrap_or(64);
    if facets < 8 {
        c.problem("facets", facets.to_string(), "must be at least 8");
    }
    let axial_step = c.opt_f64_min("axial_step", true).unwrap_or(0.005);
    let prediction_distance = c.opt_f64_min("prediction_distance", true).unwrap_or(1e-4);
    if model_kind == ModelKind::Physics && rearm >= prediction_distance {
        c.problem(
            "rearm",
            num(rearm),
            format!(
                "must be below prediction_distance ({} m): rapier reports clearances only within it",
                num(prediction_distance)
            ),
        );
    }
    let dynamic = read_dynamic(c);
    c.finish();
    ContactSpec {
        model: model_kind,
        rule: Rule {
            bodies,
            refine,
            tolerance,
            rearm,
        },
        facets,
        axial_step,
        prediction_distance,
        dynamic,
    }
}

/// An optional float with a default, `> 0` (`strict`) or `≥ 0`.
fn or_default(c: &Table<'_>, key: &'static str, default: f64, strict: bool) -> f64 {
    if c.has(key) {
        c.opt_f64_min(key, strict).unwrap_or(default)
    } else {
        default
    }
}

/// The dynamic model's fields of `[contact]` (defaults: [`DynamicSpec::default`]).
fn read_dynamic(c: &Table<'_>) -> DynamicSpec {
    let d = DynamicSpec::default();
    let friction = or_default(c, "friction", d.friction, false);
    if friction > 10.0 {
        c.problem("friction", num(friction), "must be at most 10");
    }
    let dt = or_default(c, "dt", d.dt, true);
    let substeps = match c.opt_usize("substeps") {
        Some(n) if (1..=64).contains(&n) => n,
        Some(n) => {
            c.problem("substeps", n.to_string(), "must be 1 to 64");
            d.substeps
        }
        None => d.substeps,
    };
    let anchor_force = or_default(c, "anchor_force", d.anchor_force, true);
    let release_force = if c.has("release_force") {
        or_default(c, "release_force", d.release_force, false)
    } else {
        anchor_force / 5.0
    };
    if release_force >= anchor_force {
        c.problem(
            "release_force",
            num(release_force),
            format!("must be below anchor_force ({} N)", num(anchor_force)),
        );
    }
    let release_samples = c.opt_usize("release_samples").unwrap_or(d.release_samples);
    let fall_distance = or_default(c, "fall_distance", d.fall_distance, true);
    let settle = or_default(c, "settle", d.settle, false);
    DynamicSpec {
        friction,
        dt,
        substeps,
        anchor_force,
        release_force,
        release_samples,
        fall_distance,
        settle,
    }
}

/// A mesh pipe has no centreline, so it needs the physics model.
pub(super) fn check_mesh_needs_physics(
    t: &Table<'_>,
    contact: &ContactSpec,
    pipe: Option<&ScenePipe>,
) {
    if contact.model == ModelKind::Analytic
        && let Some(p) = pipe
        && p.geometry.is_none()
    {
        t.problem(
            "contact.model",
            "\"analytic\"",
            "a mesh pipe has no centreline: use the physics model",
        );
    }
}
