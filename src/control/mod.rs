//! Closed-loop gait control: a [`Controller`] chooses each cycle's target
//! tendon lengths from what the robot knows.
//!
//! What it may use is the [`ControlInput`]: the open-loop targets of the
//! cycle, the lengths it commanded, which end it anchored, an estimate of
//! the anchored disk's pose, the contact events of the cycles so far, the
//! nominal model and the pipe map. The type holds no truth: no true pose,
//! no true tendon length, no truth model. That is structural: a
//! controller cannot read what it is not given.
//!
//! The estimate is the **model-only dead reckoning** of the anchored disk:
//! the known start pose, composed at every switch with the nominal model's
//! bottom-to-top transform of the commanded lengths (`A ← A·T(u)` when the
//! top anchors, `A ← A·T(u)⁻¹` when the bottom does). It drifts with the
//! truth's mismatch and noise; an online ESKF is the next step.
//!
//! [`Retreat`] is the one law so far (`[control] law = "retreat"`).

use nalgebra::Isometry3;

use crate::config::model::RobotModel;
use crate::geometry::pipe::Pipe;
use crate::kinematics::{self, Tendons};
use crate::locomotion::gait::End;
use crate::locomotion::sim::steer::steer_target;

/// What a cycle told the robot (its contact events).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleFeedback {
    /// Gait samples the cycle took.
    pub samples: usize,
    /// A new contact halted it.
    pub halted: bool,
}

/// Everything a controller may use to choose a cycle's targets; no truth.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// Cycle (1-based).
    pub cycle: usize,
    /// The open-loop gait's targets for this cycle.
    pub planned: &'a [Tendons],
    /// The lengths commanded now (the cycle starts from them).
    pub commanded: &'a [Tendons],
    /// The anchored end.
    pub anchored: End,
    /// Estimated world pose of the anchored disk.
    pub estimate: Isometry3<f64>,
    /// The earlier cycles' contact events, in order.
    pub history: &'a [CycleFeedback],
    /// The nominal robot model.
    pub model: &'a RobotModel,
    /// The pipe map, if the scene has one with a centreline.
    pub pipe: Option<&'a Pipe>,
}

/// A gait controller: the target lengths of each cycle.
pub trait Controller {
    /// The law's name.
    fn name(&self) -> &'static str;
    /// The targets (one triple per section, inside each section's tendon
    /// range) for the cycle of `input`.
    fn targets(&mut self, input: &ControlInput<'_>) -> Vec<Tendons>;
}

/// The `[control]` section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSpec {
    /// The law (`"retreat"`).
    pub law: Law,
    /// [`Retreat::retreat`].
    pub retreat: f64,
    /// [`Retreat::stall_samples`] (the scene's `[outcome] stall_samples`).
    pub stall_samples: usize,
    /// Steer along the pipe map from the estimate.
    pub steer: bool,
}

/// The laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// [`Retreat`].
    Retreat,
}

impl ControlSpec {
    /// The controller of this spec.
    pub fn build(&self) -> Box<dyn Controller> {
        match self.law {
            Law::Retreat => Box::new(Retreat {
                retreat: self.retreat,
                stall_samples: self.stall_samples,
                steer: self.steer,
            }),
        }
    }
}

/// Halt recovery and estimated steering.
///
/// * **Steering:** with `steer` and a pipe map, the planned targets get the
///   centreline's curvature at the sections placed from the *estimated*
///   anchor pose ([`steer_target`] with the estimate).
/// * **Halt recovery:** after a cycle that stalled (a contact halted it
///   within `stall_samples` samples, so the anchor flipped with no
///   stroke), every section's bend is scaled by `1 − retreat` about its
///   mean length (the stroke, its mean length, is kept): the body that
///   touched at the start pulls back from the wall, and the cycle can make
///   its stroke before the free disk reaches the wall again.
/// * Every target is clamped to its section's tendon range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retreat {
    /// Fraction of the bend given up after a stall (0–1).
    pub retreat: f64,
    /// A halt within this many samples is a stall.
    pub stall_samples: usize,
    /// Steer from the estimate along the pipe map.
    pub steer: bool,
}

impl Controller for Retreat {
    fn name(&self) -> &'static str {
        "retreat"
    }

    fn targets(&mut self, input: &ControlInput<'_>) -> Vec<Tendons> {
        let mut out = match (self.steer, input.pipe) {
            (true, Some(pipe)) => steer_target(
                input.model,
                pipe,
                input.anchored,
                &input.estimate,
                input.planned,
            ),
            _ => input.planned.to_vec(),
        };
        let stalled = input
            .history
            .last()
            .is_some_and(|c| c.halted && c.samples <= self.stall_samples);
        if stalled {
            for t in &mut out {
                let mean = (t[0] + t[1] + t[2]) / 3.0;
                for l in t.iter_mut() {
                    *l = mean + (*l - mean) * (1.0 - self.retreat);
                }
            }
        }
        for (t, sec) in out.iter_mut().zip(&input.model.sections) {
            let [lo, hi] = sec.tendon_range;
            for l in t.iter_mut() {
                *l = l.clamp(lo, hi);
            }
        }
        out
    }
}

/// The dead-reckoned anchor pose after a switch: the anchored disk's
/// estimate `anchor`, the anchored end before the switch, and the lengths
/// commanded at the end of the cycle (nominal model).
pub fn rebase(
    model: &RobotModel,
    anchor: &Isometry3<f64>,
    anchored: End,
    commanded: &[Tendons],
) -> Isometry3<f64> {
    match kinematics::tip(&model.sections, commanded) {
        Ok(t) => match anchored {
            End::Bottom => anchor * t,
            End::Top => anchor * t.inverse(),
        },
        Err(_) => *anchor,
    }
}
