//! The `[truth]` section: how the real robot differs from its nominal model (per-section
//! scales and offsets, actuator noise and walk).

use crate::config::input::{Table, num};
use crate::config::model::RobotModel;

use super::TruthSpec;

/// A per-section list: one number for every section, or an array with one
/// entry per section.
fn per_section(t: &Table<'_>, key: &'static str, n: usize, default: f64) -> Option<Vec<f64>> {
    match t.raw(key) {
        None => Some(vec![default; n]),
        Some(toml::Value::Float(x)) if x.is_finite() => Some(vec![*x; n]),
        Some(toml::Value::Integer(i)) => Some(vec![*i as f64; n]),
        Some(toml::Value::Array(a)) => {
            let v: Option<Vec<f64>> = a
                .iter()
                .map(|x| match x {
                    toml::Value::Float(f) if f.is_finite() => Some(*f),
                    toml::Value::Integer(i) => Some(*i as f64),
                    _ => None,
                })
                .collect();
            match v {
                Some(v) if v.len() == n => Some(v),
                _ => {
                    t.problem(
                        key,
                        crate::config::input::show(&toml::Value::Array(a.clone())),
                        format!("must be a number or {n} finite numbers (one per section)"),
                    );
                    None
                }
            }
        }
        Some(v) => {
            t.problem(
                key,
                crate::config::input::show(v),
                format!("must be a number or {n} finite numbers (one per section)"),
            );
            None
        }
    }
}

pub(super) fn read_truth(t: &Table<'_>, model: Option<&RobotModel>) -> Option<TruthSpec> {
    let n = model.map_or(1, |m| m.sections.len());
    let kr = per_section(t, "tendon_radius_scale", n, 1.0);
    let ks = per_section(t, "length_scale", n, 1.0);
    let dl = per_section(t, "link_offset", n, 0.0);
    let noise = t.opt_f64_min("actuator_noise", false).unwrap_or(0.0);
    let walk = t.opt_f64_min("actuator_walk", false).unwrap_or(0.0);
    let (kr, ks, dl, model) = (kr?, ks?, dl?, model?);
    let mut truth = model.clone();
    truth.name = format!("{} (truth)", model.name);
    let mut ok = true;
    for (k, s) in truth.sections.iter_mut().enumerate() {
        s.tendon_radius *= kr[k];
        s.length_scale *= ks[k];
        s.link_length += dl[k];
        if s.tendon_radius.is_nan() || s.tendon_radius <= 0.0 {
            t.problem(
                "tendon_radius_scale",
                num(kr[k]),
                format!(
                    "section {}: the true tendon radius must stay positive",
                    k + 1
                ),
            );
            ok = false;
        }
        if s.length_scale.is_nan() || s.length_scale <= 0.0 {
            t.problem(
                "length_scale",
                num(ks[k]),
                format!(
                    "section {}: the true length scale must stay positive",
                    k + 1
                ),
            );
            ok = false;
        }
        if s.link_length < 0.0 {
            t.problem(
                "link_offset",
                num(dl[k]),
                format!(
                    "section {}: the true link length {} m is negative",
                    k + 1,
                    num(s.link_length)
                ),
            );
            ok = false;
        }
    }
    ok.then_some(TruthSpec {
        model: truth,
        actuator_noise: noise,
        actuator_walk: walk,
    })
}
