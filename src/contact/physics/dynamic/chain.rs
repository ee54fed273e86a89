//! The pseudo-rigid-body (PRB) chain of the dynamic model: which rigid
//! bodies stand for the continuum body, how they are jointed, how stiff and
//! damped each joint is, and the joint targets that reproduce the PCC shape
//! of given tendon lengths. Pure geometry and mechanics, no rapier.
//!
//! # Bodies (in order; the root first)
//! 1. `bottom`: the bottom disk, a sphere of the first section's body
//!    radius at the section's base (mass: the model's base disk mass);
//! 2. per section k (1-based), `n` = its `dynamic_links` **chord links**
//!    `s{k}a{j}`: link j spans the backbone from arc fraction (j−1)/n to j/n
//!    (its frame: origin at the first point, z along the chord, which for a
//!    circular arc is the tangent at the sub-arc's middle). Each is a capsule
//!    of the body radius around the chord, with mass `mass/n`;
//! 3. then its **rigid link** `s{k}L` (the section's end disk): frame at the
//!    arc end, z along the end tangent, a capsule of length `link_length`,
//!    mass `disk_mass` (+ the payload for the last section); the last one also
//!    carries the `top` sphere at its far end.
//!
//! # Joints (parent → child, all in the parent's frame)
//! Each joint has three free rotations (bending about x and y, twist about
//! z) and, where the child is a chord link other than a section's first, or
//! the rigid link, a free translation along z (the axial stretch of the
//! chord). Shear is locked. A joint's frame on the parent sits at the
//! parent's far end (z = its rest length); the child's frame is its origin.
//!
//! With sub-arc bending vector `ω/n` (ω = θ(cos φ, sin φ), see
//! [`crate::kinematics::arc`]) a section's joints carry:
//! * the first (base disk or previous rigid link → chord 1) and the last
//!   (chord n → rigid link): half a sub-arc, rotation vector
//!   `(−ωy, ωx, 0)/(2n)`; stiffness `2EI/Δs`, `2GJ/Δs` (a joint that stands
//!   for half a segment is twice as stiff, so that the chain's compliance is
//!   the beam's: n − 1 joints of `Δs/EI` plus two of `Δs/(2EI)` make `s/EI`);
//! * the n − 1 inner ones: a whole sub-arc, `(−ωy, ωx, 0)/n`, stiffness
//!   `EI/Δs`, `GJ/Δs`;
//! * every joint but the first: the chord's length `c = |p(ω/n, s/n)|`
//!   (`p` the arc end point) as a translation `c − c₀` from the parent's rest
//!   chord `c₀`, stiffness `EA/Δs` (n springs in series: `EA/s`).
//!
//! `Δs = s₀/n` is the rest arc length per link (the stiffnesses stay those of
//! the material segment, whatever the tendons do). Composing these relative
//! poses reproduces the PCC backbone exactly at the chord points and every
//! disk pose (`tests` below).
//!
//! # Damping
//! Stiffness-proportional (Rayleigh) damping: every joint coordinate gets
//! the viscous coefficient `c = β k` with `β = 2ζ/ω₁`, where `ζ` is the
//! section's `damping_ratio` and `ω₁ = 22.37 √(EI/(m L³))` the first
//! free–free bending frequency of a uniform Euler–Bernoulli beam with the
//! robot's rest length `L`, total mass `m` (payload included) and smallest
//! `EI` (`(β₁L)² = 22.37`, e.g. Meirovitch, *Fundamentals of Vibrations*,
//! table 8.1). The first bending mode is then damped at about `ζ`, higher
//! modes more (`ζᵢ ≈ ζ ωᵢ/ω₁`). Damping a joint by its own two-body mode
//! instead left the chain's global bending mode ringing for seconds.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::config::model::{RobotModel, SectionModel};
use crate::kinematics::{Arc, Tendons, chain::section_arc};

/// What a body of the chain stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkKind {
    /// The bottom disk (the root).
    Base,
    /// Chord link `index` (0-based) of section `section` (0-based).
    Chord {
        /// Section, 0-based.
        section: usize,
        /// Link within the section, 0-based.
        index: usize,
    },
    /// The rigid link (end disk) of section `section` (0-based).
    Rigid {
        /// Section, 0-based.
        section: usize,
    },
}

/// One rigid body of the chain, in its own frame (origin at its joint with
/// the parent, z along its core segment).
#[derive(Debug, Clone, PartialEq)]
pub struct PrbLink {
    /// What it stands for.
    pub kind: LinkKind,
    /// Output id (`bottom`, `s1a1`, …, `s1L`, …; the last rigid link is `top`'s
    /// body and keeps its `s{k}L` id, its sphere is reported as `top`).
    pub id: String,
    /// Rest length of the core segment along z (m); 0 for a sphere.
    pub length: f64,
    /// Capsule (or sphere) radius (m).
    pub radius: f64,
    /// A sphere of `radius` at z = `length` too (the top disk).
    pub top_sphere: bool,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: Vector3<f64>,
    /// Principal moments of inertia about the centre of mass, link axes (kg·m²).
    pub inertia: Vector3<f64>,
}

/// One joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct PrbJoint {
    /// Parent body index.
    pub parent: usize,
    /// Child body index.
    pub child: usize,
    /// Section the joint's bend belongs to (0-based).
    pub section: usize,
    /// Position of the joint along the parent's z axis (m): its rest length.
    pub offset: f64,
    /// Half a sub-arc (a section's first and last joints).
    pub half: bool,
    /// The axial translation is free (every joint but a section's first).
    pub axial: bool,
    /// Bending stiffness (N·m/rad), about x and y.
    pub k_bend: f64,
    /// Twist stiffness (N·m/rad).
    pub k_twist: f64,
    /// Axial stiffness (N/m); 0 when the translation is locked.
    pub k_axial: f64,
    /// Bending damping (N·m·s/rad).
    pub c_bend: f64,
    /// Twist damping (N·m·s/rad).
    pub c_twist: f64,
    /// Axial damping (N·s/m).
    pub c_axial: f64,
}

/// The target of one joint: where its springs pull.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointTarget {
    /// Rotation vector of the child in the joint frame (rad): `(x, y, twist)`.
    pub rotation: Vector3<f64>,
    /// Axial translation beyond the rest offset (m); 0 for locked joints.
    pub axial: f64,
}

/// The whole chain: bodies, joints and the rest chord lengths.
#[derive(Debug, Clone, PartialEq)]
pub struct PrbChain {
    /// Bodies, root first.
    pub links: Vec<PrbLink>,
    /// Joints, in the order of their child body (joint i has child i + 1).
    pub joints: Vec<PrbJoint>,
    /// Chord links per section.
    pub per_section: Vec<usize>,
}

/// Inertia of a thin-walled tube segment of radius `r`, length `l`, mass `m`
/// about its centre: `I_z = m r²`, `I_x = I_y = m (r²/2 + l²/12)`.
fn tube_inertia(m: f64, r: f64, l: f64) -> Vector3<f64> {
    let t = m * (r * r / 2.0 + l * l / 12.0);
    Vector3::new(t, t, m * r * r)
}

/// Inertia of a solid disk (a cylinder) of radius `r`, thickness `l`, mass
/// `m` about its centre: `I_z = m r²/2`, `I_x = I_y = m (r²/4 + l²/12)`.
fn disk_inertia(m: f64, r: f64, l: f64) -> Vector3<f64> {
    let t = m * (r * r / 4.0 + l * l / 12.0);
    Vector3::new(t, t, m * r * r / 2.0)
}

impl PrbChain {
    /// The chain of `model` (its `dynamic_links` per section), with
    /// `payload` kg at the top disk's centre.
    pub fn new(model: &RobotModel, payload: f64) -> Self {
        let mut links = Vec::new();
        let base_r = model.sections.first().map_or(0.0, |s| s.body_radius);
        let base_m = model.base_disk_mass();
        links.push(PrbLink {
            kind: LinkKind::Base,
            id: "bottom".into(),
            length: 0.0,
            radius: base_r,
            top_sphere: false,
            mass: base_m,
            com: Vector3::zeros(),
            inertia: disk_inertia(base_m, base_r, 0.0),
        });
        let mut joints = Vec::new();
        let mut per_section = Vec::new();
        let last = model.sections.len().saturating_sub(1);
        let omega1 = first_bending_frequency(model, payload);
        for (k, sec) in model.sections.iter().enumerate() {
            let d = &sec.dynamics;
            let n = d.links.max(1);
            per_section.push(n);
            let rest = section_arc(sec, &sec.rest_lengths);
            let ds = rest.s / n as f64;
            let c0 = rest.fraction(1.0 / n as f64).end_point().coords.norm();
            for j in 0..=n {
                let parent = links.len() - 1;
                let offset = links[parent].length;
                let link = if j < n {
                    let m = d.mass / n as f64;
                    PrbLink {
                        kind: LinkKind::Chord {
                            section: k,
                            index: j,
                        },
                        id: format!("s{}a{}", k + 1, j + 1),
                        length: c0,
                        radius: sec.body_radius,
                        top_sphere: false,
                        mass: m,
                        com: Vector3::new(0.0, 0.0, c0 / 2.0),
                        inertia: tube_inertia(m, sec.body_radius, c0),
                    }
                } else {
                    rigid_link(sec, k, k == last, payload)
                };
                let half = j == 0 || j == n;
                let scale = if half { 2.0 } else { 1.0 };
                let axial = j > 0;
                links.push(link);
                let child = links.len() - 1;
                let beta = 2.0 * sec.dynamics.damping_ratio / omega1;
                joints.push(joint(
                    parent, child, k, offset, half, axial, scale, ds, beta, sec,
                ));
            }
        }
        Self {
            links,
            joints,
            per_section,
        }
    }

    /// The joint targets that give the PCC shape of `tendons` (one triple
    /// per section, the model's own kinematics: [`section_arc`]).
    pub fn targets(&self, model: &RobotModel, tendons: &[Tendons], out: &mut Vec<JointTarget>) {
        out.clear();
        for (k, (sec, l)) in model.sections.iter().zip(tendons).enumerate() {
            let n = self.per_section[k];
            let arc = section_arc(sec, l);
            let sub = arc.fraction(1.0 / n as f64);
            let v = sub.rotation_vector();
            let chord = sub.end_point().coords.norm();
            let c0 = self.rest_chord(k);
            for j in 0..=n {
                let half = j == 0 || j == n;
                out.push(JointTarget {
                    rotation: if half { v / 2.0 } else { v },
                    axial: if j > 0 { chord - c0 } else { 0.0 },
                });
            }
        }
    }

    /// Rest chord length of section `k`'s links (m).
    pub fn rest_chord(&self, k: usize) -> f64 {
        self.links
            .iter()
            .find(|l| matches!(l.kind, LinkKind::Chord { section, .. } if section == k))
            .map_or(0.0, |l| l.length)
    }

    /// The pose of every body for the joint `targets`, with the root at
    /// `base`: `child = parent · Trans(0, 0, offset + axial) · Exp(rotation)`.
    pub fn poses(&self, base: &Isometry3<f64>, targets: &[JointTarget]) -> Vec<Isometry3<f64>> {
        let mut out = Vec::with_capacity(self.links.len());
        out.push(*base);
        for (j, t) in self.joints.iter().zip(targets) {
            let p = out[j.parent];
            out.push(p * relative(j, t));
        }
        out
    }

    /// Index of the body that carries the top disk (the last rigid link).
    pub fn top(&self) -> usize {
        self.links.len() - 1
    }

    /// The bodies of section `k`'s end: for the bottom end (`top = false`)
    /// the base disk and section 1's chord links; for the top end the last
    /// section's chord links and rigid link. The force that anchors an end
    /// is the wall's normal force on these bodies.
    pub fn end_bodies(&self, top: bool) -> Vec<usize> {
        let last = self.per_section.len().saturating_sub(1);
        self.links
            .iter()
            .enumerate()
            .filter(|(_, l)| match (top, l.kind) {
                (false, LinkKind::Base) => true,
                (false, LinkKind::Chord { section, .. }) => section == 0,
                (true, LinkKind::Chord { section, .. }) => section == last,
                (true, LinkKind::Rigid { section }) => section == last,
                _ => false,
            })
            .map(|(i, _)| i)
            .collect()
    }

    /// Total mass (kg).
    pub fn mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }
}

/// The relative pose of a joint's child for a target.
pub fn relative(j: &PrbJoint, t: &JointTarget) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, j.offset + t.axial),
        UnitQuaternion::from_scaled_axis(t.rotation),
    )
}

/// The rigid link (end disk) of a section; the last one carries the top
/// sphere and the payload (a point mass at the top disk's centre, z = L).
fn rigid_link(sec: &SectionModel, k: usize, last: bool, payload: f64) -> PrbLink {
    let (l, r) = (sec.link_length, sec.body_radius);
    let m_disk = sec.dynamics.disk_mass;
    let m_pay = if last { payload } else { 0.0 };
    let m = m_disk + m_pay;
    // Disk about its own centre (z = L/2), the payload at z = L.
    let com_z = (m_disk * l / 2.0 + m_pay * l) / m;
    let mut inertia = disk_inertia(m_disk, r, l);
    let (d_disk, d_pay) = (com_z - l / 2.0, l - com_z);
    let shift = m_disk * d_disk * d_disk + m_pay * d_pay * d_pay;
    inertia.x += shift;
    inertia.y += shift;
    PrbLink {
        kind: LinkKind::Rigid { section: k },
        id: format!("s{}L", k + 1),
        length: l,
        radius: r,
        top_sphere: last,
        mass: m,
        com: Vector3::new(0.0, 0.0, com_z),
        inertia,
    }
}

/// `ω₁ = 22.37 √(EI/(m L³))` (rad/s): the first free–free bending frequency
/// of a uniform beam of the robot's rest length, mass and smallest EI.
pub fn first_bending_frequency(model: &RobotModel, payload: f64) -> f64 {
    let l = model.rest_length();
    let m = model.total_mass() + payload;
    let ei = model
        .sections
        .iter()
        .map(|s| s.dynamics.bending_stiffness)
        .fold(f64::INFINITY, f64::min);
    22.37 * (ei / (m * l * l * l)).sqrt()
}

#[allow(clippy::too_many_arguments)]
fn joint(
    parent: usize,
    child: usize,
    section: usize,
    offset: f64,
    half: bool,
    axial: bool,
    scale: f64,
    ds: f64,
    beta: f64,
    sec: &SectionModel,
) -> PrbJoint {
    let d = &sec.dynamics;
    let k_bend = scale * d.bending_stiffness / ds;
    let k_twist = scale * d.torsional_stiffness / ds;
    let k_axial = if axial { d.axial_stiffness / ds } else { 0.0 };
    PrbJoint {
        parent,
        child,
        section,
        offset,
        half,
        axial,
        k_bend,
        k_twist,
        k_axial,
        c_bend: beta * k_bend,
        c_twist: beta * k_twist,
        c_axial: beta * k_axial,
    }
}

/// The chain's capsules for the poses `poses` (body order; the top sphere
/// after the last rigid link): `(a, b, radius)` in the world frame.
pub fn capsules(
    chain: &PrbChain,
    poses: &[Isometry3<f64>],
) -> Vec<(Point3<f64>, Point3<f64>, f64)> {
    let mut out = Vec::with_capacity(chain.links.len() + 1);
    for (l, p) in chain.links.iter().zip(poses) {
        let a = p * Point3::origin();
        let b = p * Point3::new(0.0, 0.0, l.length);
        out.push((a, b, l.radius));
        if l.top_sphere {
            out.push((b, b, l.radius));
        }
    }
    out
}

/// The arc a section's joints reproduce, for tests and diagnostics.
pub fn section_shape(sec: &SectionModel, l: &Tendons) -> Arc {
    section_arc(sec, l)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics;
    use proptest::prelude::*;
    use std::path::Path;

    fn model() -> RobotModel {
        RobotModel::load(Path::new("models/kresling-3.toml")).expect("model")
    }

    fn check_shape(m: &RobotModel, u: &[Tendons]) {
        let chain = PrbChain::new(m, 0.0);
        let mut t = Vec::new();
        chain.targets(m, u, &mut t);
        let base = Isometry3::translation(0.01, -0.02, 0.3)
            * UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        let poses = chain.poses(&base, &t);
        let pcc = kinematics::forward(&m.sections, u, &base).expect("fk");
        // Every rigid link sits at its section's arc end; the top disk matches.
        for (i, l) in chain.links.iter().enumerate() {
            match l.kind {
                LinkKind::Rigid { section } => {
                    let want = pcc.sections[section].arc_end;
                    let got = poses[i];
                    assert!((got.translation.vector - want.translation.vector).norm() < 1e-12);
                    assert!(got.rotation.angle_to(&want.rotation) < 1e-12);
                }
                LinkKind::Chord { section, index } => {
                    // Chord starts on the backbone.
                    let n = chain.per_section[section] as f64;
                    let want = pcc.arc_pose(section, index as f64 / n).translation.vector;
                    assert!((poses[i].translation.vector - want).norm() < 1e-12);
                }
                LinkKind::Base => assert_eq!(poses[i], base),
            }
        }
        let tip = poses[chain.top()] * Translation3::new(0.0, 0.0, m.sections[2].link_length);
        let want = pcc.tip();
        assert!((tip.translation.vector - want.translation.vector).norm() < 1e-12);
    }

    #[test]
    fn rest_and_bent_shapes_match_pcc() {
        let m = model();
        check_shape(&m, &m.rest());
        check_shape(
            &m,
            &[
                [0.05784, 0.06108, 0.06108],
                [0.06, 0.06, 0.06],
                [0.06216, 0.05892, 0.05892],
            ],
        );
    }

    proptest! {
        #[test]
        fn any_lengths_match_pcc(
            l in proptest::array::uniform9(0.028f64..0.063),
            n in 1usize..7,
        ) {
            let mut m = model();
            for s in &mut m.sections {
                s.dynamics.links = n;
            }
            let u = [[l[0], l[1], l[2]], [l[3], l[4], l[5]], [l[6], l[7], l[8]]];
            check_shape(&m, &u);
        }
    }

    #[test]
    fn chain_compliance_is_the_beams() {
        // Σ 1/k over a section's bending joints is s₀/EI (half joints doubled).
        let m = model();
        let chain = PrbChain::new(&m, 0.0);
        let sec = &m.sections[0];
        let s0 = section_arc(sec, &sec.rest_lengths).s;
        let compliance: f64 = chain
            .joints
            .iter()
            .filter(|j| j.section == 0)
            .map(|j| 1.0 / j.k_bend)
            .sum();
        let want = s0 / sec.dynamics.bending_stiffness;
        assert!((compliance - want).abs() < 1e-12 * want);
        let axial: f64 = chain
            .joints
            .iter()
            .filter(|j| j.section == 0 && j.axial)
            .map(|j| 1.0 / j.k_axial)
            .sum();
        let want = s0 / sec.dynamics.axial_stiffness;
        assert!((axial - want).abs() < 1e-12 * want);
    }

    #[test]
    fn mass_adds_up_and_payload_sits_at_the_top_disk() {
        let m = model();
        let chain = PrbChain::new(&m, 0.0);
        assert!((chain.mass() - m.total_mass()).abs() < 1e-15);
        let with = PrbChain::new(&m, 0.02);
        assert!((with.mass() - m.total_mass() - 0.02).abs() < 1e-15);
        let top = &with.links[with.top()];
        let l = m.sections[2].link_length;
        let want = (0.005 * l / 2.0 + 0.02 * l) / 0.025;
        assert!((top.com.z - want).abs() < 1e-15);
    }
}
