//! What the estimators see ([`Inputs`]) and what they produce ([`Track`]).

use nalgebra::{Isometry3, Matrix6};

use crate::kinematics::Tendons;
use crate::locomotion::gait::End;
use crate::locomotion::sim::Run;

/// One step of the gait as the robot knows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Which disk is anchored.
    pub anchored: End,
    /// Commanded tendon lengths (m).
    pub commanded: Vec<Tendons>,
    /// The body whose new wall contact halted the cycle at this sample
    /// (an index of [`crate::locomotion::body::BodyLayout`]; a contact
    /// sensor's reading), if one did.
    pub halt_link: Option<usize>,
}

/// Everything an estimator may use (never the truth).
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    /// Known initial pose of the bottom disk.
    pub initial: Isometry3<f64>,
    /// Sample period (s).
    pub dt: f64,
    /// One step per recorded sample.
    pub steps: Vec<Step>,
}

impl Inputs {
    /// The robot's view of a run: modes, commanded lengths and the bodies
    /// that halted cycles by touching the wall.
    pub fn from_run(run: &Run, initial: Isometry3<f64>, dt: f64) -> Self {
        let mut steps: Vec<Step> = run
            .samples
            .iter()
            .map(|s| Step {
                anchored: s.anchored,
                commanded: s.commanded.clone(),
                halt_link: None,
            })
            .collect();
        for c in run.cycles.iter().filter(|c| c.halted) {
            if let Some(step) = steps.get_mut(c.last_sample) {
                step.halt_link = c.halt_link;
            }
        }
        Self { initial, dt, steps }
    }
}

/// A world-pose estimate of one disk, with its covariance if the
/// estimator has one: 6 × 6 in the tangent `[φ; ρ]` of a right
/// perturbation, `truth ≈ pose ⊕ ξ` ([`crate::geometry::lie::retract`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Estimated world pose.
    pub pose: Isometry3<f64>,
    /// Covariance of the right perturbation.
    pub cov: Option<Matrix6<f64>>,
}

/// An estimator's output over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Estimator name (`model_only`, `imu_only`, `ekf`, `eskf`, …).
    pub name: String,
    /// Bottom disk, one estimate per sample.
    pub bottom: Vec<Estimate>,
    /// Top disk, one estimate per sample.
    pub top: Vec<Estimate>,
    /// IMU samples skipped (lost or NaN): predict only.
    pub skipped: usize,
}

impl Track {
    /// An empty track.
    pub fn new(name: &str, capacity: usize) -> Self {
        Self {
            name: name.to_string(),
            bottom: Vec::with_capacity(capacity),
            top: Vec::with_capacity(capacity),
            skipped: 0,
        }
    }

    /// Record both disks given the anchored disk's and the free disk's estimates.
    pub fn push(&mut self, anchored: End, anchor: Estimate, free: Estimate) {
        let (b, t) = match anchored {
            End::Bottom => (anchor, free),
            End::Top => (free, anchor),
        };
        self.bottom.push(b);
        self.top.push(t);
    }
}
