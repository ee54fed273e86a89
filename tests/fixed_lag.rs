//! The fixed-lag smoother against independent computations: the batch
//! solver on the window's own graph, the batch smoother with a window
//! longer than the run, the batch filtering solution at the newest sample,
//! and the truth of a synthetic climb.
#![allow(clippy::needless_range_loop)]

mod common;

use common::climb_data::{Climb, climb};
use common::smoother_checks::{CHI2_6, graph_of, max_pose_diff, nees, noise, score, tight};
use kresling::estimation::smoother::{Estimate, FixedLag, SmootherConfig, build_graph};

/// The incremental update is Gauss–Newton on the window's own problem:
/// after every push, re-solving the window's graph (its factors, its
/// marginal prior; the batch Levenberg–Marquardt solver, not the
/// incremental code) from the emitted estimates moves them by less than
/// the relinearisation threshold allows. With the default threshold the
/// estimates are within a small fraction of a σ of that optimum.
#[test]
fn fixed_lag_updates_solve_the_window_problem() {
    let base = SmootherConfig {
        lm: tight(),
        ..Default::default()
    };
    let c = climb(120, 25, 4, &noise(&base));
    for (relinearize, max_pos, max_sigma) in [(1e-11, 1e-9, 1e-6), (base.relinearize, 1e-3, 0.1)] {
        let cfg = SmootherConfig {
            relinearize,
            ..base.clone()
        };
        let mut lag = fixed_lag(&c, &cfg, 20);
        let mut worst: (f64, f64) = (0.0, 0.0);
        for (i, s) in c.samples.iter().enumerate() {
            let e = lag.push(s).unwrap();
            if i % 7 != 3 {
                continue;
            }
            let g = lag.window_graph().unwrap().unwrap();
            let sol = g.optimize(&cfg.lm).unwrap();
            let (_, pos) = max_pose_diff(&lag.window_values(), &sol.values);
            let k = sol.values.len() - 1;
            let m = sol.marginals().unwrap();
            let md = nees(&sol.top[k], &e.top, &m.top(k).unwrap()).sqrt();
            worst = (worst.0.max(pos), worst.1.max(md));
        }
        assert!(
            worst.0 < max_pos && worst.1 < max_sigma,
            "relinearize {relinearize}: {worst:?}"
        );
    }
}

/// A fixed-lag smoother of window `window` with `cfg`'s other options for
/// the climb `c`, no pipe.
fn fixed_lag(c: &Climb, cfg: &SmootherConfig, window: usize) -> FixedLag {
    let cfg = SmootherConfig {
        window,
        ..cfg.clone()
    };
    FixedLag::new(&c.model, c.dt, &c.prior, &cfg, None).unwrap()
}

/// The newest estimate `e` (sample `i`): its filtering marginal equals a
/// batch solve of the samples so far (exact marginalisation up to
/// relinearisation).
fn newest_is_the_batch_filtering_solution(c: &Climb, cfg: &SmootherConfig, i: usize, e: &Estimate) {
    let gi = build_graph(&c.model, &c.samples[..=i], c.dt, &c.prior, cfg, None).unwrap();
    let si = gi.optimize(&cfg.lm).unwrap();
    let mi = si.marginals().unwrap();
    // the marginalised priors were linearised at earlier estimates:
    // agreement to a small fraction of a standard deviation
    let ct = mi.top(i).unwrap();
    for (x, y, cov) in [
        (&si.top[i], &e.top, ct),
        (&si.bottom[i], &e.bottom, mi.bottom(i).unwrap()),
    ] {
        let md = nees(x, y, &cov).sqrt();
        assert!(
            md < 0.01,
            "sample {i}: {md} σ from the batch filtering solution"
        );
    }
    assert!(
        (ct - e.cov_top).amax() < 0.02 * ct.amax(),
        "sample {i} covariance"
    );
}

#[test]
fn fixed_lag_equals_batch_with_a_long_window_and_sits_between_with_a_short_one() {
    let cfg = SmootherConfig {
        lm: tight(),
        lag_lm: tight(),
        relinearize: 1e-11,
        ..Default::default()
    };
    let c = climb(150, 25, 9, &noise(&cfg));
    let g = graph_of(&c, &cfg);
    let batch = g.optimize(&cfg.lm).unwrap();
    // W ≥ N: the last window is the batch problem
    let mut long = fixed_lag(&c, &cfg, 200);
    for s in &c.samples {
        long.push(s).unwrap();
    }
    let w = long.window_values();
    let (rot, pos) = max_pose_diff(&w, &batch.values);
    assert!(rot < 1e-8 && pos < 1e-9, "{rot} {pos}");
    // W = 30: online estimates, consistent and between batch and dead reckoning
    let mut lag = fixed_lag(&c, &cfg, 30);
    let mut online = Vec::new();
    let mut inside = 0;
    for (i, s) in c.samples.iter().enumerate() {
        let e = lag.push(s).unwrap();
        assert_eq!(e.index, i);
        for (x, t, cov) in [
            (&e.bottom, &c.truth[i].0, &e.cov_bottom),
            (&e.top, &c.truth[i].1, &e.cov_top),
        ] {
            if (CHI2_6.0..=CHI2_6.1).contains(&nees(x, t, cov)) {
                inside += 1;
            }
        }
        online.push((e.bottom, e.top));
        if i == 40 || i == 149 {
            newest_is_the_batch_filtering_solution(&c, &cfg, i, &e);
        }
    }
    assert_eq!(lag.len(), 150);
    assert_eq!(lag.window_len(), 30);
    let dr: Vec<_> = g
        .initial()
        .samples
        .iter()
        .map(|s| (s.bottom, s.top))
        .collect();
    let est: Vec<_> = batch
        .bottom
        .iter()
        .copied()
        .zip(batch.top.iter().copied())
        .collect();
    let (sb, so, sd) = (
        score(&est, &c.truth),
        score(&online, &c.truth),
        score(&dr, &c.truth),
    );
    eprintln!(
        "batch {:.3} mm {:.3}°, fixed-lag {:.3} mm {:.3}°, dead reckoning {:.3} mm {:.3}°",
        sb.rmse_pos * 1e3,
        sb.rmse_rot_deg,
        so.rmse_pos * 1e3,
        so.rmse_rot_deg,
        sd.rmse_pos * 1e3,
        sd.rmse_rot_deg
    );
    assert!(so.rmse_pos < sd.rmse_pos && so.rmse_rot_deg < sd.rmse_rot_deg);
    assert!(so.rmse_pos >= 0.99 * sb.rmse_pos && so.rmse_rot_deg >= 0.99 * sb.rmse_rot_deg);
    assert!(
        inside as f64 >= 0.9 * 300.0,
        "online NEES in bounds {inside}/300"
    );
    // the default online options (relinearisation threshold, capped
    // passes) give the same estimates to a small fraction of their
    // uncertainty
    // (relinearisation threshold 1e-3; measured: 0.026 σ at most here,
    // 0.13 σ with 3e-3, 0.002 σ with 1e-4)
    let mut quick = fixed_lag(&c, &SmootherConfig::default(), 30);
    let mut tight_lag = fixed_lag(&c, &cfg, 30);
    for s in &c.samples {
        let (a, b) = (quick.push(s).unwrap(), tight_lag.push(s).unwrap());
        assert!(nees(&a.top, &b.top, &b.cov_top).sqrt() < 0.05);
        assert!(nees(&a.bottom, &b.bottom, &b.cov_bottom).sqrt() < 0.05);
    }
}
