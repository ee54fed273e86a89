//! The wall–capsule contact manifolds, recomputed from scratch on every call: the candidate
//! faces of a link (plane scan, prism arcs or mesh BVH, then the plane bound), the exact
//! manifold of a face (closest points from [`super::kernels`], clipping by parry's public
//! `PolygonalFeature::contacts`) or parry's own per triangle, and the nearest facet's manifold
//! alone for [`ManifoldKernel::NearestFacet`].

use rapier3d_f64::geometry::{ContactData, ContactManifoldData, TriMeshFlags};
use rapier3d_f64::math::{Pose, Real, Vector};
use rapier3d_f64::parry;
use rapier3d_f64::parry::bounding_volume::BoundingVolume;
use rapier3d_f64::parry::query::details::NormalConstraints;
use rapier3d_f64::parry::query::{
    ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher, TrackedContact,
};
use rapier3d_f64::parry::shape::{
    Capsule as ParryCapsule, PackedFeatureId, PolygonalFeature, Shape, Triangle,
};

use super::ManifoldKernel;
use super::facets::{FacetHit, NO_PARTNER, WallFace, plane_culls, prism_nearest};
use super::kernels::{Closest, segment_polygon_closest, segment_triangle_closest};
use super::wall::WallDispatcher;

/// A wall–capsule contact manifold.
pub(super) type Manifold = ContactManifold<ContactManifoldData, ContactData>;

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
pub(super) fn triangle_feature(t: &Triangle) -> PolygonalFeature {
    let mut f = FEATURES.triangle.clone();
    f.vertices = [t.a, t.b, t.c, t.c];
    f
}

/// A convex quad face `[v0, v1, v2, v3]` (counter-clockwise).
pub(super) fn quad_feature(v: [Vector; 4]) -> PolygonalFeature {
    let mut f = FEATURES.quad.clone();
    f.vertices = v;
    f
}

/// The manifold of a wall face (a triangle, or a facet: two coplanar triangles forming a convex
/// quad) and a capsule, without normal constraints, from the exact closest points
/// `closest = (point on the face, point on the core segment, distance)` (mesh frame, from
/// [`segment_triangle_closest`] or [`segment_polygon_closest`]), in rapier's layout (points
/// `local_p1` in shape 1's frame, `local_p2` in shape 2's, `dist` along `local_n1`):
/// 1. the separating direction is the unit vector from shape 1's closest point to shape 2's;
///    a capsule farther than `prediction` has no point (the direction is kept);
/// 2. the face polygon and the core segment are clipped against each other along it by parry's
///    `PolygonalFeature::contacts` (the points where the two features overlap seen along the
///    direction), if `face` is given (`None`: the closest-point contact only);
/// 3. the closest points themselves are a contact;
/// 4. every point of the core segment is moved onto the capsule's surface: by the radius along
///    the direction, toward the face, which lowers every distance by the radius.
///
/// The same points as parry's `contact_manifold_pfm_pfm` would give with GJK's closest points in
/// place of the exact ones: for a triangle the distances agree with parry's GJK to its
/// tolerance (≤ 1e-9 m in the tests); for a facet they are those of its two triangles' (the
/// minimum over them), in one manifold. `face` is in the mesh frame; `(pos_mc, pos_cm)` are the
/// capsule's pose in the mesh frame and its inverse; `flipped`: the capsule is shape 1.
pub(super) fn exact_face_capsule_manifold(
    (pos_mc, pos_cm): (&Pose, &Pose),
    face: Option<&PolygonalFeature>,
    (on_face, on_segment, d): Closest,
    cap: &ParryCapsule,
    flipped: bool,
    prediction: Real,
    m: &mut Manifold,
) {
    // Everything in shape 1's frame: the mesh's, or the capsule's when it is shape 1.
    let (pos12, pos21, p1, p2_1) = if flipped {
        let (p1, p2_1) = (
            pos_cm.transform_point(on_segment),
            pos_cm.transform_point(on_face),
        );
        (pos_cm, pos_mc, p1, p2_1)
    } else {
        (pos_mc, pos_cm, on_face, on_segment)
    };
    let n1 = (p2_1 - p1) / d;
    m.points.clear();
    if d > prediction + cap.radius {
        m.local_n1 = n1;
        return;
    }
    // The direction from shape 2 toward shape 1, in shape 2's frame.
    let n2 = pos12.rotation.inverse() * -n1;
    if let Some(face) = face {
        let seg = segment_feature(cap.segment.a, cap.segment.b);
        let (f1, f2) = if flipped { (&seg, face) } else { (face, &seg) };
        PolygonalFeature::contacts(pos12, pos21, n1, n2, f1, f2, m, false);
    }
    m.points.push(TrackedContact::new(
        p1,
        pos12.inverse_transform_point(p2_1),
        PackedFeatureId::UNKNOWN,
        PackedFeatureId::UNKNOWN,
        (p2_1 - p1).dot(n1),
    ));
    // The capsule's outward normal at its contact points is −n1 (shape 2) or n1 (shape 1).
    for c in &mut m.points {
        if flipped {
            c.local_p1 += n1 * cap.radius;
        } else {
            c.local_p2 += n2 * cap.radius;
        }
        c.dist -= cap.radius;
    }
    m.local_n1 = n1;
    m.local_n2 = n2;
}

/// Scratch lists of [`wall_capsule_manifolds`]: candidate faces, facet hits.
type Scratch = (Vec<u32>, Vec<FacetHit>);

thread_local! {
    /// Scratch lists for [`wall_capsule_manifolds`].
    static CANDIDATES: std::cell::RefCell<Scratch> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// The manifolds handed back to rapier, reused in place: the first `used` have points.
struct Manifolds<'a> {
    list: &'a mut Vec<Manifold>,
    used: usize,
}

impl Manifolds<'_> {
    /// The next manifold (pushed if missing), reset: no points, zero cached normals (no reuse,
    /// history-free), subshape ids for the triangle `id`.
    fn fresh(&mut self, id: u32, flipped: bool) -> &mut Manifold {
        if self.used == self.list.len() {
            self.list.push(ContactManifold::with_data(
                0,
                0,
                ContactManifoldData::default(),
            ));
        }
        let m = &mut self.list[self.used];
        m.points.clear();
        m.local_n1 = Vector::ZERO;
        m.local_n2 = Vector::ZERO;
        (m.subshape1, m.subshape2) = if flipped { (0, id) } else { (id, 0) };
        m
    }

    /// Keeps the manifold last returned by [`Self::fresh`] if it has points.
    fn keep_if_touching(&mut self) {
        if !self.list[self.used].points.is_empty() {
            self.used += 1;
        }
    }

    /// Drops the manifolds past the kept ones.
    fn finish(self) {
        self.list.truncate(self.used);
    }
}

/// One wall–capsule query: the capsule's core segment in the mesh frame and what its manifolds
/// need.
struct WallQuery<'a> {
    disp: &'a WallDispatcher,
    mesh: &'a parry::shape::TriMesh,
    /// The dispatcher's precomputed faces, when they describe `mesh`.
    faces: Option<&'a [WallFace]>,
    cap_shape: &'a dyn Shape,
    cap: &'a ParryCapsule,
    /// The capsule's pose in the mesh frame, and its inverse.
    pos_mc: &'a Pose,
    pos_cm: Pose,
    /// The core segment `a→b` in the mesh frame.
    a: Vector,
    b: Vector,
    prediction: Real,
    /// `radius + prediction`: the distance within which a core point yields a contact.
    margin: Real,
    /// The capsule is shape 1.
    flipped: bool,
    /// The exact kernel applies: not [`ManifoldKernel::Gjk`], and no normal constraints (only
    /// one-sided walls have them: `triangle_normal_constraints`).
    exact: bool,
    /// [`ManifoldKernel::NearestFacet`].
    nearest: bool,
}

/// Wall–capsule manifolds, recomputed from scratch on every call (replaces parry's
/// `contact_manifolds_trimesh_shape`, whose cached, enlarged interference list hands rapier one
/// manifold per nearby triangle, most of them empty, and whose per-triangle manifolds are reused
/// through `try_update_contacts`):
/// 1. triangles whose AABB meets the capsule's AABB loosened by `prediction` (mesh BVH), or, for
///    small walls, every face (plane scan, see
///    [`PLANE_SCAN_MAX_FACES`](super::facets::PLANE_SCAN_MAX_FACES)); a facet (two triangles
///    paired by [`wall_faces`](super::facets::wall_faces)) is visited once;
/// 2. skip those failing the plane bound ([`plane_culls`], planes precomputed);
/// 3. the convex–convex manifold on a reset manifold (no points, zero cached normals: no reuse,
///    history-free), per [`ManifoldKernel`]: [`exact_face_capsule_manifold`] on the facet
///    (`ExactFacets`) or the triangle, else (one-sided walls, or where the exact kernel does not
///    apply: a core segment touching a face) parry's own (`contact_manifold_pfm_pfm`: GJK
///    segment–triangle + feature clipping, radius subtracted), per triangle;
/// 4. keep only manifolds with points. Manifold objects are reused in place.
///
/// With `NearestFacet` only the nearest facet gets a manifold (its closest-point contact): on a
/// prism by [`prism_nearest`], else by branch and bound over the facets that passed step 2.
///
/// `pos_mc` is the capsule's pose in the mesh frame; `flipped` = the capsule is the first shape.
#[allow(clippy::too_many_arguments)]
pub(super) fn wall_capsule_manifolds(
    disp: &WallDispatcher,
    pos_mc: &Pose,
    mesh: &parry::shape::TriMesh,
    cap_shape: &dyn Shape,
    cap: &ParryCapsule,
    prediction: Real,
    manifolds: &mut Vec<Manifold>,
    flipped: bool,
) {
    let q = WallQuery::new(disp, pos_mc, mesh, cap_shape, cap, prediction, flipped);
    let mut out = Manifolds {
        list: manifolds,
        used: 0,
    };
    if !q.prism_nearest_manifold(&mut out) {
        CANDIDATES.with_borrow_mut(|(cand, hits)| {
            q.candidates(cand);
            hits.clear();
            for &id in cand.iter() {
                q.candidate_manifolds(&mut out, id, hits);
            }
            q.nearest_hit_manifolds(&mut out, hits);
        });
    }
    out.finish();
}

impl<'a> WallQuery<'a> {
    fn new(
        disp: &'a WallDispatcher,
        pos_mc: &'a Pose,
        mesh: &'a parry::shape::TriMesh,
        cap_shape: &'a dyn Shape,
        cap: &'a ParryCapsule,
        prediction: Real,
        flipped: bool,
    ) -> Self {
        WallQuery {
            disp,
            mesh,
            faces: (disp.faces.len() == mesh.num_triangles()).then_some(&*disp.faces),
            cap_shape,
            cap,
            pos_mc,
            pos_cm: pos_mc.inverse(),
            a: pos_mc.transform_point(cap.segment.a),
            b: pos_mc.transform_point(cap.segment.b),
            prediction,
            margin: cap.radius + prediction,
            flipped,
            exact: disp.kernel != ManifoldKernel::Gjk
                && !mesh.flags().contains(TriMeshFlags::FIX_INTERNAL_EDGES),
            nearest: disp.kernel == ManifoldKernel::NearestFacet,
        }
    }

    /// The face of triangle `id` (precomputed, or from the mesh).
    fn face_of(&self, id: u32) -> WallFace {
        self.faces
            .map_or_else(|| WallFace::of(&self.mesh.triangle(id)), |f| f[id as usize])
    }

    /// The vertices of a facet's quad.
    fn quad(&self, face: &WallFace) -> [Vector; 4] {
        let verts = self.mesh.vertices();
        face.quad.map(|k| verts[k as usize])
    }

    /// Appends the exact manifold of face `id` (clipped against `feature`, or the closest-point
    /// contact only), kept when it has points.
    fn push_exact(
        &self,
        out: &mut Manifolds,
        id: u32,
        feature: Option<&PolygonalFeature>,
        closest: Closest,
    ) {
        let m = out.fresh(id, self.flipped);
        let poses = (self.pos_mc, &self.pos_cm);
        exact_face_capsule_manifold(
            poses,
            feature,
            closest,
            self.cap,
            self.flipped,
            self.prediction,
            m,
        );
        out.keep_if_touching();
    }

    /// Appends the manifold of triangle `id`: the exact kernel (if `exact` and it applies), or
    /// parry's, kept when it has points.
    fn triangle(&self, out: &mut Manifolds, id: u32, exact: bool) {
        let tri = self.mesh.triangle(id);
        let closest = if exact {
            segment_triangle_closest(self.a, self.b, &tri)
        } else {
            None
        };
        if let Some(cl) = closest {
            self.push_exact(out, id, Some(&triangle_feature(&tri)), cl);
            return;
        }
        let m = out.fresh(id, self.flipped);
        let constraints = self.mesh.triangle_normal_constraints(id);
        let constraints = constraints.as_ref().map(|c| c as &dyn NormalConstraints);
        let (pred, cap) = (self.prediction, self.cap_shape);
        let _ = if self.flipped {
            DefaultQueryDispatcher.contact_manifold_convex_convex(
                &self.pos_cm,
                cap,
                &tri,
                None,
                constraints,
                pred,
                m,
            )
        } else {
            DefaultQueryDispatcher.contact_manifold_convex_convex(
                self.pos_mc,
                &tri,
                cap,
                constraints,
                None,
                pred,
                m,
            )
        };
        out.keep_if_touching();
    }

    /// A facet's two triangles, one by one.
    fn both_triangles(&self, out: &mut Manifolds, id: u32, partner: u32, exact: bool) {
        self.triangle(out, id, exact);
        self.triangle(out, partner, exact);
    }

    /// [`ManifoldKernel::NearestFacet`] on a wall of facets forming a prism: the nearest facet's
    /// manifold by [`prism_nearest`]. `false` when it does not apply (another kernel or wall, or
    /// a facet's plane meets the core segment): the general path then runs.
    fn prism_nearest_manifold(&self, out: &mut Manifolds) -> bool {
        let (Some(faces), Some(scan)) = (self.faces, self.disp.scan.as_deref()) else {
            return false;
        };
        let Some(prism) = scan.prism.as_ref().filter(|_| scan.facets) else {
            return false;
        };
        if !(self.nearest && self.exact) {
            return false;
        }
        let verts = self.mesh.vertices();
        let Some(hit) = prism_nearest(prism, scan, faces, verts, self.a, self.b, self.margin)
        else {
            return false;
        };
        if let Some((id, closest)) = hit {
            self.push_nearest(out, id, closest);
        }
        true
    }

    /// The nearest facet's manifold: its closest-point contact, or with the
    /// dispatcher's `clip_nearest` its whole clipped manifold (the points of
    /// the core segment over the facet: two for a link lying on it).
    fn push_nearest(&self, out: &mut Manifolds, id: u32, closest: Closest) {
        if self.disp.clip_nearest {
            let face = self.face_of(id);
            let feature = quad_feature(self.quad(&face));
            self.push_exact(out, id, Some(&feature), closest);
        } else {
            self.push_exact(out, id, None, closest);
        }
    }

    /// Step 1: the candidate faces into `cand`, each facet by its lower triangle id: the plane
    /// scan's (which already passed the plane bound), or those of the mesh BVH.
    fn candidates(&self, cand: &mut Vec<u32>) {
        cand.clear();
        if let Some(scan) = self.plane_scan() {
            scan.candidates(self.a, self.b, self.margin, cand);
            return;
        }
        let n_tri = self.mesh.num_triangles();
        let aabb = self
            .cap_shape
            .compute_aabb(self.pos_mc)
            .loosened(self.prediction);
        for id in self.mesh.bvh().intersect_aabb(&aabb) {
            if id as usize >= n_tri {
                continue; // SIMD padding of the BVH.
            }
            let p = self.faces.map_or(NO_PARTNER, |f| f[id as usize].partner);
            cand.push(if p == NO_PARTNER { id } else { id.min(p) });
        }
        cand.sort_unstable();
        cand.dedup();
    }

    /// The dispatcher's plane scan, when it applies (the faces describe the mesh).
    fn plane_scan(&self) -> Option<&'a super::facets::PlaneScan> {
        self.disp.scan.as_deref().filter(|_| self.faces.is_some())
    }

    /// Steps 2–3 for the candidate face `id`: culled by the plane bound, or its manifolds
    /// appended (a lone triangle, a facet's exact manifold, or its two triangles'), or, with
    /// `NearestFacet`, the facet put in `hits` for [`Self::nearest_hit_manifolds`].
    fn candidate_manifolds(&self, out: &mut Manifolds, id: u32, hits: &mut Vec<FacetHit>) {
        let face = self.face_of(id);
        let scanned = self.plane_scan().is_some();
        if !scanned
            && face.normal != Vector::ZERO
            && plane_culls(&face, self.a, self.b, self.margin)
        {
            return;
        }
        if face.partner == NO_PARTNER || !self.exact {
            self.triangle(out, id, self.exact);
            if face.partner != NO_PARTNER {
                self.triangle(out, face.partner, self.exact);
            }
            return;
        }
        if self.nearest {
            let da = self.a.dot(face.normal) - face.offset;
            let db = self.b.dot(face.normal) - face.offset;
            let bound = if da * db > 0.0 {
                da.abs().min(db.abs())
            } else {
                0.0
            };
            hits.push(FacetHit { id, bound });
            return;
        }
        let quad = self.quad(&face);
        match segment_polygon_closest(self.a, self.b, &quad, face.normal, face.offset) {
            Some(cl) => self.push_exact(out, id, Some(&quad_feature(quad)), cl),
            // The core segment touches the facet's plane: its triangles one by one.
            None => self.both_triangles(out, id, face.partner, self.exact),
        }
    }

    /// `NearestFacet`: branch and bound over the facet `hits` in increasing plane bound; only
    /// the nearest facet (ties: each) gets a manifold, its closest-point contact. (Selection of
    /// the least bound left, not a sort: 1–2 facets are visited of up to ~20.)
    fn nearest_hit_manifolds(&self, out: &mut Manifolds, hits: &mut Vec<FacetHit>) {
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
            let face = self.face_of(hit.id);
            let quad = self.quad(&face);
            match segment_polygon_closest(self.a, self.b, &quad, face.normal, face.offset) {
                Some(cl) if cl.2 < best => {
                    best = cl.2;
                    nearest_hits = [Some((hit.id, cl)), None];
                }
                Some(cl) if cl.2 == best => nearest_hits[1] = Some((hit.id, cl)),
                Some(_) => {}
                // The core segment touches the facet's plane: its triangles one by one.
                None => self.both_triangles(out, hit.id, face.partner, true),
            }
        }
        for (id, closest) in nearest_hits.into_iter().flatten() {
            self.push_nearest(out, id, closest);
        }
    }
}
