//! Exact closest-point kernels of a link's core segment against the wall's faces: segment–segment
//! (Ericson's algorithm), segment–triangle and segment–convex polygon (a facet). They replace
//! the GJK step of the wall–capsule manifolds.

use rapier3d_f64::math::{Real, Vector};
use rapier3d_f64::parry::query::PointQuery;
use rapier3d_f64::parry::shape::Triangle;

/// Below this core distance (m) the exact kernel hands the pair to parry's GJK/EPA (the core
/// segment touches or crosses the triangle: outside the model's validity anyway).
pub(super) const KERNEL_MIN_DISTANCE: Real = 1e-12;

/// Closest points of the segments `p0→p1` and `q0→q1`, as points: Ericson's
/// `ClosestPtSegmentSegment` (*Real-Time Collision Detection* §5.1.9), the parameters clamped to
/// the segments, with parallel segments detected by the relative test `denom ≤ ε·a·e`.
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
pub(super) fn segment_triangle_closest(a: Vector, b: Vector, tri: &Triangle) -> Option<Closest> {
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
#[inline]
pub(super) fn segment_polygon_closest(
    a: Vector,
    b: Vector,
    poly: &[Vector],
    n: Vector,
    offset: Real,
) -> Option<Closest> {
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

/// Exact closest points of a core segment and a face: (point on the face, point on the
/// segment, distance), as [`segment_polygon_closest`] returns them.
pub(super) type Closest = (Vector, Vector, Real);
