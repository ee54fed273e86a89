//! The `[pipe]` section: a straight pipe, a bent one (`[[pipe.segments]]`) or a wall mesh file.

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};

use crate::config::input::Table;
use crate::geometry::pipe::{Centreline, Pipe, PipeError, Segment};

use super::ScenePipe;

fn vec3(t: &Table<'_>, key: &'static str) -> Option<Vector3<f64>> {
    t.f64_array::<3>(key).map(Vector3::from)
}

fn unit(t: &Table<'_>, key: &'static str) -> Option<Vector3<f64>> {
    let v = vec3(t, key)?;
    if v.norm() < 1e-12 {
        t.problem(
            key,
            format!("{:?}", v.as_slice()),
            "must be a non-zero direction",
        );
        return None;
    }
    Some(v.normalize())
}

/// The pipe of a `[pipe]` table: the fields every kind has, then those of its kind.
pub(super) fn read_pipe(dir: &Path, t: &Table<'_>) -> Option<ScenePipe> {
    let kind = t.opt_choice("kind", &["straight", "bent", "mesh"]);
    if !t.has("kind") {
        t.problem(
            "kind",
            "",
            "missing required field (straight, bent or mesh)",
        );
    }
    let radius = t.f64_min("radius", true);
    let start = vec3(t, "start").map(Point3::from);
    let axis = unit(t, "axis");
    let Some(kind) = kind else {
        // Without a (valid) kind no kind's own fields can be checked: they
        // are not unknown, so the one problem to report is the kind.
        for key in ["length", "segments", "toward", "file"] {
            t.has(key);
        }
        return None;
    };
    let mut geometry = None;
    let mut mesh_file = None;
    match kind {
        "straight" => geometry = straight_pipe(t, radius, start, axis),
        "bent" => geometry = bent_pipe(t, radius, start, axis),
        _ => mesh_file = read_mesh_file(dir, t),
    }
    Some(ScenePipe {
        kind,
        radius: radius?,
        start: start?,
        axis: axis?,
        geometry,
        mesh_file,
    })
    .filter(|p| p.geometry.is_some() || p.mesh_file.is_some())
}

/// `kind = "straight"`: the run of `length` along the axis.
fn straight_pipe(
    t: &Table<'_>,
    radius: Option<f64>,
    start: Option<Point3<f64>>,
    axis: Option<Vector3<f64>>,
) -> Option<Pipe> {
    let length = t.f64_min("length", true);
    let (Some(r), Some(s), Some(a), Some(l)) = (radius, start, axis, length) else {
        return None;
    };
    match Pipe::straight(r, s, a, l) {
        Ok(p) => Some(p),
        Err(e) => {
            t.problem("kind", "straight", e.to_string());
            None
        }
    }
}

/// `kind = "bent"`: the `[[pipe.segments]]` chain, turning toward `toward` if given.
fn bent_pipe(
    t: &Table<'_>,
    radius: Option<f64>,
    start: Option<Point3<f64>>,
    axis: Option<Vector3<f64>>,
) -> Option<Pipe> {
    let toward = t.opt_f64_array::<3>("toward").map(Vector3::from);
    let mut segs = Vec::new();
    let mut ok = true;
    for s in t.tables("segments").unwrap_or_default() {
        match read_segment(&s) {
            Some(seg) => segs.push(seg),
            None => ok = false,
        }
        s.finish();
    }
    if segs.is_empty() && ok {
        t.problem("segments", "[]", "a bent pipe needs at least one segment");
        ok = false;
    }
    let (Some(r), Some(s), Some(a), true) = (radius, start, axis, ok) else {
        return None;
    };
    let cl = match toward {
        Some(n) => Centreline::with_normal(s, a, n, segs),
        None => Centreline::new(s, a, segs),
    };
    match cl.and_then(|c| Pipe::new(r, c)) {
        Ok(p) => Some(p),
        Err(PipeError::InvalidGeometry { field, value, rule }) => {
            // The geometry names its own parameters; report the file's keys.
            let (key, value) = scene_key(&field, value);
            t.problem(&key, value, rule);
            None
        }
        Err(e) => {
            t.problem("segments", "", e.to_string());
            None
        }
    }
}

/// The `[pipe]` key of a [`Centreline`] / [`Pipe`] parameter:
/// `segments[i].radius` → `segments[i].bend_radius`, `.angle` → `.bend`,
/// `.plane_angle` → `.plane`, `normal` → `toward`, `radius` → `radius`
/// (1-based segment numbers as the geometry gives them are kept).
fn scene_key(field: &str, value: String) -> (String, String) {
    let key = if field == "normal" {
        "toward".to_string()
    } else if let Some((seg, param)) = field.split_once("].") {
        let param = match param {
            "radius" => "bend_radius",
            "angle" => "bend",
            "plane_angle" => "plane",
            other => other,
        };
        format!("{seg}].{param}")
    } else {
        field.to_string()
    };
    (key, value)
}

/// One `[[pipe.segments]]` table: `straight = length`, or `bend = angle` with `bend_radius`
/// (and `plane`, default 0).
fn read_segment(s: &Table<'_>) -> Option<Segment> {
    let straight = s.opt_f64_min("straight", true);
    let bend = s.opt_f64_min("bend", true);
    let br = s.opt_f64_min("bend_radius", true);
    let plane = s.opt_f64("plane").unwrap_or(0.0);
    match (s.has("straight"), s.has("bend")) {
        (true, false) => straight.map(|length| Segment::Straight { length }),
        (false, true) => match (bend, br) {
            (Some(angle), Some(radius)) => Some(Segment::Bend {
                radius,
                angle,
                plane_angle: plane,
            }),
            (Some(_), None) if !s.has("bend_radius") => {
                s.problem("bend_radius", "", "missing: a bend needs bend_radius (m)");
                None
            }
            _ => None,
        },
        _ => {
            s.problem(
                "straight",
                "",
                "a segment has exactly one of `straight = length` or `bend = angle`",
            );
            None
        }
    }
}

/// `kind = "mesh"`: the wall mesh `file`, relative to the scene file's directory.
fn read_mesh_file(dir: &Path, t: &Table<'_>) -> Option<PathBuf> {
    let f = t.str("file")?;
    let p = dir.join(f);
    if !p.is_file() {
        t.problem(
            "file",
            format!("{f:?}"),
            format!("mesh file not found (looked for {})", p.display()),
        );
        None
    } else if let Err(e) = crate::geometry::pipe::load_obj(&p) {
        // `check` validates the mesh too, so that `run` never meets a bad
        // one after the scene was accepted.
        t.problem("file", format!("{f:?}"), e.to_string());
        None
    } else {
        Some(p)
    }
}
