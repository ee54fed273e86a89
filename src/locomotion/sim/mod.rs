//! The co-simulation loop: gait → shape → contact → halt / switch.
//!
//! Each cycle moves the tendon lengths toward its targets sample by sample.
//! At every sample the body's capsules go to the contact model. A cycle
//! halts when a *new* contact is made by a body that may halt it (the free
//! end disk for [`Bodies::Tip`], any body for [`Bodies::Whole`]):
//!
//! * a body that touches at the start of a cycle (the disk that just
//!   anchored, a disk that starts at the wall) is *disarmed*: it cannot halt
//!   the cycle until it has left the wall by more than `rearm`, or unless it
//!   pushes deeper into the wall than `tolerance` beyond
//!   `min(starting depth, tolerance)` (so no depth ever exceeds
//!   2 · `tolerance`, however many cycles a body stays at the wall);
//! * every other body is armed, and halts the cycle at its first contact.
//!
//! With `refine`, the halting configuration is bisected on the interpolation
//! parameter between the last free sample and the touching one, to the
//! first touching configuration (to 1e-7 of the cycle). The free disk then
//! anchors there, the other disk is released, and the mode flips. A cycle
//! that completes without contact flips the mode too. This is what keeps the
//! robot climbing after its first contact (the seed code froze there).
//!
//! # Files
//! - `mod.rs`: the setup and [`simulate`] (the records of a run, [`Sample`],
//!   [`Event`], [`CycleOutcome`], [`Run`], live in
//!   [`crate::locomotion::record`], shared with the dynamic loop);
//! - [`actuator`]: the truth's actuator error ([`Actuator`]);
//! - `steps.rs`: the steps of the loop (evaluate a configuration, the halting
//!   rule, advance one sample, bisect, record, switch) on the run's mutable
//!   state;
//! - [`steer`]: steering a cycle's target along a known centreline
//!   ([`steer_target`]).

use nalgebra::{Isometry3, Point3, Vector3};

use crate::config::model::RobotModel;
use crate::contact::{ContactError, ContactModel};
use crate::kinematics::Tendons;
use crate::locomotion::body::BodyLayout;
use crate::locomotion::gait::{Bodies, Gait};

pub mod actuator;
pub mod steer;
mod steps;

pub use actuator::Actuator;
pub use steer::steer_target;

use steps::{Evaluator, RunState};

pub use crate::locomotion::record::{CycleOutcome, Event, EventKind, Run, Sample};

/// Contact rule options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rule {
    /// Which bodies may halt a cycle.
    pub bodies: Bodies,
    /// Bisect to the touching configuration.
    pub refine: bool,
    /// Extra penetration (m) a disarmed body may build before it halts.
    pub tolerance: f64,
    /// Clearance (m) a disarmed body must reach before it is armed again
    /// (hysteresis against actuator jitter at the wall).
    pub rearm: f64,
}

/// Everything the loop needs.
#[derive(Debug, Clone)]
pub struct Setup<'a> {
    /// The robot that moves: the truth model (the nominal one when the
    /// scene has no `[truth]`).
    pub model: &'a RobotModel,
    /// Actuator error of the truth, if any.
    pub actuator: Option<Actuator>,
    /// The gait.
    pub gait: &'a Gait,
    /// Contact rule.
    pub rule: Rule,
    /// Initial pose of the bottom disk.
    pub initial: Isometry3<f64>,
    /// Initial tendon lengths.
    pub initial_tendons: Vec<Tendons>,
    /// Steer along a known pipe centreline: the pipe and the nominal model
    /// the planner uses (see [`steer_target`]).
    pub steer: Option<(&'a crate::geometry::pipe::Pipe, &'a RobotModel)>,
    /// A closed-loop controller ([`crate::control`]): its spec, the pipe
    /// map and the nominal model it plans with. `None`: the open-loop gait.
    pub control: Option<(
        crate::control::ControlSpec,
        Option<&'a crate::geometry::pipe::Pipe>,
        &'a RobotModel,
    )>,
    /// Origin and unit axis that define "height".
    pub height_origin: Point3<f64>,
    /// Unit axis of "height" (the pipe's axis at its start).
    pub height_axis: Vector3<f64>,
}

impl Run {
    /// Height of a point along the setup's axis.
    pub fn height(setup: &Setup<'_>, p: &Isometry3<f64>) -> f64 {
        (Point3::from(p.translation.vector) - setup.height_origin).dot(&setup.height_axis)
    }
}

/// Run the gait against a contact model. `progress(done, total)` is called
/// once per cycle.
pub fn simulate(
    setup: &Setup<'_>,
    contact: &mut dyn ContactModel,
    mut progress: impl FnMut(usize, usize),
) -> Result<Run, ContactError> {
    let model = setup.model;
    let layout = BodyLayout::new(model);
    let mut ev = Evaluator::new(model, setup.gait.profile, contact, layout.len());
    let mut run = RunState::start(setup, &mut ev)?;
    let total = setup.gait.cycles.len();
    let mut ctl = setup
        .control
        .map(|(spec, pipe, nominal)| (spec.build(), pipe, nominal));
    // what the controller knows: the start pose, then dead reckoning
    let mut estimate = setup.initial;
    let mut history: Vec<crate::control::CycleFeedback> = Vec::new();
    let mut chosen = Vec::new();
    for (ci, cyc) in setup.gait.cycles.iter().enumerate() {
        let cycle = ci + 1;
        let planned;
        let cyc = match ctl.as_mut() {
            Some((c, pipe, nominal)) => {
                let input = crate::control::ControlInput {
                    cycle,
                    planned: &cyc.tendons,
                    commanded: run.commanded(),
                    anchored: run.anchored(),
                    estimate,
                    history: &history,
                    model: nominal,
                    pipe: *pipe,
                    preload: None,
                };
                let target = c.targets(&input);
                chosen.push(crate::locomotion::record::ControlStep {
                    cycle,
                    first_sample: run.samples.len() - 1,
                    anchored: run.anchored(),
                    estimate,
                    planned: cyc.tendons.clone(),
                    target: target.clone(),
                });
                planned = crate::locomotion::gait::Cycle {
                    tendons: target,
                    samples: cyc.samples,
                };
                &planned
            }
            None => cyc,
        };
        let first = run.samples.len() - 1;
        let Some(end) = run.cycle(setup, &layout, &mut ev, cycle, cyc)? else {
            continue;
        };
        if let Some((_, _, nominal)) = ctl.as_ref() {
            let free = match run.anchored() {
                crate::locomotion::gait::End::Bottom => layout.top(),
                crate::locomotion::gait::End::Top => 0,
            };
            history.push(crate::control::CycleFeedback {
                samples: run.samples.len() - 1 - first,
                halted: end.halt_link.is_some(),
                reached: end.halt_link == Some(free),
                anchored: run.anchored(),
                param: end.a_end,
                halt_body: end.halt_link,
            });
            estimate = crate::control::rebase(nominal, &estimate, run.anchored(), &end.u_end);
        }
        run.switch(setup.gait.profile, cycle, end);
        progress(cycle, total);
    }
    Ok(Run {
        layout,
        samples: run.samples,
        events: run.events,
        cycles: run.cycles,
        evaluations: ev.evaluations,
        dynamics: None,
        control: chosen,
    })
}
