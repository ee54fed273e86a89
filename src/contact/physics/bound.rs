//! The exact centreline filter: a rigorous lower bound of a link's clearance to a wall mesh
//! generated from a pipe with a centreline, so that links far from the wall can skip rapier.

use crate::geometry::pipe::Pipe;

use super::Capsule;

/// Safety margin of the centreline filter (m): a link is left out of rapier only when its
/// clearance lower bound exceeds the prediction distance by this much, far more than the
/// rounding of the bound and parry's GJK tolerance (its distances agree with the exact geometry
/// to 1e-9 m in the tests).
pub const FILTER_MARGIN: f64 = 1e-6;

/// Exact broad-phase filter for a wall mesh generated from a pipe with a centreline
/// ([`Pipe::wall_mesh`]): a rigorous lower bound of every link's clearance to the mesh,
/// `r − inset − max_{p ∈ a→b} dist(p, centreline) − ρ`, with the distance bounded by
/// [`Pipe::max_distance_on_segment`] and `inset` = [`Pipe::wall_mesh_inset`] (0 for straight
/// pipes). Every mesh point is at least `r − inset` from the centreline and the distance from the
/// centreline is 1-Lipschitz, so `dist(p, mesh) ≥ r − inset − dist(p, centreline)` for every
/// point `p` of the core segment. For a straight pipe the bound is the analytic model's
/// clearance.
#[derive(Clone, Debug)]
pub struct CentrelineBound {
    pipe: Pipe,
    inset: f64,
}

impl CentrelineBound {
    /// The bound for the mesh `pipe.wall_mesh(facets_around, max_axial_step)`.
    pub fn for_wall_mesh(pipe: &Pipe, facets_around: usize, max_axial_step: f64) -> Self {
        CentrelineBound {
            pipe: pipe.clone(),
            inset: pipe.wall_mesh_inset(facets_around, max_axial_step),
        }
    }

    /// How far the mesh may come inside the true wall (m).
    pub fn inset(&self) -> f64 {
        self.inset
    }

    /// Lower bound of the capsule's clearance to the wall mesh (m).
    #[inline]
    pub fn clearance_lower_bound(&self, c: &Capsule) -> f64 {
        self.pipe.radius - self.inset - self.pipe.max_distance_on_segment(&c.a, &c.b) - c.radius
    }
}
