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
//! Two laws: [`Retreat`] (`[control] law = "retreat"`: steering from the
//! estimate, and a smaller bend after a stall) and [`Reach`] (`law =
//! "reach"`: adaptive bend gains that bring the free disk to the wall, or
//! in the dynamic model to its preload, whatever the calibration, and a
//! lift-off after a stall). Both run in the kinematic loop
//! ([`crate::locomotion::sim`]) and the dynamic one
//! ([`crate::locomotion::dynamic`]).

use nalgebra::{Isometry3, Vector3};

use crate::config::model::RobotModel;
use crate::geometry::pipe::Pipe;
use crate::kinematics::{self, Tendons};
use crate::locomotion::gait::End;
use crate::locomotion::sim::steer::steer_target;

/// What a cycle told the robot (its contact events).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleFeedback {
    /// Gait samples the cycle took.
    pub samples: usize,
    /// A new contact halted it.
    pub halted: bool,
    /// The free end disk's contact halted it (the free disk reached the
    /// wall).
    pub reached: bool,
    /// The end that was anchored during the cycle.
    pub anchored: End,
    /// How far through its stroke the cycle ended (the interpolation
    /// parameter, 0–1; 1 for a completed cycle).
    pub param: f64,
    /// The body whose contact halted it (body order of
    /// [`crate::locomotion::body`]), if the loop reports one.
    pub halt_body: Option<usize>,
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
    /// The preload at which the free end anchors (N) in the dynamic model
    /// (`contact.anchor_force`); `None` in the kinematic models, where it
    /// anchors at its first touch and every cycle switches the anchor.
    pub preload: Option<f64>,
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
    /// [`Reach::step`].
    pub reach_step: f64,
    /// [`Reach::max_gain`].
    pub max_gain: f64,
    /// [`Reach::aim`].
    pub aim: f64,
    /// [`Reach::lift`].
    pub lift: f64,
    /// Steer along the pipe map from the estimate.
    pub steer: bool,
}

/// The laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// [`Retreat`].
    Retreat,
    /// [`Reach`].
    Reach,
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
            Law::Reach => Box::new(Reach::new(
                Retreat {
                    retreat: self.retreat,
                    stall_samples: self.stall_samples,
                    steer: self.steer,
                },
                self.reach_step,
                self.max_gain,
                self.aim,
                self.lift,
            )),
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
        self.shaped(input, input.planned)
    }
}

impl Retreat {
    /// The retreat law applied to `planned` (in place of the open-loop
    /// targets).
    fn shaped(&self, input: &ControlInput<'_>, planned: &[Tendons]) -> Vec<Tendons> {
        let mut out = match (self.steer, input.pipe) {
            (true, Some(pipe)) => {
                steer_target(input.model, pipe, input.anchored, &input.estimate, planned)
            }
            _ => planned.to_vec(),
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

/// A section's bend as the spread of its tendon lengths, max − min (m).
pub fn bend(t: &Tendons) -> f64 {
    t[0].max(t[1]).max(t[2]) - t[0].min(t[1]).min(t[2])
}

/// Scales each section's bend by `gain` about its mean length (the mean,
/// the stroke, is kept).
fn scale_bend(targets: &[Tendons], gain: f64) -> Vec<Tendons> {
    targets
        .iter()
        .map(|t| {
            let mean = (t[0] + t[1] + t[2]) / 3.0;
            t.map(|l| mean + (l - mean) * gain)
        })
        .collect()
}

/// Reach the wall at the end of the stroke, whatever the calibration:
/// [`Retreat`] on bend gains that adapt to the unknown robot.
///
/// In the kinematic contact models a cycle halts at the first touch, so the
/// free disk anchors where it touches: its clearance target is zero, and
/// what matters is *when* in the stroke it gets there. Too little bend (the
/// truth bends less than the model, or the estimate steered it short) and
/// the cycle completes with the disk in mid-air, where it anchors anyway;
/// too much and it touches early and cuts the stroke (the axial extension
/// or contraction) short. The law keeps one gain `g` per distinct planned
/// target (start 1) and, after each cycle with that target:
///
/// * completed without a touch: `g ← g·(1 + step)`;
/// * halted by the free disk at stroke fraction `a < aim`: `g ← g·a / aim`
///   (the lateral reach is about linear in the gain, so the next touch
///   comes near `aim`);
/// * halted by another body: `g` is kept (the bend is not what stopped it);
///
/// always within `[1 / max_gain, max_gain]`. A cycle's planned bend is
/// scaled by its `g` about each section's mean length (`scale_bend`),
/// then shaped by [`Retreat`] (steering from the estimate, halt recovery,
/// clamping to the tendon range).
///
/// **In the dynamic model** ([`ControlInput::preload`]) the free end anchors
/// when its wall force reaches `contact.anchor_force`, and a cycle that
/// does not anchor keeps its anchor (a stroke cycle, by design), so only an
/// *anchoring move* that fails counts: a cycle that bends the free end's
/// section further than it was bent at the cycle's start and ends without
/// anchoring raises its gain, until the bend presses the preload whatever
/// the stiffness or calibration of the truth. An early anchor is not
/// lowered (the anchoring bend cuts no stroke short), and the dynamic loop
/// reports no halting body, so it has no lift-off.
///
/// **Lift-off after a stall.** A stall (a halt within `stall_samples`)
/// means that the cycle's first motion pushed a body that rests at the wall
/// deeper into it: an end disk tilted into the wall, wedged there. Replaying
/// the gait repeats the stall every time that end is free. So after a stall
/// by body `b`, the next cycle with the same end free gets a lift: with the
/// nominal model placed at the estimated anchor, `p_b(u)` the position of
/// `b`, `J = ∂p_b/∂u` (central differences) and `n` the wall's inward
/// normal at `p_b` from the pipe map, the cycle's change `d = target − u`
/// moves `b` along `n` by `s = nᵀJd`; when `s < lift` the target gets
/// `(lift − s)·g/|g|²` with `g = Jᵀn`, the smallest change of the lengths
/// that makes the first-order lift `lift` (m). Then the targets are clamped
/// to the tendon range again.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach {
    /// The steering, halt recovery and clamping.
    pub retreat: Retreat,
    /// Relative gain increase after a cycle that did not reach (> 0).
    pub step: f64,
    /// Largest gain (≥ 1); the smallest is its inverse.
    pub max_gain: f64,
    /// The stroke fraction at which the free disk should touch (0–1).
    pub aim: f64,
    /// The lift (m) of a body that stalled a cycle, over the next cycle
    /// with its end free (0: no lift).
    pub lift: f64,
    /// The end that was free and the body that stalled its cycle.
    pending: Option<(End, usize)>,
    /// The gains, one per distinct planned target.
    pub gains: Vec<(Vec<Tendons>, f64)>,
    /// The planned target of the last cycle (its gain's key).
    last: Option<usize>,
    /// The last cycle bent its free end's section further (an anchoring
    /// move, for the dynamic model's rule).
    last_anchoring: bool,
}

impl Reach {
    /// A reach law with no history.
    pub fn new(retreat: Retreat, step: f64, max_gain: f64, aim: f64, lift: f64) -> Self {
        Self {
            retreat,
            step,
            max_gain,
            aim,
            lift,
            pending: None,
            gains: Vec::new(),
            last: None,
            last_anchoring: false,
        }
    }
}

impl Controller for Reach {
    fn name(&self) -> &'static str {
        "reach"
    }

    fn targets(&mut self, input: &ControlInput<'_>) -> Vec<Tendons> {
        if let (Some(k), Some(fb)) = (self.last, input.history.last()) {
            let g = &mut self.gains[k].1;
            let dynamic = input.preload.is_some();
            if !fb.halted && (!dynamic || self.last_anchoring) {
                *g *= 1.0 + self.step;
            } else if !dynamic && fb.reached && fb.param < self.aim {
                *g *= fb.param.max(1e-3) / self.aim;
            }
            *g = g.clamp(1.0 / self.max_gain, self.max_gain);
        }
        if let Some(fb) = input.history.last()
            && fb.halted
            && fb.samples <= self.retreat.stall_samples
            && let Some(b) = fb.halt_body
        {
            self.pending = Some((fb.anchored.other(), b));
        }
        let k = match self.gains.iter().position(|(p, _)| p == input.planned) {
            Some(k) => k,
            None => {
                self.gains.push((input.planned.to_vec(), 1.0));
                self.gains.len() - 1
            }
        };
        self.last = Some(k);
        let free_section = match input.anchored {
            End::Bottom => input.planned.len() - 1,
            End::Top => 0,
        };
        self.last_anchoring =
            bend(&input.planned[free_section]) > bend(&input.commanded[free_section]) + 1e-6;
        let planned = scale_bend(input.planned, self.gains[k].1);
        let mut out = self.retreat.shaped(input, &planned);
        if let (Some((free, b)), Some(pipe)) = (self.pending, input.pipe)
            && free == input.anchored.other()
            && self.lift > 0.0
        {
            self.pending = None;
            lift_body(input, pipe, b, self.lift, &mut out);
        }
        out
    }
}

/// The estimated world position of body `b` (its capsule's midpoint) for
/// lengths `u`, with the nominal model placed at the estimated anchor.
pub fn body_position(input: &ControlInput<'_>, u: &[Tendons], b: usize) -> Option<Vector3<f64>> {
    let sections = &input.model.sections;
    let base = match input.anchored {
        End::Bottom => input.estimate,
        End::Top => input.estimate * kinematics::tip(sections, u).ok()?.inverse(),
    };
    let chain = kinematics::forward(sections, u, &base).ok()?;
    let mut caps = Vec::new();
    crate::locomotion::body::capsules(input.model, &chain, &mut caps);
    let c = caps.get(b)?;
    Some((c.a.coords + c.b.coords) * 0.5)
}

/// Adds to `target` the smallest length change that lifts body `b` off the
/// wall by `lift` (m) to first order over the cycle ([`Reach`]), then
/// clamps to the tendon range.
pub fn lift_body(
    input: &ControlInput<'_>,
    pipe: &Pipe,
    b: usize,
    lift: f64,
    target: &mut [Tendons],
) {
    let u0 = input.commanded;
    let Some(p0) = body_position(input, u0, b) else {
        return;
    };
    let c = pipe.closest(&nalgebra::Point3::from(p0));
    let radial = c.point.coords - p0;
    let inward = radial - c.tangent * c.tangent.dot(&radial);
    if inward.norm() < 1e-9 {
        return;
    }
    let n = inward.normalize();
    // g = Jᵀn by central differences, one tendon at a time
    const H: f64 = 1e-6;
    let mut g = vec![[0.0; 3]; u0.len()];
    let mut u = u0.to_vec();
    for k in 0..u0.len() {
        for i in 0..3 {
            u[k][i] = u0[k][i] + H;
            let plus = body_position(input, &u, b);
            u[k][i] = u0[k][i] - H;
            let minus = body_position(input, &u, b);
            u[k][i] = u0[k][i];
            let (Some(plus), Some(minus)) = (plus, minus) else {
                return;
            };
            g[k][i] = n.dot(&(plus - minus)) / (2.0 * H);
        }
    }
    let dot = |x: &[Tendons], y: &[Tendons]| -> f64 {
        x.iter()
            .zip(y)
            .map(|(a, b)| a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
            .sum()
    };
    let d: Vec<Tendons> = target
        .iter()
        .zip(u0)
        .map(|(t, u)| [t[0] - u[0], t[1] - u[1], t[2] - u[2]])
        .collect();
    let s = dot(&g, &d);
    let gg = dot(&g, &g);
    if s >= lift || gg < 1e-12 {
        return;
    }
    let lambda = (lift - s) / gg;
    for ((t, gk), sec) in target.iter_mut().zip(&g).zip(&input.model.sections) {
        let [lo, hi] = sec.tendon_range;
        for i in 0..3 {
            t[i] = (t[i] + lambda * gk[i]).clamp(lo, hi);
        }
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
