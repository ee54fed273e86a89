//! Tests of the manifold kernels against parry's GJK manifolds, of the clipping through parry's
//! public `PolygonalFeature::contacts`, of the dispatcher's symmetry and of the prism scan.

use super::*;
use rapier3d_f64::geometry::ContactManifoldData;
use rapier3d_f64::parry;
use rapier3d_f64::parry::query::{ContactManifold, PersistentQueryDispatcher};
use rapier3d_f64::parry::shape::{PolygonalFeature, Triangle};

use crate::contact::physics::facets::plane_culls;
use crate::contact::physics::kernels::{segment_polygon_closest, segment_triangle_closest};
use crate::contact::physics::manifolds::{
    Manifold, exact_face_capsule_manifold, quad_feature, triangle_feature,
};

#[test]
fn dispatcher_is_symmetric() {
    // Rapier may hand the pair as (wall, link) or (link, wall): both give the same distances.
    let w = wall();
    let verts: Vec<Vector> = w.vertices.iter().map(to_glam).collect();
    let mesh = SharedShape::trimesh(verts, w.indices.clone()).unwrap();
    let c = capsule_at(-3e-5, 0.5);
    let (pose, h) = capsule_pose(&c);
    let cap = SharedShape::capsule_y(h, c.radius);
    let min_dist = |ms: &[Manifold]| {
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

/// Asserts that two manifolds have the same least distance and the same point distances as
/// sets (within 1e-9 m); whether they have as many points (in degenerate parallel
/// configurations the clipping may repeat a point: the counts can differ by duplicates).
fn same_distances(mg: &Manifold, me: &Manifold) -> bool {
    let sorted = |m: &Manifold| {
        let mut d: Vec<f64> = m.points.iter().map(|p| p.dist).collect();
        d.sort_by(f64::total_cmp);
        d
    };
    let (dg, de) = (sorted(mg), sorted(me));
    assert!((dg[0] - de[0]).abs() < 1e-9, "{} vs {}", dg[0], de[0]);
    let covered = |x: &[f64], y: &[f64]| x.iter().all(|p| y.iter().any(|q| (p - q).abs() < 1e-9));
    assert!(covered(&dg, &de) && covered(&de, &dg), "{dg:?} vs {de:?}");
    dg.len() == de.len()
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
                let mut mg: Manifold =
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
                    (&pos_mc, &pos_cm),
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
                same_count += usize::from(same_distances(&mg, &me));
                compared += 1;
            }
        }
    }
    assert!(compared > 1000, "{compared}");
    // (GJK stops at a tolerance: near-parallel cases clip along a slightly different axis,
    // which may add or drop a repeated point; the distances are the same.)
    assert!(same_count > compared / 2, "{same_count} of {compared}");
}

/// `g_e(p) = ((e₁ − e₀) × (p − e₀))·n` for the edge `e` of the face `poly` (counter-clockwise
/// about `n`): `p` projects inside the face ⇔ `g_e(p) ≥ 0` for every edge.
fn edge_side(poly: &[Vector], n: Vector, e: usize, p: Vector) -> f64 {
    let (e0, e1) = (poly[e], poly[(e + 1) % poly.len()]);
    (e1 - e0).cross(p - e0).dot(n)
}

/// A capsule of radius `r` for the clipping test: its core starts over a random point inside
/// the face `poly` (normal `n`), at the clearance `c` returned, on the side `up` (`±n`)
/// returned, and runs 2–22 mm along the face, rising from it by up to 5 % (or `parallel`).
/// Returns `(pose in the mesh frame, capsule, up, c)`.
fn capsule_over(
    poly: &[Vector],
    n: Vector,
    r: f64,
    parallel: bool,
    rng: &mut Lcg,
) -> (Pose, ParryCapsule, Vector, f64) {
    let up = if rng.next() < 0.5 { n } else { -n };
    let w: Vec<f64> = poly.iter().map(|_| 0.05 + rng.next()).collect();
    let foot = poly.iter().zip(&w).map(|(v, w)| *v * *w).sum::<Vector>() / w.iter().sum::<f64>();
    let c = -2e-4 + 3.5e-4 * rng.next();
    let start = foot + up * (r + c);
    let tangent = (Vector::new(rng.next() - 0.5, 0.0, rng.next() - 0.5)).normalize();
    let rise = if parallel { 0.0 } else { 0.05 * rng.next() };
    let len = 0.002 + 0.02 * rng.next();
    let dir = (tangent + up * rise).normalize();
    let pose = Pose::from_parts(
        start + dir * (len / 2.0),
        Rotation::from_rotation_arc(Vector::Y, dir),
    );
    (pose, ParryCapsule::new_y(len / 2.0, r), up, c)
}

/// The part of the segment `a→b` (`a` over the face) over the face `poly`: the parameter `t₁`
/// where `a + t(b − a)` leaves it (Cyrus–Beck on the edges' half-planes; 1 if it does not),
/// or `None` when `b` or the crossing is within 1 µm of an edge or a vertex (where the
/// clipping's strict tests may keep or drop a point) or the part is under 1/1000 of it.
fn part_over_face(poly: &[Vector], n: Vector, a: Vector, b: Vector) -> Option<f64> {
    let mut t1 = 1.0f64;
    for e in 0..poly.len() {
        let (ga, gb) = (edge_side(poly, n, e, a), edge_side(poly, n, e, b));
        assert!(ga > 0.0);
        if gb < 0.0 {
            t1 = t1.min(ga / (ga - gb));
        }
    }
    let near_edge = |p: Vector| {
        (0..poly.len()).any(|e| {
            let len = (poly[(e + 1) % poly.len()] - poly[e]).length();
            edge_side(poly, n, e, p).abs() / len < 1e-6
        })
    };
    let crossing = a + (b - a) * t1;
    let near_vertex = poly
        .iter()
        .any(|v| (crossing - (crossing - *v).dot(n) * n - *v).length() < 1e-6);
    let skip = (t1 < 1.0 && near_vertex) || near_edge(b) || t1 < 1e-3;
    (!skip).then_some(t1)
}

/// A manifold's points in the mesh frame: (point on the face, point on the capsule's surface,
/// distance); `flipped`: the capsule is shape 1.
fn mesh_frame_points(m: &Manifold, pos_mc: &Pose, flipped: bool) -> Vec<(Vector, Vector, f64)> {
    m.points
        .iter()
        .map(|p| {
            if flipped {
                (p.local_p2, pos_mc.transform_point(p.local_p1), p.dist)
            } else {
                (p.local_p1, pos_mc.transform_point(p.local_p2), p.dist)
            }
        })
        .collect()
}

#[test]
fn clipping_keeps_the_part_of_a_segment_over_a_face() {
    // A capsule whose core segment starts over a face (a quad facet or a triangle) and rises
    // slowly from it, so that its start is the closest point and the separating direction is
    // the face normal: the manifold's points are the two ends of the part of the segment over
    // the face (its start, and its end or its crossing of the face's boundary), each at that
    // point's height over the face minus the radius (the closest-point contact is the start
    // again), with the capsule's point on its surface. The part over the face is found here by
    // clipping the segment's parameter against the half-planes of the face's edges
    // (Cyrus–Beck), with the capsule as either shape.
    let mut rng = Lcg(5);
    let quad = [
        Vector::new(0.0, 0.0, 0.0),
        Vector::new(0.003, 0.0, 0.0),
        Vector::new(0.003, 0.0, 0.02),
        Vector::new(0.0, 0.0, 0.02),
    ];
    let tri = Triangle::new(
        quad[0],
        Vector::new(0.01, 0.0, 0.0),
        Vector::new(0.003, 0.0, 0.008),
    );
    let (r, prediction) = (0.01, 1e-4);
    let (mut clipped, mut crossing) = (0, 0);
    for k in 0..4000 {
        let (poly, feature) = if k % 2 == 0 {
            (quad.to_vec(), quad_feature(quad))
        } else {
            (vec![tri.a, tri.b, tri.c], triangle_feature(&tri))
        };
        let n = (poly[1] - poly[0]).cross(poly[2] - poly[1]).normalize(); // −y
        let (pos_mc, cap, up, c) = capsule_over(&poly, n, r, k % 4 == 1, &mut rng);
        let pos_cm = pos_mc.inverse();
        let (a, b) = (
            pos_mc.transform_point(cap.segment.a),
            pos_mc.transform_point(cap.segment.b),
        );
        let Some(t1) = part_over_face(&poly, n, a, b) else {
            continue;
        };
        let expected = [a, a + (b - a) * t1]
            .map(|p| (p - n * (p - poly[0]).dot(n), (p - poly[0]).dot(up) - r));
        let closest = if poly.len() == 4 {
            segment_polygon_closest(a, b, &poly, n, n.dot(poly[0]))
        } else {
            segment_triangle_closest(a, b, &tri)
        }
        .unwrap();
        // (A segment parallel to the face is as near at its crossing of the boundary.)
        assert!(expected.iter().any(|e| (closest.0 - e.0).length() < 1e-12));
        for flipped in [false, true] {
            let mut m = ContactManifold::with_data(0, 0, ContactManifoldData::default());
            let poses = (&pos_mc, &pos_cm);
            let face = Some(&feature);
            exact_face_capsule_manifold(poses, face, closest, &cap, flipped, prediction, &mut m);
            if c > prediction {
                assert!(m.points.is_empty());
                continue;
            }
            let points = mesh_frame_points(&m, &pos_mc, flipped);
            let matches = |(q, d): (Vector, f64), (p, _, dist): (Vector, Vector, f64)| {
                (p - q).length() < 1e-12 && (dist - d).abs() < 1e-12
            };
            for &x in &points {
                let e = &expected;
                assert!(e.iter().any(|&e| matches(e, x)), "{k}: {x:?} not in {e:?}");
                // On the capsule's surface: `dist` over the face point, `r` below the core.
                assert!((x.1 - (x.0 + up * x.2)).length() < 1e-12, "{k}: {x:?}");
            }
            for &e in &expected {
                let found = points.iter().any(|&x| matches(e, x));
                assert!(found, "{k} {flipped}: {e:?} missing from {points:?}");
            }
            clipped += 1;
            crossing += usize::from(t1 < 1.0);
        }
    }
    let counts = format!("{clipped} clipped, {crossing} crossing the boundary");
    assert!(clipped > 3000 && crossing > 1000, "{counts}");
}
