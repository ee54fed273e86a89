//! The wall's faces: the planes of its triangles, the facets (two coplanar triangles forming a
//! convex quad, as every facet of a straight run is), the plane-bound culling, the plane scan of
//! small walls (by prism arcs on straight runs) and the nearest-facet search of
//! [`ManifoldKernel::NearestFacet`](super::ManifoldKernel::NearestFacet)(super::ManifoldKernel::NearestFacet) on a prism.

use rapier3d_f64::math::{Real, Vector};
use rapier3d_f64::parry;
use rapier3d_f64::parry::shape::Triangle;

use super::kernels::{Closest, segment_polygon_closest};
use super::prism::Prism;

/// Precomputed data of a wall triangle: its plane (unit normal `n`, zero for a degenerate
/// triangle, and offset `n·v0`) and, with [`ManifoldKernel::ExactFacets`](super::ManifoldKernel::ExactFacets), the coplanar
/// neighbour that forms a convex quad (a facet) with it.
#[derive(Clone, Copy, Debug)]
pub(super) struct WallFace {
    pub(super) normal: Vector,
    pub(super) offset: Real,
    /// The other triangle of the facet (`NO_PARTNER`: none).
    pub(super) partner: u32,
    /// The facet's vertex ids, counter-clockwise about `normal` (with a partner).
    pub(super) quad: [u32; 4],
}

pub(super) const NO_PARTNER: u32 = u32::MAX;

impl WallFace {
    pub(super) fn of(tri: &Triangle) -> Self {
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
/// with it (greedily, in index order): on straight runs every facet of [`Pipe::wall_mesh`](crate::geometry::pipe::Pipe::wall_mesh) is
/// such a pair.
pub(super) fn wall_faces(mesh: &parry::shape::TriMesh, merge: bool) -> Vec<WallFace> {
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
pub(super) fn plane_culls(plane: &WallFace, a: Vector, b: Vector, margin: Real) -> bool {
    let da = a.dot(plane.normal) - plane.offset;
    let db = b.dot(plane.normal) - plane.offset;
    ((da > margin) && (db > margin)) || ((da < -margin) && (db < -margin))
}

/// The planes of a wall's faces (facets and lone triangles), structure of arrays, with each
/// face's representative triangle id.
#[derive(Clone, Debug, Default)]
pub(super) struct PlaneScan {
    nx: Vec<Real>,
    ny: Vec<Real>,
    nz: Vec<Real>,
    offset: Vec<Real>,
    pub(super) ids: Vec<u32>,
    /// The faces as a regular prism (a straight run of [`Pipe::wall_mesh`](crate::geometry::pipe::Pipe::wall_mesh)), if they are one:
    /// the candidates then come from the segment's angles about the axis, not from every plane.
    pub(super) prism: Option<Prism>,
    /// Every face is a facet (two triangles forming a convex quad).
    pub(super) facets: bool,
}

impl PlaneScan {
    /// The scan of the faces `ids` with planes `(normals, offsets)`; `facets`: every face is a
    /// facet.
    pub(super) fn new(ids: Vec<u32>, normals: &[Vector], offsets: &[Real], facets: bool) -> Self {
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
    pub(super) fn plane_distance(&self, i: usize, p: Vector) -> Real {
        p.x * self.nx[i] + p.y * self.ny[i] + p.z * self.nz[i] - self.offset[i]
    }

    /// Lower bound of the segment `a→b`'s distance to face `i`: its distance to the face's
    /// plane, `min(|d_a|, |d_b|)` on one side, 0 if it meets the plane.
    pub(super) fn plane_bound(&self, i: usize, a: Vector, b: Vector) -> Real {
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
    pub(super) fn candidates(&self, a: Vector, b: Vector, margin: Real, out: &mut Vec<u32>) {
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
pub(super) const PLANE_SCAN_MAX_FACES: usize = 1024;

/// A facet that the plane bound did not cull, for [`ManifoldKernel::NearestFacet`](super::ManifoldKernel::NearestFacet)'s branch and
/// bound: its representative triangle id and a lower bound of the core segment's distance to
/// it, the distance to its plane (`min(|d_a|, |d_b|)`, 0 if the segment meets the plane).
#[derive(Clone, Copy, Debug)]
pub(super) struct FacetHit {
    pub(super) id: u32,
    pub(super) bound: Real,
}

/// [`ManifoldKernel::NearestFacet`](super::ManifoldKernel::NearestFacet) on a wall of facets forming a [`Prism`]: the nearest facet
/// to the core segment `a→b` (mesh frame) within `margin`, as `(triangle id, closest points)`,
/// `Some(None)` if none is within it, or `None` when a facet's plane meets the segment (the
/// general path then handles it). Branch and bound seeded by the facet nearest the angle of
/// the end nearer its plane: its exact distance `d₀` bounds the answer, so only the faces with a
/// plane distance `< min(d₀, margin)` at an end can do better — the prism arcs for that margin
/// (a few faces rather than all within `margin`: at 256 facets ~3 instead of ~19), each visited
/// only if its plane bound is below the best distance found.
#[inline]
pub(super) fn prism_nearest(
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
