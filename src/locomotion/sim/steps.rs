//! The steps of the co-simulation loop (see the [module doc](super)): evaluating a
//! configuration, the halting rule of a cycle, advancing one sample, bisecting to the first
//! touching configuration, recording a sample and switching the anchored end, on the run's
//! mutable state ([`RunState`]; the [`Setup`] stays constant).

use nalgebra::Isometry3;

use crate::config::model::RobotModel;
use crate::contact::{Capsule, ContactError, ContactModel, LinkContact};
use crate::kinematics::Tendons;
use crate::locomotion::body::BodyLayout;
use crate::locomotion::gait::{self, Bodies, Cycle, End, Gait, Profile};

use super::actuator::ActuatorState;
use super::{CycleOutcome, Event, EventKind, Rule, Sample, Setup, steer_target};

/// Depth (m) a disarmed body must sink past its limit to halt a cycle: far
/// below any physical depth, far above the rounding of a body that does not
/// move (a body rigid with the anchored disk re-evaluates to within 1e-17 m
/// of its depth, and without this margin halted every cycle at its start).
const DEPTH_EPS: f64 = 1e-9;

/// One contact evaluation: the shape of a configuration, the contact
/// model's verdict on each body, and the true tendon lengths that made it.
pub(super) struct Eval {
    shape: gait::Shape,
    contacts: Vec<LinkContact>,
    truth: Vec<Tendons>,
}

/// Evaluates configurations: commanded tendon lengths, through the
/// actuator error, to the shape and its contacts; counts the evaluations.
pub(super) struct Evaluator<'a> {
    model: &'a RobotModel,
    profile: Profile,
    contact: &'a mut dyn ContactModel,
    caps: Vec<Capsule>,
    /// The true lengths of the configuration being evaluated.
    truth: Vec<Tendons>,
    /// Contact evaluations so far (samples + bisection steps).
    pub(super) evaluations: usize,
}

impl<'a> Evaluator<'a> {
    /// An evaluator of `model`'s configurations against `contact`, for
    /// `bodies` bodies.
    pub(super) fn new(
        model: &'a RobotModel,
        profile: Profile,
        contact: &'a mut dyn ContactModel,
        bodies: usize,
    ) -> Self {
        Self {
            model,
            profile,
            contact,
            caps: Vec::with_capacity(bodies),
            truth: Vec::with_capacity(model.sections.len()),
            evaluations: 0,
        }
    }

    fn eval(
        &mut self,
        anchored: End,
        anchor: &Isometry3<f64>,
        u: &[Tendons],
        act: Option<&ActuatorState>,
    ) -> Result<Eval, ContactError> {
        match act {
            Some(a) => a.apply(self.model, u, &mut self.truth),
            None => {
                self.truth.clear();
                self.truth.extend_from_slice(u);
            }
        }
        let shape = gait::shape(
            self.model,
            self.profile,
            anchored,
            anchor,
            &self.truth,
            &mut self.caps,
        );
        let mut contacts = Vec::with_capacity(self.caps.len());
        self.contact.evaluate(&self.caps, &mut contacts)?;
        self.evaluations += 1;
        Ok(Eval {
            shape,
            contacts,
            truth: self.truth.clone(),
        })
    }
}

/// Which new contacts halt the current cycle (see the module doc).
struct Halting {
    rule: Rule,
    /// The free end disk's body.
    free: usize,
    /// Bodies that halt the cycle at their first contact.
    armed: Vec<bool>,
    /// Each body's penetration at the start of the cycle (m).
    start_pen: Vec<f64>,
}

impl Halting {
    /// The halting state of a cycle that starts at `start` with body `free`
    /// free: bodies already within `rearm` of the wall are disarmed.
    fn new(rule: Rule, free: usize, start: &[LinkContact]) -> Self {
        let armed: Vec<bool> = start.iter().map(|c| c.clearance > rule.rearm).collect();
        let start_pen: Vec<f64> = start.iter().map(|c| c.penetration).collect();
        Self {
            rule,
            free,
            armed,
            start_pen,
        }
    }

    fn may_halt(&self, b: usize) -> bool {
        match self.rule.bodies {
            Bodies::Tip => b == self.free,
            Bodies::Whole => true,
        }
    }

    /// The body whose new contact halts the cycle at `e` (the one with the
    /// smallest clearance), if any.
    fn trigger(&self, contacts: &[LinkContact]) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (b, c) in contacts.iter().enumerate() {
            if !self.may_halt(b) || !c.in_contact {
                continue;
            }
            // a disarmed body may sink by `tolerance` below min(its starting
            // depth, `tolerance`): depths never ratchet past 2·tolerance (but
            // for the bisection's overshoot, a few nm: a body that starts
            // there and does not sink deeper does not halt)
            let cap = self.start_pen[b].min(self.rule.tolerance) + self.rule.tolerance;
            let limit = cap.max(self.start_pen[b]) + DEPTH_EPS;
            let new = self.armed[b] || c.penetration > limit;
            if new && best.is_none_or(|(_, cl)| c.clearance < cl) {
                best = Some((b, c.clearance));
            }
        }
        best.map(|(b, _)| b)
    }
}

/// One sample of a cycle: its evaluation, the interpolation parameter it
/// reached, and the body that halts the cycle there.
struct Step {
    e: Eval,
    a: f64,
    hit: Option<usize>,
}

/// How a cycle ended: its last evaluation, parameter and commanded lengths,
/// and the body that halted it.
pub(super) struct CycleEnd {
    e: Eval,
    pub(super) a_end: f64,
    pub(super) u_end: Vec<Tendons>,
    pub(super) halt_link: Option<usize>,
}

/// The mutable state of a run (what [`Setup`] leaves constant).
pub(super) struct RunState {
    act: Option<ActuatorState>,
    anchored: End,
    anchor: Isometry3<f64>,
    /// Commanded tendon lengths at the start of the cycle.
    current: Vec<Tendons>,
    /// The evaluation at the start of the cycle.
    start: Eval,
    /// Which bodies touched at the last recorded sample.
    prev_contact: Vec<bool>,
    /// Commanded lengths of the configuration being evaluated.
    lengths: Vec<Tendons>,
    pub(super) samples: Vec<Sample>,
    pub(super) events: Vec<Event>,
    pub(super) cycles: Vec<CycleOutcome>,
}

impl RunState {
    /// The initial state: bottom anchored at the initial pose, sample 0
    /// recorded, a contact event for every body that touches already.
    pub(super) fn start(setup: &Setup<'_>, ev: &mut Evaluator<'_>) -> Result<Self, ContactError> {
        let model = setup.model;
        let act = setup
            .actuator
            .map(|a| ActuatorState::new(a, model.sections.len()));
        let anchored = End::Bottom;
        let anchor = setup.initial;
        let current = setup.initial_tendons.clone();
        let mut samples = Vec::new();
        let mut events = Vec::new();

        let e0 = ev.eval(anchored, &anchor, &current, act.as_ref())?;
        let prev_contact: Vec<bool> = e0.contacts.iter().map(|c| c.in_contact).collect();
        for (b, c) in prev_contact.iter().enumerate() {
            if *c {
                events.push(Event {
                    sample: 0,
                    cycle: 0,
                    kind: EventKind::ContactStart,
                    link: Some(b),
                    detail: "at start".into(),
                });
            }
        }
        samples.push(record(0, 0.0, 0, 0.0, anchored, &current, &e0, false));
        Ok(Self {
            act,
            anchored,
            anchor,
            current,
            start: e0,
            prev_contact,
            lengths: Vec::with_capacity(model.sections.len()),
            samples,
            events,
            cycles: Vec::new(),
        })
    }

    /// Runs cycle `cycle` (`cyc`) sample by sample until a new contact halts
    /// it or it completes; `None` if it has no sample.
    pub(super) fn cycle(
        &mut self,
        setup: &Setup<'_>,
        layout: &BodyLayout,
        ev: &mut Evaluator<'_>,
        cycle: usize,
        cyc: &Cycle,
    ) -> Result<Option<CycleEnd>, ContactError> {
        let gait = setup.gait;
        let free = match self.anchored {
            End::Bottom => layout.top(),
            End::Top => 0,
        };
        // for the paper profile the cycle restarts from zero lengths: its
        // start configuration is its own a = 0 sample
        if gait.profile == Profile::Paper {
            gait.lengths(&self.current, &cyc.tendons, 0.0, &mut self.lengths);
            self.start = ev.eval(
                self.anchored,
                &self.anchor,
                &self.lengths,
                self.act.as_ref(),
            )?;
        }
        let mut halting = Halting::new(setup.rule, free, &self.start.contacts);
        let target = match setup.steer {
            Some((pipe, nominal)) if gait.profile == Profile::Exact => {
                steer_target(nominal, pipe, self.anchored, &self.anchor, &cyc.tendons)
            }
            _ => cyc.tendons.clone(),
        };
        let mut prev_a = 0.0;
        let mut last: Option<(Eval, f64, Vec<Tendons>)> = None;
        let mut halt_link = None;
        for a in gait.params(cyc.samples) {
            let step = self.sample(setup, ev, &halting, &target, prev_a, a)?;
            self.record_step(setup, &mut halting, cycle, &step);
            prev_a = step.a;
            last = Some((step.e, step.a, self.lengths.clone()));
            if let Some(b) = step.hit {
                halt_link = Some(b);
                break;
            }
        }
        Ok(last.map(|(e, a_end, u_end)| CycleEnd {
            e,
            a_end,
            u_end,
            halt_link,
        }))
    }

    /// Advances to the sample at parameter `a` (the previous one at
    /// `prev_a`): draws its actuator error and evaluates it; with `refine`, a
    /// halting sample is bisected back to the first touching configuration.
    fn sample(
        &mut self,
        setup: &Setup<'_>,
        ev: &mut Evaluator<'_>,
        halting: &Halting,
        target: &[Tendons],
        prev_a: f64,
        a: f64,
    ) -> Result<Step, ContactError> {
        let gait = setup.gait;
        if let Some(s) = self.act.as_mut() {
            s.advance(gait.sample_period);
        }
        gait.lengths(&self.current, target, a, &mut self.lengths);
        let e = ev.eval(
            self.anchored,
            &self.anchor,
            &self.lengths,
            self.act.as_ref(),
        )?;
        let hit = halting.trigger(&e.contacts);
        if hit.is_some() && setup.rule.refine && a > prev_a {
            let (best, hi) = self.bisect(gait, ev, halting, target, (prev_a, a))?;
            return Ok(match best {
                Some((em, b)) => Step {
                    e: em,
                    a: hi,
                    hit: Some(b),
                },
                None => Step { e, a: hi, hit },
            });
        }
        Ok(Step { e, a, hit })
    }

    /// Bisects the interpolation parameter between a free sample at `a0`
    /// and a touching one at `a1` to the first touching configuration (to
    /// 1e-7), blending the actuator error between the two samples. Returns
    /// the last touching evaluation found and its body, if any, and the
    /// parameter reached, at which it leaves the blend and the commanded
    /// lengths.
    fn bisect(
        &mut self,
        gait: &Gait,
        ev: &mut Evaluator<'_>,
        halting: &Halting,
        target: &[Tendons],
        (a0, a1): (f64, f64),
    ) -> Result<(Option<(Eval, usize)>, f64), ContactError> {
        let (mut lo, mut hi) = (a0, a1);
        let mut best = None;
        while hi - lo > 1e-7 {
            let mid = 0.5 * (lo + hi);
            if let Some(s) = self.act.as_mut() {
                s.blend = (mid - a0) / (a1 - a0);
            }
            gait.lengths(&self.current, target, mid, &mut self.lengths);
            let em = ev.eval(
                self.anchored,
                &self.anchor,
                &self.lengths,
                self.act.as_ref(),
            )?;
            if let Some(b) = halting.trigger(&em.contacts) {
                hi = mid;
                best = Some((em, b));
            } else {
                lo = mid;
            }
        }
        if let Some(s) = self.act.as_mut() {
            s.blend = (hi - a0) / (a1 - a0);
        }
        gait.lengths(&self.current, target, hi, &mut self.lengths);
        Ok((best, hi))
    }

    /// Records a sample of cycle `cycle`: contact start / end events (a body
    /// that clears the wall by more than `rearm` is armed again), the sample,
    /// and the halt event if it halts the cycle.
    fn record_step(&mut self, setup: &Setup<'_>, halting: &mut Halting, cycle: usize, step: &Step) {
        let index = self.samples.len();
        let time = index as f64 * setup.gait.sample_period;
        for (b, c) in step.e.contacts.iter().enumerate() {
            if c.in_contact != self.prev_contact[b] {
                self.events.push(Event {
                    sample: index,
                    cycle,
                    kind: if c.in_contact {
                        EventKind::ContactStart
                    } else {
                        EventKind::ContactEnd
                    },
                    link: Some(b),
                    detail: String::new(),
                });
                self.prev_contact[b] = c.in_contact;
            }
            if c.clearance > setup.rule.rearm {
                halting.armed[b] = true;
            }
        }
        self.samples.push(record(
            index,
            time,
            cycle,
            step.a,
            self.anchored,
            &self.lengths,
            &step.e,
            step.hit.is_some(),
        ));
        if let Some(b) = step.hit {
            self.events.push(Event {
                sample: index,
                cycle,
                kind: EventKind::Halt,
                link: Some(b),
                detail: format!(
                    "new contact while the {} end is free",
                    self.anchored.other().name()
                ),
            });
        }
    }

    /// Switches at the end of a cycle: the free disk anchors where it is
    /// (position only for the paper profile), the other is released, and the
    /// next cycle starts from this configuration (now with the other end
    /// anchored: same shape, so the same contacts).
    /// The lengths commanded now.
    pub(super) fn commanded(&self) -> &[Tendons] {
        &self.current
    }

    /// The anchored end.
    pub(super) fn anchored(&self) -> End {
        self.anchored
    }

    pub(super) fn switch(&mut self, profile: Profile, cycle: usize, end: CycleEnd) {
        let CycleEnd {
            e,
            a_end,
            u_end,
            halt_link,
        } = end;
        let free_pose = match self.anchored {
            End::Bottom => e.shape.top,
            End::Top => e.shape.bottom,
        };
        let new_anchor = match profile {
            Profile::Exact => free_pose,
            Profile::Paper => Isometry3::translation(
                free_pose.translation.x,
                free_pose.translation.y,
                free_pose.translation.z,
            ),
        };
        let index = self.samples.len() - 1;
        self.events.push(Event {
            sample: index,
            cycle,
            kind: EventKind::Switch,
            link: None,
            detail: format!(
                "{} → {}",
                self.anchored.name(),
                self.anchored.other().name()
            ),
        });
        self.cycles.push(CycleOutcome {
            cycle,
            anchored: self.anchored,
            halted: halt_link.is_some(),
            halt_link,
            last_sample: index,
            param: a_end,
            new_anchor,
        });
        self.anchored = self.anchored.other();
        self.anchor = new_anchor;
        self.current = u_end;
        self.start = e;
    }
}

#[allow(clippy::too_many_arguments)]
fn record(
    index: usize,
    time: f64,
    cycle: usize,
    param: f64,
    anchored: End,
    commanded: &[Tendons],
    e: &Eval,
    halted: bool,
) -> Sample {
    let clearances: Vec<f64> = e.contacts.iter().map(|c| c.clearance).collect();
    let penetration = e.contacts.iter().map(|c| c.penetration).fold(0.0, f64::max);
    let min_clearance = clearances
        .iter()
        .enumerate()
        .fold(
            (f64::INFINITY, 0),
            |acc, (i, c)| if *c < acc.0 { (*c, i) } else { acc },
        );
    Sample {
        index,
        time,
        cycle,
        param,
        anchored,
        tendons: e.truth.clone(),
        commanded: commanded.to_vec(),
        bottom: e.shape.bottom,
        top: e.shape.top,
        clearances,
        penetration,
        min_clearance,
        contact: e.contacts.iter().any(|c| c.in_contact),
        halted,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact(depth: f64) -> LinkContact {
        LinkContact {
            clearance: -depth,
            in_contact: true,
            penetration: depth,
        }
    }

    fn rule() -> Rule {
        Rule {
            bodies: Bodies::Whole,
            refine: true,
            tolerance: 4e-5,
            rearm: 5e-5,
        }
    }

    /// A disarmed body halts only when it sinks `tolerance` past
    /// min(its starting depth, `tolerance`).
    #[test]
    fn a_disarmed_body_halts_when_it_sinks_past_its_limit() {
        let h = Halting::new(rule(), 1, &[contact(1e-5), contact(0.0)]);
        assert_eq!(h.trigger(&[contact(4.9e-5), contact(0.0)]), None);
        assert_eq!(h.trigger(&[contact(5.1e-5), contact(0.0)]), Some(0));
        // a body that starts at the cap (2·tolerance) may not sink further
        let h = Halting::new(rule(), 1, &[contact(8e-5), contact(0.0)]);
        assert_eq!(h.trigger(&[contact(8.1e-5), contact(0.0)]), Some(0));
    }

    /// The bisection leaves a halted body a few nm past the cap. In the
    /// next cycle it starts there; if it does not move (it is rigid with the
    /// anchored disk) it must not halt the cycle again, or the anchor flips
    /// every sample with no stroke (seen in a noisy elbow: 31 of 40 cycles).
    #[test]
    fn a_body_past_the_cap_that_does_not_sink_does_not_halt() {
        let past = 8e-5 + 3e-9;
        let away = LinkContact {
            clearance: 1e-3,
            in_contact: false,
            penetration: 0.0,
        };
        let h = Halting::new(rule(), 1, &[contact(past), away]);
        // the same depth, up to rounding
        assert_eq!(h.trigger(&[contact(past + 1e-17), away]), None);
        // sinking deeper still halts
        assert_eq!(h.trigger(&[contact(past + 1e-7), away]), Some(0));
        // an armed body halts at its first contact
        assert_eq!(h.trigger(&[contact(past), contact(1e-12)]), Some(1));
    }
}
