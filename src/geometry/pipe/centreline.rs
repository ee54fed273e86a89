//! The centreline of a pipe: a chain of straight runs and circular bends ([`Segment`]) from a
//! start point and frame, compiled into pieces (the two end rays, one piece per segment) for
//! exact queries: point, frame and curvature at an arc length, and the exact closest point of a
//! query point (its distance and axial coordinate). Also the distance queries of a [`Pipe`],
//! which go through its centreline.
//!
//! Frames and the end rays: see the [module doc](super).

use std::f64::consts::PI;

use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};

use super::{Pipe, PipeError, invalid};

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
pub(super) enum PieceGeom {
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
pub(super) struct Piece {
    /// Arc length at the piece's local origin (`u = 0` / `φ = 0`).
    pub(super) s0: f64,
    /// Frame at the local origin.
    pub(super) frame0: Frame,
    pub(super) geom: PieceGeom,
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
    pub(super) start: Point3<f64>,
    pub(super) start_frame: Frame,
    pub(super) segments: Vec<Segment>,
    /// Compiled pieces: ray before the start, one per segment, ray after the end.
    pub(super) pieces: Vec<Piece>,
    pub(super) length: f64,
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

/// The validated start frame of a centreline: `start` finite, `direction` a non-zero finite
/// vector (normalised to the tangent `t`), `normal` finite and not parallel to it (projected ⊥
/// `t`, normalised); binormal `t × n`.
fn start_frame(
    start: &Point3<f64>,
    direction: &Vector3<f64>,
    normal: &Vector3<f64>,
) -> Result<Frame, PipeError> {
    finite_point("start", start)?;
    let t = unit_direction("direction", direction)?;
    if !normal.iter().all(|v| v.is_finite()) {
        return Err(invalid(
            "normal",
            normal.as_slice(),
            "components must be finite",
        ));
    }
    let n = normal - t * t.dot(normal);
    if n.norm() < 1e-9 * normal.norm().max(1e-300) || n.norm() < 1e-12 {
        return Err(invalid(
            "normal",
            normal.as_slice(),
            "must be non-zero and not parallel to the direction",
        ));
    }
    let n = n.normalize();
    Ok(Frame {
        tangent: t,
        normal: n,
        binormal: t.cross(&n),
    })
}

/// The pieces of a centreline under construction: the ray before the start, then one piece per
/// segment pushed so far; `(p, f, s)` is the point, frame and arc length at the current end.
struct Chain {
    pieces: Vec<Piece>,
    p: Point3<f64>,
    f: Frame,
    s: f64,
}

impl Chain {
    /// The chain of no segments: the ray before `start`, along the start tangent.
    fn new(start: Point3<f64>, frame: Frame, segments: usize) -> Self {
        let mut pieces = Vec::with_capacity(segments + 2);
        pieces.push(Piece {
            s0: 0.0,
            frame0: frame,
            geom: PieceGeom::Line {
                p0: start,
                t: frame.tangent,
                lo: f64::NEG_INFINITY,
                hi: 0.0,
            },
        });
        Chain {
            pieces,
            p: start,
            f: frame,
            s: 0.0,
        }
    }

    /// Appends segment `i`, a straight run of `length` along the current tangent.
    fn straight(&mut self, i: usize, length: f64) -> Result<(), PipeError> {
        if !(length.is_finite() && length > 0.0) {
            return Err(invalid(
                format!("segments[{i}].length"),
                length,
                "straight length must be finite and > 0",
            ));
        }
        let f = self.f;
        self.pieces.push(Piece {
            s0: self.s,
            frame0: f,
            geom: PieceGeom::Line {
                p0: self.p,
                t: f.tangent,
                lo: 0.0,
                hi: length,
            },
        });
        self.p += f.tangent * length;
        self.s += length;
        Ok(())
    }

    /// Appends segment `i`, a bend (see [`Segment::Bend`]).
    fn bend(
        &mut self,
        i: usize,
        radius: f64,
        angle: f64,
        plane_angle: f64,
    ) -> Result<(), PipeError> {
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
        let (p, f) = (self.p, self.f);
        // m = cos ψ n + sin ψ b ; c = p + R m ; axis = t × m.
        let m = f.normal * plane_angle.cos() + f.binormal * plane_angle.sin();
        let c = p + m * radius;
        let axis = Unit::new_normalize(f.tangent.cross(&m));
        let piece = Piece {
            s0: self.s,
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
        self.pieces.push(piece);
        self.p = p_end;
        self.f = f_end;
        self.s += radius * angle;
        Ok(())
    }

    /// The pieces, closed by the ray after the end, and the total arc length.
    fn finish(mut self) -> (Vec<Piece>, f64) {
        self.pieces.push(Piece {
            s0: self.s,
            frame0: self.f,
            geom: PieceGeom::Line {
                p0: self.p,
                t: self.f.tangent,
                lo: 0.0,
                hi: f64::INFINITY,
            },
        });
        (self.pieces, self.s)
    }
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
        let frame = start_frame(&start, &direction, &normal)?;
        if segments.is_empty() {
            return Err(invalid(
                "segments",
                "[]",
                "at least one segment is required",
            ));
        }
        let mut chain = Chain::new(start, frame, segments.len());
        for (i, seg) in segments.iter().enumerate() {
            match *seg {
                Segment::Straight { length } => chain.straight(i, length)?,
                Segment::Bend {
                    radius,
                    angle,
                    plane_angle,
                } => chain.bend(i, radius, angle, plane_angle)?,
            }
        }
        let (pieces, length) = chain.finish();
        Ok(Centreline {
            start,
            start_frame: frame,
            segments,
            pieces,
            length,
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

impl Pipe {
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
}
