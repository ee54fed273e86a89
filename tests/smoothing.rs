//! The factor-graph smoothers in a run: the consider covariance against
//! re-solving with perturbed parameters, `--export-graph` round trips, the
//! `[estimators.smoother]` section's validation.

#[path = "common/cli.rs"]
mod cli;

use std::path::Path;

use cli::kresling;
use kresling::config::scene::Scene;
use kresling::contact::ModelKind;
use kresling::estimation::config::EstimatorsSpec;
use kresling::estimation::consider::{self, Consider, Sources};
use kresling::estimation::model::calibrated;
use kresling::estimation::runner::smoothers::Problem;
use kresling::estimation::track::Inputs;
use kresling::geometry::lie;
use kresling::run;
use kresling::sensors::imu::{self, AhrsSpec, ImuData};
use nalgebra::{Matrix6, Vector3};

/// Two cycles of `estimate-climb` (analytic contact) with the nominal
/// robot as the truth, its IMU readings and the robot's inputs. (With a
/// mismatched truth the residuals are large and the Gauss–Newton
/// information the consider analysis uses differs from the cost's true
/// Hessian by the residual-curvature terms, a few per cent here.)
fn short_run() -> (Scene, Inputs, ImuData) {
    let mut s = Scene::load(Path::new("scenes/estimate-climb.toml")).unwrap();
    s.gait.cycles.truncate(2);
    s.truth = None;
    let (r, _) = run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap();
    let spec = s.imu.as_ref().unwrap();
    let data = imu::simulate(&r.samples, spec, s.gait.sample_period, s.seed);
    let inputs = Inputs::from_run(&r, s.initial, s.gait.sample_period);
    (s, inputs, data)
}

/// The plain graph (no walk or bias variables: their effect is what the
/// consider parameters carry), solved to convergence.
fn tight(spec: &EstimatorsSpec) -> EstimatorsSpec {
    let mut spec = spec.clone();
    spec.smoother.walk_states = false;
    spec.smoother.ahrs_bias = false;
    spec.smoother.tolerance = 1e-14;
    spec.smoother.max_iterations = 500;
    spec.smoother.relinearize = 1e-11;
    // plain least squares: with a kernel in its linear part the optimum's
    // true sensitivity has the kernel's curvature, which the reweighted
    // Gauss–Newton information of the consider analysis leaves out
    spec.smoother.kernel = kresling::estimation::smoother::Robust::None;
    spec
}

/// The optimum's poses (bottom, top) of a problem.
fn solve(p: &Problem<'_>) -> (Vec<nalgebra::Isometry3<f64>>, Vec<nalgebra::Isometry3<f64>>) {
    let cfg = p.config();
    let g = p.graph().unwrap();
    let sol = g.optimize(&cfg.lm).unwrap();
    (sol.bottom, sol.top)
}

/// `Σ_k σ_k² Δ_k Δ_kᵀ` of the top pose at sample `i`, `Δ_k` the central
/// difference of the re-solved optimum (local coordinates at the nominal
/// optimum).
fn numeric(
    base: &[nalgebra::Isometry3<f64>],
    plus: &[nalgebra::Isometry3<f64>],
    minus: &[nalgebra::Isometry3<f64>],
    i: usize,
    h: f64,
    sigma: f64,
) -> Matrix6<f64> {
    let d = (lie::local(&base[i], &plus[i]) - lie::local(&base[i], &minus[i])) / (2.0 * h);
    d * d.transpose() * (sigma * sigma)
}

fn close(a: &Matrix6<f64>, b: &Matrix6<f64>, what: &str) {
    let scale = a.amax().max(b.amax());
    assert!(scale > 0.0, "{what}: zero covariance");
    assert!(
        (a - b).amax() < 2e-3 * scale,
        "{what}: consider\n{a}\nvs re-solved\n{b}"
    );
}

#[test]
fn consider_covariance_equals_the_spread_of_re_solved_optima() {
    let (s, inputs, data) = short_run();
    let spec = tight(s.estimators.as_ref().unwrap());
    let imu = s.imu.as_ref().unwrap();
    let problem = Problem {
        model: &s.model,
        inputs: &inputs,
        imu: Some((imu, &data)),
        pipe: None,
        spec: &spec,
    };
    let cfg = problem.config();
    let graph = problem.graph().unwrap();
    let sol = graph.optimize(&cfg.lm).unwrap();
    let (base_b, base_t) = (sol.bottom.clone(), sol.top.clone());
    let n = base_t.len();
    let probe = [n / 3, n - 1];

    // calibration of every section
    let sig = [0.03, 0.02, 0.001];
    let src = Sources {
        calibration: Some(sig),
        walk: 0.0,
        ahrs: None,
    };
    let (_, ct) =
        consider::covariances(&graph, &sol.values, &Consider::new(&s.model, &inputs, &src))
            .unwrap();
    let mut want = vec![Matrix6::zeros(); probe.len()];
    let mut sections = Vec::new();
    for k in 0..s.model.sections.len() {
        for (c, sigma) in sig.iter().enumerate() {
            let h = sigma * 1e-3;
            let mut solved = Vec::new();
            for sign in [1.0, -1.0] {
                let mut cal = vec![[0.0; 3]; s.model.sections.len()];
                cal[k][c] = sign * h;
                calibrated(&s.model.sections, &cal, &mut sections);
                let mut m = s.model.clone();
                m.sections = sections.clone();
                let p = Problem {
                    model: &m,
                    ..problem
                };
                solved.push(solve(&p).1);
            }
            for (w, &i) in want.iter_mut().zip(&probe) {
                *w += numeric(&base_t, &solved[0], &solved[1], i, h, *sigma);
            }
        }
    }
    for (w, &i) in want.iter().zip(&probe) {
        close(&ct[i], w, &format!("calibration, top pose at sample {i}"));
    }

    // the turn-on biases of both AHRS, three world axes each
    let ahrs = AhrsSpec {
        noise: [0.0; 3],
        bias: [2e-3, 2e-3, 1e-3],
        drift: [0.0; 3],
    };
    let src = Sources {
        calibration: None,
        walk: 0.0,
        ahrs: Some(ahrs),
    };
    let (cb, ct) =
        consider::covariances(&graph, &sol.values, &Consider::new(&s.model, &inputs, &src))
            .unwrap();
    let mut want_b = vec![Matrix6::zeros(); probe.len()];
    let mut want_t = vec![Matrix6::zeros(); probe.len()];
    for disk in 0..2 {
        for axis in 0..3 {
            let h = 1e-4;
            let mut solved = Vec::new();
            for sign in [1.0, -1.0] {
                let mut d = data.clone();
                let turn = lie::exp_so3(&(Vector3::ith(axis, 1.0) * (sign * h)));
                let readings = if disk == 0 { &mut d.bottom } else { &mut d.top };
                for r in readings.iter_mut() {
                    let q = turn * r.orientation().unwrap();
                    r.orientation = [q.w, q.i, q.j, q.k];
                }
                let p = Problem {
                    imu: Some((imu, &d)),
                    ..problem
                };
                solved.push(solve(&p));
            }
            for (k, &i) in probe.iter().enumerate() {
                want_b[k] += numeric(&base_b, &solved[0].0, &solved[1].0, i, h, ahrs.bias[axis]);
                want_t[k] += numeric(&base_t, &solved[0].1, &solved[1].1, i, h, ahrs.bias[axis]);
            }
        }
    }
    for (k, &i) in probe.iter().enumerate() {
        close(
            &cb[i],
            &want_b[k],
            &format!("AHRS bias, bottom pose at sample {i}"),
        );
        close(
            &ct[i],
            &want_t[k],
            &format!("AHRS bias, top pose at sample {i}"),
        );
    }
}

/// Filtering equals smoothing at the newest sample: the fixed-lag
/// smoother's covariance of its last sample (marginal plus consider, the
/// consider part carried through marginalisation) equals the batch
/// smoother's there: exactly with a window longer than the run, to 2 % of
/// the largest entry with a short one (marginalisation fixes the old
/// samples' linearisation points).
#[test]
fn fixed_lag_consider_covariance_matches_the_batch_at_the_last_sample() {
    let (s, inputs, data) = short_run();
    let mut spec = tight(s.estimators.as_ref().unwrap());
    spec.smoother.lag_iterations = 50;
    let imu = s.imu.as_ref().unwrap();
    let p = Problem {
        model: &s.model,
        inputs: &inputs,
        imu: Some((imu, &data)),
        pipe: None,
        spec: &spec,
    };
    let batch = kresling::estimation::runner::smoothers::batch(&p).unwrap();
    let n = batch.top.len();
    let last = batch.top[n - 1].cov.unwrap();
    for window in [n + 5, 12] {
        let mut spec = spec.clone();
        spec.smoother.window = window;
        let lag = kresling::estimation::runner::smoothers::fixed_lag(&Problem { spec: &spec, ..p })
            .unwrap();
        let got = lag.top[n - 1].cov.unwrap();
        let tol = if window > n { 1e-6 } else { 2e-2 };
        assert!(
            (got - last).amax() < tol * last.amax(),
            "window {window}: fixed-lag\n{got}\nvs batch\n{last}"
        );
        // and the consider part matters: without it the covariance is smaller
        let mut plain = spec.clone();
        plain.smoother.consider = false;
        plain.eskf.calibration = None;
        let bare =
            kresling::estimation::runner::smoothers::fixed_lag(&Problem { spec: &plain, ..p })
                .unwrap();
        assert!(bare.top[n - 1].cov.unwrap().trace() < 0.5 * got.trace());
    }
}

#[test]
fn export_graph_writes_the_solved_graph_and_it_reads_back() {
    let d = tempfile::tempdir().unwrap();
    let json = d.path().join("graph.json");
    let (code, out, err) = kresling(&[
        "run",
        "scenes/estimate-climb.toml",
        "--contact",
        "analytic",
        "--quiet",
        "--no-render",
        "--out",
        d.path().to_str().unwrap(),
        "--export-graph",
        json.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("factor graph in"), "{out}");
    let text = std::fs::read_to_string(&json).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let samples = std::fs::read_to_string(d.path().join("truth.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(doc["samples"], samples);
    let kinds: std::collections::BTreeSet<&str> = doc["factors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["type"].as_str().unwrap())
        .collect();
    for want in [
        "PriorFactorPose3",
        "BetweenFactorPose3",
        "WalkCouplingFactor",
        "AhrsRotationFactor",
        "PriorFactorVector3",
        "BetweenFactorVector3",
    ] {
        assert!(kinds.contains(want), "{want} missing from {kinds:?}");
    }
    // the imported graph, solved again, lands on the exported optimum
    let imported = kresling::estimation::smoother::export::from_json(&text).unwrap();
    let opt = imported.optimized.expect("optimised values exported");
    let sol = imported
        .graph
        .optimize(&kresling::estimation::smoother::LmOptions::default())
        .unwrap();
    for (a, b) in sol.top.iter().zip(opt.samples.iter().map(|s| s.top)) {
        assert!(lie::local(a, &b).amax() < 1e-6);
    }
    // and the smoother's top pose in estimates.csv is that optimum
    let est = std::fs::read_to_string(d.path().join("estimates.csv")).unwrap();
    let row: Vec<f64> = est
        .lines()
        .filter(|l| l.split(',').nth(2) == Some("smoother"))
        .nth(samples - 1)
        .unwrap()
        .split(',')
        .skip(3)
        .take(3)
        .map(|v| v.parse().unwrap())
        .collect();
    let p = opt.samples[samples - 1].top.translation.vector;
    assert!((Vector3::new(row[0], row[1], row[2]) - p).norm() < 1e-6);
    // a scene without estimation has no graph: bad input
    let (code, _, err) = kresling(&[
        "run",
        "scenes/climb-straight.toml",
        "--quiet",
        "--no-render",
        "--out",
        d.path().join("x").to_str().unwrap(),
        "--export-graph",
        json.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--export-graph"), "{err}");
}

#[test]
fn bad_smoother_sections_exit_2_naming_every_field() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("scenes/estimate-climb.toml")
        .unwrap()
        .replace(
            "../models/",
            &format!("{}/models/", env!("CARGO_MANIFEST_DIR")),
        )
        + "[estimators.smoother]\nwindow = 1\nkernel = \"tukey\"\nimu_sigma = [0.0, 1e-3, 1e-3]\ncoupling_floor = [1e-3]\nmax_iterations = 0\nconsider = \"yes\"\nwiggle = 3\nrelinearize = -1e-3\n";
    let f = d.path().join("bad.toml");
    std::fs::write(&f, text).unwrap();
    let (code, _, err) = kresling(&["check", f.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    for want in [
        "bad.toml",
        "estimators.smoother.window = 1",
        "estimators.smoother.kernel = \"tukey\"",
        "estimators.smoother.imu_sigma",
        "estimators.smoother.coupling_floor",
        "estimators.smoother.max_iterations = 0",
        "estimators.smoother.consider",
        "estimators.smoother.wiggle",
        "estimators.smoother.relinearize = -0.001",
    ] {
        assert!(err.contains(want), "missing {want:?} in\n{err}");
    }
}
