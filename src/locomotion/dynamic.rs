//! The dynamic co-simulation loop (`contact.model = "dynamic"`): the gait
//! sets the joint springs' targets, rapier's dynamics decide where the body
//! goes ([`crate::contact::dynamic`]). No disk is fixed by decree.
//!
//! # The loop
//! 1. **Placement and settle.** A shape that presses the wall cannot be
//!    placed in the pipe undeformed. The body starts at the initial pose in
//!    the PCC shape of the initial lengths with every section's bend scaled
//!    by the largest `f ∈ [0, 1]` that clears the wall (bisection; each
//!    tendon at `mean + f (l − mean)`), at rest and without gravity. Over the
//!    first half of `settle` the bends ramp to the full initial shape (the
//!    wall pushes the body into place), over the second half gravity ramps
//!    from 0 to full; then the first sample is recorded. A shape that does
//!    not press the wall falls here already (the ramp stops once the centre
//!    of mass has dropped `fall_distance`).
//! 2. **Cycles.** Each cycle moves the commanded lengths toward its targets
//!    sample by sample (the same interpolation as the kinematic gait); within
//!    a sample, rapier steps at `dt` with the targets interpolated linearly
//!    step by step. The free end **anchors** when the wall's normal force on
//!    its end (the end disk and its section's links:
//!    [`PrbChain::end_bodies`]) reaches `anchor_force`: the cycle halts there
//!    (not at first touch) and the anchored end switches. A free end that
//!    already presses with `anchor_force` when its cycle starts (a released
//!    end still jammed) is disarmed until its force has dropped below
//!    `anchor_force` once. A cycle that ends
//!    without the free end anchoring keeps the anchored end (unlike the
//!    kinematic gait, which switches after every cycle): releasing the only
//!    end that holds would drop the robot. So a stride can take several
//!    cycles (extend, then bend the free end until it anchors).
//! 3. **Release.** After a switch (and at the start, for the top end), the
//!    end that was anchored is released: its section's bend relaxes toward
//!    straight (each tendon toward the section's mean length) over up to
//!    `release_samples` samples, until the wall's normal force on that end
//!    falls below `release_force`. Friction resists until it lifts. The next
//!    cycle bends it again toward its targets.
//! 4. **Fall.** The run ends with `fell` when the body's centre of mass has
//!    dropped more than `fall_distance` along the pipe axis below its
//!    highest point so far (an anchor that slides that far has been lost,
//!    whether it still presses or not), or when a body comes within
//!    [`PIPE_END_MARGIN`] of either end of the pipe. A fall is an outcome, not
//!    an error.
//!
//! # What is measured
//! Per sample and body: the wall's normal force, the friction force, the
//! slip speed and the contact state ([`BodyForce`]). Per anchored phase: the
//! anchored disk's displacement along the pipe axis (its slip).

use nalgebra::{Isometry3, Point3, Vector3};

use crate::config::model::RobotModel;
use crate::contact::dynamic::{
    BodyForce, DynamicError, DynamicOptions, DynamicWorld, JointTarget, PrbChain,
};
use crate::contact::physics::{Capsule, LinkContact, PhysicsContact, PhysicsError, PhysicsOptions};
use crate::geometry::pipe::{Pipe, TriMesh};
use crate::kinematics::Tendons;
use crate::locomotion::body::BodyLayout;
use crate::locomotion::gait::{End, Gait};
use crate::locomotion::record::{
    AnchorPhase, CycleOutcome, DynamicRecord, Event, EventKind, Run, Sample,
};

/// Everything the dynamic loop needs.
#[derive(Debug, Clone)]
pub struct DynamicSetup<'a> {
    /// The robot that moves (the truth model).
    pub model: &'a RobotModel,
    /// The gait (its profile must be exact).
    pub gait: &'a Gait,
    /// Initial pose of the bottom disk.
    pub initial: Isometry3<f64>,
    /// Initial tendon lengths.
    pub initial_tendons: Vec<Tendons>,
    /// The wall (`None`: free space).
    pub wall: Option<&'a TriMesh>,
    /// The pipe's centreline, for the axial coordinate (`None`: the height
    /// axis is used).
    pub pipe: Option<&'a Pipe>,
    /// Rapier settings.
    pub opts: DynamicOptions,
    /// Payload at the top disk (kg).
    pub payload: f64,
    /// Normal force at which the free end anchors (N).
    pub anchor_force: f64,
    /// Drop of the centre of mass without an anchor that counts as a fall (m).
    pub fall_distance: f64,
    /// Gravity ramp before the first sample (s).
    pub settle: f64,
    /// Largest number of release samples after a switch.
    pub release_samples: usize,
    /// Normal force on a released end below which it counts as lifted (N).
    pub release_force: f64,
    /// Origin of "height".
    pub height_origin: Point3<f64>,
    /// Unit axis of "height" (the pipe's axis at its start).
    pub height_axis: Vector3<f64>,
    /// Actuator error of the truth, if any: the joints are driven by the
    /// true lengths (commanded plus error), as in the kinematic loop.
    pub actuator: Option<crate::locomotion::sim::Actuator>,
    /// A closed-loop controller ([`crate::control`]): its spec, the pipe
    /// map and the nominal model it plans with. `None`: the open-loop gait.
    pub control: Option<(
        crate::control::ControlSpec,
        Option<&'a Pipe>,
        &'a RobotModel,
    )>,
}

/// A failure of the dynamic loop (bad settings reach here as errors of the
/// world; the scene validation catches them first).
#[derive(Debug, thiserror::Error)]
pub enum DynamicRunError {
    /// The rapier world.
    #[error(transparent)]
    World(#[from] DynamicError),
    /// The clearance query.
    #[error(transparent)]
    Clearance(#[from] PhysicsError),
}

/// How close to either end of the pipe a body may come before the run stops
/// as a fall (m).
pub const PIPE_END_MARGIN: f64 = 0.05;

/// The loop's state between samples.
struct State<'a> {
    setup: &'a DynamicSetup<'a>,
    world: DynamicWorld,
    clearance: Option<PhysicsContact>,
    targets: Vec<JointTarget>,
    next: Vec<JointTarget>,
    step_targets: Vec<JointTarget>,
    poses: Vec<Isometry3<f64>>,
    caps: Vec<Capsule>,
    contacts: Vec<LinkContact>,
    forces: Vec<BodyForce>,
    commanded: Vec<Tendons>,
    /// The true lengths of the commanded ones (through the actuator error).
    truth: Vec<Tendons>,
    act: Option<crate::locomotion::sim::actuator::ActuatorState>,
    anchored: End,
    run: Run,
    rec: DynamicRecord,
    prev_contact: Vec<bool>,
    best_height: f64,
    phase_start: (usize, f64),
    cycle: usize,
    param: f64,
}

fn lerp(a: &JointTarget, b: &JointTarget, f: f64) -> JointTarget {
    JointTarget {
        rotation: a.rotation + (b.rotation - a.rotation) * f,
        axial: a.axial + (b.axial - a.axial) * f,
    }
}

/// The chain's capsules (layout order: bodies, then the top sphere).
fn chain_capsules(chain: &PrbChain, poses: &[Isometry3<f64>]) -> Vec<Capsule> {
    let mut caps: Vec<Capsule> = chain
        .links
        .iter()
        .zip(poses)
        .map(|(l, p)| Capsule {
            a: p * Point3::origin(),
            b: p * Point3::new(0.0, 0.0, l.length),
            radius: l.radius,
        })
        .collect();
    let top = &chain.links[chain.top()];
    let p = poses[chain.top()] * Point3::new(0.0, 0.0, top.length);
    caps.push(Capsule {
        a: p,
        b: p,
        radius: top.radius,
    });
    caps
}

/// The initial lengths with every section's bend scaled by the largest
/// `f ∈ [0, 1]` whose shape clears the wall at the initial pose (each
/// tendon at `mean + f (l − mean)`; bisection to 1e-4).
fn placement(
    chain: &PrbChain,
    model: &RobotModel,
    setup: &DynamicSetup<'_>,
    clearance: Option<&mut PhysicsContact>,
) -> Vec<Tendons> {
    let scaled = |f: f64| -> Vec<Tendons> {
        setup
            .initial_tendons
            .iter()
            .map(|l| {
                let m = (l[0] + l[1] + l[2]) / 3.0;
                [m + f * (l[0] - m), m + f * (l[1] - m), m + f * (l[2] - m)]
            })
            .collect()
    };
    let Some(c) = clearance else {
        return setup.initial_tendons.clone();
    };
    let mut t = Vec::new();
    let mut out = Vec::new();
    let mut fits = |f: f64| -> bool {
        chain.targets(model, &scaled(f), &mut t);
        let caps = chain_capsules(chain, &chain.poses(&setup.initial, &t));
        c.evaluate(&caps, &mut out).is_ok() && out.iter().all(|x| x.clearance >= 0.0)
    };
    if fits(1.0) {
        return setup.initial_tendons.clone();
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while hi - lo > 1e-4 {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    scaled(lo)
}

/// Run the gait with the dynamic model. `progress(done, total)` is called
/// once per cycle. The run's [`Run::dynamics`] holds the forces, slips and
/// outcome.
pub fn simulate(
    setup: &DynamicSetup<'_>,
    mut progress: impl FnMut(usize, usize),
) -> Result<Run, DynamicRunError> {
    let mut st = State::new(setup)?;
    st.settle();
    st.record_sample(false);
    st.phase_start = (0, st.disk_height(End::Bottom));
    st.release(End::Top);
    let total = setup.gait.cycles.len();
    let mut ctl = setup
        .control
        .map(|(spec, pipe, nominal)| (spec.build(), pipe, nominal));
    // what the controller knows: the start pose, then dead reckoning at
    // every switch (a cycle that does not anchor keeps its anchor)
    let mut estimate = setup.initial;
    let mut history: Vec<crate::control::CycleFeedback> = Vec::new();
    for (ci, cyc) in setup.gait.cycles.iter().enumerate() {
        st.cycle = ci + 1;
        let first = st.run.samples.len();
        let target = match ctl.as_mut() {
            Some((c, pipe, nominal)) => {
                let target = c.targets(&crate::control::ControlInput {
                    cycle: st.cycle,
                    planned: &cyc.tendons,
                    commanded: &st.commanded,
                    anchored: st.anchored,
                    estimate,
                    history: &history,
                    model: nominal,
                    pipe: *pipe,
                    preload: Some(setup.anchor_force),
                });
                st.run.control.push(crate::locomotion::record::ControlStep {
                    cycle: st.cycle,
                    first_sample: first.saturating_sub(1),
                    anchored: st.anchored,
                    estimate,
                    planned: cyc.tendons.clone(),
                    target: target.clone(),
                });
                target
            }
            None => cyc.tendons.clone(),
        };
        let was = st.anchored;
        let anchored = st.run_cycle(&target, cyc.samples);
        if st.rec.fell {
            break;
        }
        if let Some((_, _, nominal)) = ctl.as_ref() {
            history.push(crate::control::CycleFeedback {
                samples: st.run.samples.len() - first,
                halted: anchored,
                // the free end anchors by its own normal force: the preload
                reached: anchored,
                anchored: was,
                param: st.param,
                halt_body: None,
            });
            if anchored {
                estimate = crate::control::rebase(nominal, &estimate, was, &st.commanded);
            }
        }
        if anchored {
            st.switch(true);
        } else {
            st.keep();
        }
        if st.rec.fell {
            break;
        }
        progress(ci + 1, total);
    }
    st.close_phase();
    st.rec.stage_times = st.world.stage_times();
    let mut run = st.run;
    run.dynamics = Some(st.rec);
    Ok(run)
}

impl<'a> State<'a> {
    fn new(setup: &'a DynamicSetup<'a>) -> Result<Self, DynamicRunError> {
        let model = setup.model;
        let chain = PrbChain::new(model, setup.payload);
        let mut clearance = match setup.wall {
            Some(mesh) => {
                let caps = chain_capsules(
                    &chain,
                    &chain.poses(&setup.initial, &{
                        let mut t = Vec::new();
                        chain.targets(model, &model.rest(), &mut t);
                        t
                    }),
                );
                Some(PhysicsContact::with_bound(
                    mesh,
                    &caps,
                    &PhysicsOptions::default(),
                    None,
                )?)
            }
            None => None,
        };
        let placed = placement(&chain, model, setup, clearance.as_mut());
        let mut targets = Vec::new();
        chain.targets(model, &placed, &mut targets);
        let mass = chain.mass();
        let chain_lengths: Vec<f64> = chain.links.iter().map(|l| l.length).collect();
        let chain_radii: Vec<f64> = chain.links.iter().map(|l| l.radius).collect();
        let body_ids: Vec<String> = chain.links.iter().map(|l| l.id.clone()).collect();
        let mut ids = body_ids.clone();
        ids.push("top".into());
        let section = chain
            .links
            .iter()
            .map(|l| match l.kind {
                crate::contact::dynamic::LinkKind::Base => None,
                crate::contact::dynamic::LinkKind::Chord { section, .. }
                | crate::contact::dynamic::LinkKind::Rigid { section } => Some(section),
            })
            .chain(std::iter::once(None))
            .collect();
        let mut opts = setup.opts;
        let gravity = opts.gravity;
        opts.gravity = Vector3::zeros();
        let mut world = DynamicWorld::new(chain, setup.wall, &setup.initial, &targets, &opts)?;
        world.set_gravity(&gravity);
        let mut st = Self {
            setup,
            world,
            clearance,
            next: targets.clone(),
            step_targets: targets.clone(),
            targets,
            poses: Vec::new(),
            caps: Vec::new(),
            contacts: Vec::new(),
            forces: Vec::new(),
            truth: placed.clone(),
            commanded: placed,
            act: setup.actuator.map(|a| {
                crate::locomotion::sim::actuator::ActuatorState::new(a, model.sections.len())
            }),
            anchored: End::Bottom,
            run: Run {
                layout: BodyLayout { ids, section },
                samples: Vec::new(),
                events: Vec::new(),
                cycles: Vec::new(),
                evaluations: 0,
                dynamics: None,
                control: Vec::new(),
            },
            rec: DynamicRecord {
                forces: Vec::new(),
                poses: Vec::new(),
                lengths: chain_lengths.clone(),
                radii: chain_radii.clone(),
                body_ids,
                com: Vec::new(),
                phases: Vec::new(),
                fell: false,
                fall_sample: None,
                steps: 0,
                stage_times: Default::default(),
                mass,
            },
            prev_contact: Vec::new(),
            best_height: f64::NEG_INFINITY,
            phase_start: (0, 0.0),
            cycle: 0,
            param: 0.0,
        };
        st.capsules();
        st.prev_contact = vec![false; st.caps.len()];
        Ok(st)
    }

    /// Ramp the bends to the initial shape without gravity over the first
    /// half of `settle`, then gravity from 0 to full over the second half.
    fn settle(&mut self) {
        let g = self.setup.opts.gravity;
        let half = (0.5 * self.setup.settle / self.setup.opts.dt).round() as usize;
        self.world.set_gravity(&Vector3::zeros());
        let mut start = Vec::new();
        self.world
            .chain()
            .targets(self.setup.model, &self.commanded, &mut start);
        let mut end = Vec::new();
        self.world
            .chain()
            .targets(self.setup.model, &self.setup.initial_tendons, &mut end);
        for i in 1..=half {
            let f = i as f64 / half as f64;
            self.step_targets.clear();
            self.step_targets
                .extend(start.iter().zip(&end).map(|(a, b)| lerp(a, b, f)));
            self.world.set_targets(&self.step_targets);
            self.world.step();
            self.rec.steps += 1;
        }
        self.commanded = self.setup.initial_tendons.clone();
        self.truth = self.commanded.clone();
        self.targets = end;
        self.world.set_targets(&self.targets);
        let start_height = self.axial(&self.world.center_of_mass());
        for i in 1..=half {
            self.world.set_gravity(&(g * (i as f64 / half as f64)));
            self.world.step();
            self.rec.steps += 1;
            // A shape that does not hold falls already here: stop before it
            // leaves the wall (rapier's solver does not survive a body leaving
            // the wall mesh mid-contact).
            if i % 10 == 0
                && start_height - self.axial(&self.world.center_of_mass())
                    > self.setup.fall_distance
            {
                break;
            }
        }
        self.world.set_gravity(&g);
    }

    /// The current capsules (layout order: chain bodies, then the top sphere).
    fn capsules(&mut self) {
        self.world.poses(&mut self.poses);
        self.caps = chain_capsules(self.world.chain(), &self.poses);
    }

    fn axial(&self, p: &Point3<f64>) -> f64 {
        match self.setup.pipe {
            Some(pipe) => pipe.axial_coordinate(p),
            None => (p - self.setup.height_origin).dot(&self.setup.height_axis),
        }
    }

    /// A body within [`PIPE_END_MARGIN`] of either end of a centreline
    /// pipe: the run stops there (a body leaving the wall mesh mid-contact
    /// breaks rapier's solver).
    fn near_pipe_end(&self) -> bool {
        let Some(pipe) = self.setup.pipe else {
            return false;
        };
        let len = pipe.centreline.length();
        self.caps.iter().any(|c| {
            let (a, b) = (pipe.axial_coordinate(&c.a), pipe.axial_coordinate(&c.b));
            a.min(b) < PIPE_END_MARGIN || a.max(b) > len - PIPE_END_MARGIN
        })
    }

    /// Axial coordinate of an end disk's centre.
    fn disk_height(&self, end: End) -> f64 {
        let i = match end {
            End::Bottom => 0,
            End::Top => self.caps.len() - 1,
        };
        self.axial(&self.caps[i].a)
    }

    /// Normal force of the wall on an end (N).
    fn end_force(&self, end: End) -> f64 {
        self.world
            .chain()
            .end_bodies(end == End::Top)
            .iter()
            .map(|&i| self.forces[i].normal)
            .sum()
    }

    /// One sample: rapier steps from the current targets to `self.next`.
    fn advance(&mut self) {
        let n = (self.setup.gait.sample_period / self.setup.opts.dt)
            .round()
            .max(1.0) as usize;
        for i in 1..=n {
            let f = i as f64 / n as f64;
            self.step_targets.clear();
            self.step_targets.extend(
                self.targets
                    .iter()
                    .zip(&self.next)
                    .map(|(a, b)| lerp(a, b, f)),
            );
            self.world.set_targets(&self.step_targets);
            self.world.step();
            self.rec.steps += 1;
        }
        std::mem::swap(&mut self.targets, &mut self.next);
    }

    /// Command `u` for the next sample (the joints get its true lengths:
    /// one actuator draw per sample).
    fn command(&mut self, u: &[Tendons]) {
        self.commanded.clear();
        self.commanded.extend_from_slice(u);
        match self.act.as_mut() {
            Some(a) => {
                a.advance(self.setup.gait.sample_period);
                a.apply(self.setup.model, &self.commanded, &mut self.truth);
            }
            None => self.truth.clone_from(&self.commanded),
        }
        let mut next = std::mem::take(&mut self.next);
        self.world
            .chain()
            .targets(self.setup.model, &self.truth, &mut next);
        self.next = next;
    }

    /// Measure and record the current state as a sample.
    fn record_sample(&mut self, halted: bool) {
        self.capsules();
        self.world.forces(&mut self.forces);
        self.contacts.clear();
        // The bodies' own query (exact distances); the forces come from the
        // dynamic world.
        if let Some(c) = &mut self.clearance
            && c.evaluate(&self.caps, &mut self.contacts).is_err()
        {
            self.contacts.clear();
        }
        if self.contacts.len() != self.caps.len() {
            self.contacts.clear();
            self.contacts.extend(self.caps.iter().map(|_| LinkContact {
                clearance: f64::INFINITY,
                in_contact: false,
                penetration: 0.0,
            }));
        }
        let index = self.run.samples.len();
        let time = index as f64 * self.setup.gait.sample_period;
        // Contact state from the forces (the top sphere shares its body's).
        let n = self.forces.len();
        let touching: Vec<bool> = (0..self.caps.len())
            .map(|b| self.forces[b.min(n - 1)].contact)
            .collect();
        for (b, &c) in touching.iter().enumerate() {
            if c != self.prev_contact[b] {
                self.run.events.push(Event {
                    sample: index,
                    cycle: self.cycle,
                    kind: if c {
                        EventKind::ContactStart
                    } else {
                        EventKind::ContactEnd
                    },
                    link: Some(b),
                    detail: if index == 0 {
                        "at start".into()
                    } else {
                        String::new()
                    },
                });
                self.prev_contact[b] = c;
            }
        }
        let (mut min_c, mut min_b, mut pen) = (f64::INFINITY, 0, 0.0f64);
        for (b, c) in self.contacts.iter().enumerate() {
            if c.clearance < min_c {
                min_c = c.clearance;
                min_b = b;
            }
            pen = pen.max(c.penetration);
        }
        let top = self.world.chain().top();
        let l_top = self.world.chain().links[top].length;
        self.run.samples.push(Sample {
            index,
            time,
            cycle: self.cycle,
            param: self.param,
            anchored: self.anchored,
            tendons: self.truth.clone(),
            commanded: self.commanded.clone(),
            bottom: self.poses[0],
            top: self.poses[top] * nalgebra::Translation3::new(0.0, 0.0, l_top),
            clearances: self.contacts.iter().map(|c| c.clearance).collect(),
            penetration: pen,
            min_clearance: (min_c, min_b),
            contact: touching.iter().any(|c| *c),
            halted,
        });
        self.rec.forces.push(self.forces.clone());
        self.rec.poses.push(self.poses.clone());
        let com = self.world.center_of_mass();
        self.rec.com.push(com);
        self.run.evaluations += 1;
        let h = self.axial(&com);
        self.best_height = self.best_height.max(h);
        // An anchor that slides this far has been lost, pressing or not.
        if self.best_height - h > self.setup.fall_distance || self.near_pipe_end() {
            self.rec.fell = true;
            self.rec.fall_sample = Some(index);
        }
    }

    /// A cycle toward `target` over `samples` samples; true when the free
    /// end anchored (the cycle halted).
    fn run_cycle(&mut self, target: &[Tendons], samples: usize) -> bool {
        let from = self.commanded.clone();
        let free = self.anchored.other();
        let mut u = Vec::with_capacity(from.len());
        // A free end that already presses with `anchor_force` when the cycle
        // starts (a released end still jammed) is disarmed until its force
        // has dropped below `anchor_force` once: otherwise its left-over
        // force would count as a new anchor (the kinematic models' rearm rule).
        let mut armed = self.end_force(free) < self.setup.anchor_force;
        for a in self.setup.gait.params(samples) {
            self.setup.gait.lengths(&from, target, a, &mut u);
            self.param = a;
            self.command(&u.clone());
            self.advance();
            let force_free = {
                self.world.forces(&mut self.forces);
                self.end_force(free)
            };
            let halt = armed && force_free >= self.setup.anchor_force;
            armed |= force_free < self.setup.anchor_force;
            self.record_sample(halt);
            if self.rec.fell {
                return false;
            }
            if halt {
                let index = self.run.samples.len() - 1;
                self.run.events.push(Event {
                    sample: index,
                    cycle: self.cycle,
                    kind: EventKind::Halt,
                    link: None,
                    detail: format!(
                        "the {} end presses the wall with {force_free:.3} N",
                        free.name()
                    ),
                });
                return true;
            }
        }
        false
    }

    /// Close the current anchored phase at the last sample.
    fn close_phase(&mut self) {
        let Some(last) = self.run.samples.len().checked_sub(1) else {
            return;
        };
        let (start, h0) = self.phase_start;
        let slip = self.disk_height(self.anchored) - h0;
        self.rec.phases.push(AnchorPhase {
            cycle: self.cycle.max(1),
            end: self.anchored,
            samples: (start, last),
            slip,
        });
    }

    /// A cycle ended without the free end anchoring: the same end stays
    /// anchored.
    fn keep(&mut self) {
        let index = self.run.samples.len() - 1;
        let new_anchor = match self.anchored {
            End::Bottom => self.run.samples[index].bottom,
            End::Top => self.run.samples[index].top,
        };
        self.run.cycles.push(CycleOutcome {
            cycle: self.cycle,
            anchored: self.anchored,
            halted: false,
            halt_link: None,
            last_sample: index,
            param: self.param,
            new_anchor,
        });
    }

    /// Switch the anchored end and release the old one.
    fn switch(&mut self, halted: bool) {
        let index = self.run.samples.len() - 1;
        self.close_phase();
        let old = self.anchored;
        self.run.events.push(Event {
            sample: index,
            cycle: self.cycle,
            kind: EventKind::Switch,
            link: None,
            detail: format!("{} → {}", old.name(), old.other().name()),
        });
        self.anchored = old.other();
        let new_anchor = match self.anchored {
            End::Bottom => self.run.samples[index].bottom,
            End::Top => self.run.samples[index].top,
        };
        self.run.cycles.push(CycleOutcome {
            cycle: self.cycle,
            anchored: old,
            halted,
            halt_link: None,
            last_sample: index,
            param: self.param,
            new_anchor,
        });
        self.phase_start = (index, self.disk_height(self.anchored));
        self.release(old);
    }

    /// Relax the released end's section toward straight until it lifts.
    fn release(&mut self, end: End) {
        let k = match end {
            End::Bottom => 0,
            End::Top => self.commanded.len() - 1,
        };
        let n = self.setup.release_samples;
        if n == 0 {
            return;
        }
        let start = self.commanded[k];
        let mean = (start[0] + start[1] + start[2]) / 3.0;
        for i in 1..=n {
            if self.end_force(end) < self.setup.release_force {
                break;
            }
            let f = i as f64 / n as f64;
            let mut u = self.commanded.clone();
            for (x, s) in u[k].iter_mut().zip(start) {
                *x = s + (mean - s) * f;
            }
            self.param = f;
            self.command(&u);
            self.advance();
            self.record_sample(false);
            if self.rec.fell {
                return;
            }
        }
    }
}
