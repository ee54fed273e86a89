//! Estimation: synthetic IMUs, the EKF, the ESKF, baselines and metrics,
//! scored against the truth of the co-simulation.

use std::path::Path;

use kresling::contact::ModelKind;
use kresling::estimation::config::EstimatorsSpec;
use kresling::estimation::pipeline::{self, Evaluation, Setup};
use kresling::run;
use kresling::scene::Scene;
use kresling::sensors::imu::{ImuModel, ImuSpec};

fn scene(name: &str) -> Scene {
    Scene::load(Path::new(&format!("scenes/{name}.toml"))).unwrap_or_else(|e| panic!("{e}"))
}

fn evaluate(s: &Scene) -> (kresling::sim::Run, Evaluation) {
    let (r, _) = run::simulate(s, ModelKind::Analytic, |_, _| {}).unwrap();
    let e = pipeline::evaluate_scene(s, &r).expect("the scene estimates");
    (r, e)
}

#[test]
fn noise_free_imu_and_no_mismatch_give_zero_error() {
    let mut s = scene("estimate-climb");
    s.truth = None;
    let spec = s.imu.as_mut().unwrap();
    spec.model = ImuModel::ideal();
    let (_, e) = evaluate(&s);
    for (name, m) in &e.metrics {
        println!(
            "{name}: {} m {} deg nees {:?}",
            m.max_position, m.max_orientation_deg, m.nees_mean
        );
        assert!(m.max_position < 1e-9, "{name}: {}", m.max_position);
        assert!(
            m.max_orientation_deg < 1e-7,
            "{name}: {}",
            m.max_orientation_deg
        );
    }
}

/// Per-component normalized errors (diagnostic; `cargo test -- --ignored diagnose --nocapture`).
#[test]
#[ignore]
fn diagnose() {
    let mut s = scene(&std::env::var("SCENE").unwrap_or("estimate-climb".into()));
    if let Ok(x) = std::env::var("SEED") {
        s.seed = x.parse().unwrap();
    }
    let seeds: u64 = std::env::var("SEEDS")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(1);
    for seed in 0..seeds {
        let mut s = s.clone();
        s.seed += seed;
        if std::env::var("PRED").is_ok_and(|p| p == "increment") {
            s.estimators.as_mut().unwrap().ekf.prediction =
                kresling::estimation::config::Prediction::Increment;
        }
        let (r, e) = evaluate(&s);
        for t in &e.tracks {
            let m = &e.metrics[&t.name];
            println!(
                "seed {} {:<10} pos {:.3} mm rot {:.3} deg nees {:?} in {:?}",
                s.seed,
                t.name,
                m.rmse_position * 1e3,
                m.rmse_orientation_deg,
                m.nees_mean,
                m.nees_in_bounds
            );
            if t.top[0].cov.is_none() || seeds > 1 {
                continue;
            }
            // normalized error per component over time, in chunks
            let n = r.samples.len();
            let chunk = n / 8;
            for c in 0..8 {
                let mut z2 = [0.0; 6];
                let mut e2 = [0.0; 6];
                let mut cnt = 0.0;
                for k in c * chunk..(c + 1) * chunk {
                    let est = &t.top[k];
                    let xi = kresling::lie::local(&est.pose, &r.samples[k].top);
                    let p = est.cov.unwrap();
                    for i in 0..6 {
                        z2[i] += xi[i] * xi[i] / p[(i, i)];
                        e2[i] += xi[i] * xi[i];
                    }
                    cnt += 1.0;
                }
                let z: Vec<String> = z2
                    .iter()
                    .map(|x| format!("{:6.2}", (x / cnt).sqrt()))
                    .collect();
                let ee: Vec<String> = e2
                    .iter()
                    .map(|x| format!("{:6.2}", (x / cnt).sqrt() * 1e3))
                    .collect();
                println!(
                    "   samples {:4}..: rms z [φ ρ] = {}   rms err [mrad, mm] = {}",
                    c * chunk,
                    z.join(" "),
                    ee.join(" ")
                );
            }
        }
    }
    let _ = (
        Setup::<'static>::clone,
        EstimatorsSpec::default,
        ImuSpec::clone,
    );
}

/// ESKF internals: relative-pose and anchor z-scores (diagnostic).
#[test]
#[ignore]
fn diagnose_eskf() {
    use kresling::estimation::eskf::{Assumptions, Eskf};
    use kresling::estimation::track::Inputs;
    use kresling::gait::End;
    let mut s = scene(&std::env::var("SCENE").unwrap_or("estimate-climb".into()));
    let on = |k: &str| std::env::var(k).is_ok();
    if let Ok(x) = std::env::var("SEED") {
        s.seed = x.parse().unwrap();
    }
    if on("NOMISMATCH") {
        let t = s.truth.as_mut().unwrap();
        t.model = s.model.clone();
    }
    if on("NOWALK") {
        s.truth.as_mut().unwrap().actuator_walk = 0.0;
        s.estimators.as_mut().unwrap().actuator_walk = 0.0;
    }
    if on("NOYAW") {
        s.imu.as_mut().unwrap().model.ahrs.noise[2] = 1.0;
    }
    if on("NOIMU") {
        s.estimators.as_mut().unwrap().eskf.use_orientation = false;
    }
    if on("IDEALAHRS") {
        let a = &mut s.imu.as_mut().unwrap().model.ahrs;
        a.bias = [1e-9; 3];
        a.drift = [1e-9; 3];
    }
    let (r, _) = run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap();
    let spec = s.imu.as_ref().unwrap();
    let data = kresling::sensors::imu::simulate(&r.samples, spec, s.gait.sample_period, s.seed);
    let est = s.estimators.clone().unwrap();
    let inputs = Inputs::from_run(&r, s.initial, s.gait.sample_period);
    let asm = Assumptions {
        noise: est.actuator_noise,
        walk: est.actuator_walk,
        dt: s.gait.sample_period,
    };
    let first = &inputs.steps[0];
    let mut f = Eskf::new(
        &s.model.sections,
        &est.eskf,
        asm,
        Some(spec),
        first.anchored,
        &first.commanded,
        s.initial,
    );
    let n = inputs.steps.len();
    let mut acc = vec![[0.0f64; 12]; 8];
    let mut cnt = vec![0.0; 8];
    for (k, step) in inputs.steps.iter().enumerate() {
        if k > 0 {
            if step.anchored != f.anchored {
                f.rebase();
            }
            f.predict(&step.commanded, None);
        }
        f.update_model(&step.commanded);
        for d in 0..2 {
            if let Some(q) = data.disk(d)[k].orientation() {
                f.update_ahrs(d, &q);
            }
        }
        let smp = &r.samples[k];
        let (ta, tf) = match f.anchored {
            End::Bottom => (smp.bottom, smp.top),
            End::Top => (smp.top, smp.bottom),
        };
        let ea = kresling::lie::local(&f.anchor, &ta);
        let ex = kresling::lie::local(&f.x, &(ta.inverse() * tf));
        let c = (k * 8 / n).min(7);
        for i in 0..6 {
            acc[c][i] += ea[i] * ea[i] / f.p[(i, i)];
            acc[c][6 + i] += ex[i] * ex[i] / f.p[(6 + i, 6 + i)];
        }
        cnt[c] += 1.0;
    }
    for c in 0..8 {
        let z: Vec<String> = acc[c]
            .iter()
            .map(|x| format!("{:5.2}", (x / cnt[c]).sqrt()))
            .collect();
        println!(
            "chunk {c}: anchor z [φ ρ] {} | X z [φ ρ] {}",
            z[..6].join(" "),
            z[6..].join(" ")
        );
    }
    println!(
        "calib {:?}\nwalk {:?}\nahrs bias {:?}",
        f.calib, f.walk, f.ahrs_bias
    );
    let last = r.samples.last().unwrap();
    let e: Vec<String> = last
        .tendons
        .iter()
        .zip(&last.commanded)
        .flat_map(|(a, b)| (0..3).map(move |i| format!("{:.1e}", a[i] - b[i])))
        .collect();
    println!("true e  {}", e.join(" "));
    if let Some(w) = f.layout.walk {
        let sd: Vec<String> = (0..9)
            .map(|i| format!("{:.1e}", f.p[(w + i, w + i)].sqrt()))
            .collect();
        println!("σ_w     {}", sd.join(" "));
    }
    let mut tot = [0.0; 12];
    for c in 0..8 {
        for i in 0..12 {
            tot[i] += acc[c][i];
        }
    }
    let z: Vec<String> = tot
        .iter()
        .map(|x| format!("{:5.2}", (x / n as f64).sqrt()))
        .collect();
    println!("all: anchor {} | X {}", z[..6].join(" "), z[6..].join(" "));
}

/// Linearization of the truth's relative pose in the tendon error (diagnostic).
#[test]
#[ignore]
fn diagnose_linearization() {
    use kresling::estimation::model::{TangentJac, relative, relative_jacobians};
    use kresling::gait::End;
    let mut s = scene("estimate-climb");
    s.truth.as_mut().unwrap().model = s.model.clone();
    if let Ok(x) = std::env::var("SEED") {
        s.seed = x.parse().unwrap();
    }
    let (r, _) = run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap();
    let mut jt = TangentJac::zeros(9);
    for (k, smp) in r.samples.iter().enumerate() {
        if k % 60 != 0 {
            continue;
        }
        let g = relative_jacobians(
            &s.model.sections,
            smp.anchored,
            &smp.commanded,
            &[],
            &mut jt,
            None,
        );
        let e: Vec<f64> = smp
            .tendons
            .iter()
            .zip(&smp.commanded)
            .flat_map(|(a, b)| (0..3).map(move |i| a[i] - b[i]))
            .collect();
        let lin = &jt * nalgebra::DVector::from_vec(e.clone());
        let (ta, tf) = match smp.anchored {
            End::Bottom => (smp.bottom, smp.top),
            End::Top => (smp.top, smp.bottom),
        };
        let xt = ta.inverse() * tf;
        let act = kresling::lie::local(&g, &xt);
        let exact =
            kresling::lie::local(&g, &relative(&s.model.sections, smp.anchored, &smp.tendons));
        println!(
            "    tilt lin {:9.2e} {:9.2e} act {:9.2e} {:9.2e}",
            lin[0], lin[1], act[0], act[1]
        );
        println!(
            "k {k:4} {:?} yaw lin {:9.2e} act {:9.2e} fk {:9.2e} | ρx lin {:9.2e} act {:9.2e} | e max {:.1e}",
            smp.anchored,
            lin[2],
            act[2],
            exact[2],
            lin[3],
            act[3],
            e.iter().fold(0.0f64, |a, b| a.max(b.abs()))
        );
    }
}
