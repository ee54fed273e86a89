//! Running a scene through the stages: build its contact model
//! ([`contact`]), simulate it ([`crate::locomotion::sim`]), summarise it
//! ([`crate::output::summary`]), run its estimators
//! ([`crate::estimation::runner`]) and write the output files
//! ([`crate::output`]).

pub mod contact;
pub mod dynamic;

use std::collections::BTreeMap;
use std::path::Path;

use crate::config::scene::Scene;
use crate::contact::ModelKind;
use crate::estimation::metrics::{self, Metrics};
use crate::estimation::runner::{self, Evaluation};
use crate::geometry::pipe;
use crate::locomotion::sim::{self, Run, Setup};
use crate::output::atomic::write_atomic;
use crate::output::outcome;
use crate::output::summary::{self, EstimationInfo, SeedScores, Summary};
use crate::output::tables;

pub use contact::{contact_model, physics_contact};

/// A failure while running (exit code 1), as opposed to bad input.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The contact model failed.
    #[error(transparent)]
    Contact(#[from] crate::contact::ContactError),
    /// Building the wall failed.
    #[error("pipe wall: {0}")]
    Pipe(#[from] pipe::PipeError),
    /// The dynamic model failed.
    #[error(transparent)]
    Dynamic(#[from] crate::locomotion::dynamic::DynamicRunError),
    /// Forward kinematics failed (tendon lengths outside the model's range).
    #[error(transparent)]
    Kinematics(#[from] crate::kinematics::KinematicsError),
    /// The physics engine failed inside a step.
    #[error("dynamic contact: {0}")]
    Engine(String),
    /// The dynamic model has no configuration-only contact evaluation.
    #[error("the dynamic contact model runs its own loop, not a kinematic contact evaluation")]
    NotKinematic,
    /// The scene asks for something this contact model does not do.
    #[error("{0}")]
    Unsupported(String),
    /// Writing outputs failed.
    #[error("writing {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
}

/// The truth's actuator error, if the scene has any (both loops use it).
pub(crate) fn actuator(scene: &Scene) -> Option<sim::Actuator> {
    scene.truth.as_ref().and_then(|t| {
        (t.actuator_noise > 0.0 || t.actuator_walk > 0.0).then_some(sim::Actuator {
            noise: t.actuator_noise,
            walk: t.actuator_walk,
            seed: scene.seed,
        })
    })
}

/// The scene's controller, if any: its spec, the pipe map and the nominal
/// model it plans with (both loops use it).
pub(crate) fn control(
    scene: &Scene,
) -> Option<(
    crate::control::ControlSpec,
    Option<&crate::geometry::pipe::Pipe>,
    &crate::config::model::RobotModel,
)> {
    scene.control.map(|c| {
        (
            c,
            scene.pipe.as_ref().and_then(|p| p.geometry.as_ref()),
            &scene.model,
        )
    })
}

/// The setup of a scene's simulation.
pub fn setup(scene: &Scene) -> Setup<'_> {
    let (origin, axis) = scene.height_frame();
    Setup {
        model: scene.truth_model(),
        actuator: actuator(scene),
        gait: &scene.gait,
        rule: scene.rule(),
        initial: scene.initial,
        initial_tendons: scene.initial_tendons.clone(),
        steer: if scene.gait.steer {
            scene
                .pipe
                .as_ref()
                .and_then(|p| p.geometry.as_ref())
                .map(|p| (p, &scene.model))
        } else {
            None
        },
        control: control(scene),
        height_origin: origin,
        height_axis: axis,
    }
}

/// Simulate a scene with a contact model; the summary includes the run's
/// [`crate::output::outcome::Outcome`].
pub fn simulate(
    scene: &Scene,
    kind: ModelKind,
    progress: impl FnMut(usize, usize),
) -> Result<(Run, Summary), RunError> {
    let (run, mut summary) = simulate_plain(scene, kind, progress)?;
    let cycles = outcome::cycles(scene, &run);
    let reference = match scene.outcome.reference_progress {
        Some(r) => r,
        None => match noise_free(scene) {
            Some(clean) => {
                let (r, _) = simulate_plain(&clean, kind, |_, _| {})?;
                outcome::progress_of(&clean, &r)
            }
            // an open-loop, noise-free dynamic run is measured against the
            // ideal inchworm of its own commands (no slip); a kinematic one
            // is its own reference
            None => match &summary.dynamics {
                Some(d) => d.kinematic_progress,
                None => outcome::progress_of(scene, &run),
            },
        },
    };
    summary.outcome = Some(outcome::outcome(scene, &run, &cycles, reference));
    Ok((run, summary))
}

/// The open-loop, noise-free version of the scene that success is
/// measured against, when the run is not already that: without actuator
/// noise, and without `[control]` (a controller that steers from the
/// estimate is compared with the open-loop gait steered along the pipe
/// map). The same contact model runs it.
fn noise_free(scene: &Scene) -> Option<Scene> {
    let noisy = scene
        .truth
        .as_ref()
        .is_some_and(|t| t.actuator_noise > 0.0 || t.actuator_walk > 0.0);
    if !noisy && scene.control.is_none() {
        return None;
    }
    let mut clean = scene.clone();
    if let Some(t) = clean.truth.as_mut() {
        t.actuator_noise = 0.0;
        t.actuator_walk = 0.0;
    }
    if let Some(c) = clean.control.take()
        && c.steer
    {
        clean.gait.steer = true;
    }
    Some(clean)
}

/// [`simulate`] without the outcome.
fn simulate_plain(
    scene: &Scene,
    kind: ModelKind,
    progress: impl FnMut(usize, usize),
) -> Result<(Run, Summary), RunError> {
    let t0 = std::time::Instant::now();
    let run = if kind == ModelKind::Dynamic {
        dynamic::simulate(scene, progress)?
    } else {
        let mut cm = contact_model(scene, kind)?;
        sim::simulate(&setup(scene), cm.as_mut(), progress)?
    };
    let wall = t0.elapsed().as_secs_f64();
    let mut summary = summary::summarise(scene, &setup(scene), kind, &run, wall);
    if let Some(d) = &run.dynamics {
        let kin = dynamic::kinematic_progress(scene, &run)?;
        summary.dynamics = Some(summary::dynamic_summary(
            scene,
            d,
            outcome::progress_of(scene, &run),
            kin,
        ));
    }
    Ok((run, summary))
}

/// Write a file atomically, mapping the error.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    write_atomic(path, bytes).map_err(|source| RunError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Write `trajectory.csv`, `events.csv`, `clearance.csv`, `summary.json`
/// (all reproducible byte for byte) and `timing.json` (the wall-clock
/// time, `{"wall_time_s": …}`, and for the dynamic model rapier's time by
/// stage, `"rapier": {"step_s", "collision_s", "solver_s", "steps"}`) into
/// `dir`.
pub fn write_outputs(
    dir: &Path,
    scene: &Scene,
    run: &Run,
    summary: &Summary,
) -> Result<(), RunError> {
    write(
        &dir.join("trajectory.csv"),
        tables::trajectory_csv(scene, run).as_bytes(),
    )?;
    write(&dir.join("events.csv"), tables::events_csv(run).as_bytes())?;
    write(
        &dir.join("cycles.csv"),
        tables::cycles_csv(&outcome::cycles(scene, run)).as_bytes(),
    )?;
    write(
        &dir.join("clearance.csv"),
        tables::clearance_csv(run).as_bytes(),
    )?;
    if !run.control.is_empty() {
        write(
            &dir.join("control.csv"),
            tables::control_csv(run).as_bytes(),
        )?;
    }
    if let Some(d) = &run.dynamics {
        write(
            &dir.join("forces.csv"),
            tables::forces_csv(run, d).as_bytes(),
        )?;
        write(
            &dir.join("bodies.csv"),
            tables::bodies_csv(run, d).as_bytes(),
        )?;
    }
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    write(&dir.join("summary.json"), format!("{json}\n").as_bytes())?;
    let mut timing = serde_json::json!({ "wall_time_s": summary.wall_time_s });
    if let Some(d) = &run.dynamics {
        timing["rapier"] = serde_json::to_value(d.stage_times).expect("times serialise");
    }
    let json = serde_json::to_string_pretty(&timing).expect("timing serialises");
    write(&dir.join("timing.json"), format!("{json}\n").as_bytes())
}

/// One simulated and estimated seed.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The simulation.
    pub run: Run,
    /// Its summary (with the estimators' scores).
    pub summary: Summary,
    /// Estimation, if the scene asks for it.
    pub eval: Option<Evaluation>,
}

fn info(scene: &Scene, eval: &Evaluation, seeds: Vec<u64>) -> EstimationInfo {
    EstimationInfo {
        imu_model: scene.imu.as_ref().map(|i| i.model.name.clone()),
        imu_kind: scene.imu.as_ref().map(|i| i.kind.name().to_string()),
        imu_lost: eval.imu.as_ref().map_or(0, |d| d.lost()),
        skipped: eval
            .skipped
            .iter()
            .map(|(a, b)| [a.clone(), b.clone()])
            .collect(),
        seeds,
        per_seed: Vec::new(),
    }
}

/// Simulate a scene and run its estimators.
pub fn simulate_and_estimate(
    scene: &Scene,
    kind: ModelKind,
    progress: impl FnMut(usize, usize),
) -> Result<Outcome, RunError> {
    let (run, mut summary) = simulate(scene, kind, progress)?;
    let eval = runner::evaluate_scene(scene, &run);
    if let Some(e) = &eval {
        summary.estimators = Some(
            e.metrics
                .iter()
                .map(|(k, m)| {
                    (
                        k.clone(),
                        serde_json::to_value(m).expect("metrics serialise"),
                    )
                })
                .collect(),
        );
        summary.estimation = Some(info(scene, e, vec![scene.seed]));
    }
    Ok(Outcome { run, summary, eval })
}

/// Run seeds `scene.seed, scene.seed + 1, …` (`n` of them) in parallel
/// (rayon). The returned summary is the first seed's, with `estimators`
/// holding the mean and standard deviation of every metric over the seeds
/// and `estimation.per_seed` every seed's scores.
pub fn run_seeds(
    scene: &Scene,
    kind: ModelKind,
    n: usize,
) -> Result<(Vec<Outcome>, Summary), RunError> {
    use rayon::prelude::*;
    let seeds: Vec<u64> = (0..n.max(1) as u64)
        .map(|i| scene.seed.wrapping_add(i))
        .collect();
    let outcomes: Vec<Outcome> = seeds
        .par_iter()
        .map(|&seed| {
            let mut sc = scene.clone();
            sc.set_seed(seed);
            simulate_and_estimate(&sc, kind, |_, _| {})
        })
        .collect::<Result<_, _>>()?;
    let mut summary = outcomes[0].summary.clone();
    if n > 1
        && let Some(e) = &outcomes[0].eval
    {
        let tables: Vec<&BTreeMap<String, Metrics>> = outcomes
            .iter()
            .filter_map(|o| o.eval.as_ref().map(|e| &e.metrics))
            .collect();
        summary.estimators = Some(
            metrics::aggregate_all(&tables)
                .into_iter()
                .map(|(k, v)| (k, serde_json::Value::Object(v)))
                .collect(),
        );
        let mut inf = info(scene, e, seeds.clone());
        inf.per_seed = outcomes
            .iter()
            .zip(&seeds)
            .filter_map(|(o, s)| {
                o.eval.as_ref().map(|e| SeedScores {
                    seed: *s,
                    estimators: e.metrics.clone(),
                })
            })
            .collect();
        summary.estimation = Some(inf);
    }
    Ok((outcomes, summary))
}

/// Write `imu.csv`, `truth.csv` and `estimates.csv` into `dir`.
pub fn write_estimation(
    dir: &Path,
    scene: &Scene,
    run: &Run,
    eval: &Evaluation,
) -> Result<(), RunError> {
    if let Some(d) = &eval.imu {
        write(
            &dir.join("imu.csv"),
            crate::sensors::imu::csv(d, scene.gait.sample_period).as_bytes(),
        )?;
    }
    write(&dir.join("truth.csv"), runner::truth_csv(run).as_bytes())?;
    write(
        &dir.join("estimates.csv"),
        runner::estimates_csv(eval, run).as_bytes(),
    )
}
