//! The faceted wall mesh of a pipe: [`TriMesh`], the mesh stations along the centreline
//! (segment boundaries plus bend subdivisions), [`Pipe::wall_mesh`] and how far the mesh comes
//! inside the true wall ([`Pipe::wall_mesh_inset`]).

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};

use super::centreline::{Centreline, PieceGeom};
use super::{Pipe, PipeError, invalid};

/// Largest wall mesh [`Pipe::wall_mesh`] builds (vertices).
pub const MAX_MESH_VERTICES: usize = 50_000_000;

/// A triangle mesh (used for the pipe's inner wall).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions (m).
    pub vertices: Vec<Point3<f64>>,
    /// Triangles as vertex indices; the normal is `(v1 − v0) × (v2 − v0)` (counter-clockwise).
    pub indices: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Checks the mesh is usable: at least one triangle, finite vertices, indices in range.
    pub fn validate(&self) -> Result<(), PipeError> {
        if self.indices.is_empty() {
            return Err(PipeError::InvalidMesh {
                reason: "the mesh has no triangles".into(),
            });
        }
        if let Some((i, v)) = self
            .vertices
            .iter()
            .enumerate()
            .find(|(_, v)| !v.iter().all(|c| c.is_finite()))
        {
            return Err(PipeError::InvalidMesh {
                reason: format!("vertex {i} = {:?} is not finite", v.coords.as_slice()),
            });
        }
        let n = self.vertices.len();
        if let Some((i, t)) = self
            .indices
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&k| k as usize >= n))
        {
            return Err(PipeError::InvalidMesh {
                reason: format!("triangle {i} = {t:?} refers past the {n} vertices"),
            });
        }
        Ok(())
    }

    /// The three corners of triangle `i`.
    pub fn triangle(&self, i: usize) -> [Point3<f64>; 3] {
        let [a, b, c] = self.indices[i];
        [
            self.vertices[a as usize],
            self.vertices[b as usize],
            self.vertices[c as usize],
        ]
    }

    /// Unnormalised normal of triangle `i`: `(v1 − v0) × (v2 − v0)`.
    pub fn triangle_normal(&self, i: usize) -> Vector3<f64> {
        let [a, b, c] = self.triangle(i);
        (b - a).cross(&(c - a))
    }
}

impl Centreline {
    /// End arc length of segment piece `k` (pieces `1..n-1` are the segments).
    fn piece_end(&self, k: usize) -> f64 {
        if k + 1 < self.pieces.len() - 1 {
            self.pieces[k + 1].s0
        } else {
            self.length
        }
    }

    /// Number of mesh steps of segment piece `k` for `max_step` (as `f64`, so it cannot
    /// overflow): 1 for a straight run (its two end rings are translates of each other, so one
    /// span is exact), `⌈arc length / max_step⌉` for a bend.
    fn piece_steps(&self, k: usize, max_step: f64) -> f64 {
        match self.pieces[k].geom {
            PieceGeom::Line { .. } => 1.0,
            PieceGeom::Arc { .. } => ((self.piece_end(k) - self.pieces[k].s0) / max_step)
                .ceil()
                .max(1.0),
        }
    }

    /// Number of mesh stations for `max_step` (as `f64`, so it cannot overflow).
    fn station_count(&self, max_step: f64) -> f64 {
        1.0 + (1..self.pieces.len() - 1)
            .map(|k| self.piece_steps(k, max_step))
            .sum::<f64>()
    }

    /// Arc lengths of the mesh stations: every segment boundary, plus subdivisions of the bends
    /// so that no step exceeds `max_step` along the centreline.
    fn stations(&self, max_step: f64) -> Vec<f64> {
        let mut out = vec![0.0];
        for k in 1..self.pieces.len() - 1 {
            let (s0, s1) = (self.pieces[k].s0, self.piece_end(k));
            let steps = self.piece_steps(k, max_step) as usize;
            for j in 1..=steps {
                out.push(if j == steps {
                    s1
                } else {
                    s0 + (s1 - s0) * j as f64 / steps as f64
                });
            }
        }
        out
    }
}

impl Pipe {
    /// How far the wall mesh [`Self::wall_mesh`]`(facets_around, max_axial_step)` can come
    /// inside the true wall (m): every mesh point is at least `radius − inset` from the
    /// centreline. 0 for straight pipes; for bends the chord error
    /// `max (R_b + r_v)(1 − cos(Δφ/2))` over the bends (bend radius `R_b`, vertex radius
    /// `r_v = r / cos(π/N)`, `Δφ` the bend angle between two stations).
    ///
    /// Derivation. Straight runs: two consecutive rings are translates along the run, so each
    /// facet is a plane parallel to the axis at distance `r` from it (its mid-line is at `r`),
    /// and every point of it is ≥ `r` from the axis line. Bends: in cylindrical coordinates about
    /// the bend axis (through the bend centre), the frame is transported by rotation about that
    /// axis, so vertex `k` of every ring sits at the same radius `ρ_k = R_b + r_v α_k` and height
    /// `r_v β_k` (α² + β² = 1) at the station's angle φ. A triangle's vertices therefore project,
    /// in the meridian half-plane, onto the two ends of one facet chord, whose distance from the
    /// centreline point `(R_b, 0)` is `r_v cos(π/N) = r`. A convex combination `q` of the vertices
    /// has the height and (at most) the radius of the same combination on the chord, and at least
    /// `cos(Δφ/2)` times that radius (projection on the bisecting direction), so its meridian
    /// point is within `(R_b + r_v)(1 − cos(Δφ/2))` of the chord: its distance from the bend's
    /// circle is ≥ `r − inset`, and its distance from the arc is at least that. The adjacent
    /// straight runs are not nearer (their points nearest to a bend wall point are the joints,
    /// for bends ≤ π). Assumption: the pipe does not come back within about `2r` of itself, so
    /// that no wall point is nearer to a non-adjacent piece of the centreline.
    pub fn wall_mesh_inset(&self, facets_around: usize, max_axial_step: f64) -> f64 {
        let cl = &self.centreline;
        let rv = self.radius / (PI / facets_around.max(3) as f64).cos();
        let mut inset: f64 = 0.0;
        for k in 1..cl.pieces.len() - 1 {
            if let PieceGeom::Arc { radius, angle, .. } = cl.pieces[k].geom {
                let dphi = angle / cl.piece_steps(k, max_axial_step);
                // 1 − cos(x) = 2 sin²(x/2)
                inset = inset.max((radius + rv) * 2.0 * (dphi / 4.0).sin().powi(2));
            }
        }
        inset
    }

    /// Triangle mesh of the inner wall over `[0, length]`.
    ///
    /// Each station (segment boundaries, plus subdivisions of the bends so that no step along
    /// their centreline exceeds `max_axial_step`) carries a ring of `facets_around` vertices at
    /// `c + (r / cos(π/N))·(cos θk·n + sin θk·b)`, `θk = 2πk/N`, so each facet's mid-line is at
    /// distance `r` from the centreline: the faces are tangent to the true wall (on straight runs
    /// exactly; in bends to within the chord error). Neighbouring stations are joined by two
    /// triangles per facet, wound so that normals `(v1 − v0) × (v2 − v0)` face the centreline.
    /// A straight run is a single span (two rings), whatever `max_axial_step`: its facets are
    /// exact planes over the whole run, so subdividing it would only add triangles (and contact
    /// work); bends need the subdivision (chord error, see [`Self::wall_mesh_inset`]).
    /// Rules: `facets_around ≥ 3`; `max_axial_step` finite and > 0; at most
    /// [`MAX_MESH_VERTICES`] vertices.
    pub fn wall_mesh(
        &self,
        facets_around: usize,
        max_axial_step: f64,
    ) -> Result<TriMesh, PipeError> {
        if facets_around < 3 {
            return Err(invalid("facets_around", facets_around, "must be ≥ 3"));
        }
        if !(max_axial_step.is_finite() && max_axial_step > 0.0) {
            return Err(invalid(
                "max_axial_step",
                max_axial_step,
                "must be finite and > 0",
            ));
        }
        // Count first: a tiny step must be an error, not an enormous allocation.
        let n = facets_around;
        let rings = self.centreline.station_count(max_axial_step);
        let total = rings * n as f64;
        if total > MAX_MESH_VERTICES as f64 {
            return Err(invalid(
                "facets_around × stations",
                total,
                "mesh would exceed 50,000,000 vertices (raise max_axial_step or lower facets_around)",
            ));
        }
        let stations = self.centreline.stations(max_axial_step);
        let total = stations.len() * n;
        let rv = self.radius / (PI / n as f64).cos();
        let mut vertices = Vec::with_capacity(total);
        for &s in &stations {
            let (c, f) = self.centreline.frame_at(s);
            for k in 0..n {
                let th = 2.0 * PI * k as f64 / n as f64;
                vertices.push(c + (f.normal * th.cos() + f.binormal * th.sin()) * rv);
            }
        }
        let mut indices = Vec::with_capacity(2 * n * (stations.len() - 1));
        for i in 0..stations.len() - 1 {
            for k in 0..n {
                let a = (i * n + k) as u32;
                let b = (i * n + (k + 1) % n) as u32;
                let c = ((i + 1) * n + (k + 1) % n) as u32;
                let d = ((i + 1) * n + k) as u32;
                // θ increases counter-clockwise about t, so (a, b, c) faces outward: flip it.
                indices.push([a, c, b]);
                indices.push([a, d, c]);
            }
        }
        Ok(TriMesh { vertices, indices })
    }
}
