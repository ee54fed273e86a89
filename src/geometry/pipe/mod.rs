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
//!
//! # Files
//! - `mod.rs`: the [`Pipe`] (radius + centreline), its constructors and [`PipeError`];
//! - [`centreline`]: straight runs and bends, the centreline's frames, curvature and exact
//!   closest points (the axial coordinate), and the distance queries of a [`Pipe`];
//! - [`mesh`]: the faceted wall mesh ([`TriMesh`], [`Pipe::wall_mesh`]) and its inset;
//! - [`obj`]: Wavefront OBJ files (writing a [`TriMesh`], [`load_obj`]).

use std::path::PathBuf;

use nalgebra::{Point3, Vector3};
use thiserror::Error;

pub mod centreline;
pub mod mesh;
pub mod obj;
#[cfg(test)]
mod tests;

pub use centreline::{Centreline, Closest, Frame, Segment, default_normal};
pub use mesh::{MAX_MESH_VERTICES, TriMesh};
pub use obj::load_obj;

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
}
