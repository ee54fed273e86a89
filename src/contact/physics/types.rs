//! The public types of the contact model: a link ([`Capsule`]), its contact state
//! ([`LinkContact`]), the options ([`PhysicsOptions`] and the choices it holds) and the errors
//! ([`PhysicsError`]).

use thiserror::Error;

use crate::geometry::pipe::PipeError;
use nalgebra::Point3;

/// A link of the robot body for contact: a capsule around the world-frame segment a→b.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// First end of the core segment (m).
    pub a: Point3<f64>,
    /// Second end of the core segment (m).
    pub b: Point3<f64>,
    /// Capsule radius (m), > 0.
    pub radius: f64,
}

/// Contact state of one link for the evaluated configuration.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LinkContact {
    /// Signed link–wall distance (m): `min_manifolds(dist)`, i.e. `dist(segment, mesh) − radius`
    /// (negative when penetrating). When no manifold point is within the prediction distance the
    /// value depends on [`ClearanceMode`]: `Bounded` reports the prediction distance (a lower
    /// bound of the true clearance), `Exact` a parry distance query.
    pub clearance: f64,
    /// `clearance ≤ contact_tolerance`.
    pub in_contact: bool,
    /// `max(0, −min dist)` over the manifold points: the deepest penetration (m), ≥ 0.
    pub penetration: f64,
}

/// What to report as clearance for a link with no manifold point within the prediction distance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ClearanceMode {
    /// Report the prediction distance: the true clearance is at least that (cheap).
    #[default]
    Bounded,
    /// Run a parry distance query (capsule vs wall trimesh) for those links (exact, slower).
    Exact,
}

/// Whether the wall triangles are two-sided or one-sided for contact generation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WallSides {
    /// No normal constraints: exact distances, winding irrelevant (default).
    #[default]
    TwoSided,
    /// `TriMeshFlags::FIX_INTERNAL_EDGES`: contact normals constrained to the triangles'
    /// pseudo-normal cones; triangle normals must face the links.
    OneSided,
}

/// How the wall–capsule contact manifolds are generated (one-sided walls always use parry's
/// per triangle, for its normal constraints).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ManifoldKernel {
    /// As `ExactFacets`, with one manifold per link: that of the facet nearest to the core
    /// segment, found by branch and bound (facets visited in increasing distance to their plane,
    /// a lower bound of the distance to the facet, until the bound reaches the nearest distance
    /// found). The same minimum distance, contact state and penetration per link as every other
    /// kernel, with one manifold instead of one per facet within the prediction distance (9 for
    /// a link resting on a 256-facet wall), and the exact closest points of ~1–2 facets instead
    /// of all of them. Lone triangles (and a core segment touching a facet's plane) are handled
    /// as by `ExactFacets` (default).
    #[default]
    NearestFacet,
    /// As `ExactTriangles`, with each facet of the wall (two coplanar triangles sharing an edge
    /// and forming a convex quad, as every facet of a straight run is) handled as one convex
    /// face: one manifold instead of two, the same distances.
    ExactFacets,
    /// Per triangle: parry's manifold construction with its GJK step replaced by exact
    /// segment–triangle closest points; distances equal to parry's GJK within 1e-9 m.
    ExactTriangles,
    /// Per triangle: parry's own `contact_manifold_pfm_pfm` (GJK + feature clipping).
    Gjk,
}

/// Options of the contact model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsOptions {
    /// Rapier prediction distance (m) (> 0): manifold points are produced for separations up to
    /// this, so clearances below it are exact. Larger values widen the AABBs (more triangles).
    pub prediction_distance: f64,
    /// A link is in contact when its clearance is ≤ this (m) (≥ 0).
    pub contact_tolerance: f64,
    /// Clearance reported beyond the prediction distance.
    pub clearance: ClearanceMode,
    /// Triangle sidedness.
    pub wall_sides: WallSides,
    /// How the wall–capsule manifolds are generated.
    pub kernel: ManifoldKernel,
}

impl Default for PhysicsOptions {
    fn default() -> Self {
        PhysicsOptions {
            prediction_distance: 1e-4,
            contact_tolerance: 1e-9,
            clearance: ClearanceMode::Bounded,
            wall_sides: WallSides::TwoSided,
            kernel: ManifoldKernel::NearestFacet,
        }
    }
}

/// Errors of the contact model.
#[derive(Debug, Error)]
pub enum PhysicsError {
    /// The wall mesh is unusable.
    #[error(transparent)]
    Mesh(#[from] PipeError),
    /// Rapier refused the wall mesh.
    #[error("rapier rejected the wall mesh: {0}")]
    Rapier(String),
    /// An option broke a rule.
    #[error("invalid physics option {field} = {value}: {rule}")]
    InvalidOption {
        /// Option name.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// Rule broken.
        rule: &'static str,
    },
    /// A link broke a rule.
    #[error("invalid link {index}: {field} = {value}: {rule}")]
    InvalidLink {
        /// Index of the link.
        index: usize,
        /// Field (`a`, `b` or `radius`).
        field: &'static str,
        /// Offending value, formatted.
        value: String,
        /// Rule broken.
        rule: &'static str,
    },
    /// `evaluate` got a different number of links than `new`.
    #[error("expected {expected} links (as given to PhysicsContact::new), got {got}")]
    LinkCount {
        /// Links at construction.
        expected: usize,
        /// Links given.
        got: usize,
    },
}
