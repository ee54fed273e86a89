//! The rapier side of the dynamic model: the [`PrbChain`] as one multibody per section
//! of dynamic rigid bodies inside a static wall mesh, with gravity, the
//! joint springs pulling toward the PCC targets, and Coulomb friction.
//!
//! # Configuration (rapier3d-f64 0.36)
//! * **One multibody per section, free roots.** Reduced coordinates: the
//!   joints cannot drift apart, and rapier integrates the joint springs **implicitly**
//!   (`MultibodyJoint::set_spring`: backward Euler, `dt²·k` on the mass
//!   matrix diagonal), so a stiff spring on a light link is stable at any
//!   step. Impulse joints with position motors were tried first: their
//!   projected Gauss–Seidel solve does not converge on a 30-link chain (the
//!   static cantilever deflection came out 2–5× off beam theory, depending
//!   on the iteration count), so they are not used. The joint damping is
//!   the multibody's per-coordinate viscous damping (also implicit).
//! * **Cut at the rigid links.** Every rigid link that carries a next
//!   section is two coincident bodies, each with half its mass and inertia:
//!   the link itself (the last body of its section's multibody, with the
//!   collider) and a twin without collider, the root of the next section's
//!   multibody, joined by a fixed impulse joint (rapier's default joint
//!   softness, 10⁶ Hz). rapier rebuilds and factorises each multibody's
//!   dense mass matrix at every substep, at a cost of about links × dofs²:
//!   one 66-dof multibody for kresling-3 cost 2.6 ms per 5 ms step, three
//!   of 25 dofs cost 0.73 ms. The cut joints add about 0.5 % to the
//!   cantilever's tip deflection (0.34 % → 0.82 % error at 4 links per
//!   section; neither their softness, 10⁵–10⁸ Hz, nor warm-starting them
//!   changed it). Cutting inside the sections too (a twin every second or
//!   third chord) changed the outcome (no anchor switched) and was not
//!   faster. Locking the twist (two free rotations per joint) is not
//!   possible: rapier's multibody joint leaves two free angular axes
//!   unimplemented (`todo!()` in `MultibodyJoint::integrate`).
//! * **Undamped roots.** rapier damps every free angular coordinate of a
//!   multibody by 0.1 N·m·s/rad by default, the free root's too, which held
//!   the robot's turn against the world; every coordinate starts undamped,
//!   and only the joint damping below is set.
//! * **Bodies never sleep** (`can_sleep(false)`): a resting robot would
//!   otherwise freeze, and a sleeping body does not feel its targets move.
//! * **Link–link contacts are off** (collision groups: links only meet the
//!   wall). Neighbouring capsules overlap by design.
//! * **Coulomb friction per contact point** (`FrictionModel::Coulomb`): the
//!   simplified model solves one friction row per manifold, which would not
//!   give a force per point to check `|F_t| ≤ μ F_n` against.
//! * **No contact recycling**: rapier reuses a pair's contact points until
//!   the pair has moved 5 cm (`contact_recycle_distance`), which freezes the
//!   contact anchors of a rolling or sliding link (a cylinder on a slope did
//!   not roll); every step recomputes them here.
//! * **Forces** come from the solver's contact impulses (`ContactData::
//!   impulse`, `tangent_impulse`, total over the step) divided by `dt`.
//! * **Contacts** go through the kinematic physics model's query dispatcher
//!   (`physics::dispatcher`): fresh manifolds every step from exact
//!   segment–facet closest points; by default one contact point per link,
//!   at the nearest facet (`ManifoldKernel::NearestFacet`). parry's trimesh
//!   path makes a manifold for every facet within the prediction distance:
//!   a 16 mm link against a 17.5 mm pipe is within 1 mm of about ten facets,
//!   and each contact row costs the multibody a dense solve.
//! * **Solver**: `num_solver_iterations` substeps (default 4; the multibody
//!   mass matrices are rebuilt and factorised at every substep, the dominant
//!   cost; with 1 substep at 5 ms a snug single-section anchor did not hold,
//!   with 3 the earthworm gait slipped 7× more), `num_internal_pgs_iterations`
//!   Gauss–Seidel sweeps per substep for
//!   the contacts (default 1: more sweeps made a body at 97 % of the
//!   friction limit creep down a slope, `tests/dynamic.rs`).

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d_f64::dynamics::{
    FixedJointBuilder, FrictionModel, GenericJointBuilder, IntegrationParameters, JointAxesMask,
    MultibodyJointHandle, RigidBodyBuilder, RigidBodyHandle, RigidBodyType,
};
use rapier3d_f64::geometry::{
    ColliderBuilder, ColliderHandle, Group, InteractionGroups, NarrowPhase,
};
use rapier3d_f64::math::{Pose, Vector};
use rapier3d_f64::parry::mass_properties::MassProperties;
use rapier3d_f64::pipeline::PhysicsWorld;

use super::super::ManifoldKernel;
use super::super::wall::WallDispatcher;
use super::chain::{JointTarget, LinkKind, PrbChain};
use crate::geometry::pipe::TriMesh;

/// Settings of the dynamic world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicOptions {
    /// Rapier step (s).
    pub dt: f64,
    /// Coulomb friction coefficient of the wall and the body (combined: μ).
    pub friction: f64,
    /// Gravity (m/s², world frame).
    pub gravity: Vector3<f64>,
    /// Distance within which contacts are generated ahead of touching (m).
    pub prediction_distance: f64,
    /// Substeps per step (rapier's `num_solver_iterations`).
    pub substeps: usize,
    /// Gauss–Seidel sweeps per substep.
    pub sweeps: usize,
    /// Natural frequency of the contact constraints (Hz; rapier's contact
    /// softness, default 1000). rapier's defaults (30 Hz, 60 Hz against fixed
    /// bodies) are for human-scale bodies: a gram-scale link pressed with
    /// ~1 N sank 1.6 mm into the wall; at 1000 Hz it sinks a few µm.
    /// `0`: rapier's defaults.
    pub contact_frequency: f64,
    /// How the wall–link contact manifolds are built (the kinematic physics
    /// model's kernels; default: the nearest facet's closest point, one
    /// contact point per link and facet group).
    pub kernel: ManifoldKernel,
}

impl Default for DynamicOptions {
    fn default() -> Self {
        Self {
            dt: 0.002,
            friction: 0.5,
            gravity: Vector3::new(0.0, 0.0, -9.80665),
            prediction_distance: 1e-3,
            substeps: 4,
            sweeps: 1,
            kernel: ManifoldKernel::NearestFacet,
            contact_frequency: 1000.0,
        }
    }
}

/// A failure building the world.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicError {
    /// An option breaks its rule.
    #[error("dynamic contact: {field} = {value}: {rule}")]
    InvalidOption {
        /// Option name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The rule.
        rule: &'static str,
    },
    /// Rapier rejected the wall mesh.
    #[error("dynamic contact: the wall mesh: {0}")]
    Mesh(String),
    /// Targets of the wrong length.
    #[error("dynamic contact: {got} joint targets for {expected} joints")]
    Targets {
        /// Joints.
        expected: usize,
        /// Targets given.
        got: usize,
    },
}

/// Wall contact of one body after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyForce {
    /// Normal force of the wall on the body (N, ≥ 0).
    pub normal: f64,
    /// Friction force magnitude (N).
    pub friction: f64,
    /// Speed of the body's material point at the contact, tangent to the
    /// wall (m/s); 0 without contact.
    pub slip_speed: f64,
    /// The wall pushes on the body (normal force > 0).
    pub contact: bool,
    /// Deepest penetration into the wall (m, ≥ 0).
    pub penetration: f64,
    /// Force-weighted contact point (world, m); the body origin without contact.
    pub point: Point3<f64>,
    /// Total wall force on the body (world, N): normal plus friction.
    pub force: Vector3<f64>,
    /// Largest friction-to-normal ratio of the body's contact points
    /// (|F_t|/(μ F_n) ≤ 1 for Coulomb's law; 0 without contact).
    pub coulomb_ratio: f64,
}

/// One body and its colliders.
#[derive(Debug, Clone)]
struct Body {
    handle: RigidBodyHandle,
    colliders: Vec<ColliderHandle>,
}

/// The dynamic world: the chain in rapier.
pub struct DynamicWorld {
    world: PhysicsWorld,
    chain: PrbChain,
    bodies: Vec<Body>,
    joints: Vec<MultibodyJointHandle>,
    wall: ColliderHandle,
    opts: DynamicOptions,
    times: StageTimes,
}

impl std::fmt::Debug for DynamicWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DynamicWorld")
            .field("bodies", &self.bodies.len())
            .field("opts", &self.opts)
            .finish()
    }
}

use crate::locomotion::record::StageTimes;

use super::super::convert::{pose_from_glam as pose_from, pose_to_glam as pose_to};
use super::super::convert::{vec_from_glam as v_from, vec_to_glam as v_to};

const LINKS: Group = Group::GROUP_1;
const WALL: Group = Group::GROUP_2;

fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    rule: &'static str,
) -> Result<(), DynamicError> {
    if ok {
        Ok(())
    } else {
        Err(DynamicError::InvalidOption { field, value, rule })
    }
}

impl DynamicWorld {
    /// Build the world: `wall` (static, two-sided), the chain with its root
    /// at `base` in the shape of `targets` (at rest, zero velocity).
    /// `wall = None`: free space.
    pub fn new(
        chain: PrbChain,
        wall: Option<&TriMesh>,
        base: &Isometry3<f64>,
        targets: &[JointTarget],
        opts: &DynamicOptions,
    ) -> Result<Self, DynamicError> {
        check(
            "dt",
            opts.dt,
            opts.dt.is_finite() && opts.dt > 0.0,
            "must be finite and > 0",
        )?;
        check(
            "friction",
            opts.friction,
            opts.friction.is_finite() && opts.friction >= 0.0,
            "must be finite and ≥ 0",
        )?;
        check(
            "prediction_distance",
            opts.prediction_distance,
            opts.prediction_distance.is_finite() && opts.prediction_distance > 0.0,
            "must be finite and > 0",
        )?;
        if targets.len() != chain.joints.len() {
            return Err(DynamicError::Targets {
                expected: chain.joints.len(),
                got: targets.len(),
            });
        }
        let mut world = PhysicsWorld {
            gravity: v_to(&opts.gravity),
            integration_parameters: integration(opts),
            ..PhysicsWorld::default()
        };
        let wall_handle = match wall {
            Some(mesh) => {
                let vertices: Vec<Vector> = mesh.vertices.iter().map(|p| v_to(&p.coords)).collect();
                let c = ColliderBuilder::trimesh(vertices, mesh.indices.clone())
                    .map_err(|e| DynamicError::Mesh(e.to_string()))?
                    .friction(opts.friction)
                    .collision_groups(InteractionGroups::new(WALL, LINKS, Default::default()))
                    .build();
                world.narrow_phase = NarrowPhase::with_query_dispatcher(
                    WallDispatcher::new(c.shape().as_trimesh(), opts.kernel).for_dynamics(),
                );
                world.colliders.insert(c)
            }
            None => ColliderHandle::invalid(),
        };
        let poses = chain.poses(base, targets);
        let (bodies, twins) = insert_bodies(&mut world, &chain, &poses, opts);
        let mut joints = Vec::with_capacity(chain.joints.len());
        for j in &chain.joints {
            let locked = if j.axial {
                JointAxesMask::LIN_X | JointAxesMask::LIN_Y
            } else {
                JointAxesMask::LIN_AXES
            };
            let g = GenericJointBuilder::new(locked)
                .local_frame1(Pose::from_translation(Vector::new(0.0, 0.0, j.offset)))
                .local_frame2(Pose::IDENTITY)
                .contacts_enabled(false);
            let h = world
                .multibody_joints
                .insert(
                    twins[j.parent].unwrap_or(bodies[j.parent].handle),
                    bodies[j.child].handle,
                    g,
                    true,
                )
                .expect("a chain joint closes no loop");
            joints.push(h);
        }
        let mut me = Self {
            world,
            chain,
            bodies,
            joints,
            wall: wall_handle,
            opts: *opts,
            times: StageTimes::default(),
        };
        me.world.physics_pipeline.counters.enable();
        me.set_springs_and_damping(targets);
        me.place(targets);
        Ok(me)
    }

    /// The chain.
    pub fn chain(&self) -> &PrbChain {
        &self.chain
    }

    /// The options.
    pub fn options(&self) -> &DynamicOptions {
        &self.opts
    }

    /// Joint springs with their stiffness, rest at `targets`, and the
    /// per-coordinate damping (the free coordinates of a joint are, in
    /// rapier's order, the free translations then the three rotations).
    fn set_springs_and_damping(&mut self, targets: &[JointTarget]) {
        self.set_targets(targets);
        // rapier damps a multibody's free angular coordinates by 0.1 N·m·s/rad
        // by default, the free root's too: that would hold a root's turn
        // against the world. Every coordinate starts undamped.
        for h in &self.joints {
            let (mb, _) = self
                .world
                .multibody_joints
                .get_mut(*h)
                .expect("the joint exists");
            mb.damping_mut().fill(0.0);
        }
        for (h, j) in self.joints.iter().zip(&self.chain.joints) {
            let (mb, id) = self
                .world
                .multibody_joints
                .get_mut(*h)
                .expect("the joint exists");
            let a0 = mb.link(id).expect("the link exists").assembly_id();
            let d = mb.damping_mut();
            let mut i = a0;
            if j.axial {
                d[i] = j.c_axial;
                i += 1;
            }
            d[i] = j.c_bend;
            d[i + 1] = j.c_bend;
            d[i + 2] = j.c_twist;
        }
    }

    /// Move every joint spring's rest position to `targets` (one per joint).
    pub fn set_targets(&mut self, targets: &[JointTarget]) {
        for ((h, j), t) in self.joints.iter().zip(&self.chain.joints).zip(targets) {
            let (mb, id) = self
                .world
                .multibody_joints
                .get_mut(*h)
                .expect("the joint exists");
            let joint = &mut mb.link_mut(id).expect("the link exists").joint;
            if j.axial {
                joint.set_spring(2, j.k_axial, t.axial);
            }
            joint.set_spring(3, j.k_bend, t.rotation.x);
            joint.set_spring(4, j.k_bend, t.rotation.y);
            joint.set_spring(5, j.k_twist, t.rotation.z);
        }
    }

    /// Put the chain in the shape of `targets` (generalized coordinates =
    /// the targets, from the straight chain), root where it was built.
    fn place(&mut self, targets: &[JointTarget]) {
        // One displacement vector per multibody (keyed by its root body).
        let mut disps: Vec<(RigidBodyHandle, MultibodyJointHandle, Vec<f64>)> = Vec::new();
        for ((h, j), t) in self.joints.iter().zip(&self.chain.joints).zip(targets) {
            let (mb, id) = self
                .world
                .multibody_joints
                .get(*h)
                .expect("the joint exists");
            let root = mb.root().rigid_body_handle();
            let a0 = mb.link(id).expect("the link exists").assembly_id();
            let k = match disps.iter().position(|d| d.0 == root) {
                Some(k) => k,
                None => {
                    disps.push((root, *h, vec![0.0; mb.ndofs()]));
                    disps.len() - 1
                }
            };
            let disp = &mut disps[k].2;
            let mut i = a0;
            if j.axial {
                disp[i] = t.axial;
                i += 1;
            }
            disp[i] = t.rotation.x;
            disp[i + 1] = t.rotation.y;
            disp[i + 2] = t.rotation.z;
        }
        for (_, h, disp) in disps {
            let (mb, _) = self
                .world
                .multibody_joints
                .get_mut(h)
                .expect("the joint exists");
            mb.apply_displacements(&disp);
            mb.forward_kinematics(&self.world.bodies, true);
            mb.update_rigid_bodies(&mut self.world.bodies, true);
        }
    }

    /// Hold the root body (the bottom disk) fixed in the world: a clamp, for
    /// tests against beam theory. Nothing in a gait does this.
    pub fn clamp_root(&mut self) {
        let h = self.bodies[0].handle;
        self.world.bodies[h].set_body_type(RigidBodyType::Fixed, true);
    }

    /// Advance one step of `dt`.
    pub fn step(&mut self) {
        self.world.step();
        let c = &self.world.physics_pipeline.counters;
        self.times.step_s += c.step_time().as_secs_f64();
        self.times.collision_s += c.stages.collision_detection_time.time().as_secs_f64();
        self.times.solver_s += c.stages.solver_time.time().as_secs_f64();
        self.times.steps += 1;
    }

    /// Wall-clock time of the steps so far, by rapier stage.
    pub fn stage_times(&self) -> StageTimes {
        self.times
    }

    /// Set the gravity (m/s²).
    pub fn set_gravity(&mut self, g: &Vector3<f64>) {
        self.world.gravity = v_to(g);
    }

    /// World pose of every body (chain order).
    pub fn poses(&self, out: &mut Vec<Isometry3<f64>>) {
        out.clear();
        out.extend(
            self.bodies
                .iter()
                .map(|b| pose_from(self.world.bodies[b.handle].position())),
        );
    }

    /// Centre of mass of the whole chain (world, m).
    pub fn center_of_mass(&self) -> Point3<f64> {
        let mut m = 0.0;
        let mut c = Vector3::zeros();
        for (b, l) in self.bodies.iter().zip(&self.chain.links) {
            let rb = &self.world.bodies[b.handle];
            c += l.mass * v_from(rb.center_of_mass());
            m += l.mass;
        }
        Point3::from(c / m.max(f64::MIN_POSITIVE))
    }

    /// Wall forces on every body after the last step (chain order).
    pub fn forces(&self, out: &mut Vec<BodyForce>) {
        out.clear();
        let dt = self.opts.dt;
        for b in &self.bodies {
            let rb = &self.world.bodies[b.handle];
            let com = rb.center_of_mass();
            let (v, w) = (rb.linvel(), rb.angvel());
            let mut f = BodyForce {
                point: v_from(rb.position().translation).into(),
                ..BodyForce::default()
            };
            let mut weighted = Vector3::zeros();
            let mut slip_weighted = 0.0;
            for &c in &b.colliders {
                let Some(pair) = self.world.narrow_phase.contact_pair(c, self.wall) else {
                    continue;
                };
                // The normal points from collider 1 to collider 2; the wall's
                // push on the body is along −n if the body is collider 1.
                let sign = if pair.collider1 == c { -1.0 } else { 1.0 };
                for m in pair.solver_manifolds() {
                    let n = v_from(m.data.normal) * sign;
                    let body_is_1 = pair.collider1 == c;
                    let pose = self.world.colliders[c].position();
                    for pt in &m.points {
                        f.penetration = f.penetration.max(-pt.dist);
                        let jn = pt.data.impulse;
                        if jn <= 0.0 {
                            continue;
                        }
                        let local = if body_is_1 { pt.local_p1 } else { pt.local_p2 };
                        let p = pose.transform_point(local);
                        let fn_ = jn / dt;
                        let ft = pt.data.tangent_impulse.norm() / dt;
                        let vel = v + w.cross(p - com);
                        let vel = v_from(vel);
                        let vt = vel - n * n.dot(&vel);
                        f.normal += fn_;
                        f.friction += ft;
                        weighted += v_from(p) * fn_;
                        slip_weighted += vt.norm() * fn_;
                        let ratio = if self.opts.friction > 0.0 {
                            ft / (self.opts.friction * fn_)
                        } else if ft > 0.0 {
                            f64::INFINITY
                        } else {
                            0.0
                        };
                        f.coulomb_ratio = f.coulomb_ratio.max(ratio);
                        // The friction force's direction: the solver's last
                        // friction impulse as a world vector (it applies to
                        // collider 1's body), its size the total over the step.
                        let tw = v_from(pt.data.warmstart_tangent_world) * -sign;
                        let t_dir = if tw.norm() > 0.0 {
                            tw / tw.norm()
                        } else {
                            Vector3::zeros()
                        };
                        f.force += n * fn_ + t_dir * ft;
                    }
                }
            }
            if f.normal > 0.0 {
                f.contact = true;
                f.point = Point3::from(weighted / f.normal);
                f.slip_speed = slip_weighted / f.normal;
            }
            out.push(f);
        }
    }

    /// Linear velocity of body `i`'s centre of mass (world, m/s).
    pub fn velocity(&self, i: usize) -> Vector3<f64> {
        v_from(self.world.bodies[self.bodies[i].handle].linvel())
    }

    /// The generalized coordinates of every joint spring axis, in the order
    /// of [`Self::set_targets`]: `(axial, rotation)` per joint.
    pub fn joint_coordinates(&self, out: &mut Vec<JointTarget>) {
        out.clear();
        for (h, j) in self.joints.iter().zip(&self.chain.joints) {
            let (mb, id) = self
                .world
                .multibody_joints
                .get(*h)
                .expect("the joint exists");
            let c = mb.link(id).expect("the link exists").joint().coords();
            out.push(JointTarget {
                rotation: Vector3::new(c[3], c[4], c[5]),
                axial: if j.axial { c[2] } else { 0.0 },
            });
        }
    }
}

/// Insert the chain's bodies and their colliders into `world` at `poses`,
/// cutting it into one multibody per section: each cut rigid link gets a
/// twin (`twins[i]`), fixed to it by an impulse joint (see the module docs).
fn insert_bodies(
    world: &mut PhysicsWorld,
    chain: &PrbChain,
    poses: &[Isometry3<f64>],
    opts: &DynamicOptions,
) -> (Vec<Body>, Vec<Option<RigidBodyHandle>>) {
    let mut bodies = Vec::with_capacity(chain.links.len());
    // The chain is cut into one multibody per section at every rigid link
    // that has a child joint (see the module docs).
    let cut: Vec<bool> = (0..chain.links.len())
        .map(|i| {
            matches!(chain.links[i].kind, LinkKind::Rigid { .. })
                && chain.joints.iter().any(|j| j.parent == i)
        })
        .collect();
    let mut twins = vec![None; chain.links.len()];
    for (i, (l, p)) in chain.links.iter().zip(poses).enumerate() {
        // A cut rigid link's mass is shared half and half with its twin.
        let share = if cut[i] { 0.5 } else { 1.0 };
        let mp = MassProperties::new(v_to(&l.com), share * l.mass, v_to(&(share * l.inertia)));
        let rb = RigidBodyBuilder::dynamic()
            .pose(pose_to(p))
            .can_sleep(false)
            .additional_mass_properties(mp)
            .build();
        let handle = world.bodies.insert(rb);
        if cut[i] {
            let twin = RigidBodyBuilder::dynamic()
                .pose(pose_to(p))
                .can_sleep(false)
                .additional_mass_properties(mp)
                .build();
            let th = world.bodies.insert(twin);
            world.impulse_joints.insert(
                handle,
                th,
                FixedJointBuilder::new().contacts_enabled(false),
                true,
            );
            twins[i] = Some(th);
        }
        let groups = InteractionGroups::new(LINKS, WALL, Default::default());
        // Spheres are capsules of zero length: the wall dispatcher's
        // exact kernels handle capsules.
        let end = Vector::new(0.0, 0.0, l.length);
        let shapes = vec![ColliderBuilder::capsule_from_endpoints(
            Vector::ZERO,
            end,
            l.radius,
        )];
        // The top disk's sphere is the capsule's own far cap (same
        // radius): a second collider there would count its contact twice.
        let colliders = shapes
            .into_iter()
            .map(|b| {
                let c = b
                    .density(0.0)
                    .friction(opts.friction)
                    .collision_groups(groups)
                    .build();
                world
                    .colliders
                    .insert_with_parent(c, handle, &mut world.bodies)
            })
            .collect();
        bodies.push(Body { handle, colliders });
    }
    (bodies, twins)
}

/// Rapier's integration parameters for the options.
fn integration(opts: &DynamicOptions) -> IntegrationParameters {
    let mut p = IntegrationParameters {
        dt: opts.dt,
        num_solver_iterations: opts.substeps.max(1),
        num_internal_pgs_iterations: opts.sweeps.max(1),
        normalized_prediction_distance: opts.prediction_distance,
        friction_model: FrictionModel::Coulomb,
        // Recycling keeps a pair's old contact points while it moved less
        // than 5 cm: a rolling or sliding link would keep stale anchors.
        contact_recycling: false,
        // Clustering merges a pair's manifolds into solver clusters; with the
        // wall dispatcher's fresh manifolds every step the solver then hit a
        // stale manifold reference (a rapier panic), and one manifold per
        // link needs no clustering.
        contact_clustering: false,
        // Friction in the position-correction (bias) pass too: without it a
        // body held by stiff contacts at 97 % of the friction limit crept down
        // a slope by millimetres per second (`tests/dynamic.rs`).
        friction_in_bias_pass: true,
        ..IntegrationParameters::default()
    };
    if opts.contact_frequency > 0.0 {
        p.contact_softness.natural_frequency = opts.contact_frequency;
        p.static_contact_softness.natural_frequency = opts.contact_frequency;
    }
    p
}
