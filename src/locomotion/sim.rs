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

use nalgebra::{Isometry3, Point3, Vector3};

use crate::config::model::RobotModel;
use crate::contact::{Capsule, ContactError, ContactModel, LinkContact};
use crate::kinematics::Tendons;
use crate::locomotion::body::BodyLayout;
use crate::locomotion::gait::{self, Bodies, End, Gait, Profile};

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

/// Actuator error of the truth: per-sample white noise plus a random walk
/// on every tendon length, `u_true = clamp(u_cmd + n_k + w_k)` with
/// `n_k ~ N(0, σ²)` and `w_k = w_{k−1} + N(0, σ_w² Δt)`, clamped to the
/// section's tendon range. Drawn from a ChaCha8 stream seeded by the scene
/// seed, one draw per recorded sample (bisection steps reuse the draw of the
/// sample they refine), so results are reproducible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// White-noise σ per sample (m).
    pub noise: f64,
    /// Random-walk σ per √s (m/√s).
    pub walk: f64,
    /// Seed.
    pub seed: u64,
}

struct ActuatorState {
    spec: Actuator,
    rng: rand_chacha::ChaCha8Rng,
    walk: Vec<Tendons>,
    previous: Vec<Tendons>,
    current: Vec<Tendons>,
    /// Blend between `previous` (0) and `current` (1): bisection steps
    /// between two samples interpolate the error, so the truth moves
    /// continuously and the refined halt touches exactly.
    blend: f64,
}

impl ActuatorState {
    fn new(spec: Actuator, sections: usize) -> Self {
        use rand::SeedableRng;
        // stream 1 of the scene seed is the actuator's
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(spec.seed);
        rng.set_stream(1);
        Self {
            spec,
            rng,
            walk: vec![[0.0; 3]; sections],
            previous: vec![[0.0; 3]; sections],
            current: vec![[0.0; 3]; sections],
            blend: 1.0,
        }
    }

    /// Draw the error of the next recorded sample.
    fn advance(&mut self, dt: f64) {
        use rand_distr::{Distribution, StandardNormal};
        let sw = self.spec.walk * dt.sqrt();
        // the error the robot actually had at the last recorded sample
        // (blended if that sample was a refined halt)
        let f = self.blend;
        for (p, c) in self.previous.iter_mut().zip(self.current.iter_mut()) {
            for i in 0..3 {
                p[i] += f * (c[i] - p[i]);
            }
            c.copy_from_slice(p);
        }
        self.blend = 1.0;
        for (w, c) in self.walk.iter_mut().zip(self.current.iter_mut()) {
            for i in 0..3 {
                let a: f64 = StandardNormal.sample(&mut self.rng);
                let b: f64 = StandardNormal.sample(&mut self.rng);
                w[i] += sw * a;
                c[i] = w[i] + self.spec.noise * b;
            }
        }
    }

    /// Apply the current error to commanded lengths.
    fn apply(&self, model: &RobotModel, cmd: &[Tendons], out: &mut Vec<Tendons>) {
        out.clear();
        let f = self.blend;
        out.extend(
            cmd.iter()
                .zip(self.current.iter().zip(&self.previous))
                .zip(&model.sections)
                .map(|((u, (c, p)), s)| {
                    let [lo, hi] = s.tendon_range;
                    let e = |i: usize| p[i] + f * (c[i] - p[i]);
                    [
                        (u[0] + e(0)).clamp(lo, hi),
                        (u[1] + e(1)).clamp(lo, hi),
                        (u[2] + e(2)).clamp(lo, hi),
                    ]
                }),
        );
    }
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
    /// Origin and unit axis that define "height".
    pub height_origin: Point3<f64>,
    /// Unit axis of "height" (the pipe's axis at its start).
    pub height_axis: Vector3<f64>,
}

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
}

impl Run {
    /// Height of a point along the setup's axis.
    pub fn height(setup: &Setup<'_>, p: &Isometry3<f64>) -> f64 {
        (Point3::from(p.translation.vector) - setup.height_origin).dot(&setup.height_axis)
    }
}

struct Eval {
    shape: gait::Shape,
    contacts: Vec<LinkContact>,
    truth: Vec<Tendons>,
}

/// Run the gait against a contact model. `progress(done, total)` is called
/// once per cycle.
pub fn simulate(
    setup: &Setup<'_>,
    contact: &mut dyn ContactModel,
    mut progress: impl FnMut(usize, usize),
) -> Result<Run, ContactError> {
    let model = setup.model;
    let gait = setup.gait;
    let layout = BodyLayout::new(model);
    let mut caps: Vec<Capsule> = Vec::with_capacity(layout.len());
    let mut lengths: Vec<Tendons> = Vec::with_capacity(model.sections.len());
    let mut evaluations = 0usize;

    let mut act = setup
        .actuator
        .map(|a| ActuatorState::new(a, model.sections.len()));
    let mut truth: Vec<Tendons> = Vec::with_capacity(model.sections.len());
    let mut eval = |anchored: End,
                    anchor: &Isometry3<f64>,
                    u: &[Tendons],
                    act: &Option<ActuatorState>,
                    caps: &mut Vec<Capsule>|
     -> Result<Eval, ContactError> {
        match act {
            Some(a) => a.apply(model, u, &mut truth),
            None => {
                truth.clear();
                truth.extend_from_slice(u);
            }
        }
        let shape = gait::shape(model, gait.profile, anchored, anchor, &truth, caps);
        let mut contacts = Vec::with_capacity(caps.len());
        contact.evaluate(caps, &mut contacts)?;
        evaluations += 1;
        Ok(Eval {
            shape,
            contacts,
            truth: truth.clone(),
        })
    };

    let mut anchored = End::Bottom;
    let mut anchor = setup.initial;
    let mut current = setup.initial_tendons.clone();
    let mut samples = Vec::new();
    let mut events = Vec::new();
    let mut cycles = Vec::new();
    let dt = gait.sample_period;

    let e0 = eval(anchored, &anchor, &current, &act, &mut caps)?;
    let mut prev_contact: Vec<bool> = e0.contacts.iter().map(|c| c.in_contact).collect();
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
    let mut start = e0;

    let total = gait.cycles.len();
    for (ci, cyc) in gait.cycles.iter().enumerate() {
        let cycle = ci + 1;
        let free = match anchored {
            End::Bottom => layout.top(),
            End::Top => 0,
        };
        // for the paper profile the cycle restarts from zero lengths: its
        // start configuration is its own a = 0 sample
        if gait.profile == Profile::Paper {
            gait.lengths(&current, &cyc.tendons, 0.0, &mut lengths);
            start = eval(anchored, &anchor, &lengths, &act, &mut caps)?;
        }
        let mut armed: Vec<bool> = start
            .contacts
            .iter()
            .map(|c| c.clearance > setup.rule.rearm)
            .collect();
        let start_pen: Vec<f64> = start.contacts.iter().map(|c| c.penetration).collect();
        let may_halt = |b: usize| match setup.rule.bodies {
            Bodies::Tip => b == free,
            Bodies::Whole => true,
        };
        let trigger = |e: &Eval, armed: &[bool]| -> Option<usize> {
            let mut best: Option<(usize, f64)> = None;
            for (b, c) in e.contacts.iter().enumerate() {
                if !may_halt(b) || !c.in_contact {
                    continue;
                }
                // a disarmed body may sink by `tolerance` below min(its starting
                // depth, `tolerance`): depths never ratchet past 2·tolerance
                let limit = start_pen[b].min(setup.rule.tolerance) + setup.rule.tolerance;
                let new = armed[b] || c.penetration > limit;
                if new && best.is_none_or(|(_, cl)| c.clearance < cl) {
                    best = Some((b, c.clearance));
                }
            }
            best.map(|(b, _)| b)
        };
        let target = match setup.steer {
            Some((pipe, nominal)) if gait.profile == Profile::Exact => {
                steer_target(nominal, pipe, anchored, &anchor, &cyc.tendons)
            }
            _ => cyc.tendons.clone(),
        };
        let params = gait.params(cyc.samples);
        let mut prev_a = 0.0;
        let mut last: Option<(Eval, f64, Vec<Tendons>)> = None;
        let mut halt_link = None;
        for &a in &params {
            if let Some(s) = act.as_mut() {
                s.advance(dt);
            }
            gait.lengths(&current, &target, a, &mut lengths);
            let mut e = eval(anchored, &anchor, &lengths, &act, &mut caps)?;
            let mut a_used = a;
            let mut hit = trigger(&e, &armed);
            if hit.is_some() && setup.rule.refine && a > prev_a {
                let (mut lo, mut hi) = (prev_a, a);
                let mut best = None;
                let (a0, a1) = (lo, hi);
                while hi - lo > 1e-7 {
                    let mid = 0.5 * (lo + hi);
                    if let Some(s) = act.as_mut() {
                        s.blend = (mid - a0) / (a1 - a0);
                    }
                    gait.lengths(&current, &target, mid, &mut lengths);
                    let em = eval(anchored, &anchor, &lengths, &act, &mut caps)?;
                    if let Some(b) = trigger(&em, &armed) {
                        hi = mid;
                        best = Some((em, b));
                    } else {
                        lo = mid;
                    }
                }
                if let Some((em, b)) = best {
                    e = em;
                    hit = Some(b);
                }
                a_used = hi;
                if let Some(s) = act.as_mut() {
                    s.blend = (hi - a0) / (a1 - a0);
                }
                gait.lengths(&current, &target, a_used, &mut lengths);
            }
            let index = samples.len();
            let time = index as f64 * dt;
            for (b, c) in e.contacts.iter().enumerate() {
                if c.in_contact != prev_contact[b] {
                    events.push(Event {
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
                    prev_contact[b] = c.in_contact;
                }
                if c.clearance > setup.rule.rearm {
                    armed[b] = true;
                }
            }
            samples.push(record(
                index,
                time,
                cycle,
                a_used,
                anchored,
                &lengths,
                &e,
                hit.is_some(),
            ));
            prev_a = a_used;
            let done = hit.is_some();
            last = Some((e, a_used, lengths.clone()));
            if let Some(b) = hit {
                halt_link = Some(b);
                events.push(Event {
                    sample: index,
                    cycle,
                    kind: EventKind::Halt,
                    link: Some(b),
                    detail: format!(
                        "new contact while the {} end is free",
                        anchored.other().name()
                    ),
                });
            }
            if done {
                break;
            }
        }
        let Some((e, a_end, u_end)) = last else {
            continue;
        };
        // switch: the free disk anchors where it is
        let free_pose = match anchored {
            End::Bottom => e.shape.top,
            End::Top => e.shape.bottom,
        };
        let new_anchor = match gait.profile {
            Profile::Exact => free_pose,
            Profile::Paper => Isometry3::translation(
                free_pose.translation.x,
                free_pose.translation.y,
                free_pose.translation.z,
            ),
        };
        let index = samples.len() - 1;
        events.push(Event {
            sample: index,
            cycle,
            kind: EventKind::Switch,
            link: None,
            detail: format!("{} → {}", anchored.name(), anchored.other().name()),
        });
        cycles.push(CycleOutcome {
            cycle,
            anchored,
            halted: halt_link.is_some(),
            halt_link,
            last_sample: index,
            param: a_end,
            new_anchor,
        });
        anchored = anchored.other();
        anchor = new_anchor;
        current = u_end;
        // the next cycle starts from this configuration (now with the other
        // end anchored: same shape, so the same contacts)
        start = e;
        progress(cycle, total);
    }
    Ok(Run {
        layout,
        samples,
        events,
        cycles,
        evaluations,
    })
}

/// Steer a cycle's target along a known pipe centreline (`gait.steer =
/// "centreline"`): for each section k of the target shape (placed from the
/// current anchor with the nominal model), add the bending vector
/// `ω_bias = s_k (κ·x̂_k, κ·ŷ_k)`, where κ is the centreline's curvature
/// vector at the point closest to the section's mid-arc and `x̂_k, ŷ_k` are
/// the section base frame's axes; i.e. each section takes the pipe's local
/// curvature on top of the gait's own bending. Tendon changes are
/// `δlᵢ = −r(ωx cos σᵢ + ωy sin σᵢ)`, clamped to the range. Two fixed-point
/// passes. A straight pipe leaves the targets unchanged.
pub fn steer_target(
    model: &RobotModel,
    pipe: &crate::geometry::pipe::Pipe,
    anchored: End,
    anchor: &Isometry3<f64>,
    target: &[Tendons],
) -> Vec<Tendons> {
    use crate::kinematics::{self, Arc, TENDON_ANGLES};
    let mut out = target.to_vec();
    for _ in 0..2 {
        let base = match anchored {
            End::Bottom => *anchor,
            End::Top => match kinematics::tip(&model.sections, &out) {
                Ok(t) => anchor * t.inverse(),
                Err(_) => return target.to_vec(),
            },
        };
        let Ok(chain) = kinematics::forward(&model.sections, &out, &base) else {
            return target.to_vec();
        };
        let mut next = target.to_vec();
        for (k, (sec, pose)) in model.sections.iter().zip(&chain.sections).enumerate() {
            let mid = chain.arc_pose(k, 0.5).translation.vector;
            let c = pipe.closest(&Point3::from(mid));
            let kv = pipe.centreline.curvature_at(c.axial);
            let local = pose.base.rotation.inverse() * kv;
            let s = Arc::from_tendons(&target[k], sec.tendon_radius).s * sec.length_scale;
            let (wx, wy) = (s * local.x, s * local.y);
            let [lo, hi] = sec.tendon_range;
            for (i, l) in next[k].iter_mut().enumerate() {
                let (sn, cs) = TENDON_ANGLES[i].sin_cos();
                *l = (*l - sec.tendon_radius * (wx * cs + wy * sn)).clamp(lo, hi);
            }
        }
        out = next;
    }
    out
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
