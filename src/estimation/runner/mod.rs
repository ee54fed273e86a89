//! Running every estimator a scene asks for on a simulated run, scoring
//! them, and the CSV files `truth.csv` and `estimates.csv`.

pub mod smoothers;

use std::collections::BTreeMap;
use std::fmt::Write as _;

use nalgebra::{Isometry3, Matrix3};

use crate::estimation::config::{EstimatorsSpec, Kind};
use crate::estimation::eskf::Assumptions;
use crate::estimation::metrics::{self, Metrics};
use crate::estimation::track::{Inputs, Track};

use crate::config::model::RobotModel;
use crate::config::scene::Scene;
use crate::estimation::{baseline, ekf, eskf};
use crate::geometry::pipe::Pipe;
use crate::locomotion::sim::Run;
use crate::sensors::imu::{self, ImuData, ImuSpec};

/// What estimation needs besides the run.
#[derive(Debug, Clone, Copy)]
pub struct Setup<'a> {
    /// The nominal model (what the robot believes).
    pub model: &'a RobotModel,
    /// Known initial pose of the bottom disk.
    pub initial: Isometry3<f64>,
    /// Sample period (s).
    pub dt: f64,
    /// Seed of the IMU noise.
    pub seed: u64,
    /// The IMUs, if any.
    pub imu: Option<&'a ImuSpec>,
    /// Which estimators, and their assumptions.
    pub spec: &'a EstimatorsSpec,
    /// The pipe, if it has a centreline (the smoothers' wall factors).
    pub pipe: Option<&'a Pipe>,
}

/// Everything estimation produced for one run.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// The IMU readings (if the scene has IMUs).
    pub imu: Option<ImuData>,
    /// One track per estimator that ran, in [`Kind`] order.
    pub tracks: Vec<Track>,
    /// Scores by estimator name.
    pub metrics: BTreeMap<String, Metrics>,
    /// Estimators asked for but skipped, with the reason.
    pub skipped: Vec<(String, String)>,
}

/// The scene's estimation setup, if it has `[imu]` or `[estimators]`.
pub fn scene_setup<'a>(scene: &'a Scene, default: &'a EstimatorsSpec) -> Option<Setup<'a>> {
    if scene.imu.is_none() && scene.estimators.is_none() {
        return None;
    }
    Some(Setup {
        model: &scene.model,
        initial: scene.initial,
        dt: scene.gait.sample_period,
        seed: scene.seed,
        imu: scene.imu.as_ref(),
        spec: scene.estimators.as_ref().unwrap_or(default),
        pipe: scene.pipe.as_ref().and_then(|p| p.geometry.as_ref()),
    })
}

/// Estimate and score a scene's run (`None` without `[imu]` and `[estimators]`).
pub fn evaluate_scene(scene: &Scene, run: &Run) -> Option<Evaluation> {
    let default = EstimatorsSpec::default();
    let setup = scene_setup(scene, &default)?;
    Some(evaluate(&setup, run, None))
}

/// Simulate the IMUs (unless `readings` are given) and run the estimators.
pub fn evaluate(setup: &Setup<'_>, run: &Run, readings: Option<ImuData>) -> Evaluation {
    let data = match (setup.imu, readings) {
        (Some(_), Some(d)) => Some(d),
        (Some(spec), None) => Some(imu::simulate(&run.samples, spec, setup.dt, setup.seed)),
        (None, _) => None,
    };
    let inputs = Inputs::from_run(run, setup.initial, setup.dt);
    let sections = &setup.model.sections;
    let spec = setup.spec;
    let mut tracks = Vec::new();
    let mut skipped = Vec::new();
    let model_only = baseline::model_only(sections, &inputs);
    let orientation = setup
        .imu
        .filter(|s| s.kind.orientation())
        .zip(data.as_ref());
    for kind in &spec.run {
        match kind {
            Kind::ModelOnly => tracks.push(model_only.clone()),
            Kind::ImuOnly | Kind::Ekf => match orientation {
                Some((s, d)) => tracks.push(if *kind == Kind::ImuOnly {
                    baseline::imu_only(&model_only, s, d)
                } else {
                    ekf::run(
                        sections,
                        &inputs,
                        s,
                        d,
                        spec.actuator_noise,
                        spec.actuator_walk,
                        &spec.ekf,
                    )
                }),
                None => skipped.push((
                    kind.name().to_string(),
                    "needs an [imu] with the orientation output".to_string(),
                )),
            },
            Kind::Eskf => {
                let asm = Assumptions {
                    noise: spec.actuator_noise,
                    walk: spec.actuator_walk,
                    dt: setup.dt,
                };
                tracks.push(eskf::run(
                    sections,
                    &inputs,
                    setup.imu.zip(data.as_ref()),
                    asm,
                    &spec.eskf,
                ));
            }
            Kind::Smoother | Kind::FixedLag => {
                let problem = smoothers::Problem {
                    model: setup.model,
                    inputs: &inputs,
                    imu: setup.imu.zip(data.as_ref()),
                    pipe: setup.pipe,
                    spec,
                };
                let track = if *kind == Kind::Smoother {
                    smoothers::batch(&problem)
                } else {
                    smoothers::fixed_lag(&problem)
                };
                match track {
                    Ok(t) => tracks.push(t),
                    Err(e) => skipped.push((kind.name().to_string(), format!("failed: {e}"))),
                }
            }
        }
    }
    let bottom: Vec<Isometry3<f64>> = run.samples.iter().map(|s| s.bottom).collect();
    let top: Vec<Isometry3<f64>> = run.samples.iter().map(|s| s.top).collect();
    let length = setup.model.rest_length();
    let known = run
        .samples
        .iter()
        .take_while(|s| s.anchored == crate::locomotion::gait::End::Bottom)
        .count();
    let metrics = tracks
        .iter()
        .map(|t| {
            (
                t.name.clone(),
                metrics::score(t, &bottom, &top, length, known),
            )
        })
        .collect();
    Evaluation {
        imu: data,
        tracks,
        metrics,
        skipped,
    }
}

/// The batch smoother's factor graph of a run, solved, as JSON
/// ([`crate::estimation::smoother::export`]): what `kresling run --export-graph` writes.
/// `imu` are the run's readings (simulated again when `None`).
pub fn graph_json(
    setup: &Setup<'_>,
    run: &Run,
    imu: Option<&ImuData>,
) -> Result<String, crate::estimation::smoother::SmootherError> {
    let simulated;
    let data = match (setup.imu, imu) {
        (Some(_), Some(d)) => Some(d),
        (Some(spec), None) => {
            simulated = imu::simulate(&run.samples, spec, setup.dt, setup.seed);
            Some(&simulated)
        }
        (None, _) => None,
    };
    let inputs = Inputs::from_run(run, setup.initial, setup.dt);
    let problem = smoothers::Problem {
        model: setup.model,
        inputs: &inputs,
        imu: setup.imu.zip(data),
        pipe: setup.pipe,
        spec: setup.spec,
    };
    let cfg = problem.config();
    let graph = problem.graph()?;
    let sol = graph.optimize(&cfg.lm)?;
    crate::estimation::smoother::export::to_json(&graph, Some(&sol))
}

fn pose(s: &mut String, p: &Isometry3<f64>) {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    let _ = write!(
        s,
        ",{},{},{},{},{},{},{}",
        t.x, t.y, t.z, q.w, q.i, q.j, q.k
    );
}

/// `truth.csv`: the true world poses of both disks at every sample.
pub fn truth_csv(run: &Run) -> String {
    let mut s = String::from("sample,time,anchored");
    for d in ["bottom", "top"] {
        for c in ["x", "y", "z", "qw", "qx", "qy", "qz"] {
            let _ = write!(s, ",{d}_{c}");
        }
    }
    s.push('\n');
    for x in &run.samples {
        let _ = write!(s, "{},{},{}", x.index, x.time, x.anchored.name());
        pose(&mut s, &x.bottom);
        pose(&mut s, &x.top);
        s.push('\n');
    }
    s
}

/// `estimates.csv`: one row per sample and estimator (sample-major), the
/// top disk's estimated world pose, its errors, 3σ bounds (position in m
/// and rotation in rad, both on world axes: `3√diag(R Σ Rᵀ)` of the
/// covariance's ρ and φ blocks) and NEES; empty bounds and NEES for
/// estimators without a covariance.
pub fn estimates_csv(eval: &Evaluation, run: &Run) -> String {
    let mut s = String::from(
        "sample,time,estimator,x,y,z,qw,qx,qy,qz,err_pos,err_rot_deg,sx3,sy3,sz3,srx3,sry3,srz3,nees\n",
    );
    for (k, smp) in run.samples.iter().enumerate() {
        for t in &eval.tracks {
            let Some(e) = t.top.get(k) else { continue };
            let err = metrics::error(e, &smp.top);
            let _ = write!(s, "{},{},{}", smp.index, smp.time, t.name);
            pose(&mut s, &e.pose);
            let _ = write!(s, ",{},{}", err.position, err.rotation.to_degrees());
            match e.cov {
                Some(c) => {
                    let r = e.pose.rotation.to_rotation_matrix().into_inner();
                    let blk = |o: usize| -> Matrix3<f64> {
                        r * c.fixed_view::<3, 3>(o, o) * r.transpose()
                    };
                    let (sp, sr) = (blk(3), blk(0));
                    for m in [sp, sr] {
                        for i in 0..3 {
                            let _ = write!(s, ",{}", 3.0 * m[(i, i)].max(0.0).sqrt());
                        }
                    }
                    match err.nees {
                        Some(n) => {
                            let _ = write!(s, ",{n}");
                        }
                        None => s.push(','),
                    }
                }
                None => s.push_str(",,,,,,,"),
            }
            s.push('\n');
        }
    }
    s
}
