//! Contact model on top of rapier3d-f64 0.36: capsule links of the robot body against the
//! (static, triangle-mesh) inner wall of the pipe.
//!
//! This is the only module that talks to rapier; every glam (`glamx`) conversion lives in this
//! file. The public API uses nalgebra `f64` types.
//!
//! # Layout
//! * this file: [`PhysicsContact`], the rapier world (bodies, colliders, the collision pipeline)
//!   and the nalgebra → glam conversions;
//! * `types`: the public types (links, contact states, options, errors);
//! * `bound`: the exact centreline filter [`CentrelineBound`];
//! * `wall`: the wall dispatcher's data (`WallDispatcher`: faces, plane scan, kernel);
//! * `dispatcher`: its parry traits, the narrow phase's query dispatcher;
//! * `manifolds`: the wall–capsule contact manifolds (candidate faces, exact face manifolds,
//!   the nearest facet);
//! * `kernels`: the exact closest points of a core segment and a segment, a triangle or a
//!   convex polygon;
//! * `facets`: the wall's faces and facets, the plane bound, the plane scan and the nearest-facet
//!   search on a prism; `prism`: the regular-prism walls of straight runs and their arcs;
//! * `tests`, `tests/kernels`: the tests.
//!
//! What is parry's and what is ours: the clipping of a face against a core segment (the
//! manifold's points where the two features overlap along the separating direction) is parry's
//! public `PolygonalFeature::contacts`, called as it is; parry's GJK/EPA manifolds
//! (`DefaultQueryDispatcher`) remain for one-sided walls, [`ManifoldKernel::Gjk`] and a core
//! segment touching a face. Everything else here is this project's own, written from the
//! geometry: the closest-point kernels (segment–segment after Ericson, *Real-Time Collision
//! Detection* §5.1.9), the face manifold around the clipping (the separating direction, the
//! closest-point contact, the radius), the facets, the prism, the culling and the nearest-facet
//! search.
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
//!    [`Pipe::wall_mesh_inset`](crate::geometry::pipe::Pipe::wall_mesh_inset)), so a link's
//!    clearance to the mesh is at least `r − inset − max dist(core segment, centreline) − ρ`
//!    (the distance from the centreline is 1-Lipschitz; its maximum over the segment is bounded
//!    by [`Pipe::max_distance_on_segment`](crate::geometry::pipe::Pipe::max_distance_on_segment),
//!    exact for straight pipes: the analytic model's clearance). A link whose bound exceeds the
//!    prediction distance by more than [`FILTER_MARGIN`] cannot have a manifold point: it is not
//!    moved in rapier (its pair is not updated; its old manifolds are ignored) and reports the
//!    bound as clearance (`ClearanceMode::Exact` still queries the mesh). Every link that can
//!    touch goes through rapier. In `climb-straight` about 8 of the 35 links per evaluation.
//!    Tested: `centreline_filter_never_changes_contacts` (identical contact states and depths on
//!    random configurations, straight, inclined and bent walls), `wall_mesh_inset_bounds_bend_triangles`.
//! 2. **Straight runs are one mesh span**
//!    ([`Pipe::wall_mesh`](crate::geometry::pipe::Pipe::wall_mesh)): their facets are exact planes,
//!    so the 1.5 m pipe has 128 triangles instead of 19,200 at a 10 mm ring spacing (no BVH build,
//!    fewer candidates). Bends are still subdivided by `axial_step`.
//! 3. **Exact kernel** ([`ManifoldKernel`]): the manifold of a face and a capsule without
//!    parry's GJK step (80 % of the time of its `contact_manifold_pfm_pfm`): exact closest points
//!    of the core segment and the face (endpoint projections and segment–edge pairs), the
//!    separating direction between them, the clipping of the face against the core segment by
//!    parry's public `PolygonalFeature::contacts`, the closest-point contact and the radius.
//!    Distances equal parry's GJK ones within 1e-9 m (`kernels_agree_with_parry_on_random_links`,
//!    `exact_manifolds_match_parry_pointwise`; `clipping_keeps_the_part_of_a_segment_over_a_face`
//!    checks the clipped points against an independent clipping; the known-distance tests run
//!    every kernel). One-sided walls and core segments touching a face fall back to parry's
//!    GJK/EPA.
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
//!    prism (`prism::Prism`, a straight run) seeded by the facet nearest the segment's angle about the axis,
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
//! 8. **Inlining across the files**: the kernels and prism helpers called from another file of
//!    this module (`segment_polygon_closest`, `Prism::polar`/`arc`/`nearest`, `prism_nearest`,
//!    `CentrelineBound::clearance_lower_bound`) are `#[inline]`: a function of another file lands
//!    in another codegen unit and is not inlined otherwise (the split into files cost 2 % of the
//!    instructions without it).
//!
//! The clipping of a face against the core segment is parry's `PolygonalFeature::contacts`
//! (issue 14; it was a port of it before, bitwise the same points). It is off the default
//! path of a straight run, where `NearestFacet` keeps the closest-point contact only, so it
//! does not show in the figures.
//!
//! Measured (callgrind instructions per `run::simulate` of `examples/climb_probe`,
//! deterministic): before the exact kernel 64 facets ≈ 131 M, 256 facets ≈ 176 M; now (issue 14)
//! analytic 23.5 M, physics 64 facets 90.4 M (3.9×), 256 facets 88.7 M (3.8×) (the port and
//! one file: analytic 24.0 M, 90.6 M and 89.0 M). Criterion (`cargo bench --bench climb`, best
//! wall time of whole runs on the 2-core machine, load average ≈ 4.3): analytic ≈ 2.6 µs per
//! sample (≈ 375,000–385,000 samples/s); physics 64 facets ≈ 89,000–89,600 samples/s
//! (4.2–4.3×), 256 facets ≈ 88,600–91,700 samples/s (4.2×). What remains is mostly rapier's own
//! step (mass properties of moved bodies, broad-phase refit, pair bookkeeping, two joint sets
//! allocated per `CollisionPipeline::step`) and the shape computation shared with the analytic
//! model. Not kept: colliders without rigid bodies (`Collider::set_position`, collision groups
//! against link–link pairs) save 3.8 % of the instructions, so the kinematic link bodies stay;
//! a pool of spare manifolds (no gain); the BVH for one-span walls (the plane scan is cheaper);
//! skipping links whose capsule is bitwise unchanged (none are, in a gait).

//! # Validity
//! The reported distances are exact while the capsule's core segment stays inside the wall
//! (penetration < link radius). A segment that crosses the wall gives EPA depths of the segment
//! against single triangles, which are not the geometric penetration.

mod bound;
mod convert;
mod dispatcher;
pub mod dynamic;
mod facets;
mod kernels;
mod manifolds;
mod prism;
mod types;
mod wall;

#[cfg(test)]
mod tests;

pub use bound::{CentrelineBound, FILTER_MARGIN};
pub use types::{
    Capsule, ClearanceMode, LinkContact, ManifoldKernel, PhysicsError, PhysicsOptions, WallSides,
};

use nalgebra::{UnitQuaternion, Vector3};
use rapier3d_f64::dynamics::{IslandManager, RigidBodyBuilder, RigidBodyHandle, RigidBodySet};
use rapier3d_f64::geometry::{
    ActiveCollisionTypes, BroadPhaseBvh, ColliderBuilder, ColliderHandle, ColliderSet, NarrowPhase,
    SharedShape, TriMeshFlags,
};
use rapier3d_f64::math::{Pose, Vector};
use rapier3d_f64::parry::query::{DefaultQueryDispatcher, QueryDispatcher};
use rapier3d_f64::parry::shape::Capsule as ParryCapsule;
use rapier3d_f64::pipeline::CollisionPipeline;

use crate::geometry::pipe::TriMesh;

use wall::WallDispatcher;

use convert::{rot_to_glam, to_glam};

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
