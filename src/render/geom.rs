//! The robot's drawable shape at a recorded sample, rebuilt from the
//! sample's tendon lengths and disk poses the way [`crate::locomotion::gait::shape`]
//! builds it for contact.

use nalgebra::{Isometry3, Point3, Vector3};

use super::data::TrajRow;
use crate::config::model::RobotModel;
use crate::kinematics;
use crate::locomotion::gait::{End, Profile};

/// How the chain's local frame maps to the world (see [`crate::locomotion::gait::shape`]).
#[derive(Debug, Clone, Copy)]
enum Map {
    /// Exact profile: the chain from the recorded bottom pose.
    Iso(Isometry3<f64>),
    /// Paper profile, bottom anchored: `p ↦ b + p`.
    Shift(Vector3<f64>),
    /// Paper profile, top anchored: `p ↦ b − p` (the seed code's reflection).
    Reflect(Vector3<f64>),
}

impl Map {
    fn point(&self, p: &Point3<f64>) -> Point3<f64> {
        match self {
            Map::Iso(t) => t * p,
            Map::Shift(b) => p + b,
            Map::Reflect(b) => Point3::from(b - p.coords),
        }
    }
    fn dir(&self, d: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Map::Iso(t) => t.rotation * d,
            Map::Shift(_) => *d,
            Map::Reflect(_) => -d,
        }
    }
}

/// A disk of the body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk {
    /// Centre (world).
    pub centre: Point3<f64>,
    /// Unit normal (world).
    pub normal: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
    /// 0 = bottom end disk, k = section k's end disk (the last is the top).
    pub index: usize,
}

/// One section's arc.
#[derive(Debug, Clone, PartialEq)]
pub struct ArcShape {
    /// Backbone points of the arc, base to end (world).
    pub points: Vec<Point3<f64>>,
    /// Centre of curvature (world), `None` for a straight arc.
    pub centre: Option<Point3<f64>>,
    /// Bend angle θ (rad).
    pub theta: f64,
    /// Curvature κ (1/m).
    pub kappa: f64,
    /// End of the rigid link after the arc (world).
    pub link_end: Point3<f64>,
}

/// Everything drawn of the body at one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyShape {
    /// Backbone polyline bottom → top (world), arcs and rigid links.
    pub backbone: Vec<Point3<f64>>,
    /// Body radius at each backbone point (m).
    pub radii: Vec<f64>,
    /// The disks: index 0 is the bottom disk, the largest index the top disk.
    pub disks: Vec<Disk>,
    /// Each section's arc.
    pub arcs: Vec<ArcShape>,
    /// Top-disk pose as recorded (world).
    pub tip: Isometry3<f64>,
}

/// Arc samples per section used for drawing.
pub const ARC_SAMPLES: usize = 16;

/// The body of `row` for a run's drawing, or a draw error when the row's
/// tendon lengths do not match the robot.
pub fn body_of(
    data: &super::data::RunData,
    row: &TrajRow,
) -> Result<BodyShape, super::RenderError> {
    body_shape(data.scene.truth_model(), data.scene.gait.profile, row).ok_or_else(|| {
        super::RenderError::Draw("tendon lengths do not match the robot's sections".into())
    })
}

/// The body of `model` at a recorded sample.
pub fn body_shape(model: &RobotModel, profile: Profile, row: &TrajRow) -> Option<BodyShape> {
    let map = match (profile, row.anchored) {
        (Profile::Exact, _) => Map::Iso(row.bottom),
        (Profile::Paper, End::Bottom) => Map::Shift(row.bottom.translation.vector),
        (Profile::Paper, End::Top) => Map::Reflect(row.top.translation.vector),
    };
    let chain = kinematics::forward(&model.sections, &row.tendons, &Isometry3::identity()).ok()?;
    let mut backbone = Vec::new();
    let mut radii = Vec::new();
    let mut arcs = Vec::new();
    let z = Vector3::z();
    let mut disks = vec![Disk {
        centre: map.point(&Point3::from(chain.base.translation.vector)),
        normal: map.dir(&(chain.base.rotation * z)),
        radius: model.sections[0].body_radius,
        index: 0,
    }];
    for (k, (sec, pose)) in model.sections.iter().zip(&chain.sections).enumerate() {
        let mut pts = Vec::with_capacity(ARC_SAMPLES + 1);
        for i in 0..=ARC_SAMPLES {
            let f = i as f64 / ARC_SAMPLES as f64;
            pts.push(map.point(&(pose.base * pose.arc.fraction(f).end_point())));
        }
        let theta = pose.arc.theta();
        let kappa = pose.arc.kappa();
        let centre = (theta > 1e-9 && kappa > 0.0).then(|| {
            let phi = pose.arc.phi();
            let c = Point3::new(phi.cos() / kappa, phi.sin() / kappa, 0.0);
            map.point(&(pose.base * c))
        });
        let link_end = map.point(&Point3::from(pose.end.translation.vector));
        for p in &pts {
            if backbone.last() != Some(p) {
                backbone.push(*p);
                radii.push(sec.body_radius);
            }
        }
        if sec.link_length > 0.0 {
            backbone.push(link_end);
            radii.push(sec.body_radius);
        }
        disks.push(Disk {
            centre: link_end,
            normal: map.dir(&(pose.end.rotation * z)),
            radius: sec.body_radius,
            index: k + 1,
        });
        arcs.push(ArcShape {
            points: pts,
            centre,
            theta,
            kappa,
            link_end,
        });
    }
    if let Map::Reflect(_) = map {
        // the seed code's reflection swaps the end disks' roles: the chain's
        // base lands on the (anchored) top disk
        let last = disks.len() - 1;
        for d in &mut disks {
            d.index = last - d.index;
        }
    }
    Some(BodyShape {
        backbone,
        radii,
        disks,
        arcs,
        tip: row.top,
    })
}

/// Total bend of a sample (sum of the sections' θ, rad).
pub fn total_bend(model: &RobotModel, row: &TrajRow) -> f64 {
    model
        .sections
        .iter()
        .zip(&row.tendons)
        .map(|(s, l)| kinematics::Arc::from_tendons(l, s.tendon_radius).theta())
        .sum()
}

#[cfg(test)]
mod tests;
