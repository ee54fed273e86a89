//! Conversions between the smoother's types and their JSON parts, both
//! ways: poses and quaternions, noise models, robust kernels, variable
//! values and the pipe.

use nalgebra::{DMatrix, Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::schema::{NoiseJson, PipeJson, PoseJson, RobustJson, SegmentJson, ValueJson};
use crate::estimation::smoother::error::SmootherError;
use crate::estimation::smoother::noise::Gaussian;
use crate::estimation::smoother::robust::Robust;
use crate::estimation::smoother::variables::{Key, Layout, SampleState};
use crate::geometry::pipe::{Centreline, Pipe, Segment};

pub(super) fn pose_json(x: &Isometry3<f64>) -> PoseJson {
    let q = x.rotation.quaternion();
    let p = x.translation.vector;
    PoseJson {
        position: [p.x, p.y, p.z],
        quaternion: [q.w, q.i, q.j, q.k],
    }
}

pub(super) fn quat(q: [f64; 4], what: &str) -> Result<UnitQuaternion<f64>, SmootherError> {
    let raw = Quaternion::new(q[0], q[1], q[2], q[3]);
    let n = raw.norm();
    if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
        return Err(SmootherError::Json(format!(
            "{what}: quaternion {q:?} must be finite and of unit norm"
        )));
    }
    // keep a quaternion that is unit to working precision bit for bit, so
    // that an export → import round trip is exact
    Ok(if (n - 1.0).abs() <= 4.0 * f64::EPSILON {
        UnitQuaternion::new_unchecked(raw)
    } else {
        UnitQuaternion::from_quaternion(raw)
    })
}

pub(super) fn pose_from(p: &PoseJson, what: &str) -> Result<Isometry3<f64>, SmootherError> {
    Ok(Isometry3::from_parts(
        Translation3::new(p.position[0], p.position[1], p.position[2]),
        quat(p.quaternion, what)?,
    ))
}

pub(super) fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub(super) fn noise_json(n: &Gaussian) -> NoiseJson {
    match n.sigmas() {
        Some(s) => NoiseJson::Diagonal { sigmas: s.to_vec() },
        None => {
            let c = n.covariance();
            NoiseJson::Gaussian {
                covariance: c.row_iter().map(|r| r.iter().copied().collect()).collect(),
                sigmas: n.marginal_sigmas(),
            }
        }
    }
}

pub(super) fn noise_from(n: &NoiseJson, what: &str) -> Result<Gaussian, SmootherError> {
    let ctx = |e: SmootherError| SmootherError::Json(format!("{what}: {e}"));
    match n {
        NoiseJson::Diagonal { sigmas } => Gaussian::from_sigmas(sigmas).map_err(ctx),
        NoiseJson::Gaussian { covariance, .. } => {
            let m = covariance.len();
            if covariance.iter().any(|r| r.len() != m) {
                return Err(SmootherError::Json(format!(
                    "{what}: covariance must be square"
                )));
            }
            let flat: Vec<f64> = covariance.iter().flatten().copied().collect();
            Gaussian::from_covariance(&DMatrix::from_row_slice(m, m, &flat)).map_err(ctx)
        }
    }
}

pub(super) fn robust_json(r: &Robust) -> Option<RobustJson> {
    match *r {
        Robust::None => None,
        Robust::Huber(k) => Some(RobustJson::Huber { k }),
        Robust::Cauchy(k) => Some(RobustJson::Cauchy { k }),
    }
}

pub(super) fn robust_from(r: &Option<RobustJson>) -> Robust {
    match r {
        None => Robust::None,
        Some(RobustJson::Huber { k }) => Robust::Huber(*k),
        Some(RobustJson::Cauchy { k }) => Robust::Cauchy(*k),
    }
}

pub(super) fn value_json(layout: Layout, s: &SampleState, k: &Key) -> ValueJson {
    let _ = layout;
    match k {
        Key::Pose(p) => ValueJson::Pose(pose_json(s.pose(p.disk))),
        Key::Bias(b) => ValueJson::Vector(v3(s.bias(b.disk))),
        Key::Walk(w) => ValueJson::Vector(v3(&s.walk[w.section])),
        Key::Calib(c) => ValueJson::Vector(v3(&s.calib[c.section])),
    }
}

pub(super) fn pipe_json(p: &Pipe) -> PipeJson {
    let c = &p.centreline;
    let f = c.start_frame();
    PipeJson {
        radius: p.radius,
        start: [c.start().x, c.start().y, c.start().z],
        tangent: v3(&f.tangent),
        normal: v3(&f.normal),
        segments: c
            .segments()
            .iter()
            .map(|s| match *s {
                Segment::Straight { length } => SegmentJson::Straight { length },
                Segment::Bend {
                    radius,
                    angle,
                    plane_angle,
                } => SegmentJson::Bend {
                    radius,
                    angle,
                    plane_angle,
                },
            })
            .collect(),
    }
}

pub(super) fn pipe_from(p: &PipeJson) -> Result<Pipe, SmootherError> {
    let segs = p
        .segments
        .iter()
        .map(|s| match *s {
            SegmentJson::Straight { length } => Segment::Straight { length },
            SegmentJson::Bend {
                radius,
                angle,
                plane_angle,
            } => Segment::Bend {
                radius,
                angle,
                plane_angle,
            },
        })
        .collect();
    let c = Centreline::with_normal(
        Point3::from(p.start),
        Vector3::from(p.tangent),
        Vector3::from(p.normal),
        segs,
    )
    .map_err(|e| SmootherError::Json(format!("pipe: {e}")))?;
    Pipe::new(p.radius, c).map_err(|e| SmootherError::Json(format!("pipe: {e}")))
}
