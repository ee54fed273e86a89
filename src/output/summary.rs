//! `summary.json`: what a run did, in numbers.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::config::scene::Scene;
use crate::contact::ModelKind;
use crate::estimation::metrics::Metrics;
use crate::locomotion::sim::{EventKind, Run, Setup};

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
    /// The truth robot's parameters drawn for this seed, by section
    /// (`s1`, `s2`, …; only with `[truth.spread]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth: Option<BTreeMap<String, SectionTruth>>,
    /// How the run climbed: status, progress, stalls, success
    /// ([`crate::output::outcome`]; `None` only inside
    /// [`crate::run::simulate`], which fills it in).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outcome: Option<crate::output::outcome::Outcome>,
    /// Forces, slip, fall and efficiency (dynamic model only).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<DynamicSummary>,
    /// Wall-clock time of the simulation (s). Not in `summary.json`, which
    /// is reproducible byte for byte: [`crate::run::write_outputs`] puts it in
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

/// One section's drawn truth parameters.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SectionTruth {
    /// Tendon radius scale.
    pub tendon_radius_scale: f64,
    /// Arc length scale.
    pub length_scale: f64,
    /// Rigid link offset (m).
    pub link_offset: f64,
}

/// What a dynamic-model run adds to `summary.json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DynamicSummary {
    /// Every anchor was lost and the body dropped (the run ended there).
    pub fell: bool,
    /// Sample at which the fall was detected.
    pub fall_sample: Option<usize>,
    /// Largest wall normal force on any one rapier body at any sample (N;
    /// the per-end sums are in `forces.csv`).
    pub max_normal_force: f64,
    /// Σ over anchored phases of |the anchored disk's displacement along
    /// the pipe axis| (m).
    pub total_slip: f64,
    /// Largest downward slip of an anchored disk in one phase (m, ≥ 0).
    pub max_slip_down: f64,
    /// Anchored phases.
    pub anchored_phases: usize,
    /// Bottom disk's progress along the centreline (m).
    pub progress: f64,
    /// The progress of an ideal, non-slipping inchworm replaying the run's
    /// tendon lengths and switch schedule (m;
    /// [`crate::run::dynamic::kinematic_progress`]).
    pub kinematic_progress: f64,
    /// `progress / kinematic_progress` (`null` when the kinematic gait
    /// advances less than 1 mm).
    pub efficiency: Option<f64>,
    /// Largest |friction| / (μ · normal) of any contact point (≤ 1: Coulomb).
    pub max_coulomb_ratio: f64,
    /// Mass of the robot and its payload (kg).
    pub mass: f64,
    /// Friction coefficient μ.
    pub friction: f64,
    /// Rapier steps taken (the settle included).
    pub rapier_steps: usize,
}

/// Ideal progress (m) below which the efficiency is not defined (a run that
/// fell before its first stride).
pub const MIN_KINEMATIC_PROGRESS: f64 = 1e-3;

/// The dynamic part of a summary.
pub fn dynamic_summary(
    scene: &Scene,
    d: &crate::locomotion::record::DynamicRecord,
    progress: f64,
    kinematic_progress: f64,
) -> DynamicSummary {
    let max_normal_force = d
        .forces
        .iter()
        .flatten()
        .map(|f| f.normal)
        .fold(0.0, f64::max);
    let max_coulomb_ratio = d
        .forces
        .iter()
        .flatten()
        .map(|f| f.coulomb_ratio)
        .fold(0.0, f64::max);
    DynamicSummary {
        fell: d.fell,
        fall_sample: d.fall_sample,
        max_normal_force,
        total_slip: d.phases.iter().map(|p| p.slip.abs()).sum(),
        max_slip_down: d.phases.iter().map(|p| -p.slip).fold(0.0, f64::max),
        anchored_phases: d.phases.len(),
        progress,
        kinematic_progress,
        efficiency: (kinematic_progress > MIN_KINEMATIC_PROGRESS)
            .then(|| progress / kinematic_progress),
        max_coulomb_ratio,
        mass: d.mass,
        friction: scene.contact.dynamic.friction,
        rapier_steps: d.steps,
    }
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
/// `s` is the scene's simulation setup ([`crate::run::setup`]), which
/// gives the height frame.
pub fn summarise(
    scene: &Scene,
    s: &Setup<'_>,
    kind: ModelKind,
    run: &Run,
    wall_time_s: f64,
) -> Summary {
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
        final_bottom_height: Run::height(s, &last.bottom),
        final_top_height: Run::height(s, &last.top),
        climbed: Run::height(s, &last.bottom) - Run::height(s, &first.bottom),
        final_bottom_axial: geometry
            .map(|g| g.axial_coordinate(&nalgebra::Point3::from(last.bottom.translation.vector))),
        final_top_axial: geometry
            .map(|g| g.axial_coordinate(&nalgebra::Point3::from(last.top.translation.vector))),
        cycle_base_heights: run
            .cycles
            .iter()
            .map(|c| Run::height(s, &c.new_anchor))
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
        dynamics: None,
        outcome: None,
        truth: scene
            .truth
            .as_ref()
            .filter(|t| t.spread.is_some())
            .map(|t| {
                (0..t.drawn.tendon_radius_scale.len())
                    .map(|k| {
                        (
                            format!("s{}", k + 1),
                            SectionTruth {
                                tendon_radius_scale: t.drawn.tendon_radius_scale[k],
                                length_scale: t.drawn.length_scale[k],
                                link_offset: t.drawn.link_offset[k],
                            },
                        )
                    })
                    .collect()
            }),
    }
}
