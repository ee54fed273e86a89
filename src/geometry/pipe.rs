//! Pipe geometry: a circular tube of constant inner radius around a centreline made of straight
//! runs and circular bends.
//!
//! All lengths are in metres and all angles in radians.
//!
//! # Frames
//! The centreline carries an orthonormal frame `(t, n, b)` with `b = t × n`: `t` is the unit
//! tangent, `n` a reference normal. Along a straight run the frame is constant; along a bend it is
//! rotated rigidly with the tangent (rotation about the bend axis `t × m`, see [`Segment::Bend`]),
//! so it is the parallel-transport (rotation-minimising) frame of the centreline.
//!
//! # Beyond the ends
//! For the closest-point queries ([`Centreline::closest`], [`Pipe::closest`], ...) the centreline is
//! extended at both ends by infinite rays along its end tangents: a point "below" the start gets a
//! negative axial coordinate, a point "above" the end an axial coordinate greater than the
//! length. This is the same as treating the first and last straight runs as extending
//! infinitely. The wall mesh ([`Pipe::wall_mesh`]) covers only `[0, length]`.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};
use thiserror::Error;

/// Errors of pipe construction, meshing and mesh loading.
#[derive(Debug, Error)]
pub enum PipeError {
    /// A geometric parameter broke a rule.
    #[error("invalid pipe geometry: {field} = {value}: {rule}")]
    InvalidGeometry {
        /// Which field (e.g. `segments[1].radius`).
        field: String,
        /// The offending value, formatted.
        value: String,
        /// The rule that was broken.
        rule: &'static str,
    },
    /// A mesh file could not be read.
    #[error("cannot read mesh file {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A mesh file was read but is not a usable triangle mesh.
    #[error("bad mesh file {}: {reason}", path.display())]
    BadMeshFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An in-memory mesh is not a usable triangle mesh.
    #[error("invalid triangle mesh: {reason}")]
    InvalidMesh {
        /// What is wrong.
        reason: String,
    },
}

fn invalid(field: impl Into<String>, value: impl std::fmt::Debug, rule: &'static str) -> PipeError {
    PipeError::InvalidGeometry {
        field: field.into(),
        value: format!("{value:?}"),
        rule,
    }
}

/// One piece of a centreline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// A straight run of the given `length` (> 0) along the current tangent.
    Straight {
        /// Length of the run (m), > 0.
        length: f64,
    },
    /// A circular bend of the centreline.
    ///
    /// With the current frame `(t, n, b)`, the bend turns toward
    /// `m = cos(plane_angle)·n + sin(plane_angle)·b`; its centre is `c = p + radius·m` and the
    /// point at bend angle `φ ∈ [0, angle]` is `c + radius·(−cos φ·m + sin φ·t)`, with tangent
    /// `cos φ·t + sin φ·m`. The arc length is `radius·angle`.
    Bend {
        /// Bend radius of the centreline (m); must exceed the pipe radius.
        radius: f64,
        /// Bend angle (rad), in `(0, 2π)`.
        angle: f64,
        /// Rotation of the bend plane about the current tangent, from the current normal `n` (rad).
        plane_angle: f64,
    },
}

/// Orthonormal frame `(t, n, b)`, `b = t × n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Unit tangent.
    pub tangent: Vector3<f64>,
    /// Unit reference normal (⊥ tangent).
    pub normal: Vector3<f64>,
    /// Unit binormal `tangent × normal`.
    pub binormal: Vector3<f64>,
}

impl Frame {
    fn rotated(&self, q: &UnitQuaternion<f64>) -> Frame {
        let tangent = (q * self.tangent).normalize();
        let normal = q * self.normal;
        // Re-orthonormalise to keep rounding from accumulating along long chains.
        let normal = (normal - tangent * tangent.dot(&normal)).normalize();
        Frame {
            tangent,
            normal,
            binormal: tangent.cross(&normal),
        }
    }
}

#[derive(Clone, Debug)]
enum PieceGeom {
    /// Points `p0 + u·t`, `u ∈ [lo, hi]` (`lo`/`hi` may be infinite for the end rays).
    Line {
        p0: Point3<f64>,
        t: Vector3<f64>,
        lo: f64,
        hi: f64,
    },
    /// Points `c + R(cos φ·e1 + sin φ·e2)`, `φ ∈ [0, angle]`; rotation `q(φ)` about `axis`.
    Arc {
        c: Point3<f64>,
        e1: Vector3<f64>,
        e2: Vector3<f64>,
        axis: Unit<Vector3<f64>>,
        radius: f64,
        angle: f64,
    },
}

#[derive(Clone, Debug)]
struct Piece {
    /// Arc length at the piece's local origin (`u = 0` / `φ = 0`).
    s0: f64,
    /// Frame at the local origin.
    frame0: Frame,
    geom: PieceGeom,
}

/// Result of a closest-point query on the centreline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    /// Euclidean distance from the query point to the closest centreline point (m).
    pub distance: f64,
    /// Arc length of the closest centreline point (m) ("height along the pipe"); negative before
    /// the start, greater than the length beyond the end (end rays, see the module doc).
    pub axial: f64,
    /// The closest centreline point.
    pub point: Point3<f64>,
    /// Unit tangent of the centreline there.
    pub tangent: Vector3<f64>,
}

impl Piece {
    /// Exact closest point of this piece to `q`: `(distance², s, point, tangent)`.
    fn closest(&self, q: &Point3<f64>) -> (f64, f64, Point3<f64>, Vector3<f64>) {
        match &self.geom {
            PieceGeom::Line { p0, t, lo, hi } => {
                // u* = clamp((q − p0)·t, lo, hi)
                let u = (q - p0).dot(t).clamp(*lo, *hi);
                let p = p0 + t * u;
                ((q - p).norm_squared(), self.s0 + u, p, *t)
            }
            PieceGeom::Arc {
                c,
                e1,
                e2,
                radius,
                angle,
                ..
            } => {
                // Project onto the bend plane: φq = atan2((q−c)·e2, (q−c)·e1) ∈ [0, 2π).
                // If φq ∈ [0, angle] the closest point is at φq, else at the nearer end.
                let d = q - c;
                let (x, y) = (d.dot(e1), d.dot(e2));
                let at = |phi: f64| c + (e1 * phi.cos() + e2 * phi.sin()) * *radius;
                let phi = if x == 0.0 && y == 0.0 {
                    // On the bend axis: every arc point is equidistant; take the start.
                    0.0
                } else {
                    let mut a = y.atan2(x);
                    if a < 0.0 {
                        a += 2.0 * PI;
                    }
                    if a <= *angle {
                        a
                    } else {
                        let d0 = (q - at(0.0)).norm_squared();
                        let d1 = (q - at(*angle)).norm_squared();
                        if d0 <= d1 { 0.0 } else { *angle }
                    }
                };
                let p = at(phi);
                let tangent = e2 * phi.cos() - e1 * phi.sin();
                ((q - p).norm_squared(), self.s0 + radius * phi, p, tangent)
            }
        }
    }

    /// Point and frame at local arc length `u` from the piece origin.
    fn at(&self, u: f64) -> (Point3<f64>, Frame) {
        match &self.geom {
            PieceGeom::Line { p0, t, .. } => (p0 + t * u, self.frame0),
            PieceGeom::Arc {
                c,
                e1,
                e2,
                axis,
                radius,
                ..
            } => {
                let phi = u / radius;
                let p = c + (e1 * phi.cos() + e2 * phi.sin()) * *radius;
                let q = UnitQuaternion::from_axis_angle(axis, phi);
                (p, self.frame0.rotated(&q))
            }
        }
    }
}

/// A chain of [`Segment`]s from a start point and start frame.
#[derive(Clone, Debug)]
pub struct Centreline {
    start: Point3<f64>,
    start_frame: Frame,
    segments: Vec<Segment>,
    /// Compiled pieces: ray before the start, one per segment, ray after the end.
    pieces: Vec<Piece>,
    length: f64,
}

fn finite_point(field: &str, p: &Point3<f64>) -> Result<(), PipeError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(invalid(
            field,
            p.coords.as_slice(),
            "coordinates must be finite",
        ))
    }
}

fn unit_direction(field: &str, d: &Vector3<f64>) -> Result<Vector3<f64>, PipeError> {
    if !d.iter().all(|v| v.is_finite()) {
        return Err(invalid(field, d.as_slice(), "components must be finite"));
    }
    let n = d.norm();
    if n < 1e-12 {
        return Err(invalid(field, d.as_slice(), "direction must be non-zero"));
    }
    Ok(d / n)
}

/// Default reference normal for a tangent `t`: the world axis least aligned with `t`
/// (first of x, y, z on ties), made orthogonal to `t` (Gram–Schmidt) and normalised.
pub fn default_normal(t: &Vector3<f64>) -> Vector3<f64> {
    let a = t.abs();
    let e = if a.x <= a.y && a.x <= a.z {
        Vector3::x()
    } else if a.y <= a.z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    (e - t * t.dot(&e)).normalize()
}

impl Centreline {
    /// Centreline from `start`, start `direction` (any non-zero vector) and `segments`, with the
    /// reference normal chosen by [`default_normal`].
    pub fn new(
        start: Point3<f64>,
        direction: Vector3<f64>,
        segments: Vec<Segment>,
    ) -> Result<Self, PipeError> {
        let t = unit_direction("direction", &direction)?;
        Self::with_normal(start, direction, default_normal(&t), segments)
    }

    /// Centreline with an explicit reference `normal` at the start (projected ⊥ `direction`);
    /// a bend with `plane_angle = 0` as first bend turns toward it.
    pub fn with_normal(
        start: Point3<f64>,
        direction: Vector3<f64>,
        normal: Vector3<f64>,
        segments: Vec<Segment>,
    ) -> Result<Self, PipeError> {
        finite_point("start", &start)?;
        let t = unit_direction("direction", &direction)?;
        if !normal.iter().all(|v| v.is_finite()) {
            return Err(invalid(
                "normal",
                normal.as_slice(),
                "components must be finite",
            ));
        }
        let n = normal - t * t.dot(&normal);
        if n.norm() < 1e-9 * normal.norm().max(1e-300) || n.norm() < 1e-12 {
            return Err(invalid(
                "normal",
                normal.as_slice(),
                "must be non-zero and not parallel to the direction",
            ));
        }
        let n = n.normalize();
        if segments.is_empty() {
            return Err(invalid(
                "segments",
                "[]",
                "at least one segment is required",
            ));
        }
        let frame = Frame {
            tangent: t,
            normal: n,
            binormal: t.cross(&n),
        };

        let mut pieces = Vec::with_capacity(segments.len() + 2);
        pieces.push(Piece {
            s0: 0.0,
            frame0: frame,
            geom: PieceGeom::Line {
                p0: start,
                t,
                lo: f64::NEG_INFINITY,
                hi: 0.0,
            },
        });
        let (mut p, mut f, mut s) = (start, frame, 0.0);
        for (i, seg) in segments.iter().enumerate() {
            match *seg {
                Segment::Straight { length } => {
                    if !(length.is_finite() && length > 0.0) {
                        return Err(invalid(
                            format!("segments[{i}].length"),
                            length,
                            "straight length must be finite and > 0",
                        ));
                    }
                    pieces.push(Piece {
                        s0: s,
                        frame0: f,
                        geom: PieceGeom::Line {
                            p0: p,
                            t: f.tangent,
                            lo: 0.0,
                            hi: length,
                        },
                    });
                    p += f.tangent * length;
                    s += length;
                }
                Segment::Bend {
                    radius,
                    angle,
                    plane_angle,
                } => {
                    if !(radius.is_finite() && radius > 0.0) {
                        return Err(invalid(
                            format!("segments[{i}].radius"),
                            radius,
                            "bend radius must be finite and > 0",
                        ));
                    }
                    if !(angle.is_finite() && angle > 0.0 && angle < 2.0 * PI) {
                        return Err(invalid(
                            format!("segments[{i}].angle"),
                            angle,
                            "bend angle must be in (0, 2π) rad",
                        ));
                    }
                    if !plane_angle.is_finite() {
                        return Err(invalid(
                            format!("segments[{i}].plane_angle"),
                            plane_angle,
                            "bend plane angle must be finite",
                        ));
                    }
                    // m = cos ψ n + sin ψ b ; c = p + R m ; axis = t × m.
                    let m = f.normal * plane_angle.cos() + f.binormal * plane_angle.sin();
                    let c = p + m * radius;
                    let axis = Unit::new_normalize(f.tangent.cross(&m));
                    let piece = Piece {
                        s0: s,
                        frame0: f,
                        geom: PieceGeom::Arc {
                            c,
                            e1: -m,
                            e2: f.tangent,
                            axis,
                            radius,
                            angle,
                        },
                    };
                    let (p_end, f_end) = piece.at(radius * angle);
                    pieces.push(piece);
                    p = p_end;
                    f = f_end;
                    s += radius * angle;
                }
            }
        }
        pieces.push(Piece {
            s0: s,
            frame0: f,
            geom: PieceGeom::Line {
                p0: p,
                t: f.tangent,
                lo: 0.0,
                hi: f64::INFINITY,
            },
        });
        Ok(Centreline {
            start,
            start_frame: frame,
            segments,
            pieces,
            length: s,
        })
    }

    /// Total arc length (m).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Start point.
    pub fn start(&self) -> Point3<f64> {
        self.start
    }

    /// Frame at the start.
    pub fn start_frame(&self) -> Frame {
        self.start_frame
    }

    /// The segments, as given.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Index of the piece containing arc length `s` (rays for `s < 0` / `s > length`).
    fn piece_index(&self, s: f64) -> usize {
        if s < 0.0 {
            return 0;
        }
        let n = self.pieces.len();
        if s > self.length {
            return n - 1;
        }
        // Segment pieces are 1..n-1, sorted by s0.
        let mut k = 1;
        while k + 1 < n - 1 && self.pieces[k + 1].s0 <= s {
            k += 1;
        }
        k
    }

    /// Point and frame at arc length `s` (extended by the end rays outside `[0, length]`).
    pub fn frame_at(&self, s: f64) -> (Point3<f64>, Frame) {
        let piece = &self.pieces[self.piece_index(s)];
        piece.at(s - piece.s0)
    }

    /// Curvature vector of the centreline at arc length `s` (1/m): zero on
    /// straight runs; in a bend `(c − p)/R²`, of length 1/R and pointing
    /// from the centreline point toward the bend's centre.
    pub fn curvature_at(&self, s: f64) -> Vector3<f64> {
        let piece = &self.pieces[self.piece_index(s)];
        match &piece.geom {
            PieceGeom::Line { .. } => Vector3::zeros(),
            PieceGeom::Arc { c, radius, .. } => {
                let (p, _) = piece.at(s - piece.s0);
                (c - p) / (radius * radius)
            }
        }
    }

    /// Point at arc length `s`.
    pub fn point_at(&self, s: f64) -> Point3<f64> {
        self.frame_at(s).0
    }

    /// Exact closest centreline point to `p`: minimum over the segments (exact point–segment and
    /// point–circular-arc distances) and the two end rays. Ties go to the smaller arc length.
    pub fn closest(&self, p: &Point3<f64>) -> Closest {
        let mut best = (f64::INFINITY, 0.0, self.start, self.start_frame.tangent);
        for piece in &self.pieces {
            let c = piece.closest(p);
            if c.0 < best.0 {
                best = c;
            }
        }
        Closest {
            distance: best.0.sqrt(),
            axial: best.1,
            point: best.2,
            tangent: best.3,
        }
    }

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

    /// Largest curvature of the centreline (1/m): `1 / (smallest bend radius)`, 0 without bends.
    pub fn max_curvature(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| match *s {
                Segment::Straight { .. } => 0.0,
                Segment::Bend { radius, .. } => 1.0 / radius,
            })
            .fold(0.0, f64::max)
    }
}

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

    /// The mesh as Wavefront OBJ text (`v x y z` lines, then 1-based `f i j k` lines).
    pub fn to_obj_string(&self) -> String {
        let mut s = String::new();
        for v in &self.vertices {
            let _ = writeln!(s, "v {:.17e} {:.17e} {:.17e}", v.x, v.y, v.z);
        }
        for t in &self.indices {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }

    /// Writes the mesh as an OBJ file (see [`Self::to_obj_string`]).
    pub fn write_obj(&self, path: impl AsRef<Path>) -> Result<(), PipeError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_obj_string()).map_err(|source| PipeError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// Loads a triangle mesh of the pipe's inner wall from a Wavefront OBJ file.
///
/// Every object/group of the file is merged into one mesh; polygons are fan-triangulated; normals
/// and texture coordinates are ignored. The winding is kept as given: for the contact model the
/// triangles' normals `(v1 − v0) × (v2 − v0)` should face the inside of the pipe (toward the
/// robot), as those of [`Pipe::wall_mesh`] do. Errors (never panics) on a missing/unreadable file,
/// a malformed file, an empty mesh, non-finite coordinates or out-of-range indices.
pub fn load_obj(path: impl AsRef<Path>) -> Result<TriMesh, PipeError> {
    let path = path.as_ref();
    // Read ourselves first so a missing file is an I/O error naming the file.
    let text = std::fs::read(path).map_err(|source| PipeError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |reason: String| PipeError::BadMeshFile {
        path: path.to_path_buf(),
        reason,
    };
    let opts = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let mut reader = std::io::BufReader::new(&text[..]);
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &opts, |_| {
        // Materials are irrelevant for collision: never open .mtl files.
        Ok(Default::default())
    })
    .map_err(|e| bad(format!("OBJ parse error: {e}")))?;

    let mut mesh = TriMesh::default();
    for model in &models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0 {
            return Err(bad(format!(
                "object '{}' has {} position values, not a multiple of 3",
                model.name,
                m.positions.len()
            )));
        }
        if m.indices.len() % 3 != 0 {
            return Err(bad(format!(
                "object '{}' has {} indices after triangulation, not a multiple of 3",
                model.name,
                m.indices.len()
            )));
        }
        let base = mesh.vertices.len();
        let nv = m.positions.len() / 3;
        for (k, v) in m.positions.chunks_exact(3).enumerate() {
            let p = Point3::new(v[0], v[1], v[2]);
            if !p.iter().all(|c| c.is_finite()) {
                return Err(bad(format!(
                    "object '{}' vertex {} = {:?} is not finite",
                    model.name,
                    k + 1,
                    v
                )));
            }
            mesh.vertices.push(p);
        }
        for (k, t) in m.indices.chunks_exact(3).enumerate() {
            if let Some(&i) = t.iter().find(|&&i| i as usize >= nv) {
                return Err(bad(format!(
                    "object '{}' triangle {k} uses vertex {} but the object has {nv}",
                    model.name,
                    i + 1
                )));
            }
            let idx = |i: u32| -> Result<u32, PipeError> {
                u32::try_from(base + i as usize)
                    .map_err(|_| bad("more than u32::MAX vertices".into()))
            };
            mesh.indices.push([idx(t[0])?, idx(t[1])?, idx(t[2])?]);
        }
    }
    if mesh.indices.is_empty() {
        return Err(bad("the file contains no triangles".into()));
    }
    Ok(mesh)
}

/// Parameters of an elbow pipe: straight run-in, one bend, straight run-out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElbowSpec {
    /// Straight length before the bend (m) (≥ 0; 0 omits the run).
    pub run_in: f64,
    /// Bend radius of the centreline (m) (> pipe radius).
    pub bend_radius: f64,
    /// Bend angle (rad), in `(0, 2π)` (e.g. `π/2` for a 90° elbow).
    pub angle: f64,
    /// Straight length after the bend (m) (≥ 0; 0 omits the run).
    pub run_out: f64,
}

/// A circular pipe of inner `radius` around a [`Centreline`].
#[derive(Clone, Debug)]
pub struct Pipe {
    /// Inner radius (m).
    pub radius: f64,
    /// Centreline.
    pub centreline: Centreline,
}

impl Pipe {
    /// Pipe from a radius and a centreline. Rules: `radius` finite and > 0; every bend radius
    /// > `radius` (otherwise the inner side of the wall would fold over itself).
    pub fn new(radius: f64, centreline: Centreline) -> Result<Self, PipeError> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(invalid(
                "radius",
                radius,
                "pipe radius must be finite and > 0",
            ));
        }
        for (i, seg) in centreline.segments.iter().enumerate() {
            if let Segment::Bend { radius: rb, .. } = *seg
                && rb <= radius
            {
                return Err(invalid(
                    format!("segments[{i}].radius"),
                    rb,
                    "bend radius must exceed the pipe radius",
                ));
            }
        }
        Ok(Pipe { radius, centreline })
    }

    /// Straight pipe from `start` along `axis` (any direction: vertical, inclined, horizontal)
    /// for `length`.
    pub fn straight(
        radius: f64,
        start: Point3<f64>,
        axis: Vector3<f64>,
        length: f64,
    ) -> Result<Self, PipeError> {
        Self::new(
            radius,
            Centreline::new(start, axis, vec![Segment::Straight { length }])?,
        )
    }

    /// Pipe from a general list of segments, with the default reference normal.
    pub fn from_segments(
        radius: f64,
        start: Point3<f64>,
        axis: Vector3<f64>,
        segments: Vec<Segment>,
    ) -> Result<Self, PipeError> {
        Self::new(radius, Centreline::new(start, axis, segments)?)
    }

    /// Elbow: `run_in` along `axis`, then a bend of `angle` turning toward `toward` (projected
    /// ⊥ `axis`), then `run_out`.
    pub fn elbow(
        radius: f64,
        start: Point3<f64>,
        axis: Vector3<f64>,
        toward: Vector3<f64>,
        spec: ElbowSpec,
    ) -> Result<Self, PipeError> {
        let mut segments = Vec::with_capacity(3);
        for (name, len) in [("run_in", spec.run_in), ("run_out", spec.run_out)] {
            if !(len.is_finite() && len >= 0.0) {
                return Err(invalid(name, len, "run length must be finite and ≥ 0"));
            }
        }
        if spec.run_in > 0.0 {
            segments.push(Segment::Straight {
                length: spec.run_in,
            });
        }
        segments.push(Segment::Bend {
            radius: spec.bend_radius,
            angle: spec.angle,
            plane_angle: 0.0,
        });
        if spec.run_out > 0.0 {
            segments.push(Segment::Straight {
                length: spec.run_out,
            });
        }
        Self::new(
            radius,
            Centreline::with_normal(start, axis, toward, segments)?,
        )
    }

    /// Exact distance from `p` to the centreline (m) (see [`Centreline::closest`]).
    pub fn distance_to_centreline(&self, p: &Point3<f64>) -> f64 {
        self.centreline.closest(p).distance
    }

    /// Arc length of the centreline point closest to `p` (m) ("height along the pipe").
    pub fn axial_coordinate(&self, p: &Point3<f64>) -> f64 {
        self.centreline.closest(p).axial
    }

    /// Distance, axial coordinate, closest point and tangent in one query.
    pub fn closest(&self, p: &Point3<f64>) -> Closest {
        self.centreline.closest(p)
    }

    /// An upper bound of the distance from the centreline over the segment a→b (m):
    /// `max(d_L(a), d_L(b)) + κ·max(s_a², s_b²)/2`, exact for a straight centreline.
    ///
    /// `c0`, `t0` are the closest centreline point to the midpoint and its unit tangent, `L0` the
    /// line through `c0` along `t0`, `s_p = (p − c0)·t0` and `d_L(p) = |p − c0 − s_p t0|` the
    /// distance from `L0`; κ is [`Centreline::max_curvature`]. Why it is a bound: the centreline
    /// (extended by its end rays) is a unit-speed C¹ curve `c(s)` whose tangent turns at rate
    /// ≤ κ, so `|c(s₀ + s) − c0 − s t0| ≤ κ s²/2`; hence for any `p`,
    /// `dist(p, centreline) ≤ |p − c(s₀ + s_p)| ≤ d_L(p) + κ s_p²/2`. Along the segment `d_L` and
    /// `s_p²` are convex, so their maxima are at the ends. With κ = 0 (straight pipe) `L0` is the
    /// centreline itself (any of its points serves as `c0`) and the bound is the exact maximum.
    pub fn max_distance_on_segment(&self, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
        let kappa = self.centreline.max_curvature();
        let (c0, t0) = if kappa == 0.0 {
            // No bend: the centreline (with its end rays) is one line.
            (self.centreline.start, self.centreline.start_frame.tangent)
        } else {
            let c = self.centreline.closest(&nalgebra::center(a, b));
            (c.point, c.tangent)
        };
        let line = |p: &Point3<f64>| {
            let v = p - c0;
            let s = v.dot(&t0);
            ((v - t0 * s).norm(), s * s)
        };
        let (da, sa) = line(a);
        let (db, sb) = line(b);
        let curve = if kappa > 0.0 {
            0.5 * kappa * sa.max(sb)
        } else {
            0.0
        };
        da.max(db) + curve
    }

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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn inclined() -> Pipe {
        Pipe::straight(
            0.04,
            Point3::new(0.1, -0.2, 0.3),
            Vector3::new(1.0, 0.5, 2.0),
            1.0,
        )
        .unwrap()
    }

    fn elbow90() -> Pipe {
        Pipe::elbow(
            0.04,
            Point3::origin(),
            Vector3::z(),
            Vector3::x(),
            ElbowSpec {
                run_in: 0.3,
                bend_radius: 0.15,
                angle: PI / 2.0,
                run_out: 0.3,
            },
        )
        .unwrap()
    }

    fn general() -> Pipe {
        Pipe::from_segments(
            0.03,
            Point3::new(0.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            vec![
                Segment::Straight { length: 0.2 },
                Segment::Bend {
                    radius: 0.1,
                    angle: 1.0,
                    plane_angle: 0.7,
                },
                Segment::Bend {
                    radius: 0.2,
                    angle: 2.0,
                    plane_angle: -1.9,
                },
                Segment::Straight { length: 0.1 },
            ],
        )
        .unwrap()
    }

    /// Brute force: min distance over dense samples of [−1, L+1] (the end rays included).
    fn brute(pipe: &Pipe, p: &Point3<f64>, h: f64) -> (f64, f64) {
        let l = pipe.centreline.length();
        let n = ((l + 2.0) / h).ceil() as usize;
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..=n {
            let s = -1.0 + (l + 2.0) * i as f64 / n as f64;
            let d = (p - pipe.centreline.point_at(s)).norm();
            if d < best.0 {
                best = (d, s);
            }
        }
        best
    }

    fn check_vs_brute(pipe: &Pipe, p: Point3<f64>) {
        let h = 2e-4;
        let c = pipe.closest(&p);
        let (bd, _) = brute(pipe, &p, h);
        // The exact minimum is never above any sample, and the best sample is within h/2 of it.
        assert!(
            c.distance <= bd + 1e-12,
            "exact {} > brute {}",
            c.distance,
            bd
        );
        assert!(
            bd - c.distance <= h / 2.0,
            "exact {} vs brute {}",
            c.distance,
            bd
        );
        // Consistency: reported point is the centreline point at the reported axial coordinate,
        // at the reported distance, and (off the axis) the offset is ⊥ tangent.
        let q = pipe.centreline.point_at(c.axial);
        assert!((q - c.point).norm() < 1e-9, "{q} vs {}", c.point);
        assert!(((p - c.point).norm() - c.distance).abs() < 1e-12);
        assert!((c.tangent.norm() - 1.0).abs() < 1e-12);
        let s_in = c.axial > 1e-9 && c.axial < pipe.centreline.length() - 1e-9;
        if s_in || c.axial < 0.0 || c.axial > pipe.centreline.length() {
            assert!((p - c.point).dot(&c.tangent).abs() < 1e-9);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn straight_vertical_exact(x in -0.2..0.2f64, y in -0.2..0.2f64, z in -0.5..1.5f64) {
            let pipe = Pipe::straight(0.04, Point3::origin(), Vector3::z(), 1.0).unwrap();
            let p = Point3::new(x, y, z);
            check_vs_brute(&pipe, p);
            let c = pipe.closest(&p);
            prop_assert!((c.distance - (x * x + y * y).sqrt()).abs() < 1e-12);
            prop_assert!((c.axial - z).abs() < 1e-12);
        }

        #[test]
        fn inclined_exact(x in -0.5..1.0f64, y in -0.6..0.6f64, z in -0.3..1.5f64) {
            check_vs_brute(&inclined(), Point3::new(x, y, z));
        }

        #[test]
        fn elbow_exact(x in -0.2..0.8f64, y in -0.2..0.2f64, z in -0.2..0.8f64) {
            check_vs_brute(&elbow90(), Point3::new(x, y, z));
        }

        #[test]
        fn general_exact(x in -0.4..0.4f64, y in -0.2..0.6f64, z in -0.4..0.4f64) {
            check_vs_brute(&general(), Point3::new(x, y, z));
        }
    }

    #[test]
    fn horizontal_and_ends() {
        let pipe = Pipe::straight(0.05, Point3::new(1.0, 2.0, 3.0), Vector3::x(), 2.0).unwrap();
        // Beyond the end: the last run extends infinitely.
        let c = pipe.closest(&Point3::new(5.0, 2.0, 3.1));
        assert!((c.distance - 0.1).abs() < 1e-12);
        assert!((c.axial - 4.0).abs() < 1e-12);
        let c = pipe.closest(&Point3::new(0.0, 2.3, 3.0));
        assert!((c.axial + 1.0).abs() < 1e-12);
        assert!((c.distance - 0.3).abs() < 1e-12);
    }

    #[test]
    fn elbow_geometry() {
        let pipe = elbow90();
        let l = pipe.centreline.length();
        assert!((l - (0.6 + 0.15 * PI / 2.0)).abs() < 1e-12);
        let (end, f) = pipe.centreline.frame_at(l);
        // Up 0.3, bend of radius 0.15 toward +x, then 0.3 along +x.
        assert!((end - Point3::new(0.45, 0.0, 0.45)).norm() < 1e-12, "{end}");
        assert!((f.tangent - Vector3::x()).norm() < 1e-12);
        // A point at the bend centre is at distance R from every arc point.
        let c = pipe.closest(&Point3::new(0.15, 0.0, 0.3));
        assert!((c.distance - 0.15).abs() < 1e-12);
        // A point on the arc's mid radius line.
        let mid =
            Point3::new(0.15, 0.0, 0.3) + Vector3::new(-1.0, 0.0, 1.0).normalize() * (0.15 + 0.02);
        let c = pipe.closest(&mid);
        assert!((c.distance - 0.02).abs() < 1e-12);
        assert!((c.axial - (0.3 + 0.15 * PI / 4.0)).abs() < 1e-12);
    }

    #[test]
    fn geometry_errors_name_field_and_rule() {
        let e = Pipe::straight(-1.0, Point3::origin(), Vector3::z(), 1.0).unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("radius") && s.contains("-1.0") && s.contains("> 0"),
            "{s}"
        );
        let e = Pipe::straight(0.1, Point3::origin(), Vector3::zeros(), 1.0).unwrap_err();
        assert!(e.to_string().contains("direction"), "{e}");
        let e = Pipe::straight(0.1, Point3::origin(), Vector3::z(), f64::NAN).unwrap_err();
        assert!(e.to_string().contains("segments[0].length"), "{e}");
        let e = Pipe::from_segments(
            0.1,
            Point3::origin(),
            Vector3::z(),
            vec![Segment::Bend {
                radius: 0.05,
                angle: 1.0,
                plane_angle: 0.0,
            }],
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("segments[0].radius") && e.to_string().contains("exceed"),
            "{e}"
        );
        let e = Pipe::from_segments(0.1, Point3::origin(), Vector3::z(), vec![]).unwrap_err();
        assert!(e.to_string().contains("segments"), "{e}");
        let p = Pipe::straight(0.1, Point3::origin(), Vector3::z(), 1.0).unwrap();
        assert!(p.wall_mesh(2, 0.1).is_err());
        assert!(p.wall_mesh(8, 0.0).is_err());
        assert!(p.wall_mesh(8, f64::INFINITY).is_err());
        // (straight runs are one span, so the step only subdivides bends)
        assert_eq!(p.wall_mesh(8, 1e-12).unwrap().vertices.len(), 16);
        let e = elbow90().wall_mesh(8, 1e-12).unwrap_err();
        assert!(e.to_string().contains("50,000,000"), "{e}");
        assert!(p.wall_mesh(usize::MAX, 1.0).is_err());
    }

    fn check_mesh_inward(pipe: &Pipe, mesh: &TriMesh) {
        mesh.validate().unwrap();
        for i in 0..mesh.indices.len() {
            let [a, b, c] = mesh.triangle(i);
            let centroid = Point3::from((a.coords + b.coords + c.coords) / 3.0);
            let n = mesh.triangle_normal(i);
            assert!(n.norm() > 0.0);
            let to_axis = pipe.closest(&centroid).point - centroid;
            assert!(n.dot(&to_axis) > 0.0, "triangle {i} faces outward");
        }
    }

    #[test]
    fn straight_mesh_faces_tangent_and_inward() {
        for (axis, n) in [
            (Vector3::z(), 64),
            (Vector3::new(1.0, 0.5, 2.0), 7),
            (Vector3::x(), 256),
        ] {
            let r = 0.04;
            let pipe = Pipe::straight(r, Point3::new(0.1, 0.2, 0.3), axis, 1.0).unwrap();
            // A straight run is one span whatever the step.
            let mesh = pipe.wall_mesh(n, 0.25).unwrap();
            assert_eq!(mesh.vertices.len(), 2 * n);
            assert_eq!(mesh.indices.len(), 2 * n);
            check_mesh_inward(&pipe, &mesh);
            let t = axis.normalize();
            for i in 0..mesh.indices.len() {
                let [a, b, c] = mesh.triangle(i);
                // The face plane is parallel to the axis at distance r from it (tangent).
                let nn = mesh.triangle_normal(i).normalize();
                assert!(nn.dot(&t).abs() < 1e-12);
                let plane_dist = nn.dot(&(pipe.centreline.start() - a));
                assert!((plane_dist - r).abs() < 1e-12, "{plane_dist}");
                let _ = (b, c);
            }
            // Facet centres (midpoint of the two triangles' shared diagonal) are at distance r.
            for q in mesh.indices.chunks_exact(2) {
                let [a, c, _] = q[0].map(|k| mesh.vertices[k as usize]);
                let mid = Point3::from((a.coords + c.coords) / 2.0);
                assert!((pipe.distance_to_centreline(&mid) - r).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn bend_mesh_inward_and_nearly_tangent() {
        for pipe in [elbow90(), general()] {
            let step = 0.005;
            let mesh = pipe.wall_mesh(32, step).unwrap();
            check_mesh_inward(&pipe, &mesh);
            // Facet centres lie at r up to the bends' sagitta (R + r)·Δφ²/8, Δφ = step / R.
            let r = pipe.radius;
            let tol = pipe
                .centreline
                .segments()
                .iter()
                .map(|s| match *s {
                    Segment::Bend { radius, .. } => (radius + r) * (step / radius).powi(2) / 8.0,
                    Segment::Straight { .. } => 0.0,
                })
                .fold(1e-12, f64::max);
            for q in mesh.indices.chunks_exact(2) {
                let [a, c, _] = q[0].map(|k| mesh.vertices[k as usize]);
                let mid = Point3::from((a.coords + c.coords) / 2.0);
                let d = pipe.distance_to_centreline(&mid);
                assert!((d - r).abs() < 1.5 * tol, "{d} vs {r} (tol {tol})");
            }
        }
    }

    #[test]
    fn obj_roundtrip_and_errors() {
        let dir = std::env::temp_dir().join(format!("kresling-pipe-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pipe = elbow90();
        let mesh = pipe.wall_mesh(16, 0.05).unwrap();
        let path = dir.join("wall.obj");
        mesh.write_obj(&path).unwrap();
        let back = load_obj(&path).unwrap();
        // tobj may renumber vertices; compare triangle corners (winding kept). It is built with
        // `use_f64` and the OBJ text has 17 significant digits, so positions round-trip exactly.
        assert_eq!(back.indices.len(), mesh.indices.len());
        for i in 0..mesh.indices.len() {
            assert_eq!(back.triangle(i), mesh.triangle(i));
        }

        let missing = dir.join("missing.obj");
        let e = load_obj(&missing).unwrap_err();
        assert!(matches!(e, PipeError::Io { .. }) && e.to_string().contains("missing.obj"));

        let cases = [
            ("garbage.obj", "this is not an obj\nv 1 2\nf a b c\n"),
            ("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"),
            ("empty.obj", ""),
            ("points.obj", "v 0 0 0\nv 1 0 0\n"),
            ("nan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
            ("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"),
            ("binary.obj", "\u{0}\u{1}\u{2}\u{ff}\u{fe}"),
        ];
        for (name, text) in cases {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            let r = load_obj(&p);
            let e = r.expect_err(name);
            assert!(e.to_string().contains(name), "{name}: {e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
