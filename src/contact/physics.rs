//! Contact model on top of rapier3d-f64 0.36: capsule links of the robot body against the
//! (static, triangle-mesh) inner wall of the pipe.
//!
//! This is the only module that talks to rapier; every glam (`glamx`) conversion lives here. The
//! public API uses nalgebra `f64` types.
//!
//! # How the pipeline is configured (and why)
//! * **Collision detection only.** A [`CollisionPipeline`] (broad phase + narrow phase, no
//!   solver, no integration) is stepped once per [`PhysicsContact::evaluate`].
//! * **No one-step lag.** Each link is a `KinematicPositionBased` body. The pose is written with
//!   `RigidBody::set_position` (position *and* next position, flags the body modified), which the
//!   `CollisionPipeline` propagates to the collider before the broad phase. With
//!   `set_next_kinematic_position` plus a `PhysicsPipeline` the contacts would be those of the
//!   previous pose (the target is reached only by the integration that ends the step), and the
//!   `CollisionPipeline` never integrates, so the target would never be reached at all.
//! * **Kinematic–fixed pairs enabled.** The default `ActiveCollisionTypes` (dynamic–dynamic,
//!   dynamic–kinematic, dynamic–fixed) drops kinematic–fixed pairs in the broad phase; the link
//!   colliders use `ActiveCollisionTypes::KINEMATIC_FIXED` only, so link–wall pairs exist and
//!   link–link pairs are never created.
//! * **Small prediction distance.** Rapier's default (`IntegrationParameters::prediction_distance`,
//!   2 cm for `length_unit = 1`) makes manifolds appear 2 cm before contact and widens every AABB;
//!   here it is [`PhysicsOptions::prediction_distance`] (default 0.1 mm). Contact *state* never
//!   comes from the prediction: `in_contact` tests the manifold distances against
//!   [`PhysicsOptions::contact_tolerance`]; the prediction only bounds how far clearances are
//!   known exactly from the manifolds (and costs time: every wall face within it is a manifold).
//! * **No stale depths, no early contacts.** Parry reuses a triangle's manifold when the
//!   relative pose moved by ≤ 1 mm tangentially / ≤ 1° (`ContactManifold::try_update_contacts_eps`
//!   in `contact_manifold_pfm_pfm`), only re-projecting the old points (measured here: clearance
//!   errors up to 2·10⁻⁷ m for a capsule rocking by < 1°), and its trimesh path keeps one manifold
//!   per triangle of a cached, enlarged interference list. The narrow phase is built with
//!   [`NarrowPhase::with_query_dispatcher`] and a dispatcher (`WallDispatcher`) whose wall–capsule
//!   manifolds are recomputed from scratch on every call (`wall_capsule_manifolds`: candidate
//!   faces from the mesh BVH or a plane scan, plane-bound culling, a fresh manifold per face —
//!   see *Performance* below —, only non-empty manifolds kept). Rapier's own pair-level recycling
//!   (`contact_recycle_distance`) is `0` (off) in the `CollisionPipeline`. (An alternative that
//!   needs no dispatcher is `TriMeshFlags::DEFORMABLE`, which routes the mesh through
//!   `contact_manifolds_composite_shape_shape` and `ContactManifold::mark_shapes_deformed`: also
//!   exact, but without the culling it hands rapier one manifold per triangle in the AABB.)
//! * **Winding.** By default the mesh is two-sided (no normal constraints): each manifold's
//!   minimum is then the exact segment–face distance minus the capsule radius, so the minimum over
//!   the manifolds is the exact link–mesh distance. [`WallSides::OneSided`] adds
//!   `TriMeshFlags::FIX_INTERNAL_EDGES` (pseudo-normal cones); it then requires the triangle
//!   normals to face the links (as [`crate::geometry::pipe::Pipe::wall_mesh`] builds them) — contacts from
//!   behind are discarded.
//!
//! # Performance
//! Target (issue 3): a `climb-straight` run (35 links, ~990 samples + bisection ≈ 1190
//! evaluations, many links resting on the wall) at ≥ 20,000 samples/s and ≤ 5× the analytic
//! model's cost, at 64 and 256 facets, with rapier's contacts still deciding, measured by
//! `benches/climb.rs` (`examples/climb_probe.rs` gives the per-evaluation statistics). What is
//! done, by effect:
//! 1. **Exact centreline filter** ([`CentrelineBound`], [`PhysicsContact::with_bound`], used by
//!    `run::contact_model` for straight and bent pipes). The faceted wall lies outside the true
//!    one (vertices at `r / cos(π/N)`, faces tangent to `r`; in bends up to the chord error
//!    [`Pipe::wall_mesh_inset`]), so a link's clearance to the mesh is at least
//!    `r − inset − max dist(core segment, centreline) − ρ` (the distance from the centreline is
//!    1-Lipschitz; its maximum over the segment is bounded by [`Pipe::max_distance_on_segment`],
//!    exact for straight pipes: the analytic model's clearance). A link whose bound exceeds the
//!    prediction distance by more than [`FILTER_MARGIN`] cannot have a manifold point: it is not
//!    moved in rapier (its pair is not updated; its old manifolds are ignored) and reports the
//!    bound as clearance (`ClearanceMode::Exact` still queries the mesh). Every link that can
//!    touch goes through rapier. In `climb-straight` about 8 of the 35 links per evaluation.
//!    Tested: `centreline_filter_never_changes_contacts` (identical contact states and depths on
//!    random configurations, straight, inclined and bent walls), `wall_mesh_inset_bounds_bend_triangles`.
//! 2. **Straight runs are one mesh span** ([`Pipe::wall_mesh`]): their facets are exact planes,
//!    so the 1.5 m pipe has 128 triangles instead of 19,200 at a 10 mm ring spacing (no BVH build,
//!    fewer candidates). Bends are still subdivided by `axial_step`.
//! 3. **Exact kernel** ([`ManifoldKernel`]): parry's `contact_manifold_pfm_pfm` for a face and a
//!    capsule, with the GJK step (80 % of its time) replaced by exact closest points of the core
//!    segment and the face (endpoint projections and segment–edge pairs), then parry's own
//!    clipping (`face_segment_contacts`: `PolygonalFeature::contacts` with its loops bounded by
//!    the features' vertex counts, bitwise the same points), the extra closest-point contact
//!    and the radius. Distances equal parry's GJK ones within 1e-9 m
//!    (`kernels_agree_with_parry_on_random_links`, `exact_manifolds_match_parry_pointwise`,
//!    `face_segment_contacts_is_parrys_clipping`; the known-distance tests run every kernel).
//!    One-sided walls and core segments touching a face fall back to parry's GJK/EPA.
//! 4. **Facets** (`ManifoldKernel::ExactFacets`): two coplanar triangles sharing an edge and
//!    forming a convex quad (every facet of a straight run) give one manifold against the quad
//!    (a 4-vertex face feature, as parry's for a cuboid face) instead of two.
//! 5. **Nearest facet** (`ManifoldKernel::NearestFacet`, default). Every facet within the
//!    prediction distance of a link used to be a manifold: a link resting on a 256-facet wall is
//!    within 0.1 mm of the facets `k ± j` for `ρ(1 − cos jΔ)` up to 0.1 mm (ρ the core's offset
//!    from the axis, Δ = 2π/N), 9 of them, ~75 manifolds per evaluation. Only the minimum over
//!    them is ever read (clearance, contact state, penetration), so the kernel keeps one
//!    manifold per link — the nearest facet's closest-point contact — found by branch and bound
//!    on the facets' plane distances (a lower bound of the distance to the facet), and on a
//!    [`Prism`] (a straight run) seeded by the facet nearest the segment's angle about the axis,
//!    whose exact distance narrows the arcs of facets left to visit to ~1–3. The same minimum as
//!    every other kernel (tested against parry's GJK on random links, straight and bent).
//! 6. **Prism scan**: a straight run's facets are found from the ends' polar angles about the
//!    prism axis (an arc of facets per end: `f_k(p) ≤ m ⇔ cos(α_k − ψ) ≥ (h − m)/ρ`) instead of
//!    testing every facet's plane (`prism_scan_never_misses_a_candidate`: the same candidates).
//! 7. Smaller items: walls of ≤ `PLANE_SCAN_MAX_FACES` (1024) faces that are not prisms are
//!    culled by scanning their precomputed planes (the BVH boxes of one-span facets are poor);
//!    capsule shapes updated in place (no `SharedShape` allocation); parry's feature ids built
//!    once; a fast path for the link validation.
//!
//! Measured (callgrind instructions per run, deterministic; analytic 23.9 M): before this
//! kernel 64 facets ≈ 131 M, 256 facets ≈ 176 M; now 90.6 M (3.8×) and 88.8 M (3.7×). Criterion
//! (`cargo bench --bench climb`, best wall time of whole runs on the 2-core machine): analytic
//! ≈ 2.4–2.5 µs per sample (≈ 400,000 samples/s); physics 64 facets ≈ 91,800 samples/s (4.4–4.5×),
//! 256 facets ≈ 91,000–94,600 samples/s (4.3–4.5×). What remains is mostly rapier's own step
//! (mass properties of moved bodies, broad-phase refit, pair bookkeeping, two joint sets
//! allocated per `CollisionPipeline::step`) and the shape computation shared with the analytic
//! model. Not kept: colliders without rigid bodies (`Collider::set_position`, collision groups
//! against link–link pairs) save 3.8 % of the instructions, so the kinematic link bodies stay;
//! a pool of spare manifolds (no gain); the BVH for one-span walls (the plane scan is cheaper);
//! skipping links whose capsule is bitwise unchanged (none are, in a gait).

//! # Validity
//! The reported distances are exact while the capsule's core segment stays inside the wall
//! (penetration < link radius). A segment that crosses the wall gives EPA depths of the segment
//! against single triangles, which are not the geometric penetration.

use std::sync::Arc;

use nalgebra::{Point3, UnitQuaternion, Vector3};
use rapier3d_f64::dynamics::{IslandManager, RigidBodyBuilder, RigidBodyHandle, RigidBodySet};
use rapier3d_f64::geometry::{
    ActiveCollisionTypes, BroadPhaseBvh, ColliderBuilder, ColliderHandle, ColliderSet, ContactData,
    ContactManifoldData, NarrowPhase, SharedShape, TriMeshFlags,
};
use rapier3d_f64::math::{Pose, Real, Rotation, Vector, Vector2};
use rapier3d_f64::parry;
use rapier3d_f64::parry::bounding_volume::BoundingVolume;
use rapier3d_f64::parry::query::details::NormalConstraints;
use rapier3d_f64::parry::query::details::contact_manifolds_trimesh_shape_shapes;
use rapier3d_f64::parry::query::{
    ClosestPoints, Contact, ContactManifold, ContactManifoldsWorkspace, DefaultQueryDispatcher,
    NonlinearRigidMotion, PersistentQueryDispatcher, PointQuery, QueryDispatcher, ShapeCastHit,
    ShapeCastOptions, ShapeDistance, ShapeIntersection, TrackedContact, Unsupported,
};
use rapier3d_f64::parry::shape::{
    Capsule as ParryCapsule, PackedFeatureId, PolygonalFeature, Shape, Triangle,
};
use rapier3d_f64::pipeline::CollisionPipeline;
use thiserror::Error;

use crate::geometry::pipe::{Pipe, PipeError, TriMesh};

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
    pub fn clearance_lower_bound(&self, c: &Capsule) -> f64 {
        self.pipe.radius - self.inset - self.pipe.max_distance_on_segment(&c.a, &c.b) - c.radius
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

/// nalgebra → glam point.
fn to_glam(p: &Point3<f64>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// nalgebra [w,x,y,z] unit quaternion → glam `DQuat` (stored x, y, z, w).
fn rot_to_glam(q: &UnitQuaternion<f64>) -> Rotation {
    let q = q.quaternion();
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

/// Pose of a capsule whose local core segment is `(0, ±h, 0)`: translation `(a + b)/2`, rotation
/// taking `+y` onto `(b − a)/|b − a|` (identity for a degenerate segment, π about `x` when
/// antiparallel). Returns `(pose, h = |b − a|/2)`.
fn capsule_pose(c: &Capsule) -> (Pose, f64) {
    let d: Vector3<f64> = c.b - c.a;
    let len = d.norm();
    let mid = nalgebra::center(&c.a, &c.b);
    let rot = if len > 0.0 {
        UnitQuaternion::rotation_between(&Vector3::y(), &d).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        })
    } else {
        UnitQuaternion::identity()
    };
    (
        Pose::from_parts(to_glam(&mid), rot_to_glam(&rot)),
        len / 2.0,
    )
}

fn validate_link(index: usize, c: &Capsule) -> Result<(), PhysicsError> {
    // Fast path: a finite sum of finite terms (the detailed checks below name the culprit).
    let sum = c.a.x + c.a.y + c.a.z + c.b.x + c.b.y + c.b.z;
    if sum.is_finite() && c.radius.is_finite() && c.radius > 0.0 {
        return Ok(());
    }
    for (field, p) in [("a", &c.a), ("b", &c.b)] {
        if !p.iter().all(|v| v.is_finite()) {
            return Err(PhysicsError::InvalidLink {
                index,
                field,
                value: format!("{:?}", p.coords.as_slice()),
                rule: "coordinates must be finite",
            });
        }
    }
    if !(c.radius.is_finite() && c.radius > 0.0) {
        return Err(PhysicsError::InvalidLink {
            index,
            field: "radius",
            value: format!("{:?}", c.radius),
            rule: "radius must be finite and > 0",
        });
    }
    Ok(())
}

/// Precomputed data of a wall triangle: its plane (unit normal `n`, zero for a degenerate
/// triangle, and offset `n·v0`) and, with [`ManifoldKernel::ExactFacets`], the coplanar
/// neighbour that forms a convex quad (a facet) with it.
#[derive(Clone, Copy, Debug)]
struct WallFace {
    normal: Vector,
    offset: Real,
    /// The other triangle of the facet (`NO_PARTNER`: none).
    partner: u32,
    /// The facet's vertex ids, counter-clockwise about `normal` (with a partner).
    quad: [u32; 4],
}

const NO_PARTNER: u32 = u32::MAX;

impl WallFace {
    fn of(tri: &Triangle) -> Self {
        let normal = tri.scaled_normal().try_normalize().unwrap_or(Vector::ZERO);
        WallFace {
            normal,
            offset: normal.dot(tri.a),
            partner: NO_PARTNER,
            quad: [0; 4],
        }
    }
}

/// Two triangles whose unit normals differ by at most this (and offsets by at most this, in m)
/// are coplanar for facet merging (a straight run's facet is planar to rounding, ~1e-13 here).
const COPLANAR_TOLERANCE: Real = 1e-10;

/// The faces of every triangle of `mesh`; with `merge`, each triangle that shares an edge with a
/// coplanar, consistently wound triangle whose union with it is a strictly convex quad is paired
/// with it (greedily, in index order): on straight runs every facet of [`Pipe::wall_mesh`] is
/// such a pair.
fn wall_faces(mesh: &parry::shape::TriMesh, merge: bool) -> Vec<WallFace> {
    let mut faces: Vec<WallFace> = (0..mesh.num_triangles() as u32)
        .map(|id| WallFace::of(&mesh.triangle(id)))
        .collect();
    if !merge {
        return faces;
    }
    let (verts, idx) = (mesh.vertices(), mesh.indices());
    let mut edges: std::collections::HashMap<(u32, u32), u32> =
        std::collections::HashMap::with_capacity(idx.len() * 3);
    for (t, tri) in idx.iter().enumerate() {
        let t = t as u32;
        for k in 0..3 {
            let (u, v) = (tri[k], tri[(k + 1) % 3]);
            let key = (u.min(v), u.max(v));
            let Some(&o) = edges.get(&key) else {
                edges.insert(key, t);
                continue;
            };
            let (ft, fo) = (faces[t as usize], faces[o as usize]);
            if ft.partner != NO_PARTNER
                || fo.partner != NO_PARTNER
                || fo.normal == Vector::ZERO
                || (ft.normal - fo.normal).abs().max_element() > COPLANAR_TOLERANCE
                || (ft.offset - fo.offset).abs() > COPLANAR_TOLERANCE
            {
                continue;
            }
            // Quad in o's orientation: o = (x_i, x_{i+1}, x_{i+2}) with the shared edge
            // x_i → x_{i+1}; t's third vertex w goes between them.
            let xo = idx[o as usize];
            let Some(i) = (0..3).find(|&i| {
                let (p, q) = (xo[i], xo[(i + 1) % 3]);
                (p, q) == (u, v) || (p, q) == (v, u)
            }) else {
                continue;
            };
            let Some(&w) = tri.iter().find(|&&x| x != u && x != v) else {
                continue;
            };
            let quad = [xo[i], w, xo[(i + 1) % 3], xo[(i + 2) % 3]];
            let convex = (0..4).all(|j| {
                let p = |k: usize| verts[quad[(j + k) % 4] as usize];
                (p(1) - p(0)).cross(p(2) - p(1)).dot(fo.normal) > 0.0
            });
            if convex {
                faces[t as usize].partner = o;
                faces[o as usize].partner = t;
                faces[t as usize].quad = quad;
                faces[o as usize].quad = quad;
            }
        }
    }
    faces
}

/// Lower bound culling: `true` when the core segment `a→b` (in the triangle's frame) is farther
/// than `radius + prediction` from the triangle's *plane* on one side, so no contact point within
/// the prediction distance can exist (distance to a triangle ≥ distance to its plane). Formula:
/// `d_a = a·n̂ − n̂·v0`, `d_b = b·n̂ − n̂·v0`, cull iff `d_a·d_b > 0` and
/// `min(|d_a|, |d_b|) > radius + prediction`. Never culls a degenerate triangle (`n̂ = 0`).
fn plane_culls(plane: &WallFace, a: Vector, b: Vector, margin: Real) -> bool {
    let da = a.dot(plane.normal) - plane.offset;
    let db = b.dot(plane.normal) - plane.offset;
    ((da > margin) && (db > margin)) || ((da < -margin) && (db < -margin))
}

/// Below this core distance (m) the exact kernel hands the pair to parry's GJK/EPA (the core
/// segment touches or crosses the triangle: outside the model's validity anyway).
const KERNEL_MIN_DISTANCE: Real = 1e-12;

/// Closest points of the segments `p0→p1` and `q0→q1` (Ericson, *Real-Time Collision Detection*
/// §5.1.9, as parry's `closest_points_segment_segment_with_locations_nD`), as points.
fn segment_segment_closest(p0: Vector, p1: Vector, q0: Vector, q1: Vector) -> (Vector, Vector) {
    let eps = Real::EPSILON;
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let f = d2.dot(r);
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > eps * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0 // parallel: any s, t fixes it below
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    (p0 + d1 * s, q0 + d2 * t)
}

/// Exact closest points between the segment `a→b` and a triangle (same frame), as
/// `(point on the triangle, point on the segment, distance)`. For a segment on one side of the
/// triangle's plane the distance is attained at an endpoint whose projection on the plane falls
/// inside the triangle, or between the segment and an edge; so: both endpoint projections inside
/// → the nearer endpoint and its projection (the plane distance is linear along the segment);
/// otherwise the minimum over the inside endpoint projections and the three segment–edge
/// closest pairs. A segment that crosses the plane is handled by the general minimum (two
/// endpoint projections onto the triangle with parry's point–triangle query, three segment–edge
/// pairs), and `None` is returned when it meets the triangle or nearly (distance ≤
/// [`KERNEL_MIN_DISTANCE`]), or the triangle is degenerate: parry's GJK/EPA then takes over.
fn segment_triangle_closest(
    a: Vector,
    b: Vector,
    tri: &Triangle,
) -> Option<(Vector, Vector, Real)> {
    let n = tri.scaled_normal();
    let nn = n.length_squared();
    if nn == 0.0 {
        return None;
    }
    let (da, db) = ((a - tri.a).dot(n), (b - tri.a).dot(n));
    let edges = [(tri.a, tri.b), (tri.b, tri.c), (tri.c, tri.a)];
    let mut best = (Real::INFINITY, Vector::ZERO, Vector::ZERO);
    if da * db > 0.0 {
        // One side of the plane. Projection of p inside ⇔ (v_{i+1} − v_i) × (p − v_i) · n ≥ 0
        // for the three edges (n = (b − a) × (c − a) orients them counter-clockwise).
        let inside = |p: Vector| {
            edges
                .iter()
                .all(|(e0, e1)| (*e1 - *e0).cross(p - *e0).dot(n) >= 0.0)
        };
        let (ia, ib) = (inside(a), inside(b));
        for (p, d, inside) in [(a, da, ia), (b, db, ib)] {
            if inside {
                let d2 = d * d / nn;
                if d2 < best.0 {
                    best = (d2, p - n * (d / nn), p);
                }
            }
        }
        if !(ia && ib) {
            for (e0, e1) in edges {
                let (ps, pe) = segment_segment_closest(a, b, e0, e1);
                let d2 = pe.distance_squared(ps);
                if d2 < best.0 {
                    best = (d2, pe, ps);
                }
            }
        }
    } else {
        if da == db {
            return None; // in the triangle's plane
        }
        // Crossing point of the plane: the segment meets the triangle if it is inside.
        let q = a + (b - a) * (da / (da - db));
        if tri.project_local_point(q, true).point.distance_squared(q)
            <= KERNEL_MIN_DISTANCE * KERNEL_MIN_DISTANCE
        {
            return None;
        }
        for p in [a, b] {
            let proj = tri.project_local_point(p, true).point;
            let d2 = proj.distance_squared(p);
            if d2 < best.0 {
                best = (d2, proj, p);
            }
        }
        for (e0, e1) in edges {
            let (ps, pe) = segment_segment_closest(a, b, e0, e1);
            let d2 = pe.distance_squared(ps);
            if d2 < best.0 {
                best = (d2, pe, ps);
            }
        }
    }
    let d = best.0.sqrt();
    (d > KERNEL_MIN_DISTANCE).then_some((best.1, best.2, d))
}

/// Exact closest points between the segment `a→b` and a planar convex polygon `poly`
/// (counter-clockwise about the unit normal `n`, plane `x·n = offset`), as for
/// [`segment_triangle_closest`] when the segment is on one side of the plane: the nearer endpoint
/// if both project inside, else the minimum over the inside endpoints and the segment–edge
/// pairs. `None` when the segment touches or crosses the plane, or the distance is ≤
/// [`KERNEL_MIN_DISTANCE`].
fn segment_polygon_closest(
    a: Vector,
    b: Vector,
    poly: &[Vector],
    n: Vector,
    offset: Real,
) -> Option<(Vector, Vector, Real)> {
    let (da, db) = (a.dot(n) - offset, b.dot(n) - offset);
    if da * db <= 0.0 {
        return None;
    }
    let k = poly.len();
    let inside = |p: Vector| {
        (0..k).all(|j| {
            let (e0, e1) = (poly[j], poly[(j + 1) % k]);
            (e1 - e0).cross(p - e0).dot(n) >= 0.0
        })
    };
    let (ia, ib) = (inside(a), inside(b));
    let mut best = (Real::INFINITY, Vector::ZERO, Vector::ZERO);
    for (p, d, inside) in [(a, da, ia), (b, db, ib)] {
        if inside && d * d < best.0 {
            best = (d * d, p - n * d, p);
        }
    }
    if !(ia && ib) {
        for j in 0..k {
            let (ps, pe) = segment_segment_closest(a, b, poly[j], poly[(j + 1) % k]);
            let d2 = pe.distance_squared(ps);
            if d2 < best.0 {
                best = (d2, pe, ps);
            }
        }
    }
    let d = best.0.sqrt();
    (d > KERNEL_MIN_DISTANCE).then_some((best.1, best.2, d))
}

/// Feature ids of parry's polygonal features for a segment, a triangle and a quad face
/// (`PackedFeatureId`'s constructors are not inlined across crates: built once).
struct FeatureTemplates {
    segment: PolygonalFeature,
    triangle: PolygonalFeature,
    quad: PolygonalFeature,
}

static FEATURES: std::sync::LazyLock<FeatureTemplates> =
    std::sync::LazyLock::new(|| FeatureTemplates {
        segment: PolygonalFeature::from(parry::shape::Segment::new(Vector::ZERO, Vector::ZERO)),
        triangle: PolygonalFeature::from(Triangle::new(Vector::ZERO, Vector::ZERO, Vector::ZERO)),
        quad: PolygonalFeature {
            vertices: [Vector::ZERO; 4],
            vids: [0, 1, 2, 3].map(PackedFeatureId::vertex),
            eids: [0, 1, 2, 3].map(PackedFeatureId::edge),
            fid: PackedFeatureId::face(0),
            num_vertices: 4,
        },
    });

/// Parry's `PolygonalFeature::from(Segment)`: vertices `[a, b, b, b]`.
fn segment_feature(a: Vector, b: Vector) -> PolygonalFeature {
    let mut f = FEATURES.segment.clone();
    f.vertices = [a, b, b, b];
    f
}

/// Parry's `PolygonalFeature::from(Triangle)`: vertices `[a, b, c, c]`.
fn triangle_feature(t: &Triangle) -> PolygonalFeature {
    let mut f = FEATURES.triangle.clone();
    f.vertices = [t.a, t.b, t.c, t.c];
    f
}

/// A convex quad face `[v0, v1, v2, v3]` (counter-clockwise).
fn quad_feature(v: [Vector; 4]) -> PolygonalFeature {
    let mut f = FEATURES.quad.clone();
    f.vertices = v;
    f
}

/// `approx::ulps_eq!(a, b)` with its defaults (epsilon `f64::EPSILON`, 4 ulps), as parry uses.
fn ulps_eq(a: Real, b: Real) -> bool {
    if (if a > b { a - b } else { b - a }) <= Real::EPSILON {
        return true;
    }
    if a.signum() != b.signum() {
        return false;
    }
    let (ia, ib) = (a.to_bits(), b.to_bits());
    ib.abs_diff(ia) <= 4
}

/// Parry's `closest_points_line2d` (private in `polygonal_feature3d.rs`): barycentric
/// coordinates of the intersection of two 2-D lines, `None` when parallel.
fn closest_points_line2d(edge1: [Vector2; 2], edge2: [Vector2; 2]) -> Option<(Real, Real)> {
    let dir1 = edge1[1] - edge1[0];
    let dir2 = edge2[1] - edge2[0];
    let r = edge1[0] - edge2[0];
    let a = dir1.length_squared();
    let e = dir2.length_squared();
    let f = dir2.dot(r);
    let eps = Real::EPSILON;
    if a <= eps && e <= eps {
        Some((0.0, 0.0))
    } else if a <= eps {
        Some((0.0, f / e))
    } else {
        let c = dir1.dot(r);
        if e <= eps {
            Some((-c / a, 0.0))
        } else {
            let b = dir1.dot(dir2);
            let ae = a * e;
            let bb = b * b;
            let denom = ae - bb;
            let parallel = denom <= eps || ulps_eq(ae, bb);
            let s = if !parallel {
                (b * f - c * e) / denom
            } else {
                0.0
            };
            if parallel {
                None
            } else {
                Some((s, (b * s + f) / e))
            }
        }
    }
}

/// Parry's orthonormal basis of a unit vector (Pixar's branchless construction, as
/// `parry::utils::WBasis`).
fn orthonormal_basis(v: Vector) -> [Vector; 2] {
    let sign = 1.0f64.copysign(v.z);
    let a = -1.0 / (sign + v.z);
    let b = v.x * v.y * a;
    [
        Vector::new(1.0 + sign * v.x * v.x * a, sign * b, -sign * v.x),
        Vector::new(b, sign + v.y * v.y * a, -v.y),
    ]
}

/// `PolygonalFeature::contacts` for a face (3 or 4 vertices) against a segment (2 vertices), in
/// either order: parry's `contacts_face_face` (`flipped = false`) with the same arithmetic in the
/// same order — so bitwise the same points — but its loops bounded by the features' vertex
/// counts instead of their 4-vertex padding (parry 0.31.1, Apache-2.0/MIT).
#[allow(clippy::needless_range_loop)] // parry's indexing, kept for the same arithmetic
fn face_segment_contacts(
    pos12: &Pose,
    sep_axis1: Vector,
    face1: &PolygonalFeature,
    face2: &PolygonalFeature,
    manifold: &mut ContactManifold<ContactManifoldData, ContactData>,
) {
    let (n1, n2) = (face1.num_vertices, face2.num_vertices);
    let basis = orthonormal_basis(sep_axis1);
    let proj = |v: Vector| Vector2::new(v.dot(basis[0]), v.dot(basis[1]));
    let mut projected_face1 = [Vector2::ZERO; 4];
    let mut vertices2_1 = [Vector::ZERO; 4];
    let mut projected_face2 = [Vector2::ZERO; 4];
    for i in 0..n1 {
        projected_face1[i] = proj(face1.vertices[i]);
    }
    for i in 0..n2 {
        vertices2_1[i] = pos12 * face2.vertices[i];
        projected_face2[i] = proj(vertices2_1[i]);
    }
    let relative_eq_zero = |x: Real| x.abs() <= Real::EPSILON;

    // Vertices of face 1 inside the projection of face 2.
    if n2 > 2 {
        let normal2_1 = (vertices2_1[2] - vertices2_1[1]).cross(vertices2_1[0] - vertices2_1[1]);
        let denom = normal2_1.dot(sep_axis1);
        if !relative_eq_zero(denom) {
            let last_index2 = n2 - 1;
            'point_loop1: for i in 0..n1 {
                let p1 = projected_face1[i];
                let mut sign = (projected_face2[0] - projected_face2[last_index2])
                    .perp_dot(p1 - projected_face2[last_index2]);
                for j in 0..last_index2 {
                    let new_sign = (projected_face2[j + 1] - projected_face2[j])
                        .perp_dot(p1 - projected_face2[j]);
                    if sign == 0.0 {
                        sign = new_sign;
                    } else if sign * new_sign < 0.0 {
                        continue 'point_loop1;
                    }
                }
                let dist = (vertices2_1[0] - face1.vertices[i]).dot(normal2_1) / denom;
                let local_p1 = face1.vertices[i];
                let local_p2_1 = face1.vertices[i] + dist * sep_axis1;
                manifold.points.push(TrackedContact::new(
                    local_p1,
                    pos12.inverse_transform_point(local_p2_1),
                    face1.vids[i],
                    face2.fid,
                    dist,
                ));
            }
        }
    }

    // Vertices of face 2 inside the projection of face 1.
    if n1 > 2 {
        let normal1 =
            (face1.vertices[2] - face1.vertices[1]).cross(face1.vertices[0] - face1.vertices[1]);
        let denom = -normal1.dot(sep_axis1);
        if !relative_eq_zero(denom) {
            let last_index1 = n1 - 1;
            'point_loop2: for i in 0..n2 {
                let p2 = projected_face2[i];
                let mut sign = (projected_face1[0] - projected_face1[last_index1])
                    .perp_dot(p2 - projected_face1[last_index1]);
                for j in 0..last_index1 {
                    let new_sign = (projected_face1[j + 1] - projected_face1[j])
                        .perp_dot(p2 - projected_face1[j]);
                    if sign == 0.0 {
                        sign = new_sign;
                    } else if sign * new_sign < 0.0 {
                        continue 'point_loop2;
                    }
                }
                let dist = (face1.vertices[0] - vertices2_1[i]).dot(normal1) / denom;
                let local_p2_1 = vertices2_1[i];
                let local_p1 = vertices2_1[i] - dist * sep_axis1;
                manifold.points.push(TrackedContact::new(
                    local_p1,
                    pos12.inverse_transform_point(local_p2_1),
                    face1.fid,
                    face2.vids[i],
                    dist,
                ));
            }
        }
    }

    // Edge–edge crossings of the projections.
    for j in 0..n2 {
        let projected_edge2 = [projected_face2[j], projected_face2[(j + 1) % n2]];
        for i in 0..n1 {
            let projected_edge1 = [projected_face1[i], projected_face1[(i + 1) % n1]];
            if let Some(bcoords) = closest_points_line2d(projected_edge1, projected_edge2)
                && bcoords.0 > 0.0
                && bcoords.0 < 1.0
                && bcoords.1 > 0.0
                && bcoords.1 < 1.0
            {
                let edge1 = (face1.vertices[i], face1.vertices[(i + 1) % n1]);
                let edge2 = (vertices2_1[j], vertices2_1[(j + 1) % n2]);
                let local_p1 = edge1.0 * (1.0 - bcoords.0) + edge1.1 * bcoords.0;
                let local_p2_1 = edge2.0 * (1.0 - bcoords.1) + edge2.1 * bcoords.1;
                let dist = (local_p2_1 - local_p1).dot(sep_axis1);
                manifold.points.push(TrackedContact::new(
                    local_p1,
                    pos12.inverse_transform_point(local_p2_1),
                    face1.eids[i],
                    face2.eids[j],
                    dist,
                ));
            }
        }
    }
}

/// Parry's `contact_manifold_pfm_pfm` for a wall face (a triangle, or a facet: two coplanar
/// triangles forming a convex quad) and a capsule without normal constraints, with its GJK step
/// replaced by the exact closest points `closest = (point on the face, point on the core
/// segment, distance)` (mesh frame, from [`segment_triangle_closest`] or
/// [`segment_polygon_closest`]): same separating direction (the unit vector between the closest
/// points), same features (the face polygon and the capsule's core segment), same clipping
/// (`PolygonalFeature::contacts`), same extra closest-point contact and radius adjustment. For a
/// triangle the distances agree with parry's GJK to its tolerance (≤ 1e-9 m in the tests); for a
/// facet they are those of its two triangles' (the minimum over them), in one manifold. `face`
/// is in the mesh frame (`None`: no clipping, the closest-point contact only); `pos_mc` is the
/// capsule's pose in it; `flipped`: the capsule is shape 1.
#[allow(clippy::too_many_arguments)]
fn exact_face_capsule_manifold(
    pos_mc: &Pose,
    pos_cm: &Pose,
    face: Option<&PolygonalFeature>,
    closest: (Vector, Vector, Real),
    cap: &ParryCapsule,
    flipped: bool,
    prediction: Real,
    m: &mut ContactManifold<ContactManifoldData, ContactData>,
) {
    let (pt, ps, d) = closest;
    // Everything in shape 1's frame.
    let (pos12, p1, p2_1, border1, border2) = if flipped {
        (
            pos_cm,
            pos_cm.transform_point(ps),
            pos_cm.transform_point(pt),
            cap.radius,
            0.0,
        )
    } else {
        (pos_mc, pt, ps, 0.0, cap.radius)
    };
    let n1 = (p2_1 - p1) / d;
    m.points.clear();
    if d > prediction + cap.radius {
        // GJK's `NoIntersection` within the margin: no points, the direction cached.
        m.local_n1 = n1;
        return;
    }
    let n2 = pos12.rotation.inverse() * -n1;
    let dist = (p2_1 - p1).dot(n1);
    if let Some(face) = face {
        let seg = segment_feature(cap.segment.a, cap.segment.b);
        let (f1, f2) = if flipped { (&seg, face) } else { (face, &seg) };
        face_segment_contacts(pos12, n1, f1, f2, m);
    }
    m.points.push(TrackedContact::new(
        p1,
        pos12.inverse_transform_point(p2_1),
        PackedFeatureId::UNKNOWN,
        PackedFeatureId::UNKNOWN,
        dist,
    ));
    for c in &mut m.points {
        c.local_p1 += n1 * border1;
        c.local_p2 += n2 * border2;
        c.dist -= border1 + border2;
    }
    m.local_n1 = n1;
    m.local_n2 = n2;
}

/// The manifold at `manifolds[used]` (pushed if missing), reset: no points, zero cached normals
/// (no reuse, history-free), subshape ids for the triangle `id`.
fn fresh_manifold(
    manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
    used: usize,
    id: u32,
    flipped: bool,
) -> &mut ContactManifold<ContactManifoldData, ContactData> {
    if used == manifolds.len() {
        manifolds.push(ContactManifold::with_data(
            0,
            0,
            ContactManifoldData::default(),
        ));
    }
    let m = &mut manifolds[used];
    m.points.clear();
    m.local_n1 = Vector::ZERO;
    m.local_n2 = Vector::ZERO;
    (m.subshape1, m.subshape2) = if flipped { (0, id) } else { (id, 0) };
    m
}

/// A facet that the plane bound did not cull, for [`ManifoldKernel::NearestFacet`]'s branch and
/// bound: its representative triangle id and a lower bound of the core segment's distance to
/// it, the distance to its plane (`min(|d_a|, |d_b|)`, 0 if the segment meets the plane).
#[derive(Clone, Copy, Debug)]
struct FacetHit {
    id: u32,
    bound: Real,
}

/// Scratch lists of [`wall_capsule_manifolds`]: candidate faces, facet hits.
type Scratch = (Vec<u32>, Vec<FacetHit>);

thread_local! {
    /// Scratch lists for [`wall_capsule_manifolds`].
    static CANDIDATES: std::cell::RefCell<Scratch> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// Exact closest points of a core segment and a face: (point on the face, point on the
/// segment, distance), as [`segment_polygon_closest`] returns them.
type Closest = (Vector, Vector, Real);

/// [`ManifoldKernel::NearestFacet`] on a wall of facets forming a [`Prism`]: the nearest facet
/// to the core segment `a→b` (mesh frame) within `margin`, as `(triangle id, closest points)`,
/// `Some(None)` if none is within it, or `None` when a facet's plane meets the segment (the
/// general path then handles it). Branch and bound seeded by the facet nearest the angle of
/// the end nearer its plane: its exact distance `d₀` bounds the answer, so only the faces with a
/// plane distance `< min(d₀, margin)` at an end can do better — the prism arcs for that margin
/// (a few faces rather than all within `margin`: at 256 facets ~3 instead of ~19), each visited
/// only if its plane bound is below the best distance found.
fn prism_nearest(
    prism: &Prism,
    scan: &PlaneScan,
    faces: &[WallFace],
    verts: &[Vector],
    a: Vector,
    b: Vector,
    margin: Real,
) -> Option<Option<(u32, Closest)>> {
    let exact = |i: usize| {
        let face = faces[scan.ids[i] as usize];
        let quad = face.quad.map(|k| verts[k as usize]);
        segment_polygon_closest(a, b, &quad, face.normal, face.offset)
    };
    let (pa, pb) = (prism.polar(a), prism.polar(b));
    let (ia, ib) = (prism.nearest(pa.1), prism.nearest(pb.1));
    let seed = if scan.plane_distance(ia, a) <= scan.plane_distance(ib, b) {
        ia
    } else {
        ib
    };
    let mut best = (seed, exact(seed)?);
    let mut crossed = false;
    prism.visit_polar(pa, pb, margin.min(best.1.2), |i| {
        if crossed || i == best.0 || scan.plane_bound(i, a, b) >= best.1.2 {
            return;
        }
        match exact(i) {
            Some(cl) if cl.2 < best.1.2 => best = (i, cl),
            Some(_) => {}
            None => crossed = true,
        }
    });
    if crossed {
        return None;
    }
    Some((best.1.2 <= margin).then_some((scan.ids[best.0], best.1)))
}

/// Appends the exact manifold of face `id` (clipped against `feature`, or the closest-point
/// contact only) at `manifolds[*used]`, counting it when it has points.
#[allow(clippy::too_many_arguments)]
fn push_face_manifold(
    manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
    used: &mut usize,
    id: u32,
    feature: Option<&PolygonalFeature>,
    closest: Closest,
    (pos_mc, pos_cm): (&Pose, &Pose),
    cap: &ParryCapsule,
    flipped: bool,
    prediction: Real,
) {
    let m = fresh_manifold(manifolds, *used, id, flipped);
    exact_face_capsule_manifold(
        pos_mc, pos_cm, feature, closest, cap, flipped, prediction, m,
    );
    if !m.points.is_empty() {
        *used += 1;
    }
}

/// Wall–capsule manifolds, recomputed from scratch on every call (replaces parry's
/// `contact_manifolds_trimesh_shape`, whose cached, enlarged interference list hands rapier one
/// manifold per nearby triangle, most of them empty, and whose per-triangle manifolds are reused
/// through `try_update_contacts`):
/// 1. triangles whose AABB meets the capsule's AABB loosened by `prediction` (mesh BVH), or, for
///    small walls, every face (plane scan, see [`PLANE_SCAN_MAX_FACES`]); a facet (two
///    triangles paired by [`wall_faces`]) is visited once;
/// 2. skip those failing the plane bound ([`plane_culls`], planes precomputed);
/// 3. the convex–convex manifold on a reset manifold (no points, zero cached normals: no reuse,
///    history-free), per [`ManifoldKernel`]: [`exact_face_capsule_manifold`] on the facet
///    (`ExactFacets`) or the triangle, else (one-sided walls, or where the exact kernel does not
///    apply: a core segment touching a face) parry's own (`contact_manifold_pfm_pfm`: GJK
///    segment–triangle + feature clipping, radius subtracted), per triangle;
/// 4. keep only manifolds with points. Manifold objects are reused in place.
///
/// `pos_mc` is the capsule's pose in the mesh frame; `flipped` = the capsule is the first shape.
#[allow(clippy::too_many_arguments)]
fn wall_capsule_manifolds(
    disp: &WallDispatcher,
    pos_mc: &Pose,
    mesh: &parry::shape::TriMesh,
    cap_shape: &dyn Shape,
    cap: &ParryCapsule,
    prediction: Real,
    manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
    flipped: bool,
) {
    let pos_cm = pos_mc.inverse();
    let (a, b) = (
        pos_mc.transform_point(cap.segment.a),
        pos_mc.transform_point(cap.segment.b),
    );
    let margin = cap.radius + prediction;
    let n_tri = mesh.num_triangles();
    let faces = (disp.faces.len() == n_tri).then_some(&*disp.faces);
    let face_of =
        |id: u32| faces.map_or_else(|| WallFace::of(&mesh.triangle(id)), |f| f[id as usize]);
    let verts = mesh.vertices();
    let mut used = 0;
    // One triangle: exact kernel, or parry.
    let triangle = |manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
                    id: u32,
                    used: &mut usize,
                    exact: bool| {
        let tri = mesh.triangle(id);
        let m = fresh_manifold(manifolds, *used, id, flipped);
        let closest = if exact {
            segment_triangle_closest(a, b, &tri)
        } else {
            None
        };
        if let Some(cl) = closest {
            let face = triangle_feature(&tri);
            exact_face_capsule_manifold(
                pos_mc,
                &pos_cm,
                Some(&face),
                cl,
                cap,
                flipped,
                prediction,
                m,
            );
        } else {
            let constraints = mesh.triangle_normal_constraints(id);
            let constraints = constraints.as_ref().map(|c| c as &dyn NormalConstraints);
            let _ = if flipped {
                DefaultQueryDispatcher.contact_manifold_convex_convex(
                    &pos_cm,
                    cap_shape,
                    &tri,
                    None,
                    constraints,
                    prediction,
                    m,
                )
            } else {
                DefaultQueryDispatcher.contact_manifold_convex_convex(
                    pos_mc,
                    &tri,
                    cap_shape,
                    constraints,
                    None,
                    prediction,
                    m,
                )
            };
        }
        if !m.points.is_empty() {
            *used += 1;
        }
    };
    let nearest = disp.kernel == ManifoldKernel::NearestFacet;
    // Only one-sided walls have normal constraints (`triangle_normal_constraints`).
    let exact = disp.kernel != ManifoldKernel::Gjk
        && !mesh.flags().contains(TriMeshFlags::FIX_INTERNAL_EDGES);
    if let (true, true, Some(faces), Some(scan)) = (nearest, exact, faces, disp.scan.as_deref())
        && let Some(prism) = scan.prism.as_ref().filter(|_| scan.facets)
        && let Some(hit) = prism_nearest(prism, scan, faces, verts, a, b, margin)
    {
        if let Some((id, closest)) = hit {
            let poses = (pos_mc, &pos_cm);
            push_face_manifold(
                manifolds, &mut used, id, None, closest, poses, cap, flipped, prediction,
            );
        }
        manifolds.truncate(used);
        return;
    }
    CANDIDATES.with_borrow_mut(|(cand, hits)| {
        cand.clear();
        hits.clear();
        let scan = disp.scan.as_deref().filter(|_| faces.is_some());
        // The scan's candidates already passed the plane bound.
        let scanned = scan.is_some();
        match scan {
            Some(scan) => scan.candidates(a, b, margin, cand),
            None => {
                let aabb = cap_shape.compute_aabb(pos_mc).loosened(prediction);
                for id in mesh.bvh().intersect_aabb(&aabb) {
                    if id as usize >= n_tri {
                        continue; // SIMD padding of the BVH.
                    }
                    // A facet is represented by its lower triangle id.
                    let p = faces.map_or(NO_PARTNER, |f| f[id as usize].partner);
                    cand.push(if p == NO_PARTNER { id } else { id.min(p) });
                }
                cand.sort_unstable();
                cand.dedup();
            }
        }
        for &id in cand.iter() {
            let face = face_of(id);
            if !scanned && face.normal != Vector::ZERO && plane_culls(&face, a, b, margin) {
                continue;
            }
            if face.partner == NO_PARTNER || !exact {
                triangle(manifolds, id, &mut used, exact);
                if face.partner != NO_PARTNER {
                    triangle(manifolds, face.partner, &mut used, exact);
                }
                continue;
            }
            if nearest {
                let da = a.dot(face.normal) - face.offset;
                let db = b.dot(face.normal) - face.offset;
                let bound = if da * db > 0.0 {
                    da.abs().min(db.abs())
                } else {
                    0.0
                };
                hits.push(FacetHit { id, bound });
                continue;
            }
            let quad = face.quad.map(|k| verts[k as usize]);
            match segment_polygon_closest(a, b, &quad, face.normal, face.offset) {
                Some(cl) => {
                    let feature = quad_feature(quad);
                    let poses = (pos_mc, &pos_cm);
                    push_face_manifold(
                        manifolds,
                        &mut used,
                        id,
                        Some(&feature),
                        cl,
                        poses,
                        cap,
                        flipped,
                        prediction,
                    );
                }
                // The core segment touches the facet's plane: its triangles one by one.
                None => {
                    triangle(manifolds, id, &mut used, exact);
                    triangle(manifolds, face.partner, &mut used, exact);
                }
            }
        }
        // NearestFacet: branch and bound over the facets in increasing plane bound; only the
        // nearest facet (ties: each) gets a manifold.
        // (Selection of the least bound left, not a sort: 1–2 facets are visited of up to ~20.)
        let mut best = Real::INFINITY;
        let mut nearest_hits = [None; 2];
        while let Some((at, hit)) = hits
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.bound.total_cmp(&y.1.bound))
            .map(|(at, h)| (at, *h))
        {
            if hit.bound >= best {
                break;
            }
            hits.swap_remove(at);
            let face = face_of(hit.id);
            let quad = face.quad.map(|k| verts[k as usize]);
            match segment_polygon_closest(a, b, &quad, face.normal, face.offset) {
                Some(cl) if cl.2 < best => {
                    best = cl.2;
                    nearest_hits = [Some((hit.id, cl)), None];
                }
                Some(cl) if cl.2 == best => nearest_hits[1] = Some((hit.id, cl)),
                Some(_) => {}
                // The core segment touches the facet's plane: its triangles one by one.
                None => {
                    triangle(manifolds, hit.id, &mut used, true);
                    triangle(manifolds, face.partner, &mut used, true);
                }
            }
        }
        for (id, closest) in nearest_hits.into_iter().flatten() {
            let poses = (pos_mc, &pos_cm);
            push_face_manifold(
                manifolds, &mut used, id, None, closest, poses, cap, flipped, prediction,
            );
        }
    });
    manifolds.truncate(used);
}

/// Parry's `DefaultQueryDispatcher`, except for pairs involving a triangle mesh:
/// * trimesh–capsule (the wall and a link): [`wall_capsule_manifolds`] — fresh manifolds every
///   call, plane-culled triangles skipped, only non-empty manifolds kept;
/// * trimesh–other shape: parry's `contact_manifolds_trimesh_shape_shapes` with `self` as the
///   dispatcher (the default dispatcher would pass itself down), so that triangle–capsule calls
///   still get the plane culling and `ContactManifold::mark_shapes_deformed` (no reuse of old
///   contact points) of [`PersistentQueryDispatcher::contact_manifold_convex_convex`] below.
///
/// It holds the wall's precomputed faces (used when their count matches the mesh) and the
/// manifold kernel.
#[derive(Clone, Debug, Default)]
struct WallDispatcher {
    faces: Arc<[WallFace]>,
    /// For walls of at most [`PLANE_SCAN_MAX_FACES`] faces (facets and lone triangles): their
    /// planes `(n, n·v0)` and representative triangle ids, scanned instead of querying the BVH.
    scan: Option<Arc<PlaneScan>>,
    kernel: ManifoldKernel,
}

/// The planes of a wall's faces (facets and lone triangles), structure of arrays, with each
/// face's representative triangle id.
#[derive(Clone, Debug, Default)]
struct PlaneScan {
    nx: Vec<Real>,
    ny: Vec<Real>,
    nz: Vec<Real>,
    offset: Vec<Real>,
    ids: Vec<u32>,
    /// The faces as a regular prism (a straight run of [`Pipe::wall_mesh`]), if they are one:
    /// the candidates then come from the segment's angles about the axis, not from every plane.
    prism: Option<Prism>,
    /// Every face is a facet (two triangles forming a convex quad).
    facets: bool,
}

/// A wall whose faces are the `N` sides of a regular prism: unit axis `t`, a point `c` on it,
/// an orthonormal basis `(e1, e2)` of the plane ⊥ `t`, and face normals facing the axis,
/// `n_k = −(cos α_k e1 + sin α_k e2)` with `α_k = α_0 + kΔ`, `Δ = 2π/N`, at distance `h` (the
/// apothem; the least over the faces, within rounding) from the axis. At a point `p` with polar
/// coordinates `(ρ, ψ)` of `p − c` in `(e1, e2)` the signed plane distance is
/// `f_k(p) = n_k·p − o_k = h − ρ cos(α_k − ψ)`, so `f_k(p) ≤ m ⇔ cos(α_k − ψ) ≥ (h − m)/ρ`:
/// the faces of an arc about `ψ` of half-width `acos((h − m)/ρ)`.
#[derive(Clone, Debug)]
struct Prism {
    centre: Vector,
    e1: Vector,
    e2: Vector,
    alpha0: Real,
    /// Scan index of the face at slot `k` (angle `α_0 + kΔ`).
    slots: Vec<u32>,
    apothem: Real,
}

/// Angle (rad) by which [`Prism`] arcs are widened against rounding (the faces of an arc are
/// still tested one by one): far above the rounding of `atan2`/`acos`, far below `Δ`.
const PRISM_ANGLE_SLACK: Real = 1e-7;

/// Tolerance of [`Prism::detect`]: normals' axis components and angles (rad), apothems (m).
const PRISM_TOLERANCE: Real = 1e-9;

impl Prism {
    /// The faces `(normals, offsets)` as a regular prism, or `None` when they are not one.
    fn detect(normals: &[Vector], offsets: &[Real]) -> Option<Self> {
        let n = normals.len();
        if n < 3 {
            return None;
        }
        let axis = normals[0].cross(normals[1]).try_normalize()?;
        if normals.iter().any(|v| {
            v.dot(axis).abs() > PRISM_TOLERANCE || (v.length() - 1.0).abs() > PRISM_TOLERANCE
        }) {
            return None;
        }
        let [e1, e2] = orthonormal_basis(axis);
        let angle = |v: &Vector| (-v.dot(e2)).atan2(-v.dot(e1));
        let alpha0 = angle(&normals[0]);
        let delta = std::f64::consts::TAU / n as Real;
        let mut slots = vec![u32::MAX; n];
        for (i, v) in normals.iter().enumerate() {
            let k = ((angle(v) - alpha0) / delta).round();
            let err = (angle(v) - alpha0 - k * delta).abs();
            let k = k.rem_euclid(n as Real) as usize;
            if err > PRISM_TOLERANCE || k >= n || slots[k] != u32::MAX {
                return None;
            }
            slots[k] = i as u32;
        }
        // The axis point c (in the plane ⊥ t): n_k·c − o_k is the same for every face, so
        // (n_i − n_j)·c = o_i − o_j for the faces at slots 0, ⌊N/3⌋ and ⌊2N/3⌋ (normals ≥ 60°
        // apart), two equations in c's (e1, e2) coordinates.
        let [i, j, k] = [0, n / 3, 2 * n / 3].map(|s| slots[s] as usize);
        let (u, w) = (normals[i] - normals[j], normals[i] - normals[k]);
        let (a11, a12, b1) = (u.dot(e1), u.dot(e2), offsets[i] - offsets[j]);
        let (a21, a22, b2) = (w.dot(e1), w.dot(e2), offsets[i] - offsets[k]);
        let det = a11 * a22 - a12 * a21;
        if det.abs() < 1e-3 {
            return None;
        }
        let centre = e1 * ((b1 * a22 - a12 * b2) / det) + e2 * ((a11 * b2 - a21 * b1) / det);
        let (lo, hi) = normals
            .iter()
            .zip(offsets)
            .map(|(v, o)| v.dot(centre) - o)
            .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), h| {
                (lo.min(h), hi.max(h))
            });
        (hi - lo <= PRISM_TOLERANCE && lo > 0.0).then_some(Prism {
            centre,
            e1,
            e2,
            alpha0,
            slots,
            apothem: lo,
        })
    }

    /// Polar coordinates `(ρ, ψ − α_0)` of `p − c` in `(e1, e2)`.
    fn polar(&self, p: Vector) -> (Real, Real) {
        let q = p - self.centre;
        let (x, y) = (q.dot(self.e1), q.dot(self.e2));
        ((x * x + y * y).sqrt(), y.atan2(x) - self.alpha0)
    }

    /// The slot range `[lo, hi]` (unwrapped: taken mod `N`) of the faces whose plane distance
    /// at the point of polar coordinates `(ρ, ψ)` ([`Self::polar`]) can be ≤ `margin` (widened
    /// by [`PRISM_ANGLE_SLACK`]): `None` for none, `Some(None)` for all of them.
    fn arc(&self, (rho, psi): (Real, Real), margin: Real) -> Option<Option<(i64, i64)>> {
        let n = self.slots.len() as i64;
        let c = (self.apothem - margin) / rho;
        if c.is_nan() {
            return Some(None); // ρ = 0 and h = m: let every face be tested
        }
        if c > 1.0 {
            return None; // every f_k(p) > margin
        }
        let w = if c <= -1.0 {
            std::f64::consts::PI
        } else {
            c.acos()
        } + PRISM_ANGLE_SLACK;
        let delta = std::f64::consts::TAU / n as Real;
        let (lo, hi) = (
            ((psi - w) / delta).ceil() as i64,
            ((psi + w) / delta).floor() as i64,
        );
        if hi - lo + 1 >= n {
            Some(None)
        } else {
            (lo <= hi).then_some(Some((lo, hi)))
        }
    }

    /// The scan index of the face whose slot is nearest the angle `ψ` ([`Self::polar`]): the
    /// least plane distance at the point, up to the rounding of `atan2`.
    fn nearest(&self, psi: Real) -> usize {
        let n = self.slots.len() as i64;
        let k = (psi / (std::f64::consts::TAU / n as Real)).round() as i64;
        self.slots[k.rem_euclid(n) as usize] as usize
    }

    /// Calls `visit` once with the scan index of every face whose plane distance at `a` or `b`
    /// can be ≤ `margin` (a superset of the faces that keep the segment `a→b`: a face culls it
    /// when both ends are beyond `margin`).
    fn visit(&self, a: Vector, b: Vector, margin: Real, visit: impl FnMut(usize)) {
        self.visit_polar(self.polar(a), self.polar(b), margin, visit)
    }

    /// [`Self::visit`] from the ends' polar coordinates ([`Self::polar`]).
    fn visit_polar(
        &self,
        a: (Real, Real),
        b: (Real, Real),
        margin: Real,
        mut visit: impl FnMut(usize),
    ) {
        let n = self.slots.len() as i64;
        let slot = |k: i64| self.slots[k.rem_euclid(n) as usize] as usize;
        match (self.arc(a, margin), self.arc(b, margin)) {
            (Some(None), _) | (_, Some(None)) => (0..n).for_each(|k| visit(slot(k))),
            (None, None) => {}
            (Some(Some((lo, hi))), None) | (None, Some(Some((lo, hi)))) => {
                (lo..=hi).for_each(|k| visit(slot(k)))
            }
            (Some(Some(x)), Some(Some(y))) => {
                // The union of two arcs of the circle: y's slots not in x (mod N).
                let n_x = x.1 - x.0 + 1;
                (x.0..=x.1).for_each(|k| visit(slot(k)));
                (y.0..=y.1)
                    .filter(|k| (k - x.0).rem_euclid(n) >= n_x)
                    .for_each(|k| visit(slot(k)));
            }
        }
    }
}

impl PlaneScan {
    /// The scan of the faces `ids` with planes `(normals, offsets)`; `facets`: every face is a
    /// facet.
    fn new(ids: Vec<u32>, normals: &[Vector], offsets: &[Real], facets: bool) -> Self {
        PlaneScan {
            facets,
            nx: normals.iter().map(|n| n.x).collect(),
            ny: normals.iter().map(|n| n.y).collect(),
            nz: normals.iter().map(|n| n.z).collect(),
            offset: offsets.to_vec(),
            ids,
            prism: Prism::detect(normals, offsets),
        }
    }

    /// Signed plane distance of `p` to face `i`.
    fn plane_distance(&self, i: usize, p: Vector) -> Real {
        p.x * self.nx[i] + p.y * self.ny[i] + p.z * self.nz[i] - self.offset[i]
    }

    /// Lower bound of the segment `a→b`'s distance to face `i`: its distance to the face's
    /// plane, `min(|d_a|, |d_b|)` on one side, 0 if it meets the plane.
    fn plane_bound(&self, i: usize, a: Vector, b: Vector) -> Real {
        let (da, db) = (self.plane_distance(i, a), self.plane_distance(i, b));
        if da * db > 0.0 {
            da.abs().min(db.abs())
        } else {
            0.0
        }
    }

    /// Whether face `i` keeps the segment `a→b`: [`plane_culls`] is false.
    fn keeps(&self, i: usize, a: Vector, b: Vector, margin: Real) -> bool {
        let (x, y, z, o) = (self.nx[i], self.ny[i], self.nz[i], self.offset[i]);
        let da = a.x * x + a.y * y + a.z * z - o;
        let db = b.x * x + b.y * y + b.z * z - o;
        // = !(d_a·d_b > 0 && min(|d_a|, |d_b|) > margin)
        !(((da > margin) & (db > margin)) | ((da < -margin) & (db < -margin)))
    }

    /// Appends to `out` the faces that keep the segment `a→b` (see [`plane_culls`]; degenerate
    /// faces have zero planes and are never culled): every face tested, or, for a [`Prism`],
    /// only those of its arcs.
    fn candidates(&self, a: Vector, b: Vector, margin: Real, out: &mut Vec<u32>) {
        match &self.prism {
            Some(prism) => prism.visit(a, b, margin, |i| {
                if self.keeps(i, a, b, margin) {
                    out.push(self.ids[i]);
                }
            }),
            None => out.extend(
                (0..self.ids.len())
                    .filter(|&i| self.keeps(i, a, b, margin))
                    .map(|i| self.ids[i]),
            ),
        }
    }
}

/// Walls with at most this many faces are culled by scanning every face's plane rather than by
/// the mesh BVH (whose boxes are poor for the long facets of a straight run: each spans the run).
const PLANE_SCAN_MAX_FACES: usize = 1024;

impl WallDispatcher {
    fn new(mesh: Option<&parry::shape::TriMesh>, kernel: ManifoldKernel) -> Self {
        let faces = mesh
            .map(|m| {
                let merge = matches!(
                    kernel,
                    ManifoldKernel::ExactFacets | ManifoldKernel::NearestFacet
                );
                wall_faces(m, merge)
            })
            .unwrap_or_default();
        let reps: Vec<u32> = (0..faces.len() as u32)
            .filter(|&id| {
                let p = faces[id as usize].partner;
                p == NO_PARTNER || id < p
            })
            .collect();
        let scan = (reps.len() <= PLANE_SCAN_MAX_FACES).then(|| {
            let normals: Vec<Vector> = reps.iter().map(|&id| faces[id as usize].normal).collect();
            let offsets: Vec<Real> = reps.iter().map(|&id| faces[id as usize].offset).collect();
            let facets = reps
                .iter()
                .all(|&id| faces[id as usize].partner != NO_PARTNER);
            Arc::new(PlaneScan::new(reps, &normals, &offsets, facets))
        });
        WallDispatcher {
            faces: faces.into(),
            scan,
            kernel,
        }
    }
}

impl QueryDispatcher for WallDispatcher {
    fn intersection_test(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
    ) -> Result<ShapeIntersection, Unsupported> {
        DefaultQueryDispatcher.intersection_test(pos12, g1, g2)
    }

    fn distance(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
    ) -> Result<ShapeDistance, Unsupported> {
        DefaultQueryDispatcher.distance(pos12, g1, g2)
    }

    fn contact(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
    ) -> Result<Option<Contact>, Unsupported> {
        DefaultQueryDispatcher.contact(pos12, g1, g2, prediction)
    }

    fn closest_points(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        max_dist: Real,
    ) -> Result<ClosestPoints, Unsupported> {
        DefaultQueryDispatcher.closest_points(pos12, g1, g2, max_dist)
    }

    fn cast_shapes(
        &self,
        pos12: &Pose,
        local_vel12: Vector,
        g1: &dyn Shape,
        g2: &dyn Shape,
        options: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes(pos12, local_vel12, g1, g2, options)
    }

    fn cast_shapes_nonlinear(
        &self,
        motion1: &NonlinearRigidMotion,
        g1: &dyn Shape,
        motion2: &NonlinearRigidMotion,
        g2: &dyn Shape,
        start_time: Real,
        end_time: Real,
        stop_at_penetration: bool,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes_nonlinear(
            motion1,
            g1,
            motion2,
            g2,
            start_time,
            end_time,
            stop_at_penetration,
        )
    }
}

impl PersistentQueryDispatcher<ContactManifoldData, ContactData> for WallDispatcher {
    fn contact_manifolds(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
        manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
        workspace: &mut Option<ContactManifoldsWorkspace>,
    ) -> Result<(), Unsupported> {
        if let (Some(mesh), Some(cap)) = (g1.as_trimesh(), g2.as_capsule()) {
            wall_capsule_manifolds(self, pos12, mesh, g2, cap, prediction, manifolds, false);
            Ok(())
        } else if let (Some(cap), Some(mesh)) = (g1.as_capsule(), g2.as_trimesh()) {
            wall_capsule_manifolds(
                self,
                &pos12.inverse(),
                mesh,
                g1,
                cap,
                prediction,
                manifolds,
                true,
            );
            Ok(())
        } else if g1.as_trimesh().is_some() || g2.as_trimesh().is_some() {
            contact_manifolds_trimesh_shape_shapes(
                self, pos12, g1, g2, prediction, manifolds, workspace,
            );
            Ok(())
        } else {
            DefaultQueryDispatcher
                .contact_manifolds(pos12, g1, g2, prediction, manifolds, workspace)
        }
    }

    fn contact_manifold_convex_convex(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        normal_constraints1: Option<&dyn NormalConstraints>,
        normal_constraints2: Option<&dyn NormalConstraints>,
        prediction: Real,
        manifold: &mut ContactManifold<ContactManifoldData, ContactData>,
    ) -> Result<(), Unsupported> {
        let culls = |tri: &Triangle, cap: &ParryCapsule, pos_tc: &Pose| {
            let face = WallFace::of(tri);
            face.normal != Vector::ZERO
                && plane_culls(
                    &face,
                    pos_tc.transform_point(cap.segment.a),
                    pos_tc.transform_point(cap.segment.b),
                    cap.radius + prediction,
                )
        };
        let culled = match (g1.as_triangle(), g2.as_capsule()) {
            (Some(tri), Some(cap)) => culls(tri, cap, pos12),
            _ => match (g1.as_capsule(), g2.as_triangle()) {
                (Some(cap), Some(tri)) => culls(tri, cap, &pos12.inverse()),
                _ => false,
            },
        };
        if culled {
            manifold.points.clear();
            return Ok(());
        }
        manifold.mark_shapes_deformed();
        DefaultQueryDispatcher.contact_manifold_convex_convex(
            pos12,
            g1,
            g2,
            normal_constraints1,
            normal_constraints2,
            prediction,
            manifold,
        )
    }
}

/// Per-link state of a [`PhysicsContact`].
#[derive(Clone, Copy, Debug)]
struct LinkState {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    /// Current capsule half height and radius of the collider.
    half_height: f64,
    radius: f64,
    /// Clearance lower bound of the last evaluation (−∞ without a [`CentrelineBound`]).
    lower: f64,
    /// Whether the link went through rapier in the last evaluation (else the filter proved
    /// that it has no manifold point and its collider was left where it was).
    active: bool,
}

/// Rapier world for link–wall contacts: one fixed trimesh collider for the wall and one
/// kinematic position-based body (with one capsule collider) per link.
pub struct PhysicsContact {
    opts: PhysicsOptions,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    pipeline: CollisionPipeline,
    wall: ColliderHandle,
    links: Vec<LinkState>,
    /// Optional exact broad-phase filter (see the module doc).
    bound: Option<CentrelineBound>,
    /// Scratch for [`ClearanceMode::Exact`]: (lower bound, triangle).
    scratch: Vec<(f64, u32)>,
}

impl PhysicsContact {
    /// Builds the world: the wall trimesh (validated; flags per [`WallSides`]) as a fixed
    /// collider, one kinematic position-based body with one massless capsule collider per link,
    /// and the narrow phase with the wall dispatcher (see the module doc); then runs one detection
    /// so the contacts of `links` are ready. No filter: every link goes through rapier on every
    /// call.
    pub fn new(
        wall: &TriMesh,
        links: &[Capsule],
        opts: &PhysicsOptions,
    ) -> Result<Self, PhysicsError> {
        Self::with_bound(wall, links, opts, None)
    }

    /// As [`Self::new`], with the exact centreline filter `bound` (which must describe `wall`,
    /// e.g. [`CentrelineBound::for_wall_mesh`] of the pipe and mesh parameters that built it):
    /// links whose clearance lower bound exceeds the prediction distance by more than
    /// [`FILTER_MARGIN`] cannot have a manifold point, so they are not moved in rapier (their
    /// pairs are not updated) and report the bound as clearance. The filter is off when
    /// `contact_tolerance ≥ prediction_distance`.
    pub fn with_bound(
        wall: &TriMesh,
        links: &[Capsule],
        opts: &PhysicsOptions,
        bound: Option<CentrelineBound>,
    ) -> Result<Self, PhysicsError> {
        if !(opts.prediction_distance.is_finite() && opts.prediction_distance > 0.0) {
            return Err(PhysicsError::InvalidOption {
                field: "prediction_distance",
                value: opts.prediction_distance,
                rule: "must be finite and > 0",
            });
        }
        if !(opts.contact_tolerance.is_finite() && opts.contact_tolerance >= 0.0) {
            return Err(PhysicsError::InvalidOption {
                field: "contact_tolerance",
                value: opts.contact_tolerance,
                rule: "must be finite and ≥ 0",
            });
        }
        wall.validate()?;
        for (i, l) in links.iter().enumerate() {
            validate_link(i, l)?;
        }

        let flags = match opts.wall_sides {
            WallSides::TwoSided => TriMeshFlags::empty(),
            WallSides::OneSided => TriMeshFlags::FIX_INTERNAL_EDGES,
        };
        let vertices: Vec<Vector> = wall.vertices.iter().map(to_glam).collect();
        let wall_collider =
            ColliderBuilder::trimesh_with_flags(vertices, wall.indices.clone(), flags)
                .map_err(|e| PhysicsError::Rapier(e.to_string()))?
                .build();

        let dispatcher = WallDispatcher::new(wall_collider.shape().as_trimesh(), opts.kernel);
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let wall = colliders.insert(wall_collider);
        let mut handles = Vec::with_capacity(links.len());
        for l in links {
            let (pose, h) = capsule_pose(l);
            let body = bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(pose));
            let collider = ColliderBuilder::new(SharedShape::capsule_y(h, l.radius))
                .active_collision_types(ActiveCollisionTypes::KINEMATIC_FIXED)
                // No mass: a shape change (link length) then costs no inertia computation.
                .density(0.0)
                .build();
            let ch = colliders.insert_with_parent(collider, body, &mut bodies);
            handles.push(LinkState {
                body,
                collider: ch,
                half_height: h,
                radius: l.radius,
                lower: f64::NEG_INFINITY,
                active: true,
            });
        }
        let mut me = PhysicsContact {
            opts: *opts,
            bodies,
            colliders,
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::with_query_dispatcher(dispatcher),
            pipeline: CollisionPipeline::new(),
            wall,
            links: handles,
            bound,
            scratch: Vec::new(),
        };
        me.step();
        Ok(me)
    }

    /// Number of links.
    pub fn num_links(&self) -> usize {
        self.links.len()
    }

    /// The options in use.
    pub fn options(&self) -> &PhysicsOptions {
        &self.opts
    }

    /// The centreline filter, if any.
    pub fn bound(&self) -> Option<&CentrelineBound> {
        self.bound.as_ref()
    }

    /// Diagnostics: number of links that went through rapier in the last evaluation (the others
    /// were proved clear by the centreline filter).
    pub fn active_links(&self) -> usize {
        self.links.iter().filter(|l| l.active).count()
    }

    /// Diagnostics: number of (non-empty) link–wall contact manifolds, i.e. wall triangles within
    /// the prediction distance of some link, and their total number of contact points (links
    /// that went through rapier in the last evaluation).
    pub fn manifold_stats(&self) -> (usize, usize) {
        let (mut m, mut p) = (0, 0);
        for l in self.links.iter().filter(|l| l.active) {
            if let Some(pair) = self.narrow_phase.contact_pair(l.collider, self.wall) {
                m += pair.manifolds().len();
                p += pair
                    .manifolds()
                    .iter()
                    .map(|x| x.points.len())
                    .sum::<usize>();
            }
        }
        (m, p)
    }

    fn step(&mut self) {
        self.pipeline.step(
            self.opts.prediction_distance,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &(),
            &(),
        );
    }

    /// Move every link to the given pose (kinematic target) and report rapier's contacts for this configuration.
    ///
    /// The poses are applied with `set_position` and the collision pipeline is stepped before the
    /// contacts are read, so they belong to *these* poses (no lag, no stale manifolds). A link
    /// whose length or radius changed gets a new capsule shape. With a [`CentrelineBound`], links
    /// proved clear of the wall by more than the prediction distance are not moved (see
    /// [`Self::with_bound`]). `out` is cleared and filled with one [`LinkContact`] per link, in
    /// order. Errors (nothing is moved) if the number of links differs from [`Self::new`]'s or a
    /// link has non-finite coordinates or a non-positive radius.
    pub fn evaluate(
        &mut self,
        links: &[Capsule],
        out: &mut Vec<LinkContact>,
    ) -> Result<(), PhysicsError> {
        if links.len() != self.links.len() {
            return Err(PhysicsError::LinkCount {
                expected: self.links.len(),
                got: links.len(),
            });
        }
        for (i, l) in links.iter().enumerate() {
            validate_link(i, l)?;
        }
        let pred = self.opts.prediction_distance;
        let filter = self
            .bound
            .as_ref()
            .filter(|_| self.opts.contact_tolerance < pred);
        let mut any_active = false;
        for (l, st) in links.iter().zip(self.links.iter_mut()) {
            st.lower = filter.map_or(f64::NEG_INFINITY, |b| b.clearance_lower_bound(l));
            // (a NaN bound, impossible for validated links, would keep the link in rapier)
            st.active = st.lower <= pred + FILTER_MARGIN || st.lower.is_nan();
            if !st.active {
                continue;
            }
            any_active = true;
            let (pose, h) = capsule_pose(l);
            if h != st.half_height || l.radius != st.radius {
                if let Some(co) = self.colliders.get_mut(st.collider) {
                    // In place (the collider owns its shape: no allocation).
                    match co.shape_mut().as_capsule_mut() {
                        Some(cap) => *cap = ParryCapsule::new_y(h, l.radius),
                        None => co.set_shape(SharedShape::capsule_y(h, l.radius)),
                    }
                }
                st.half_height = h;
                st.radius = l.radius;
            }
            if let Some(rb) = self.bodies.get_mut(st.body) {
                rb.set_position(pose, false);
            }
        }
        if any_active {
            self.step();
        }
        self.read_contacts(links, out);
        Ok(())
    }

    /// Fills `out` from the current manifolds (see [`LinkContact`]); filtered links report their
    /// lower bound (or, with [`ClearanceMode::Exact`], the exact distance).
    fn read_contacts(&mut self, links: &[Capsule], out: &mut Vec<LinkContact>) {
        out.clear();
        let pred = self.opts.prediction_distance;
        let mut scratch = std::mem::take(&mut self.scratch);
        for (l, st) in links.iter().zip(&self.links) {
            let mut min_dist = f64::INFINITY;
            if st.active
                && let Some(pair) = self.narrow_phase.contact_pair(st.collider, self.wall)
            {
                for m in pair.manifolds() {
                    for p in &m.points {
                        min_dist = min_dist.min(p.dist);
                    }
                }
            }
            let clearance = if min_dist < pred {
                min_dist
            } else {
                match self.opts.clearance {
                    ClearanceMode::Bounded if st.active => pred,
                    ClearanceMode::Bounded => st.lower,
                    ClearanceMode::Exact => self
                        .distance_query(l, &mut scratch)
                        .unwrap_or(pred.max(st.lower)),
                }
            };
            out.push(LinkContact {
                clearance,
                in_contact: clearance <= self.opts.contact_tolerance,
                penetration: (-min_dist).max(0.0),
            });
        }
        self.scratch = scratch;
    }

    /// Exact capsule–wall distance (≥ 0) by branch and bound over the triangles: lower bound
    /// `lb_k = dist(segment, plane_k) − r` (0 − r if the segment meets the plane), visited in
    /// increasing `lb_k`, each an exact parry distance (GJK) until `lb_k ≥ best`.
    /// (Parry's own `query::distance` on the whole trimesh is ~100× slower here: the wall's long
    /// thin facets make its BVH bounds useless for a link near the axis.)
    fn distance_query(&self, link: &Capsule, scratch: &mut Vec<(f64, u32)>) -> Option<f64> {
        let wall = self.colliders.get(self.wall)?;
        let mesh = wall.shape().as_trimesh()?;
        let (pose, h) = capsule_pose(link);
        let cap = ParryCapsule::new_y(h, link.radius);
        let pos_mc = wall.position().inv_mul(&pose);
        let (a, b) = (
            pos_mc.transform_point(cap.segment.a),
            pos_mc.transform_point(cap.segment.b),
        );
        scratch.clear();
        for id in 0..mesh.num_triangles() as u32 {
            let tri = mesh.triangle(id);
            let n = tri.scaled_normal();
            let nn = n.length();
            let plane = if nn > 0.0 {
                let (da, db) = ((a - tri.a).dot(n) / nn, (b - tri.a).dot(n) / nn);
                if da * db > 0.0 {
                    da.abs().min(db.abs())
                } else {
                    0.0
                }
            } else {
                0.0
            };
            scratch.push((plane - cap.radius, id));
        }
        scratch.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
        let mut best = f64::INFINITY;
        for &(lb, id) in scratch.iter() {
            if lb >= best {
                break;
            }
            let tri = mesh.triangle(id);
            if let Ok(d) = DefaultQueryDispatcher.distance(&pos_mc, &tri, &cap) {
                best = best.min(d.distance);
            }
        }
        best.is_finite().then_some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::pipe::Pipe;
    use std::f64::consts::PI;

    const R: f64 = 0.04;
    const N: usize = 64;

    fn wall() -> TriMesh {
        Pipe::straight(R, Point3::origin(), Vector3::z(), 1.0)
            .unwrap()
            .wall_mesh(N, 0.1)
            .unwrap()
    }

    /// Exact clearance of a capsule to the N-facet prism (faces at distance R from the axis),
    /// for a segment inside it: `min_k (R − max(a·u_k, b·u_k)) − r`, with `u_k` the facet normals
    /// at angles `2π(k + ½)/N` (vertices at `2πk/N`).
    fn exact_clearance(c: &Capsule) -> f64 {
        let mut best = f64::INFINITY;
        for k in 0..N {
            let th = 2.0 * PI * (k as f64 + 0.5) / N as f64;
            let u = Vector3::new(th.cos(), th.sin(), 0.0);
            let d = R - c.a.coords.dot(&u).max(c.b.coords.dot(&u));
            best = best.min(d);
        }
        best - c.radius
    }

    /// A vertical capsule of radius 10 mm, length 30 mm, facing the middle of facet 0 with
    /// `clearance` to it.
    fn capsule_at(clearance: f64, z: f64) -> Capsule {
        let th = PI / N as f64;
        let u = Vector3::new(th.cos(), th.sin(), 0.0);
        let r = 0.01;
        let off = R - r - clearance;
        Capsule {
            a: Point3::from(u * off + Vector3::z() * z),
            b: Point3::from(u * off + Vector3::z() * (z + 0.03)),
            radius: r,
        }
    }

    fn eval1(pc: &mut PhysicsContact, c: Capsule) -> LinkContact {
        let mut out = Vec::new();
        pc.evaluate(&[c], &mut out).unwrap();
        out[0]
    }

    #[test]
    fn known_distances_match_faceted_geometry() {
        let combos = [
            (WallSides::TwoSided, ClearanceMode::Bounded),
            (WallSides::TwoSided, ClearanceMode::Exact),
            (WallSides::OneSided, ClearanceMode::Bounded),
        ];
        let kernels = [
            ManifoldKernel::NearestFacet,
            ManifoldKernel::ExactFacets,
            ManifoldKernel::ExactTriangles,
            ManifoldKernel::Gjk,
        ];
        for ((sides, mode), kernel) in combos
            .into_iter()
            .flat_map(|c| kernels.into_iter().map(move |k| (c, k)))
        {
            let opts = PhysicsOptions {
                wall_sides: sides,
                clearance: mode,
                kernel,
                ..Default::default()
            };
            let pred = opts.prediction_distance;
            let far = capsule_at(0.02, 0.5);
            let mut pc = PhysicsContact::new(&wall(), &[far], &opts).unwrap();
            for clearance in [
                2e-2, 5e-4, 1e-4, 5e-5, 1e-6, 0.0, -1e-6, -5e-5, -1e-3, -5e-3,
            ] {
                let c = capsule_at(clearance, 0.5);
                assert!((exact_clearance(&c) - clearance).abs() < 1e-12);
                let lc = eval1(&mut pc, c);
                assert_eq!(
                    lc.in_contact,
                    clearance <= 0.0,
                    "{sides:?} {clearance}: {lc:?}"
                );
                assert!(
                    (lc.penetration - (-clearance).max(0.0)).abs() < 1e-9,
                    "{sides:?} {clearance}: {lc:?}"
                );
                let expected = match mode {
                    ClearanceMode::Bounded if clearance >= pred => pred,
                    _ => clearance,
                };
                assert!(
                    (lc.clearance - expected).abs() < 1e-9,
                    "{sides:?} {mode:?} {lc:?}"
                );
            }
        }
    }

    #[test]
    fn tilted_and_off_centre_capsules() {
        // Random-ish poses near the wall: compare with the exact prism geometry.
        for kernel in [
            ManifoldKernel::ExactFacets,
            ManifoldKernel::ExactTriangles,
            ManifoldKernel::Gjk,
        ] {
            tilted_and_off_centre_capsules_with(kernel);
        }
    }

    fn tilted_and_off_centre_capsules_with(kernel: ManifoldKernel) {
        let opts = PhysicsOptions {
            clearance: ClearanceMode::Exact,
            kernel,
            ..Default::default()
        };
        let mut pc = PhysicsContact::new(&wall(), &[capsule_at(0.02, 0.5)], &opts).unwrap();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let th = rnd() * 2.0 * PI;
            let rho = R - 0.01 - 0.002 + rnd() * 0.004; // clearance in [−2, 2] mm
            let z = 0.2 + rnd() * 0.6;
            let a = Point3::new(rho * th.cos(), rho * th.sin(), z);
            let dir = Vector3::new(rnd() - 0.5, rnd() - 0.5, 2.0).normalize();
            let mut b = a + dir * 0.03;
            // Keep b at most as far out as a so the capsule stays near-vertical, inside.
            let rb = (b.x * b.x + b.y * b.y).sqrt();
            if rb > rho {
                b.x *= rho / rb;
                b.y *= rho / rb;
            }
            let c = Capsule { a, b, radius: 0.01 };
            let ex = exact_clearance(&c);
            let lc = eval1(&mut pc, c);
            assert!((lc.clearance - ex).abs() < 1e-9, "{ex} vs {lc:?}");
            assert!(
                (lc.penetration - (-ex).max(0.0)).abs() < 1e-9,
                "{ex} vs {lc:?}"
            );
            assert_eq!(lc.in_contact, ex <= 1e-9, "{ex} vs {lc:?}");
        }
    }

    #[test]
    fn contact_in_same_call_and_lost_immediately() {
        let mut pc = PhysicsContact::new(
            &wall(),
            &[capsule_at(0.02, 0.5)],
            &PhysicsOptions::default(),
        )
        .unwrap();
        let lc = eval1(&mut pc, capsule_at(0.02, 0.5));
        assert!(!lc.in_contact);
        assert_eq!(lc.clearance, 1e-4); // Bounded: the prediction distance.
        // Move into contact: reported by this very call.
        let lc = eval1(&mut pc, capsule_at(-5e-5, 0.5));
        assert!(
            lc.in_contact && (lc.penetration - 5e-5).abs() < 1e-9,
            "{lc:?}"
        );
        // Tiny moves (well under parry's 1 mm / 1° manifold-reuse window) update the depth.
        for k in 1..20 {
            let d = -5e-5 + k as f64 * 1e-6;
            let lc = eval1(&mut pc, capsule_at(d, 0.5 + k as f64 * 1e-5));
            assert!((lc.penetration - (-d).max(0.0)).abs() < 1e-9, "{d}: {lc:?}");
        }
        // Move away slightly: no stale manifold.
        let lc = eval1(&mut pc, capsule_at(1e-6, 0.5));
        assert!(!lc.in_contact && lc.penetration == 0.0, "{lc:?}");
        assert!((lc.clearance - 1e-6).abs() < 1e-9, "{lc:?}");
        // Into contact, then far away.
        let lc = eval1(&mut pc, capsule_at(-1e-4, 0.5));
        assert!(lc.in_contact);
        let lc = eval1(&mut pc, capsule_at(0.02, 0.5));
        assert!(!lc.in_contact && lc.penetration == 0.0, "{lc:?}");
        // Sliding along the wall in contact: the contact follows.
        for k in 0..50 {
            let z = 0.2 + k as f64 * 0.004;
            let lc = eval1(&mut pc, capsule_at(-2e-5, z));
            assert!(
                lc.in_contact && (lc.penetration - 2e-5).abs() < 1e-9,
                "{z}: {lc:?}"
            );
        }
    }

    #[test]
    fn small_rotations_and_slides_are_not_reprojected() {
        // Parry reuses a manifold for moves < 1 mm / 1° and only re-projects its old points;
        // with the wall dispatcher every call is a fresh query, exact to 1e-9 here.
        let opts = PhysicsOptions::default();
        let base = capsule_at(-1e-4, 0.5);
        let mut pc = PhysicsContact::new(&wall(), &[base], &opts).unwrap();
        let th = PI / N as f64;
        let u = Vector3::new(th.cos(), th.sin(), 0.0);
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            // Rock the capsule about its lower end by up to ±0.8° and slide it by ≤ 0.3 mm.
            let ang = 0.8f64.to_radians() * (k as f64 * 0.37).sin();
            let slide = 3e-4 * (k as f64 * 0.21).cos();
            let a = base.a + Vector3::z() * slide;
            let dir = Vector3::z() * ang.cos() - u * ang.sin();
            let c = Capsule {
                a,
                b: a + dir * 0.03,
                radius: base.radius,
            };
            let ex = exact_clearance(&c);
            let lc = eval1(&mut pc, c);
            worst = worst.max((lc.clearance - ex).abs());
            assert!(
                (lc.penetration - (-ex).max(0.0)).abs() < 1e-9,
                "{k}: {ex} vs {lc:?}"
            );
        }
        assert!(worst < 1e-9, "worst clearance error {worst}");
    }

    #[test]
    fn winding_matters_only_when_one_sided() {
        let mut flipped = wall();
        for t in &mut flipped.indices {
            t.swap(1, 2);
        }
        let c = capsule_at(-5e-5, 0.5);
        for (sides, expect_contact) in [(WallSides::TwoSided, true), (WallSides::OneSided, false)] {
            let opts = PhysicsOptions {
                wall_sides: sides,
                ..Default::default()
            };
            let mut pc = PhysicsContact::new(&flipped, &[c], &opts).unwrap();
            let lc = eval1(&mut pc, c);
            assert_eq!(lc.in_contact, expect_contact, "{sides:?}: {lc:?}");
            if expect_contact {
                assert!((lc.penetration - 5e-5).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn dispatcher_is_symmetric() {
        // Rapier may hand the pair as (wall, link) or (link, wall): both give the same distances.
        let w = wall();
        let verts: Vec<Vector> = w.vertices.iter().map(to_glam).collect();
        let mesh = SharedShape::trimesh(verts, w.indices.clone()).unwrap();
        let c = capsule_at(-3e-5, 0.5);
        let (pose, h) = capsule_pose(&c);
        let cap = SharedShape::capsule_y(h, c.radius);
        let min_dist = |ms: &[ContactManifold<ContactManifoldData, ContactData>]| {
            ms.iter()
                .flat_map(|m| m.points.iter().map(|p| p.dist))
                .fold(f64::INFINITY, f64::min)
        };
        let (mut m1, mut m2) = (Vec::new(), Vec::new());
        let (mut w1, mut w2) = (None, None);
        let d = WallDispatcher::default();
        d.contact_manifolds(&pose, &*mesh, &*cap, 1e-4, &mut m1, &mut w1)
            .unwrap();
        d.contact_manifolds(&pose.inverse(), &*cap, &*mesh, 1e-4, &mut m2, &mut w2)
            .unwrap();
        assert!(!m1.is_empty() && m1.len() == m2.len());
        assert!((min_dist(&m1) + 3e-5).abs() < 1e-9, "{}", min_dist(&m1));
        assert!((min_dist(&m2) + 3e-5).abs() < 1e-9, "{}", min_dist(&m2));
    }

    #[test]
    fn shape_changes_and_multiple_links() {
        let links = [capsule_at(0.02, 0.2), capsule_at(0.02, 0.5)];
        let mut pc = PhysicsContact::new(&wall(), &links, &PhysicsOptions::default()).unwrap();
        let mut out = Vec::new();
        // Link 1 grows its radius into the wall; link 0 unchanged.
        let mut l1 = capsule_at(0.0, 0.5);
        l1.radius = 0.0101;
        pc.evaluate(&[links[0], l1], &mut out).unwrap();
        assert!(!out[0].in_contact);
        assert!(out[1].in_contact && (out[1].penetration - 1e-4).abs() < 1e-9);
        // Length change.
        let mut l1 = capsule_at(-3e-5, 0.5);
        l1.b.z += 0.05;
        pc.evaluate(&[links[0], l1], &mut out).unwrap();
        assert!(out[1].in_contact && (out[1].penetration - 3e-5).abs() < 1e-9);
        // Degenerate (sphere) link.
        let mut l1 = capsule_at(-3e-5, 0.5);
        l1.b = l1.a;
        pc.evaluate(&[links[0], l1], &mut out).unwrap();
        assert!(out[1].in_contact && (out[1].penetration - 3e-5).abs() < 1e-9);
    }

    #[test]
    fn errors_not_panics() {
        let w = wall();
        let ok = [capsule_at(0.02, 0.5)];
        let bad_mesh = TriMesh {
            vertices: vec![Point3::origin()],
            indices: vec![[0, 1, 2]],
        };
        assert!(PhysicsContact::new(&bad_mesh, &ok, &PhysicsOptions::default()).is_err());
        assert!(PhysicsContact::new(&TriMesh::default(), &ok, &PhysicsOptions::default()).is_err());
        let bad = PhysicsOptions {
            prediction_distance: 0.0,
            ..Default::default()
        };
        assert!(PhysicsContact::new(&w, &ok, &bad).is_err());
        let mut pc = PhysicsContact::new(&w, &ok, &PhysicsOptions::default()).unwrap();
        let mut out = Vec::new();
        let e = pc.evaluate(&[], &mut out).unwrap_err();
        assert!(matches!(e, PhysicsError::LinkCount { .. }));
        let mut c = ok[0];
        c.radius = -1.0;
        let e = pc.evaluate(&[c], &mut out).unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
        let mut c = ok[0];
        c.a.x = f64::NAN;
        assert!(pc.evaluate(&[c], &mut out).is_err());
    }

    /// Deterministic uniform numbers in [0, 1).
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A random link near the wall of `pipe`: a point at arc length `s` of the centreline, at
    /// angle θ around it and at a distance that gives a (true-circle) clearance in
    /// [−0.3 mm, 1.2 mm] (a tenth of the links far from the wall), its core segment (0–8 mm,
    /// some spheres) along the local tangent tilted by up to ~0.3 rad.
    fn random_link(pipe: &Pipe, rng: &mut Lcg, radius: f64) -> Capsule {
        let l = pipe.centreline.length();
        let s = 0.05 * l + 0.9 * l * rng.next();
        let (c, f) = pipe.centreline.frame_at(s);
        let th = 2.0 * PI * rng.next();
        let u = f.normal * th.cos() + f.binormal * th.sin();
        let clearance = if rng.next() < 0.1 {
            2e-3 + 5e-3 * rng.next()
        } else {
            -3e-4 + 1.5e-3 * rng.next()
        };
        let len = if rng.next() < 0.15 {
            0.0
        } else {
            8e-3 * rng.next()
        };
        let tilt = 0.3 * (rng.next() - 0.5);
        let side = f.tangent.cross(&u);
        let dir = (f.tangent + u * tilt + side * 0.3 * (rng.next() - 0.5)).normalize();
        let mid = c + u * (pipe.radius - radius - clearance);
        Capsule {
            a: mid - dir * (len / 2.0),
            b: mid + dir * (len / 2.0),
            radius,
        }
    }

    fn test_pipes() -> Vec<(&'static str, Pipe, usize, f64)> {
        let r = 0.02625;
        let elbow = Pipe::elbow(
            r,
            Point3::new(0.01, -0.02, 0.0),
            Vector3::z(),
            Vector3::x(),
            crate::geometry::pipe::ElbowSpec {
                run_in: 0.2,
                bend_radius: 0.1,
                angle: PI / 2.0,
                run_out: 0.2,
            },
        )
        .unwrap();
        let vertical = Pipe::straight(r, Point3::origin(), Vector3::z(), 1.5).unwrap();
        let inclined = Pipe::straight(
            r,
            Point3::new(0.1, 0.2, 0.3),
            Vector3::new(1.0, 0.5, 2.0),
            1.0,
        )
        .unwrap();
        vec![
            ("vertical 64", vertical.clone(), 64, 0.01),
            ("vertical 256", vertical, 256, 0.01),
            ("inclined 64", inclined, 64, 0.01),
            ("elbow 64", elbow.clone(), 64, 0.005),
            ("elbow 32 coarse", elbow, 32, 0.03),
        ]
    }

    #[test]
    fn prism_scan_never_misses_a_candidate() {
        // The prism arcs of the plane scan against every face tested one by one, on random
        // links of the test walls and links anywhere in the pipe's cross-section: the same
        // candidates. Straight walls are prisms (and their arcs hold few faces); bends are not.
        let mut rng = Lcg(5);
        for (name, pipe, facets, step) in test_pipes() {
            let wall = pipe.wall_mesh(facets, step).unwrap();
            let mesh = parry::shape::TriMesh::new(
                wall.vertices.iter().map(to_glam).collect(),
                wall.indices.clone(),
            )
            .unwrap();
            let disp = WallDispatcher::new(Some(&mesh), ManifoldKernel::NearestFacet);
            let straight = pipe.centreline.segments().len() == 1;
            let Some(scan) = disp.scan.as_deref() else {
                assert!(!straight, "{name}");
                continue; // culled by the BVH
            };
            assert_eq!(scan.prism.is_some(), straight, "{name}");
            let mut got = Vec::new();
            let (mut visited, mut total) = (0, 0);
            for radius in [0.016, 0.01, 0.001, 0.026] {
                for k in 0..400 {
                    let mut l = random_link(&pipe, &mut rng, radius);
                    if k % 4 == 0 {
                        // anywhere, even beyond the wall
                        let (c, _) = pipe.centreline.frame_at(pipe.centreline.length() / 2.0);
                        let mut r3 = || Vector3::new(rng.next(), rng.next(), rng.next());
                        l.a = c + (r3() - Vector3::repeat(0.5)) * 0.08;
                        l.b = l.a + (r3() - Vector3::repeat(0.5)) * 0.02;
                    }
                    let (a, b, margin) = (to_glam(&l.a), to_glam(&l.b), radius + 1e-4);
                    got.clear();
                    scan.candidates(a, b, margin, &mut got);
                    got.sort_unstable();
                    let want: Vec<u32> = scan
                        .ids
                        .iter()
                        .copied()
                        .filter(|&id| !plane_culls(&disp.faces[id as usize], a, b, margin))
                        .collect();
                    assert_eq!(got, want, "{name} {l:?}");
                    if let Some(prism) = &scan.prism {
                        prism.visit(a, b, margin, |_| visited += 1);
                        total += scan.ids.len();
                    }
                }
            }
            if total > 0 {
                let frac = visited as f64 / total as f64;
                assert!(
                    frac < 0.35,
                    "{name}: {:.0} % of the faces visited",
                    100.0 * frac
                );
            }
        }
    }

    #[test]
    fn kernels_agree_with_parry_on_random_links() {
        // NearestFacet / ExactFacets / ExactTriangles vs parry's GJK manifolds, link by link: the same contact
        // state, clearance and penetration (1e-9 m), on straight and bent walls.
        let mut rng = Lcg(7);
        for (name, pipe, facets, step) in test_pipes() {
            let wall = pipe.wall_mesh(facets, step).unwrap();
            for radius in [0.016, 0.01] {
                let links: Vec<Capsule> = (0..24)
                    .map(|_| random_link(&pipe, &mut rng, radius))
                    .collect();
                let model = |kernel| {
                    let opts = PhysicsOptions {
                        kernel,
                        ..Default::default()
                    };
                    PhysicsContact::new(&wall, &links, &opts).unwrap()
                };
                let mut gjk = model(ManifoldKernel::Gjk);
                let mut tri = model(ManifoldKernel::ExactTriangles);
                let mut fac = model(ManifoldKernel::ExactFacets);
                let mut near = model(ManifoldKernel::NearestFacet);
                let (mut og, mut ot, mut of) = (Vec::new(), Vec::new(), Vec::new());
                let mut on = Vec::new();
                let mut touching = 0;
                for _ in 0..20 {
                    let links: Vec<Capsule> = (0..24)
                        .map(|_| random_link(&pipe, &mut rng, radius))
                        .collect();
                    gjk.evaluate(&links, &mut og).unwrap();
                    tri.evaluate(&links, &mut ot).unwrap();
                    fac.evaluate(&links, &mut of).unwrap();
                    near.evaluate(&links, &mut on).unwrap();
                    for (((g, t), f), n) in og.iter().zip(&ot).zip(&of).zip(&on) {
                        for x in [t, f, n] {
                            assert_eq!(g.in_contact, x.in_contact, "{name}: {g:?} vs {x:?}");
                            assert!(
                                (g.clearance - x.clearance).abs() < 1e-9,
                                "{name}: {g:?} vs {x:?}"
                            );
                            assert!(
                                (g.penetration - x.penetration).abs() < 1e-9,
                                "{name}: {g:?} vs {x:?}"
                            );
                        }
                        touching += usize::from(g.in_contact);
                    }
                }
                assert!(touching > 50, "{name}: only {touching} contacts");
                // Facets halve the manifolds on straight runs; the nearest facet leaves at most
                // one per link on them.
                let (mf, mt) = (fac.manifold_stats().0, tri.manifold_stats().0);
                assert!(mf <= mt, "{name}: {mf} vs {mt}");
                let mn = near.manifold_stats().0;
                assert!(mn <= mf, "{name}: {mn} vs {mf}");
                if pipe.centreline.segments().len() == 1 {
                    assert!(mn <= links.len(), "{name}: {mn} manifolds");
                }
            }
        }
    }

    #[test]
    fn exact_manifolds_match_parry_pointwise() {
        // One triangle (a long facet half, as on a straight run, or a small one) against random
        // capsules near it: the exact kernel's manifold and parry's GJK manifold are both empty
        // or have the same point distances (as sets, within 1e-9 m).
        let mut rng = Lcg(99);
        let tris = [
            Triangle::new(
                Vector::new(0.0, 0.0, 0.0),
                Vector::new(0.0026, 0.0, 1.5),
                Vector::new(0.0026, 0.0, 0.0),
            ),
            Triangle::new(
                Vector::new(0.0, 0.0, 0.0),
                Vector::new(0.01, 0.0, 0.0),
                Vector::new(0.003, 0.0, 0.008),
            ),
        ];
        let (mut compared, mut same_count) = (0, 0);
        for tri in tris {
            let n = tri.scaled_normal().normalize();
            let centre = (tri.a + tri.b + tri.c) / 3.0;
            for _ in 0..3000 {
                let r = 0.016;
                let h = 0.004 * rng.next();
                let clearance = -2e-4 + 5e-4 * rng.next();
                let side = if rng.next() < 0.5 { 1.0 } else { -1.0 };
                let off = Vector::new(0.006 * (rng.next() - 0.5), 0.0, 0.012 * (rng.next() - 0.5));
                let dir = Vector::new(rng.next() - 0.5, 0.4 * (rng.next() - 0.5), rng.next() - 0.5)
                    .normalize();
                let mid = centre + off + n * side * (r + clearance);
                let rot = Rotation::from_rotation_arc(Vector::Y, dir);
                let pose = Pose::from_parts(mid, rot);
                let cap = ParryCapsule::new_y(h, r);
                for flipped in [false, true] {
                    let mut mg: ContactManifold<ContactManifoldData, ContactData> =
                        ContactManifold::with_data(0, 0, ContactManifoldData::default());
                    let mut me = mg.clone();
                    let (pos_mc, pos_cm) = (pose, pose.inverse());
                    if flipped {
                        DefaultQueryDispatcher
                            .contact_manifold_convex_convex(
                                &pos_cm, &cap, &tri, None, None, 1e-4, &mut mg,
                            )
                            .unwrap();
                    } else {
                        DefaultQueryDispatcher
                            .contact_manifold_convex_convex(
                                &pos_mc, &tri, &cap, None, None, 1e-4, &mut mg,
                            )
                            .unwrap();
                    }
                    let (a, b) = (
                        pos_mc.transform_point(cap.segment.a),
                        pos_mc.transform_point(cap.segment.b),
                    );
                    let Some(cl) = segment_triangle_closest(a, b, &tri) else {
                        continue; // core segment touching the triangle: parry's EPA
                    };
                    exact_face_capsule_manifold(
                        &pos_mc,
                        &pos_cm,
                        Some(&PolygonalFeature::from(tri)),
                        cl,
                        &cap,
                        flipped,
                        1e-4,
                        &mut me,
                    );
                    assert_eq!(
                        mg.points.is_empty(),
                        me.points.is_empty(),
                        "{:?} vs {:?}",
                        mg.points.iter().map(|p| p.dist).collect::<Vec<_>>(),
                        me.points.iter().map(|p| p.dist).collect::<Vec<_>>()
                    );
                    if mg.points.is_empty() {
                        continue;
                    }
                    let min = |m: &ContactManifold<ContactManifoldData, ContactData>| {
                        m.points
                            .iter()
                            .map(|p| p.dist)
                            .fold(f64::INFINITY, f64::min)
                    };
                    assert!(
                        (min(&mg) - min(&me)).abs() < 1e-9,
                        "{} vs {}",
                        min(&mg),
                        min(&me)
                    );
                    let mut dg: Vec<f64> = mg.points.iter().map(|p| p.dist).collect();
                    let mut de: Vec<f64> = me.points.iter().map(|p| p.dist).collect();
                    dg.sort_by(f64::total_cmp);
                    de.sort_by(f64::total_cmp);
                    // Same distances as sets (in degenerate parallel configurations the
                    // clipping may repeat a point: the counts can differ by duplicates).
                    let covered = |x: &[f64], y: &[f64]| {
                        x.iter().all(|p| y.iter().any(|q| (p - q).abs() < 1e-9))
                    };
                    assert!(covered(&dg, &de) && covered(&de, &dg), "{dg:?} vs {de:?}");
                    same_count += usize::from(dg.len() == de.len());
                    compared += 1;
                }
            }
        }
        assert!(compared > 1000, "{compared}");
        // (GJK stops at a tolerance: near-parallel cases clip along a slightly different axis,
        // which may add or drop a repeated point; the distances are the same.)
        assert!(same_count > compared / 2, "{same_count} of {compared}");
    }

    #[test]
    fn centreline_filter_never_changes_contacts() {
        // The filter only skips links that cannot have a manifold point: contact state and
        // penetration are identical with and without it on random configurations (straight,
        // inclined, bent walls), and the bound it reports never exceeds the exact clearance.
        let mut rng = Lcg(2024);
        for (name, pipe, facets, step) in test_pipes() {
            let wall = pipe.wall_mesh(facets, step).unwrap();
            let bound = CentrelineBound::for_wall_mesh(&pipe, facets, step);
            for radius in [0.016, 0.01] {
                let links: Vec<Capsule> = (0..30)
                    .map(|_| random_link(&pipe, &mut rng, radius))
                    .collect();
                let opts = PhysicsOptions::default();
                let exact = PhysicsOptions {
                    clearance: ClearanceMode::Exact,
                    ..Default::default()
                };
                let mut plain = PhysicsContact::new(&wall, &links, &opts).unwrap();
                let mut filtered =
                    PhysicsContact::with_bound(&wall, &links, &opts, Some(bound.clone())).unwrap();
                let mut reference = PhysicsContact::new(&wall, &links, &exact).unwrap();
                let (mut op, mut of, mut or) = (Vec::new(), Vec::new(), Vec::new());
                let (mut skipped, mut touching) = (0, 0);
                for _ in 0..30 {
                    let links: Vec<Capsule> = (0..30)
                        .map(|_| random_link(&pipe, &mut rng, radius))
                        .collect();
                    plain.evaluate(&links, &mut op).unwrap();
                    filtered.evaluate(&links, &mut of).unwrap();
                    reference.evaluate(&links, &mut or).unwrap();
                    skipped += links.len() - filtered.active_links();
                    for (i, ((p, f), r)) in op.iter().zip(&of).zip(&or).enumerate() {
                        assert_eq!(
                            p.in_contact, f.in_contact,
                            "{name} link {i}: {p:?} vs {f:?}"
                        );
                        assert_eq!(
                            p.penetration, f.penetration,
                            "{name} link {i}: {p:?} vs {f:?}"
                        );
                        if p.clearance < opts.prediction_distance {
                            assert_eq!(p.clearance, f.clearance, "{name} link {i}");
                        } else {
                            assert!(f.clearance >= opts.prediction_distance, "{name} {f:?}");
                            assert!(f.clearance <= r.clearance + 1e-12, "{name}: {f:?} vs {r:?}");
                        }
                        touching += usize::from(p.in_contact);
                    }
                }
                assert!(
                    skipped > 100 && touching > 50,
                    "{name}: {skipped} skipped, {touching} touching"
                );
            }
        }
    }

    #[test]
    fn wall_mesh_inset_bounds_bend_triangles() {
        // Every point of the elbow's (coarse) mesh is at least r − inset from the centreline:
        // sampled on a grid of barycentric coordinates of every triangle.
        for (_, pipe, facets, step) in test_pipes() {
            let mesh = pipe.wall_mesh(facets, step).unwrap();
            let inset = pipe.wall_mesh_inset(facets, step);
            let mut worst = f64::INFINITY;
            for i in 0..mesh.indices.len() {
                let [a, b, c] = mesh.triangle(i);
                for u in 0..=6 {
                    for v in 0..=(6 - u) {
                        let (u, v) = (u as f64 / 6.0, v as f64 / 6.0);
                        let p = a + (b - a) * u + (c - a) * v;
                        worst = worst.min(pipe.distance_to_centreline(&p) - (pipe.radius - inset));
                    }
                }
            }
            assert!(worst >= -1e-12, "mesh {worst} inside the inset bound");
        }
    }

    #[test]
    fn face_segment_contacts_is_parrys_clipping() {
        // Bitwise the same points as parry's PolygonalFeature::contacts, for triangle and quad
        // faces against segments, in both orders, on random poses and separating axes.
        let mut rng = Lcg(5);
        let mut v = || Vector::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5);
        let quad = PolygonalFeature {
            vertices: [
                Vector::new(0.0, 0.0, 0.0),
                Vector::new(0.003, 0.0, 0.0),
                Vector::new(0.003, 0.0, 0.02),
                Vector::new(0.0, 0.0, 0.02),
            ],
            vids: [0, 1, 2, 3].map(PackedFeatureId::vertex),
            eids: [0, 1, 2, 3].map(PackedFeatureId::edge),
            fid: PackedFeatureId::face(0),
            num_vertices: 4,
        };
        let tri = PolygonalFeature::from(Triangle::new(
            Vector::new(0.0, 0.0, 0.0),
            Vector::new(0.01, 0.0, 0.0),
            Vector::new(0.003, 0.0, 0.008),
        ));
        let mut nonempty = 0;
        for k in 0..20000 {
            let seg = PolygonalFeature::from(parry::shape::Segment::new(
                Vector::new(0.0, -0.005, 0.0),
                Vector::new(0.0, 0.005 * (k % 3) as f64, 0.0),
            ));
            let face = if k % 2 == 0 { &quad } else { &tri };
            let rot = Rotation::from_scaled_axis(v() * 6.0);
            let pos12 = Pose::from_parts(v() * 0.02, rot);
            // Mostly near the face normal (+y or −y), sometimes anywhere.
            let axis = if k % 5 == 0 {
                v().normalize()
            } else {
                (Vector::new(0.0, 1.0, 0.0) + v() * 0.2).normalize()
            };
            for (f1, f2) in [(face, &seg), (&seg, face)] {
                let mut a: ContactManifold<ContactManifoldData, ContactData> =
                    ContactManifold::with_data(0, 0, ContactManifoldData::default());
                let mut b = a.clone();
                PolygonalFeature::contacts(
                    &pos12,
                    &pos12.inverse(),
                    axis,
                    axis,
                    f1,
                    f2,
                    &mut a,
                    false,
                );
                face_segment_contacts(&pos12, axis, f1, f2, &mut b);
                assert_eq!(a.points.len(), b.points.len());
                for (x, y) in a.points.iter().zip(&b.points) {
                    assert_eq!(x.local_p1, y.local_p1);
                    assert_eq!(x.local_p2, y.local_p2);
                    assert_eq!((x.fid1, x.fid2), (y.fid1, y.fid2));
                    assert_eq!(x.dist.to_bits(), y.dist.to_bits());
                }
                nonempty += usize::from(!a.points.is_empty());
            }
        }
        assert!(nonempty > 5000, "{nonempty}");
    }
}
