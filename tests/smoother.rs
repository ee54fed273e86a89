//! The factor-graph smoother against independent computations: a dense
//! reference solver with numerical Jacobians, dense inverses, outliers,
//! export round trips, and a synthetic climb scored against the truth.
#![allow(clippy::needless_range_loop)]

mod common;

use common::climb_data::{climb, dead_reckoning};
use common::smoother_checks::{CHI2_6, DEG, graph_of, max_pose_diff, nees, noise, score, tight};
use kresling::estimation::smoother::{
    FactorGraph, FixedLag, GraphSample, Robust, SmootherConfig, SmootherError, Values, build_graph,
    export,
};
use kresling::geometry::lie::{angle_between, exp_so3};
use kresling::geometry::pipe::Pipe;
use kresling::locomotion::gait::End;
use nalgebra::{DMatrix, DVector, Isometry3, Matrix6, Point3, Vector3};

/// Numerical Jacobian of the whitened residual vector under `x ⊕ δ`.
fn numeric_jacobian(g: &FactorGraph, x: &Values) -> (DVector<f64>, DMatrix<f64>) {
    let r0 = DVector::from_vec(g.whitened_residuals(x).unwrap());
    let n = x.dim();
    let h = 1e-6;
    let mut j = DMatrix::zeros(r0.len(), n);
    for c in 0..n {
        let mut d = vec![0.0; n];
        d[c] = h;
        let plus = g.whitened_residuals(&x.retract(&d).unwrap()).unwrap();
        d[c] = -h;
        let minus = g.whitened_residuals(&x.retract(&d).unwrap()).unwrap();
        for r in 0..r0.len() {
            j[(r, c)] = (plus[r] - minus[r]) / (2.0 * h);
        }
    }
    (r0, j)
}

#[test]
fn small_graph_optimum_is_stationary_and_equals_a_dense_reference() {
    let cfg = SmootherConfig {
        imu_robust: Robust::None,
        ..Default::default()
    };
    let c = climb(5, 3, 1, &noise(&cfg));
    let g = graph_of(&c, &cfg);
    let sol = g.optimize(&tight()).unwrap();
    assert!(sol.termination.converged());
    assert!(sol.final_cost < sol.initial_cost);
    // first-order optimality, with numerical Jacobians: the cosine between
    // every Jacobian column and the residual vector is ~0 at the optimum
    // (and is not at the initial values)
    let cosines = |x: &Values| {
        let (r, j) = numeric_jacobian(&g, x);
        (0..j.ncols())
            .map(|c| (j.column(c).dot(&r) / (j.column(c).norm() * r.norm())).abs())
            .fold(0.0, f64::max)
    };
    let at_opt = cosines(&sol.values);
    let at_init = cosines(g.initial());
    assert!(at_opt < 1e-7, "optimum: max |cos| = {at_opt}");
    assert!(at_init > 1e-2, "initial: max |cos| = {at_init}");
    // dense Gauss–Newton with numerical Jacobians and a dense Cholesky
    let mut x = g.initial().clone();
    for _ in 0..30 {
        let (r, j) = numeric_jacobian(&g, &x);
        let h = j.transpose() * &j;
        let step = h.cholesky().unwrap().solve(&(-(j.transpose() * r)));
        x = x.retract(step.as_slice()).unwrap();
    }
    let (rot, pos) = max_pose_diff(&x, &sol.values);
    assert!(
        rot < 1e-9 && pos < 1e-10,
        "block vs dense: {rot} rad, {pos} m"
    );
    let dense_cost = g.cost(&x).unwrap();
    assert!((dense_cost - sol.final_cost).abs() < 1e-9 * dense_cost);
}

#[test]
fn robust_optimum_has_zero_gradient_of_the_robust_cost() {
    let cfg = SmootherConfig {
        imu_robust: Robust::Cauchy(2.385),
        ..Default::default()
    };
    let mut c = climb(6, 3, 2, &noise(&cfg));
    c.samples[2].imu_top =
        Some(c.samples[2].imu_top.unwrap() * exp_so3(&Vector3::new(0.5, 0.0, 0.0)));
    let g = graph_of(&c, &cfg);
    let sol = g.optimize(&tight()).unwrap();
    // central differences of the total robust cost, scaled by the curvature
    let x = &sol.values;
    let n = x.dim();
    let h = 1e-6;
    let f = |d: &[f64]| g.cost(&x.retract(d).unwrap()).unwrap();
    let f0 = f(&vec![0.0; n]);
    for k in 0..n {
        let mut d = vec![0.0; n];
        d[k] = h;
        let fp = f(&d);
        d[k] = -h;
        let fm = f(&d);
        let grad = (fp - fm) / (2.0 * h);
        let curv = ((fp - 2.0 * f0 + fm) / (h * h)).abs().max(1e-300);
        // Newton step along this coordinate ≈ 0
        assert!(
            (grad / curv).abs() < 1e-9,
            "coordinate {k}: step {}",
            grad / curv
        );
    }
}

#[test]
fn marginals_equal_the_dense_inverse_of_the_information() {
    for use_gyro in [false, true] {
        let cfg = SmootherConfig {
            imu_robust: Robust::None,
            use_gyro,
            ..Default::default()
        };
        let mut nz = noise(&cfg);
        nz.gyro_density = cfg.gyro_noise_density;
        let c = climb(5, 3, 3, &nz);
        let g = graph_of(&c, &cfg);
        let sol = g.optimize(&tight()).unwrap();
        let m = sol.marginals().unwrap();
        let (_, j) = numeric_jacobian(&g, &sol.values);
        let inv = (j.transpose() * &j).try_inverse().unwrap();
        let d = g.layout().dim();
        for i in 0..g.len() {
            let want = inv.view((i * d, i * d), (d, d));
            let got = m.sample(i).unwrap();
            let err = (&got - want).amax() / want.amax();
            assert!(
                err < 1e-6,
                "gyro {use_gyro}, sample {i}: relative error {err}"
            );
            let b: Matrix6<f64> = m.bottom(i).unwrap();
            assert!((b - want.view((0, 0), (6, 6))).amax() < 1e-6 * want.amax());
            let t: Matrix6<f64> = m.top(i).unwrap();
            assert!((t - want.view((6, 6), (6, 6))).amax() < 1e-6 * want.amax());
        }
    }
}

#[test]
fn imu_outliers_barely_move_robust_solutions_and_do_move_least_squares() {
    // 30° spikes on both IMUs at four samples, two while a disk is anchored
    // (its 15 readings of the cycle share one orientation) and two on the
    // free disk (whose orientation at that sample only the coupling, σ ≈ 3°
    // in bending, contradicts).
    let base = SmootherConfig::default();
    let clean = climb(60, 15, 4, &noise(&base));
    let mut dirty = climb(60, 15, 4, &noise(&base));
    let spiked = [7usize, 22, 37, 52];
    for (k, &i) in spiked.iter().enumerate() {
        let axis = Vector3::new(1.0, (k as f64) - 1.5, 0.5).normalize();
        let spike = exp_so3(&(axis * 30.0 * DEG));
        let s = &mut dirty.samples[i];
        s.imu_bottom = Some(s.imu_bottom.unwrap() * spike);
        s.imu_top = Some(s.imu_top.unwrap() * spike.inverse());
    }
    let mut anchored_shift = Vec::new();
    let mut free_shift = Vec::new();
    for kernel in [
        Robust::None,
        Robust::Huber(1.345),
        Robust::Cauchy(2.385),
        base.imu_robust,
    ] {
        let cfg = SmootherConfig {
            imu_robust: kernel,
            ..base.clone()
        };
        let (ga, gb) = (graph_of(&clean, &cfg), graph_of(&dirty, &cfg));
        let sa = ga.optimize(&cfg.lm).unwrap();
        let sb = gb.optimize(&cfg.lm).unwrap();
        // the anchored disk over all samples, the free disk at the spikes
        let (mut anc, mut free) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
        for i in 0..clean.samples.len() {
            let (xa, xb) = (&sa.values.samples[i], &sb.values.samples[i]);
            let (a_anch, b_anch, a_free, b_free) = match clean.samples[i].anchored {
                End::Bottom => (&xa.bottom, &xb.bottom, &xa.top, &xb.top),
                End::Top => (&xa.top, &xb.top, &xa.bottom, &xb.bottom),
            };
            let d = |x: &Isometry3<f64>, y: &Isometry3<f64>| {
                (
                    angle_between(&x.rotation, &y.rotation) / DEG,
                    (x.translation.vector - y.translation.vector).norm(),
                )
            };
            let da = d(a_anch, b_anch);
            anc = (anc.0.max(da.0), anc.1.max(da.1));
            if spiked.contains(&i) {
                let df = d(a_free, b_free);
                free = (free.0.max(df.0), free.1.max(df.1));
            }
        }
        anchored_shift.push(anc);
        free_shift.push(free);
    }
    eprintln!(
        "anchored-disk shift (deg, m): LS {:?}, Huber(1.345) {:?}, Cauchy {:?}, default Huber(2.8) {:?}",
        anchored_shift[0], anchored_shift[1], anchored_shift[2], anchored_shift[3]
    );
    eprintln!(
        "free-disk shift at the spikes: LS {:?}, Huber(1.345) {:?}, Cauchy {:?}, default {:?}",
        free_shift[0], free_shift[1], free_shift[2], free_shift[3]
    );
    // (what the robust anchors still move comes from the free disks' residual
    // pull through the coupling, not from the anchored disks' own spikes)
    let ls = anchored_shift[0];
    assert!(ls.0 > 0.5, "least squares should move the anchors: {ls:?}");
    for (k, s) in anchored_shift.iter().enumerate().skip(1) {
        assert!(
            s.0 < 0.1 * ls.0 && s.1 < 0.2 * ls.1,
            "kernel {k}: anchors moved {s:?} (LS {ls:?})"
        );
    }
    // the free disk: only the coupling (σ ≈ 3° in bending) contradicts its
    // IMU, so even a perfect rejection leaves ~1° of change; the kernels cut
    // the least-squares shift by 4× (Huber 1.345), 10× (Cauchy), 2× (Huber 2.8)
    let ls = free_shift[0];
    assert!(
        ls.0 > 10.0,
        "least squares should follow the spikes: {ls:?}"
    );
    let limits = [0.0, 0.25, 0.12, 0.5];
    for k in 1..4 {
        assert!(
            free_shift[k].0 < limits[k] * ls.0,
            "kernel {k}: free disk moved {:?} (LS {ls:?})",
            free_shift[k]
        );
    }
}

fn straight_pipe() -> Pipe {
    Pipe::straight(0.03, Point3::new(0.0, 0.0, -0.5), Vector3::z(), 3.0).unwrap()
}

#[test]
fn export_import_round_trip_reproduces_graph_and_optimum() {
    let cfg = SmootherConfig {
        use_gyro: true,
        imu_robust: Robust::Huber(1.345),
        coupling_robust: Robust::Cauchy(3.0),
        ..Default::default()
    };
    let mut nz = noise(&cfg);
    nz.gyro_density = cfg.gyro_noise_density;
    nz.gyro_bias = [
        Vector3::new(0.01, 0.0, -0.005),
        Vector3::new(0.0, 0.004, 0.0),
    ];
    let mut c = climb(12, 4, 5, &nz);
    for (i, s) in c.samples.iter_mut().enumerate() {
        s.wall_bottom = s.anchored == End::Bottom && i % 2 == 0;
        s.wall_top = s.anchored == End::Top && i % 3 == 0;
    }
    let pipe = straight_pipe();
    let g = build_graph(&c.model, &c.samples, c.dt, &c.prior, &cfg, Some(&pipe)).unwrap();
    let kinds: std::collections::BTreeSet<String> = g
        .factors()
        .iter()
        .map(|f| {
            format!("{:?}", f.kind)
                .split_whitespace()
                .next()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(kinds.len(), 7, "every factor type is exercised: {kinds:?}");
    let sol = g.optimize(&tight()).unwrap();
    let text = export::to_json(&g, Some(&sol)).unwrap();
    let back = export::from_json(&text).unwrap();
    let h = &back.graph;
    assert_eq!(h.len(), g.len());
    assert_eq!(h.layout(), g.layout());
    assert_eq!(h.dt(), g.dt());
    assert_eq!(h.factors().len(), g.factors().len());
    for (a, b) in g.factors().iter().zip(h.factors()) {
        assert_eq!(a.keys(), b.keys());
        assert_eq!(a.robust, b.robust);
        assert_eq!(
            std::mem::discriminant(&a.kind),
            std::mem::discriminant(&b.kind)
        );
        assert!((a.noise.covariance() - b.noise.covariance()).amax() < 1e-15);
        assert_eq!(a.noise.sigmas().is_some(), b.noise.sigmas().is_some());
    }
    let (rot, pos) = max_pose_diff(g.initial(), h.initial());
    assert!(rot < 1e-15 && pos < 1e-15);
    let opt = back.optimized.as_ref().unwrap();
    let (rot, pos) = max_pose_diff(&sol.values, opt);
    assert!(rot < 1e-15 && pos < 1e-15);
    // the same cost function everywhere, and the same optimum
    for v in [g.initial(), &sol.values] {
        let (c1, c2) = (g.cost(v).unwrap(), h.cost(v).unwrap());
        assert!((c1 - c2).abs() <= 1e-12 * c1, "{c1} vs {c2}");
    }
    let sol2 = h.optimize(&tight()).unwrap();
    // Both runs stop where double precision no longer lowers the cost
    // (ΔF ~ 1e-13 · F), which pins the weakly observed positions to a few
    // nanometres; the rebuilt pipe differs from the original in the last bits.
    let (rot, pos) = max_pose_diff(&sol.values, &sol2.values);
    assert!(rot < 1e-10 && pos < 2e-8, "optimum moved {rot} rad {pos} m");
    for i in 0..g.len() {
        let (a, b) = (sol.values.samples[i], sol2.values.samples[i]);
        assert!((a.bias_bottom - b.bias_bottom).amax() < 1e-10);
        assert!((a.bias_top - b.bias_top).amax() < 1e-10);
    }
    // a second export is byte-identical up to float formatting of rebuilt noise
    let again = export::to_json(h, Some(&sol2)).unwrap();
    let v1: serde_json::Value = serde_json::from_str(&text).unwrap();
    let v2: serde_json::Value = serde_json::from_str(&again).unwrap();
    assert_eq!(
        v1["factors"].as_array().unwrap().len(),
        v2["factors"].as_array().unwrap().len()
    );
    assert_eq!(v1["variables"], v2["variables"]);
    assert_eq!(v1["pipe"], v2["pipe"]);
}

#[test]
fn export_schema_names_gtsam_types_and_rotation_first_sigmas() {
    let cfg = SmootherConfig::default();
    let c = climb(3, 3, 6, &noise(&cfg));
    let g = graph_of(&c, &cfg);
    let v: serde_json::Value = serde_json::from_str(&export::to_json(&g, None).unwrap()).unwrap();
    assert_eq!(v["format"], "kresling-factor-graph");
    assert_eq!(v["variables"][0]["key"], "b0");
    assert_eq!(v["variables"][0]["symbol"], 7_061_644_215_716_937_728u64);
    let f = v["factors"].as_array().unwrap();
    assert_eq!(f[0]["type"], "PriorFactorPose3");
    let s = f[0]["noise"]["sigmas"].as_array().unwrap();
    // rotation first: the first three sigmas are the prior's rotation sigmas
    assert!((s[0].as_f64().unwrap() - cfg.prior_sigmas[0]).abs() < 1e-18);
    assert!((s[5].as_f64().unwrap() - cfg.prior_sigmas[5]).abs() < 1e-18);
    let coupling = f.iter().find(|x| x["role"] == "pcc_coupling").unwrap();
    assert_eq!(coupling["type"], "BetweenFactorPose3");
    assert_eq!(coupling["noise"]["type"], "gaussian");
    let rot = f.iter().find(|x| x["type"] == "PoseRotationPrior").unwrap();
    assert_eq!(rot["robust"]["type"], "huber");
    assert_eq!(rot["gtsam"]["sigmas"][3], 1e6);
    assert!(v["optimized"].is_null());
    // a solve stopped by its iteration cap is not exported as an optimum
    let capped = g
        .optimize(&kresling::estimation::smoother::LmOptions {
            max_iterations: 1,
            ..tight()
        })
        .unwrap();
    let w: serde_json::Value =
        serde_json::from_str(&export::to_json(&g, Some(&capped)).unwrap()).unwrap();
    assert!(w["optimized"].is_null());
    assert_eq!(w["unconverged"]["termination"], "MaxIterations");
    assert_eq!(w["unconverged"]["iterations"], 1);
    assert!(
        export::from_json(&w.to_string())
            .unwrap()
            .optimized
            .is_none()
    );
    // broken documents are errors, not panics
    assert!(export::from_json("{}").is_err());
    let mut bad = v.clone();
    bad["factors"][0]["keys"][0] = "b99".into();
    assert!(matches!(
        export::from_json(&bad.to_string()),
        Err(SmootherError::BadKey { .. })
    ));
    let mut bad = v.clone();
    bad["factors"][0]["measurement"]["quaternion"] = serde_json::json!([2.0, 0.0, 0.0, 0.0]);
    assert!(export::from_json(&bad.to_string()).is_err());
    let mut bad = v;
    bad["variables"].as_array_mut().unwrap().pop();
    assert!(export::from_json(&bad.to_string()).is_err());
}

#[test]
fn synthetic_climb_beats_dead_reckoning_and_is_consistent() {
    // Over ten seeds of 300 samples (12 cycles, alternating anchors): the
    // smoother beats dead reckoning on every run, and the marginals are
    // consistent. (The errors are strongly correlated within a run, the
    // position error being a random walk over the anchor switches, so the
    // in-bounds fraction of a single run varies; 20 seeds give 93 %.)
    let cfg = SmootherConfig::default();
    let mut inside = 0usize;
    let mut total = 0usize;
    let mut nees_sum = 0.0;
    let (mut ratio_pos, mut ratio_rot) = (0.0, 0.0);
    let seeds = 10;
    for seed in 0..seeds {
        let c = climb(300, 25, 100 + seed, &noise(&cfg));
        let g = graph_of(&c, &cfg);
        let sol = g.optimize(&cfg.lm).unwrap();
        assert!(sol.termination.converged(), "{:?}", sol.termination);
        let est: Vec<_> = sol
            .bottom
            .iter()
            .copied()
            .zip(sol.top.iter().copied())
            .collect();
        let (s, d) = (score(&est, &c.truth), score(&dead_reckoning(&c), &c.truth));
        eprintln!(
            "seed {seed}: smoother {:.3} mm {:.3}°, dead reckoning {:.3} mm {:.3}° ({} iterations)",
            s.rmse_pos * 1e3,
            s.rmse_rot_deg,
            d.rmse_pos * 1e3,
            d.rmse_rot_deg,
            sol.iterations,
        );
        assert!(s.rmse_pos < d.rmse_pos && s.rmse_rot_deg < d.rmse_rot_deg);
        ratio_pos += s.rmse_pos / d.rmse_pos / seeds as f64;
        ratio_rot += s.rmse_rot_deg / d.rmse_rot_deg / seeds as f64;
        let m = sol.marginals().unwrap();
        for i in 0..g.len() {
            for (x, t, cov) in [
                (&sol.bottom[i], &c.truth[i].0, m.bottom(i).unwrap()),
                (&sol.top[i], &c.truth[i].1, m.top(i).unwrap()),
            ] {
                let v = nees(x, t, &cov);
                nees_sum += v;
                total += 1;
                if (CHI2_6.0..=CHI2_6.1).contains(&v) {
                    inside += 1;
                }
            }
        }
    }
    let frac = inside as f64 / total as f64;
    let mean = nees_sum / total as f64;
    eprintln!(
        "mean RMSE ratio smoother/dead reckoning: position {ratio_pos:.2}, orientation {ratio_rot:.2}; NEES mean {mean:.2}, in 95 % bounds {:.1} %",
        100.0 * frac
    );
    assert!(ratio_pos < 0.6 && ratio_rot < 0.3);
    assert!((4.5..7.5).contains(&mean), "NEES mean {mean}");
    assert!(
        frac >= 0.90,
        "NEES in bounds for {:.1} % of samples",
        100.0 * frac
    );
}

#[test]
fn gyro_factors_estimate_the_bias() {
    let cfg = SmootherConfig {
        use_gyro: true,
        ..Default::default()
    };
    let mut nz = noise(&cfg);
    nz.gyro_density = cfg.gyro_noise_density;
    let bias = [
        Vector3::new(0.02, -0.01, 0.015),
        Vector3::new(-0.01, 0.02, 0.0),
    ];
    nz.gyro_bias = bias;
    let c = climb(200, 25, 7, &nz);
    let g = graph_of(&c, &cfg);
    let sol = g.optimize(&cfg.lm).unwrap();
    let m = sol.marginals().unwrap();
    let last = g.len() - 1;
    for (k, disk) in [End::Bottom, End::Top].into_iter().enumerate() {
        let est = *sol.values.samples[last].bias(disk);
        let cov = m.bias(last, disk).unwrap();
        let err = est - bias[k];
        let md = (err.transpose() * cov.try_inverse().unwrap() * err)[0];
        eprintln!(
            "bias {disk:?}: est {est:?}, err {err:?}, σ {:?}",
            cov.diagonal().map(f64::sqrt)
        );
        assert!(md < 16.27, "bias Mahalanobis² {md} beyond χ²₃ 99.9 %");
        assert!(err.norm() < 0.3 * bias[k].norm());
    }
    // and the gyro helps the orientation
    let plain_graph = graph_of(&c, &SmootherConfig::default());
    let plain = plain_graph.optimize(&cfg.lm).unwrap();
    let with: Vec<_> = sol
        .bottom
        .iter()
        .copied()
        .zip(sol.top.iter().copied())
        .collect();
    let without: Vec<_> = plain
        .bottom
        .iter()
        .copied()
        .zip(plain.top.iter().copied())
        .collect();
    assert!(score(&with, &c.truth).rmse_rot_deg < score(&without, &c.truth).rmse_rot_deg);
}

#[test]
fn wall_factor_pulls_the_anchored_disk_to_the_wall_distance() {
    let cfg = SmootherConfig {
        wall_sigma: 1e-5,
        ..Default::default()
    };
    let c = climb(20, 10, 8, &noise(&cfg));
    let mut samples = c.samples.clone();
    for s in &mut samples {
        s.wall_bottom = s.anchored == End::Bottom;
    }
    // the prior starts at (0, 0.01, 0.2): 10 mm from the axis of this pipe
    let pipe = Pipe::straight(0.03, Point3::new(0.0, 0.0, -0.5), Vector3::z(), 3.0).unwrap();
    let g = build_graph(&c.model, &samples, c.dt, &c.prior, &cfg, Some(&pipe)).unwrap();
    let sol = g.optimize(&cfg.lm).unwrap();
    let want = 0.03 - c.model.sections[0].body_radius;
    for (i, s) in samples.iter().enumerate() {
        if s.wall_bottom {
            let p = Point3::from(sol.bottom[i].translation.vector);
            let d = pipe.distance_to_centreline(&p);
            assert!((d - want).abs() < 1e-4, "sample {i}: {d} vs {want}");
        }
    }
}

#[test]
fn bad_input_is_reported_not_panicked() {
    let cfg = SmootherConfig::default();
    let c = climb(4, 2, 10, &noise(&cfg));
    let m = &c.model;
    let id = Isometry3::identity();
    assert!(matches!(
        build_graph(m, &[], c.dt, &id, &cfg, None),
        Err(SmootherError::Empty)
    ));
    assert!(build_graph(m, &c.samples, 0.0, &id, &cfg, None).is_err());
    assert!(build_graph(m, &c.samples, f64::NAN, &id, &cfg, None).is_err());
    let mut short = c.samples.clone();
    short[2].tendons.pop();
    assert!(matches!(
        build_graph(m, &short, c.dt, &id, &cfg, None),
        Err(SmootherError::SectionCount { sample: 2, .. })
    ));
    let mut nan = c.samples.clone();
    nan[1].tendons[0][1] = f64::NAN;
    assert!(build_graph(m, &nan, c.dt, &id, &cfg, None).is_err());
    let bad_cfg = SmootherConfig {
        imu_sigmas: [0.0, 1.0, 1.0],
        ..cfg.clone()
    };
    assert!(build_graph(m, &c.samples, c.dt, &id, &bad_cfg, None).is_err());
    let bad_cfg = SmootherConfig {
        imu_robust: Robust::Huber(-1.0),
        ..cfg.clone()
    };
    assert!(build_graph(m, &c.samples, c.dt, &id, &bad_cfg, None).is_err());
    assert!(
        FixedLag::new(
            m,
            c.dt,
            &id,
            &SmootherConfig {
                window: 1,
                ..cfg.clone()
            },
            None
        )
        .is_err()
    );
    // a NaN IMU reading is skipped: the graph equals one without that reading
    let mut with_nan = c.samples.clone();
    with_nan[1].imu_top = Some(nalgebra::UnitQuaternion::new_unchecked(
        nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0),
    ));
    let mut without = c.samples.clone();
    without[1].imu_top = None;
    let a = build_graph(m, &with_nan, c.dt, &id, &cfg, None).unwrap();
    let b = build_graph(m, &without, c.dt, &id, &cfg, None).unwrap();
    assert_eq!(a.factors(), b.factors());
    let mut lag = FixedLag::new(m, c.dt, &id, &cfg, None).unwrap();
    for s in &with_nan {
        lag.push(s).unwrap();
    }
    assert_eq!(lag.skipped(), 1);
    // a fixed-lag push with a bad sample fails and leaves the smoother usable
    assert!(
        lag.push(&GraphSample::new(End::Top, vec![[0.04; 3]]))
            .is_err()
    );
    assert!(lag.push(&c.samples[0]).is_ok());
    // a model without sections is an error, not an index panic
    let empty = kresling::RobotModel {
        name: "empty".into(),
        description: String::new(),
        sections: Vec::new(),
        base_mass: None,
    };
    let bare = vec![GraphSample::new(End::Bottom, Vec::new()); 3];
    assert!(build_graph(&empty, &bare, c.dt, &id, &cfg, None).is_err());
    // values of the wrong shape are rejected
    let g = graph_of(&c, &cfg);
    let mut v = g.initial().clone();
    v.samples.pop();
    assert!(g.cost(&v).is_err());
}
