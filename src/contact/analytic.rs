//! The analytic contact model: the paper's rule `‖[x, y]‖ + r_robot ≥ r_pipe`,
//! made exact for any pipe centreline (straight or bent, any axis) and
//! applied to every body of the robot, not only the tracked tip.
//!
//! For a capsule around the segment a→b with radius ρ:
//! `clearance = R − (max_{p ∈ {a, m, b}} d(p) + ρ)`, with `d` the exact
//! distance from the pipe's centreline and m the midpoint. For a straight
//! pipe `d` is convex along the segment, so its maximum is at an end and the
//! value is exact; in a bend the midpoint bounds the (sub-micrometre, for
//! link lengths of a few mm) sagitta error, so the midpoint is queried only in
//! bent pipes. Consecutive capsules share end points, each queried once.
//! Contact when `clearance ≤ 0`.

use nalgebra::Point3;

use super::{Capsule, ContactError, ContactModel, LinkContact, ModelKind};
use crate::geometry::pipe::Pipe;

/// Exact distance-from-centreline contact.
#[derive(Debug, Clone)]
pub struct AnalyticContact {
    pipe: Pipe,
    /// True when the centreline has a bend: only then can the midpoint of a
    /// segment be farther from it than both ends.
    bent: bool,
}

impl AnalyticContact {
    /// A model for `pipe`.
    pub fn new(pipe: Pipe) -> Self {
        let bent = pipe
            .centreline
            .segments()
            .iter()
            .any(|s| matches!(s, crate::geometry::pipe::Segment::Bend { .. }));
        Self { pipe, bent }
    }

    /// The clearance of one capsule (m), negative when penetrating.
    pub fn clearance(&self, c: &Capsule) -> f64 {
        let da = self.pipe.distance_to_centreline(&c.a);
        let db = self.end_distance(c, da);
        self.clearance_from(c, da, db)
    }

    /// Distance of `c.b` from the centreline, given that of `c.a`.
    fn end_distance(&self, c: &Capsule, da: f64) -> f64 {
        if c.b == c.a {
            da
        } else {
            self.pipe.distance_to_centreline(&c.b)
        }
    }

    /// The clearance from the end points' distances `da`, `db`.
    fn clearance_from(&self, c: &Capsule, da: f64, db: f64) -> f64 {
        let mut dmax = da.max(db);
        if self.bent && c.b != c.a {
            dmax = dmax.max(
                self.pipe
                    .distance_to_centreline(&nalgebra::center(&c.a, &c.b)),
            );
        }
        self.pipe.radius - (dmax + c.radius)
    }
}

impl ContactModel for AnalyticContact {
    fn kind(&self) -> ModelKind {
        ModelKind::Analytic
    }

    fn evaluate(
        &mut self,
        bodies: &[Capsule],
        out: &mut Vec<LinkContact>,
    ) -> Result<(), ContactError> {
        out.clear();
        // consecutive capsules share an end point: query each point once
        let mut prev: Option<(Point3<f64>, f64)> = None;
        out.extend(bodies.iter().map(|c| {
            let da = match prev {
                Some((p, d)) if p == c.a => d,
                _ => self.pipe.distance_to_centreline(&c.a),
            };
            let db = self.end_distance(c, da);
            prev = Some((c.b, db));
            let clearance = self.clearance_from(c, da, db);
            LinkContact {
                clearance,
                in_contact: clearance <= 0.0,
                penetration: (-clearance).max(0.0),
            }
        }));
        Ok(())
    }
}
