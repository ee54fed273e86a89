//! The robot's body for contact and drawing: a list of capsules.
//!
//! Order (stable, used for link ids in every output):
//! 1. `bottom`: the bottom end disk, a sphere of the first section's body
//!    radius at the disk centre (the paper's tip rule treats the disk so);
//! 2. for each section k (1-based): `s{k}a{j}`, j = 1…links, capsules
//!    between backbone points at arc fractions (j−1)/links and j/links; then
//!    `s{k}L`, the rigid link, when its length is > 0;
//! 3. `top`: the top end disk, a sphere of the last section's body radius.

use nalgebra::Point3;

use crate::config::model::RobotModel;
use crate::contact::Capsule;
use crate::kinematics::ChainPose;

/// Link ids and radii of a model's body, in body order.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyLayout {
    /// Link ids, e.g. `bottom`, `s1a3`, `s2L`, `top`.
    pub ids: Vec<String>,
    /// Section of each link (0-based), `None` for the end disks.
    pub section: Vec<Option<usize>>,
}

impl BodyLayout {
    /// The layout of `model`'s body.
    pub fn new(model: &RobotModel) -> Self {
        let mut ids = vec!["bottom".to_string()];
        let mut section = vec![None];
        for (k, s) in model.sections.iter().enumerate() {
            for j in 0..s.links {
                ids.push(format!("s{}a{}", k + 1, j + 1));
                section.push(Some(k));
            }
            if s.link_length > 0.0 {
                ids.push(format!("s{}L", k + 1));
                section.push(Some(k));
            }
        }
        ids.push("top".to_string());
        section.push(None);
        Self { ids, section }
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True for an empty layout (never, for a valid model).
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Index of the top disk.
    pub fn top(&self) -> usize {
        self.ids.len() - 1
    }
}

/// Fill `out` with the body's capsules for a chain pose (world frame).
pub fn capsules(model: &RobotModel, chain: &ChainPose, out: &mut Vec<Capsule>) {
    out.clear();
    let first = &model.sections[0];
    let b = chain.base.translation.vector;
    out.push(Capsule {
        a: Point3::from(b),
        b: Point3::from(b),
        radius: first.body_radius,
    });
    for (sec, pose) in model.sections.iter().zip(&chain.sections) {
        let n = sec.links.max(1);
        let mut prev = Point3::from(pose.base.translation.vector);
        for j in 1..=n {
            let f = j as f64 / n as f64;
            let p = pose.base * pose.arc.fraction(f).end_point();
            out.push(Capsule {
                a: prev,
                b: p,
                radius: sec.body_radius,
            });
            prev = p;
        }
        if sec.link_length > 0.0 {
            out.push(Capsule {
                a: prev,
                b: Point3::from(pose.end.translation.vector),
                radius: sec.body_radius,
            });
        }
    }
    let last = model
        .sections
        .last()
        .map_or(first.body_radius, |s| s.body_radius);
    let t = chain.tip().translation.vector;
    out.push(Capsule {
        a: Point3::from(t),
        b: Point3::from(t),
        radius: last,
    });
}

/// Apply a point map to every capsule (used by the paper profile's
/// reflected "upper fixed" shape).
pub fn map_points(caps: &mut [Capsule], f: impl Fn(&Point3<f64>) -> Point3<f64>) {
    for c in caps {
        c.a = f(&c.a);
        c.b = f(&c.b);
    }
}
