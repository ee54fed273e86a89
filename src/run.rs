//! Running a scene: build the contact model, simulate, summarise, write the
//! output files.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Isometry3;
use serde::Serialize;

use crate::contact::analytic::AnalyticContact;
use crate::contact::physics::{CentrelineBound, PhysicsContact, PhysicsOptions};
use crate::contact::{ContactModel, ModelKind, NoContact};
use crate::estimation::metrics::{self, Metrics};
use crate::estimation::pipeline::{self, Evaluation};
use crate::gait::{self, End};
use crate::output::write_atomic;
use crate::pipe;
use crate::scene::Scene;
use crate::sim::{self, EventKind, Run, Setup};

/// A failure while running (exit code 1), as opposed to bad input.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The contact model failed.
    #[error(transparent)]
    Contact(#[from] crate::contact::ContactError),
    /// Building the wall failed.
    #[error("pipe wall: {0}")]
    Pipe(#[from] pipe::PipeError),
    /// Writing outputs failed.
    #[error("writing {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
}

/// Build the contact model a scene asks for (`model` overrides the scene).
pub fn contact_model(scene: &Scene, model: ModelKind) -> Result<Box<dyn ContactModel>, RunError> {
    let Some(p) = &scene.pipe else {
        return Ok(Box::new(NoContact));
    };
    match model {
        ModelKind::Analytic => match &p.geometry {
            Some(g) => Ok(Box::new(AnalyticContact::new(g.clone()))),
            None => Err(RunError::Pipe(pipe::PipeError::InvalidGeometry {
                field: "contact.model".into(),
                value: "\"analytic\"".into(),
                rule: "a mesh pipe has no centreline: use the physics model",
            })),
        },
        ModelKind::Physics => Ok(Box::new(physics_contact(scene, true)?)),
    }
}

/// The rapier contact model of a scene with a pipe: the wall generated from
/// the centreline (or read from the mesh file) and one link body per body.
/// A generated wall gets the exact centreline filter when
/// `centreline_filter` (links proved clear of the wall skip rapier); a mesh
/// file has no centreline.
pub fn physics_contact(scene: &Scene, centreline_filter: bool) -> Result<PhysicsContact, RunError> {
    let Some(p) = &scene.pipe else {
        return Err(RunError::Pipe(pipe::PipeError::InvalidGeometry {
            field: "pipe".into(),
            value: String::new(),
            rule: "the physics model needs a pipe",
        }));
    };
    let mesh = match (&p.geometry, &p.mesh_file) {
        (Some(g), _) => g.wall_mesh(scene.contact.facets, scene.contact.axial_step)?,
        (None, Some(f)) => pipe::load_obj(f)?,
        (None, None) => unreachable!("a scene pipe has a geometry or a mesh"),
    };
    let mut caps = Vec::new();
    gait::shape(
        scene.truth_model(),
        scene.gait.profile,
        End::Bottom,
        &scene.initial,
        &scene.initial_tendons,
        &mut caps,
    );
    let opts = PhysicsOptions {
        prediction_distance: scene.contact.prediction_distance,
        ..PhysicsOptions::default()
    };
    let bound =
        p.geometry.as_ref().filter(|_| centreline_filter).map(|g| {
            CentrelineBound::for_wall_mesh(g, scene.contact.facets, scene.contact.axial_step)
        });
    Ok(PhysicsContact::with_bound(&mesh, &caps, &opts, bound)
        .map_err(crate::contact::ContactError::from)?)
}

/// The setup of a scene's simulation.
pub fn setup(scene: &Scene) -> Setup<'_> {
    let (origin, axis) = scene.height_frame();
    Setup {
        model: scene.truth_model(),
        actuator: scene.truth.as_ref().and_then(|t| {
            (t.actuator_noise > 0.0 || t.actuator_walk > 0.0).then_some(sim::Actuator {
                noise: t.actuator_noise,
                walk: t.actuator_walk,
                seed: scene.seed,
            })
        }),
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
        height_origin: origin,
        height_axis: axis,
    }
}

/// `summary.json` of a run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Scene name.
    pub scene: String,
    /// `analytic` or `physics`.
    pub contact_model: String,
    /// `tip` or `whole`.
    pub contact_bodies: String,
    /// `exact` or `paper`.
    pub gait_profile: String,
    /// Seed.
    pub seed: u64,
    /// Recorded samples (including the initial one).
    pub samples: usize,
    /// Cycles run.
    pub cycles: usize,
    /// Mode switches.
    pub switches: usize,
    /// Cycles halted by a new contact.
    pub halts: usize,
    /// Height of the bottom disk at the end (m, along the pipe axis at its start).
    pub final_bottom_height: f64,
    /// Height of the top disk at the end (m).
    pub final_top_height: f64,
    /// Height gained by the bottom disk (m).
    pub climbed: f64,
    /// Arc length along the pipe centreline of the bottom disk at the end
    /// (m; straight and bent pipes).
    pub final_bottom_axial: Option<f64>,
    /// Same for the top disk (m).
    pub final_top_axial: Option<f64>,
    /// Height of the anchored disk after each cycle (the cycle bases, m).
    pub cycle_base_heights: Vec<f64>,
    /// Deepest penetration of any body at any recorded sample (m).
    pub max_penetration: f64,
    /// Smallest clearance of any body at any recorded sample (m).
    pub min_clearance: f64,
    /// Contacts started (events).
    pub wall_contacts: usize,
    /// Contact-model evaluations (samples + bisection steps).
    pub evaluations: usize,
    /// Wall-clock time of the simulation (s). Not in `summary.json`, which
    /// is reproducible byte for byte: [`write_outputs`] puts it in
    /// `timing.json`.
    #[serde(skip)]
    pub wall_time_s: f64,
    /// Scores by estimator (scenes with `[imu]` or `[estimators]`): one
    /// seed's [`Metrics`], or with several seeds the mean of each metric
    /// and its sample standard deviation as `<metric>_std`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimators: Option<BTreeMap<String, serde_json::Value>>,
    /// Estimation details: IMU, skipped estimators, seeds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimation: Option<EstimationInfo>,
}

/// Estimation details of a run or of a set of seeds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EstimationInfo {
    /// IMU model name, if any.
    pub imu_model: Option<String>,
    /// IMU output kind, if any.
    pub imu_kind: Option<String>,
    /// IMU readings lost, both IMUs (first seed).
    pub imu_lost: usize,
    /// Estimators asked for but skipped: `[name, reason]`.
    pub skipped: Vec<[String; 2]>,
    /// Seeds run (the first is the one the CSV files show).
    pub seeds: Vec<u64>,
    /// Every seed's scores (only with several seeds).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_seed: Vec<SeedScores>,
}

/// One seed's scores.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SeedScores {
    /// Seed.
    pub seed: u64,
    /// Scores by estimator.
    pub estimators: BTreeMap<String, Metrics>,
}

/// Summarise a run.
pub fn summarise(scene: &Scene, kind: ModelKind, run: &Run, wall_time_s: f64) -> Summary {
    let s = setup(scene);
    let geometry = scene.pipe.as_ref().and_then(|p| p.geometry.as_ref());
    let last = run.samples.last().expect("a run has its initial sample");
    let first = &run.samples[0];
    Summary {
        scene: scene.name.clone(),
        contact_model: if scene.pipe.is_none() {
            "none".into()
        } else {
            kind.name().into()
        },
        contact_bodies: scene.contact.rule.bodies.name().into(),
        gait_profile: scene.gait.profile.name().into(),
        seed: scene.seed,
        samples: run.samples.len(),
        cycles: run.cycles.len(),
        switches: run
            .events
            .iter()
            .filter(|e| e.kind == EventKind::Switch)
            .count(),
        halts: run.cycles.iter().filter(|c| c.halted).count(),
        final_bottom_height: Run::height(&s, &last.bottom),
        final_top_height: Run::height(&s, &last.top),
        climbed: Run::height(&s, &last.bottom) - Run::height(&s, &first.bottom),
        final_bottom_axial: geometry
            .map(|g| g.axial_coordinate(&nalgebra::Point3::from(last.bottom.translation.vector))),
        final_top_axial: geometry
            .map(|g| g.axial_coordinate(&nalgebra::Point3::from(last.top.translation.vector))),
        cycle_base_heights: run
            .cycles
            .iter()
            .map(|c| Run::height(&s, &c.new_anchor))
            .collect(),
        max_penetration: run
            .samples
            .iter()
            .map(|x| x.penetration)
            .fold(0.0, f64::max),
        min_clearance: run
            .samples
            .iter()
            .map(|x| x.min_clearance.0)
            .fold(f64::INFINITY, f64::min),
        wall_contacts: run
            .events
            .iter()
            .filter(|e| e.kind == EventKind::ContactStart)
            .count(),
        evaluations: run.evaluations,
        wall_time_s,
        estimators: None,
        estimation: None,
    }
}

/// Simulate a scene with a contact model.
pub fn simulate(
    scene: &Scene,
    kind: ModelKind,
    progress: impl FnMut(usize, usize),
) -> Result<(Run, Summary), RunError> {
    let mut cm = contact_model(scene, kind)?;
    let t0 = std::time::Instant::now();
    let run = sim::simulate(&setup(scene), cm.as_mut(), progress)?;
    let wall = t0.elapsed().as_secs_f64();
    let summary = summarise(scene, kind, &run, wall);
    Ok((run, summary))
}

fn pose_cols(out: &mut String, p: &Isometry3<f64>) {
    let q = p.rotation.quaternion();
    let t = p.translation.vector;
    let _ = write!(
        out,
        ",{},{},{},{},{},{},{}",
        t.x, t.y, t.z, q.w, q.i, q.j, q.k
    );
}

/// `trajectory.csv`: one row per sample.
pub fn trajectory_csv(scene: &Scene, run: &Run) -> String {
    let mut s = String::from("sample,time,cycle,param,mode,anchored");
    for d in ["bottom", "top"] {
        for c in ["x", "y", "z", "qw", "qx", "qy", "qz"] {
            let _ = write!(s, ",{d}_{c}");
        }
    }
    for k in 1..=scene.model.sections.len() {
        for i in 1..=3 {
            let _ = write!(s, ",s{k}_l{i}");
        }
    }
    for k in 1..=scene.model.sections.len() {
        for i in 1..=3 {
            let _ = write!(s, ",s{k}_c{i}");
        }
    }
    s.push_str(",min_clearance,min_clearance_link,penetration,contact,touching_link,halted\n");
    for x in &run.samples {
        let mode = match x.anchored {
            End::Bottom => "lower_fixed",
            End::Top => "upper_fixed",
        };
        let _ = write!(
            s,
            "{},{},{},{},{},{}",
            x.index,
            x.time,
            x.cycle,
            x.param,
            mode,
            x.anchored.name()
        );
        pose_cols(&mut s, &x.bottom);
        pose_cols(&mut s, &x.top);
        for l in x.tendons.iter().chain(&x.commanded) {
            let _ = write!(s, ",{},{},{}", l[0], l[1], l[2]);
        }
        let touching = if x.contact {
            run.layout.ids[x.min_clearance.1].as_str()
        } else {
            ""
        };
        let _ = writeln!(
            s,
            ",{},{},{},{},{},{}",
            fmt_f(x.min_clearance.0),
            run.layout.ids[x.min_clearance.1],
            x.penetration,
            u8::from(x.contact),
            touching,
            u8::from(x.halted)
        );
    }
    s
}

fn fmt_f(x: f64) -> String {
    if x.is_finite() {
        x.to_string()
    } else {
        String::new()
    }
}

/// `clearance.csv`: every body's clearance at every sample.
pub fn clearance_csv(run: &Run) -> String {
    let mut s = String::from("sample");
    for id in &run.layout.ids {
        let _ = write!(s, ",{id}");
    }
    s.push('\n');
    for x in &run.samples {
        let _ = write!(s, "{}", x.index);
        for c in &x.clearances {
            let _ = write!(s, ",{}", fmt_f(*c));
        }
        s.push('\n');
    }
    s
}

/// `events.csv`.
pub fn events_csv(run: &Run) -> String {
    let mut s = String::from("sample,cycle,event,link,detail\n");
    for e in &run.events {
        let link = e.link.map_or("", |l| run.layout.ids[l].as_str());
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            e.sample,
            e.cycle,
            e.kind.name(),
            link,
            e.detail
        );
    }
    s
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
/// time, `{"wall_time_s": …}`) into `dir`.
pub fn write_outputs(
    dir: &Path,
    scene: &Scene,
    run: &Run,
    summary: &Summary,
) -> Result<(), RunError> {
    write(
        &dir.join("trajectory.csv"),
        trajectory_csv(scene, run).as_bytes(),
    )?;
    write(&dir.join("events.csv"), events_csv(run).as_bytes())?;
    write(&dir.join("clearance.csv"), clearance_csv(run).as_bytes())?;
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    write(&dir.join("summary.json"), format!("{json}\n").as_bytes())?;
    let timing = serde_json::json!({ "wall_time_s": summary.wall_time_s });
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
    let eval = pipeline::evaluate_scene(scene, &run);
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
            sc.seed = seed;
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
    write(&dir.join("truth.csv"), pipeline::truth_csv(run).as_bytes())?;
    write(
        &dir.join("estimates.csv"),
        pipeline::estimates_csv(eval, run).as_bytes(),
    )
}
