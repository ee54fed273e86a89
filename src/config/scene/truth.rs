//! The `[truth]` section: how the real robot differs from its nominal model (per-section
//! scales and offsets, actuator noise and walk), and `[truth.spread]`: those
//! parameters drawn per seed, uniformly within ± a half-width of the set
//! values, so that one sweep covers a population of robots.

use crate::config::input::{Table, num};
use crate::config::model::RobotModel;

use super::{TruthParams, TruthSpec};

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

/// The `[truth]` table for a robot `model`, its draws (`[truth.spread]`)
/// made for `seed`.
pub(super) fn read_truth(
    t: &Table<'_>,
    model: Option<&RobotModel>,
    seed: u64,
) -> Option<TruthSpec> {
    let n = model.map_or(1, |m| m.sections.len());
    let kr = per_section(t, "tendon_radius_scale", n, 1.0);
    let ks = per_section(t, "length_scale", n, 1.0);
    let dl = per_section(t, "link_offset", n, 0.0);
    let noise = t.opt_f64_min("actuator_noise", false).unwrap_or(0.0);
    let walk = t.opt_f64_min("actuator_walk", false).unwrap_or(0.0);
    let spread = t.opt_table("spread").map(|st| {
        let w = (
            per_section(&st, "tendon_radius_scale", n, 0.0),
            per_section(&st, "length_scale", n, 0.0),
            per_section(&st, "link_offset", n, 0.0),
        );
        for (key, v) in [
            ("tendon_radius_scale", &w.0),
            ("length_scale", &w.1),
            ("link_offset", &w.2),
        ] {
            if let Some(x) = v.as_ref().and_then(|v| v.iter().find(|x| **x < 0.0)) {
                st.problem(key, num(*x), "a spread is a half-width: must be ≥ 0");
            }
        }
        st.finish();
        w
    });
    let (kr, ks, dl, model) = (kr?, ks?, dl?, model?);
    let params = TruthParams {
        tendon_radius_scale: kr,
        length_scale: ks,
        link_offset: dl,
    };
    let spread = match spread {
        None => None,
        Some((Some(a), Some(b), Some(c))) => Some(TruthParams {
            tendon_radius_scale: a.into_iter().map(f64::abs).collect(),
            length_scale: b.into_iter().map(f64::abs).collect(),
            link_offset: c.into_iter().map(f64::abs).collect(),
        }),
        Some(_) => return None,
    };
    // the extremes of the draws must give a valid robot, the centre too
    let mut ok = check(t, model, &params, "");
    if let Some(w) = &spread {
        let low = TruthParams {
            tendon_radius_scale: sub(&params.tendon_radius_scale, &w.tendon_radius_scale),
            length_scale: sub(&params.length_scale, &w.length_scale),
            link_offset: sub(&params.link_offset, &w.link_offset),
        };
        ok &= check(
            t,
            model,
            &low,
            " (the lowest value [truth.spread] can draw)",
        );
    }
    let drawn = match &spread {
        Some(w) => draw(&params, w, seed),
        None => params.clone(),
    };
    let truth = apply(model, &drawn);
    ok.then_some(TruthSpec {
        model: truth,
        params,
        spread,
        drawn,
        actuator_noise: noise,
        actuator_walk: walk,
    })
}

fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, w)| x - w).collect()
}

/// Report a truth that is not a robot: a tendon radius or length scale
/// ≤ 0, or a negative rigid link. `what` says which values these are.
fn check(t: &Table<'_>, model: &RobotModel, p: &TruthParams, what: &str) -> bool {
    let mut ok = true;
    for (k, s) in model.sections.iter().enumerate() {
        let r = s.tendon_radius * p.tendon_radius_scale[k];
        if r.is_nan() || r <= 0.0 {
            t.problem(
                "tendon_radius_scale",
                num(p.tendon_radius_scale[k]),
                format!(
                    "section {}: the true tendon radius must stay positive{what}",
                    k + 1
                ),
            );
            ok = false;
        }
        let ls = s.length_scale * p.length_scale[k];
        if ls.is_nan() || ls <= 0.0 {
            t.problem(
                "length_scale",
                num(p.length_scale[k]),
                format!(
                    "section {}: the true length scale must stay positive{what}",
                    k + 1
                ),
            );
            ok = false;
        }
        let l = s.link_length + p.link_offset[k];
        if l.is_nan() || l < 0.0 {
            t.problem(
                "link_offset",
                num(p.link_offset[k]),
                format!(
                    "section {}: the true link length {} m is negative{what}",
                    k + 1,
                    num(l)
                ),
            );
            ok = false;
        }
    }
    ok
}

/// The truth parameters drawn for `seed`: each uniform in
/// `[centre − spread, centre + spread]`, from ChaCha8 stream 7 of the seed
/// (streams 1–6 are the actuator's and the IMUs', see
/// [`crate::sensors::imu`]), in the order section 1's tendon radius scale,
/// length scale, link offset, then section 2's, …
pub fn draw(centre: &TruthParams, spread: &TruthParams, seed: u64) -> TruthParams {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(7);
    let mut out = centre.clone();
    for k in 0..centre.tendon_radius_scale.len() {
        let mut u = || rng.random_range(-1.0..=1.0);
        out.tendon_radius_scale[k] += spread.tendon_radius_scale[k] * u();
        out.length_scale[k] += spread.length_scale[k] * u();
        out.link_offset[k] += spread.link_offset[k] * u();
    }
    out
}

/// The nominal `model` with the truth parameters `p` applied: each
/// section's tendon radius and arc length scaled, its rigid link offset.
pub fn apply(model: &RobotModel, p: &TruthParams) -> RobotModel {
    let mut truth = model.clone();
    truth.name = format!("{} (truth)", model.name);
    for (k, s) in truth.sections.iter_mut().enumerate() {
        s.tendon_radius *= p.tendon_radius_scale[k];
        s.length_scale *= p.length_scale[k];
        s.link_length += p.link_offset[k];
    }
    truth
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(n: usize, kr: f64, ks: f64, dl: f64) -> TruthParams {
        TruthParams {
            tendon_radius_scale: vec![kr; n],
            length_scale: vec![ks; n],
            link_offset: vec![dl; n],
        }
    }

    /// Draws are uniform in ± the spread around the centre: inside the
    /// interval, reaching near both ends, with the mean and variance of
    /// U(c − w, c + w) (variance w²/3) within 4 standard errors.
    #[test]
    fn draws_are_uniform_within_the_spread_and_reproducible() {
        let c = params(3, 1.03, 0.98, 0.001);
        let w = params(3, 0.05, 0.03, 0.001);
        let n = 4000;
        let draws: Vec<TruthParams> = (0..n).map(|s| draw(&c, &w, s as u64)).collect();
        assert_eq!(draw(&c, &w, 17), draws[17], "same seed, same draw");
        assert_ne!(draws[1], draws[2], "another seed, another draw");
        let fields = |p: &TruthParams| {
            let mut v = Vec::new();
            for k in 0..3 {
                v.push((p.tendon_radius_scale[k], 1.03, 0.05));
                v.push((p.length_scale[k], 0.98, 0.03));
                v.push((p.link_offset[k], 0.001, 0.001));
            }
            v
        };
        for j in 0..9 {
            let xs: Vec<(f64, f64, f64)> = draws.iter().map(|p| fields(p)[j]).collect();
            let (centre, half) = (xs[0].1, xs[0].2);
            let u: Vec<f64> = xs.iter().map(|x| (x.0 - centre) / half).collect();
            assert!(
                u.iter().all(|x| (-1.0..=1.0).contains(x)),
                "field {j} out of range"
            );
            let mean = u.iter().sum::<f64>() / n as f64;
            let var = u.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            // U(-1, 1): mean 0, variance 1/3, sd of the mean sqrt(1/3/n),
            // sd of the variance sqrt(4/45/n)
            assert!(
                mean.abs() < 4.0 * (1.0 / 3.0 / n as f64).sqrt(),
                "field {j}: mean {mean}"
            );
            assert!(
                (var - 1.0 / 3.0).abs() < 4.0 * (4.0 / 45.0 / n as f64).sqrt(),
                "field {j}: variance {var}"
            );
            let (lo, hi) = u
                .iter()
                .fold((1.0f64, -1.0f64), |(a, b), x| (a.min(*x), b.max(*x)));
            assert!(lo < -0.99 && hi > 0.99, "field {j}: [{lo}, {hi}]");
        }
        // fields of one draw are not copies of each other
        let d = &draws[3];
        let u0 = (d.tendon_radius_scale[0] - 1.03) / 0.05;
        let u1 = (d.length_scale[0] - 0.98) / 0.03;
        assert!((u0 - u1).abs() > 1e-9);
    }

    #[test]
    fn zero_spread_draws_the_centre() {
        let c = params(2, 1.1, 0.9, 0.002);
        assert_eq!(draw(&c, &params(2, 0.0, 0.0, 0.0), 5), c);
    }
}
