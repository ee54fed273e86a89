//! The pipe-climbing gait (the paper's section III-D, done right).
//!
//! State: which end disk is anchored, the anchored disk's world pose `A`,
//! and the current tendon lengths `u`. The body's shape follows from them:
//!
//! * bottom anchored: bottom = `A`, top = `A · FK(u)`;
//! * top anchored: top = `A`, bottom = `A · FK(u)⁻¹`;
//!
//! in full SE(3) ([`Profile::Exact`]). A mode switch makes the free disk's
//! current world pose the new `A` (the paper's rebase `T_k⁻¹`, which in
//! world coordinates is exactly this).
//!
//! [`Profile::Paper`] reproduces the seed code: every cycle scales the
//! target lengths from zero (`a·u`, `a = i/(N−1)`, `i = 0…N−1`); the anchor
//! is a position only; with the bottom fixed the free disk is at
//! `base + p(a·u)`, with the top fixed at `base − p(a·u)` (a plain negation,
//! no rotation).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

use crate::config::model::RobotModel;
use crate::contact::Capsule;
use crate::kinematics::{self, Tendons};
use crate::locomotion::body;

/// Which end disk is anchored to the wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The bottom disk (the paper's "lower fixed", s = 0).
    Bottom,
    /// The top disk (the paper's "upper fixed", s = 1).
    Top,
}

impl End {
    /// The other end.
    pub fn other(self) -> Self {
        match self {
            End::Bottom => End::Top,
            End::Top => End::Bottom,
        }
    }

    /// Name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            End::Bottom => "bottom",
            End::Top => "top",
        }
    }
}

/// How a cycle moves the tendon lengths.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// From the current lengths to the targets, exact SE(3) poses (default).
    Exact,
    /// The seed code's semantics (see the module docs).
    Paper,
}

impl Profile {
    /// Name in scene files and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Exact => "exact",
            Profile::Paper => "paper",
        }
    }
}

/// Which bodies can halt a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bodies {
    /// Only the moving free end disk (the paper's rule).
    Tip,
    /// Any link of the body.
    Whole,
}

impl Bodies {
    /// Name in scene files and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Bodies::Tip => "tip",
            Bodies::Whole => "whole",
        }
    }
}

/// One gait cycle: target tendon lengths for every section.
#[derive(Debug, Clone, PartialEq)]
pub struct Cycle {
    /// Targets, one triple per section (m).
    pub tendons: Vec<Tendons>,
    /// Samples of this cycle (overrides the gait's default).
    pub samples: usize,
}

/// A gait: cycles and timing.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    /// How lengths move within a cycle.
    pub profile: Profile,
    /// Time between samples (s).
    pub sample_period: f64,
    /// The cycles in order (repeats expanded).
    pub cycles: Vec<Cycle>,
    /// Steer the targets along the pipe's centreline (a known pipe map).
    pub steer: bool,
}

impl Gait {
    /// Interpolation parameters `a` of a cycle's recorded samples, one at a
    /// time (nothing is allocated, whatever `samples`).
    pub fn params(&self, samples: usize) -> impl Iterator<Item = f64> + use<> {
        let (lo, den) = match self.profile {
            Profile::Exact => (1, samples),
            Profile::Paper => (0, samples.saturating_sub(1)),
        };
        let hi = lo + samples;
        (lo..hi).map(move |i| {
            if den == 0 {
                // the paper's profile with one sample: its end
                1.0
            } else {
                i as f64 / den as f64
            }
        })
    }

    /// Tendon lengths at parameter `a` of a cycle from `from` to `to`.
    pub fn lengths(&self, from: &[Tendons], to: &[Tendons], a: f64, out: &mut Vec<Tendons>) {
        out.clear();
        match self.profile {
            Profile::Exact => out.extend(from.iter().zip(to).map(|(f, t)| {
                [
                    f[0] + a * (t[0] - f[0]),
                    f[1] + a * (t[1] - f[1]),
                    f[2] + a * (t[2] - f[2]),
                ]
            })),
            Profile::Paper => out.extend(to.iter().map(|t| [a * t[0], a * t[1], a * t[2]])),
        }
    }
}

/// Poses of both end disks and the body's capsules for a gait state.
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// Bottom disk pose (world).
    pub bottom: Isometry3<f64>,
    /// Top disk pose (world).
    pub top: Isometry3<f64>,
}

/// Compute the body for `anchored` at `anchor` with lengths `u`, filling
/// `caps` (world frame, [`body`] order).
pub fn shape(
    model: &RobotModel,
    profile: Profile,
    anchored: End,
    anchor: &Isometry3<f64>,
    u: &[Tendons],
    caps: &mut Vec<Capsule>,
) -> Shape {
    let sections = &model.sections;
    match profile {
        Profile::Exact => {
            let base = match anchored {
                End::Bottom => *anchor,
                End::Top => {
                    // A valid model and a matching u never fail here.
                    let t = kinematics::tip(sections, u).unwrap_or_else(|_| Isometry3::identity());
                    anchor * t.inverse()
                }
            };
            let chain =
                kinematics::forward(sections, u, &base).unwrap_or_else(|_| kinematics::ChainPose {
                    base,
                    sections: Vec::new(),
                });
            body::capsules(model, &chain, caps);
            Shape {
                bottom: chain.base,
                top: chain.tip(),
            }
        }
        Profile::Paper => {
            let chain =
                kinematics::forward(sections, u, &Isometry3::identity()).unwrap_or_else(|_| {
                    kinematics::ChainPose {
                        base: Isometry3::identity(),
                        sections: Vec::new(),
                    }
                });
            body::capsules(model, &chain, caps);
            let b = Point3::from(anchor.translation.vector);
            let tip = chain.tip();
            let p = tip.translation.vector;
            match anchored {
                End::Bottom => {
                    body::map_points(caps, |q| b + q.coords);
                    Shape {
                        bottom: Isometry3::from_parts(
                            Translation3::from(b.coords),
                            UnitQuaternion::identity(),
                        ),
                        top: Isometry3::from_parts(Translation3::from(b.coords + p), tip.rotation),
                    }
                }
                End::Top => {
                    body::map_points(caps, |q| b - q.coords);
                    // reflected shape: the body order stays bottom→top
                    // with the disk roles swapped, so swap the end spheres
                    let n = caps.len();
                    caps.swap(0, n - 1);
                    Shape {
                        bottom: Isometry3::from_parts(
                            Translation3::from(b.coords - p),
                            tip.rotation.inverse(),
                        ),
                        top: Isometry3::from_parts(
                            Translation3::from(b.coords),
                            UnitQuaternion::identity(),
                        ),
                    }
                }
            }
        }
    }
}
