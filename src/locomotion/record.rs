//! The record of a run, whichever loop made it (the kinematic co-simulation
//! [`crate::locomotion::sim`] or the dynamic one
//! [`crate::locomotion::dynamic`]): every sample, event and cycle outcome,
//! and for the dynamic model the forces, slips and fall.

use nalgebra::{Isometry3, Point3};

use crate::contact::dynamic::BodyForce;
use crate::kinematics::Tendons;
use crate::locomotion::body::BodyLayout;
use crate::locomotion::gait::End;

/// One recorded sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Sample index (0 = initial state).
    pub index: usize,
    /// Time (s).
    pub time: f64,
    /// Cycle (1-based; 0 for the initial state).
    pub cycle: usize,
    /// Interpolation parameter within the cycle.
    pub param: f64,
    /// Anchored end during this sample.
    pub anchored: End,
    /// True tendon lengths, what the robot did (m).
    pub tendons: Vec<Tendons>,
    /// Commanded tendon lengths, what the estimators know (m).
    pub commanded: Vec<Tendons>,
    /// Bottom disk pose.
    pub bottom: Isometry3<f64>,
    /// Top disk pose.
    pub top: Isometry3<f64>,
    /// Clearance of every body (m), body order.
    pub clearances: Vec<f64>,
    /// Largest penetration of any body (m).
    pub penetration: f64,
    /// Smallest clearance and its body.
    pub min_clearance: (f64, usize),
    /// True when any body touches the wall.
    pub contact: bool,
    /// True when this sample halted its cycle.
    pub halted: bool,
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// A body started touching the wall.
    ContactStart,
    /// A body stopped touching.
    ContactEnd,
    /// A new contact halted the cycle.
    Halt,
    /// A cycle ended (halted or complete) and the anchored end flipped.
    Switch,
}

impl EventKind {
    /// Name in `events.csv`.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::ContactStart => "contact_start",
            EventKind::ContactEnd => "contact_end",
            EventKind::Halt => "halt",
            EventKind::Switch => "switch",
        }
    }
}

/// One event.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Sample at which it happened.
    pub sample: usize,
    /// Cycle (1-based).
    pub cycle: usize,
    /// What.
    pub kind: EventKind,
    /// The body concerned, if any.
    pub link: Option<usize>,
    /// Free text (e.g. "bottom → top").
    pub detail: String,
}

/// Per-cycle outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleOutcome {
    /// Cycle (1-based).
    pub cycle: usize,
    /// Anchored end during the cycle.
    pub anchored: End,
    /// Halted by contact (else completed).
    pub halted: bool,
    /// Body that halted it.
    pub halt_link: Option<usize>,
    /// Last sample of the cycle.
    pub last_sample: usize,
    /// Parameter reached.
    pub param: f64,
    /// The new anchor pose after the switch (the cycle base).
    pub new_anchor: Isometry3<f64>,
}

/// A whole run.
#[derive(Debug, Clone)]
pub struct Run {
    /// Body ids.
    pub layout: BodyLayout,
    /// Every recorded sample.
    pub samples: Vec<Sample>,
    /// Every event.
    pub events: Vec<Event>,
    /// Every cycle's outcome.
    pub cycles: Vec<CycleOutcome>,
    /// Contact evaluations performed (samples + bisection steps).
    pub evaluations: usize,
    /// Forces, slips and the outcome of a dynamic-model run
    /// ([`crate::locomotion::dynamic`]); `None` for the kinematic models.
    pub dynamics: Option<DynamicRecord>,
    /// What a closed-loop controller chose, one entry per cycle (empty for
    /// the open-loop gait).
    pub control: Vec<ControlStep>,
}

/// One cycle of a closed-loop run: what the controller knew and chose.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlStep {
    /// Cycle (1-based).
    pub cycle: usize,
    /// The sample the cycle started from.
    pub first_sample: usize,
    /// The anchored end.
    pub anchored: End,
    /// The controller's estimate of the anchored disk's world pose.
    pub estimate: Isometry3<f64>,
    /// The open-loop targets of the cycle.
    pub planned: Vec<Tendons>,
    /// The targets the controller chose.
    pub target: Vec<Tendons>,
}

/// The dynamic part of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicRecord {
    /// Wall forces on every rapier body (chain order) at every sample.
    pub forces: Vec<Vec<BodyForce>>,
    /// World pose of every rapier body (chain order; origin at the body's
    /// joint with its parent, z along its core segment) at every sample.
    pub poses: Vec<Vec<Isometry3<f64>>>,
    /// Core segment length of every rapier body (m): body `i` spans
    /// `poses[s][i] * (0, 0, 0 … lengths[i])`.
    pub lengths: Vec<f64>,
    /// Capsule radius of every rapier body (m).
    pub radii: Vec<f64>,
    /// Body ids of the rapier bodies (chain order).
    pub body_ids: Vec<String>,
    /// Centre of mass at every sample (world, m).
    pub com: Vec<Point3<f64>>,
    /// Every anchored phase.
    pub phases: Vec<AnchorPhase>,
    /// The run ended in a fall.
    pub fell: bool,
    /// Sample at which the fall was detected.
    pub fall_sample: Option<usize>,
    /// Rapier steps taken.
    pub steps: usize,
    /// Mass of the robot and payload (kg).
    pub mass: f64,
    /// Wall-clock time inside rapier's steps, by stage (not a result: it
    /// goes to `timing.json`, and two records compare equal whatever it is).
    pub stage_times: StageTimes,
}

/// Wall-clock time rapier spent in its steps (s), from its own counters
/// (`PhysicsPipeline::counters`, enabled by the dynamic world).
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct StageTimes {
    /// Whole steps.
    pub step_s: f64,
    /// Collision detection (broad and narrow phase: our wall dispatcher).
    pub collision_s: f64,
    /// The constraint solver (multibody dynamics, contacts, joints).
    pub solver_s: f64,
    /// Steps counted.
    pub steps: usize,
}

impl PartialEq for StageTimes {
    /// Always equal: wall-clock times differ between identical runs.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// One anchored phase: from a switch (or the start) to the next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnchorPhase {
    /// Cycle (1-based).
    pub cycle: usize,
    /// The anchored end.
    pub end: End,
    /// First and last sample.
    pub samples: (usize, usize),
    /// The anchored disk's displacement along the pipe axis (m; negative:
    /// it slid down).
    pub slip: f64,
}
