//! Reading a run's output folder back: the scene copy in `inputs/`,
//! `trajectory.csv`, `events.csv`, `clearance.csv`, `summary.json` and, when
//! present, `estimates.csv` and `forces.csv` (dynamic runs). Columns are found by header name, so columns
//! added later do not break the renderer.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::RenderError;
use crate::config::scene::Scene;
use crate::kinematics::Tendons;
use crate::locomotion::gait::End;

/// One row of `trajectory.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajRow {
    /// Sample index.
    pub sample: usize,
    /// Time (s).
    pub time: f64,
    /// Cycle (0 for the initial state).
    pub cycle: usize,
    /// Anchored end.
    pub anchored: End,
    /// Bottom disk pose (world).
    pub bottom: Isometry3<f64>,
    /// Top disk pose (world).
    pub top: Isometry3<f64>,
    /// Tendon lengths, one triple per section (m).
    pub tendons: Vec<Tendons>,
    /// Any body touches the wall.
    pub contact: bool,
    /// This sample halted its cycle.
    pub halted: bool,
}

/// One row of `events.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRow {
    /// Sample.
    pub sample: usize,
    /// Cycle.
    pub cycle: usize,
    /// `contact_start`, `contact_end`, `halt` or `switch`.
    pub kind: String,
    /// Body id (may be empty).
    pub link: String,
}

/// `clearance.csv`: body ids and one row of clearances (m) per sample
/// (NaN where the file has no value).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Clearance {
    /// Body ids in body order.
    pub ids: Vec<String>,
    /// Samples.
    pub samples: Vec<usize>,
    /// Clearances, `rows[i][b]` for sample `samples[i]` and body `b`.
    pub rows: Vec<Vec<f64>>,
}

/// One row of `estimates.csv` (one per sample per estimator).
#[derive(Debug, Clone, PartialEq)]
pub struct EstimateRow {
    /// Sample.
    pub sample: usize,
    /// Time (s).
    pub time: f64,
    /// Estimator name (e.g. `imu`, `ekf`, `smoother`).
    pub estimator: String,
    /// Estimated top-disk pose (world).
    pub pose: Isometry3<f64>,
    /// Position error (m).
    pub err_pos: f64,
    /// Rotation error (degrees).
    pub err_rot_deg: f64,
    /// 3σ bounds: x, y, z (m), then rotation x, y, z (rad); `None` for an
    /// estimator without a covariance (empty cells).
    pub sigma3: Option<[f64; 6]>,
    /// Normalised estimation error squared (`None` without a covariance).
    pub nees: Option<f64>,
}

/// One row of `forces.csv` (one per sample per rapier body of a dynamic
/// run).
#[derive(Debug, Clone, PartialEq)]
pub struct ForceRow {
    /// Sample.
    pub sample: usize,
    /// Time (s).
    pub time: f64,
    /// Body id: `bottom`, `s{k}a{j}` (chord link j of section k) or
    /// `s{k}L` (section k's rigid link).
    pub body: String,
    /// Normal force magnitude (N).
    pub normal: f64,
    /// Friction force magnitude (N).
    pub friction: f64,
    /// Slip speed at the contact (m/s).
    pub slip_speed: f64,
    /// The body touches the wall.
    pub contact: bool,
    /// Penetration (m).
    pub penetration: f64,
    /// Force-weighted contact point (world, m).
    pub point: Point3<f64>,
    /// The wall's total force on the body (world, N).
    pub force: Vector3<f64>,
}

/// One row of `control.csv` (one per cycle of a closed-loop run).
#[derive(Debug, Clone, PartialEq)]
pub struct ControlRow {
    /// Cycle (1-based).
    pub cycle: usize,
    /// Distance of the controller's anchor estimate from the simulated
    /// anchored disk at the cycle's start (m).
    pub error: f64,
    /// Each section's planned bend (tendon spread, m).
    pub planned_bend: Vec<f64>,
    /// Each section's chosen bend (tendon spread, m).
    pub target_bend: Vec<f64>,
}

/// Parse `control.csv` (columns `cycle`, `error`, `planned_bend_s{k}` and
/// `target_bend_s{k}` for k = 1…`sections`; others are ignored).
pub fn parse_control(
    path: &Path,
    text: &str,
    sections: usize,
) -> Result<Vec<ControlRow>, RenderError> {
    let csv = Csv::parse(path, text)?;
    let (cc, ce) = (csv.col("cycle")?, csv.col("error")?);
    let names: Vec<(String, String)> = (1..=sections)
        .map(|k| (format!("planned_bend_s{k}"), format!("target_bend_s{k}")))
        .collect();
    let cols: Vec<(usize, usize)> = names
        .iter()
        .map(|(p, t)| Ok((csv.col(p)?, csv.col(t)?)))
        .collect::<Result<_, RenderError>>()?;
    let mut out = Vec::with_capacity(csv.rows.len());
    for (line, f) in &csv.rows {
        let line = *line;
        let mut planned_bend = Vec::with_capacity(sections);
        let mut target_bend = Vec::with_capacity(sections);
        for ((cp, ct), (np, nt)) in cols.iter().zip(&names) {
            planned_bend.push(csv.f64_at(line, f, *cp, np)?);
            target_bend.push(csv.f64_at(line, f, *ct, nt)?);
        }
        out.push(ControlRow {
            cycle: csv.usize_at(line, f, cc, "cycle")?,
            error: csv.f64_at(line, f, ce, "error")?,
            planned_bend,
            target_bend,
        });
    }
    Ok(out)
}

/// Everything the renderer reads from a run folder.
#[derive(Debug, Clone)]
pub struct RunData {
    /// The run folder.
    pub dir: PathBuf,
    /// The scene (from `inputs/scene.toml`).
    pub scene: Scene,
    /// The scene file's text.
    pub scene_text: String,
    /// `trajectory.csv`.
    pub traj: Vec<TrajRow>,
    /// `events.csv`.
    pub events: Vec<EventRow>,
    /// `clearance.csv`.
    pub clearance: Clearance,
    /// `summary.json`.
    pub summary: serde_json::Value,
    /// `estimates.csv`, if present.
    pub estimates: Option<Vec<EstimateRow>>,
    /// `forces.csv`, if present (dynamic runs).
    pub forces: Option<Vec<ForceRow>>,
    /// `control.csv`, if present (closed-loop runs).
    pub control: Option<Vec<ControlRow>>,
}

fn read_text(path: &Path) -> Result<String, RenderError> {
    std::fs::read_to_string(path).map_err(|source| RenderError::Read {
        path: path.to_path_buf(),
        source,
    })
}

fn bad(path: &Path, line: usize, message: impl Into<String>) -> RenderError {
    RenderError::Csv {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

/// A CSV file split into a header map and rows of fields.
struct Csv<'a> {
    path: &'a Path,
    cols: HashMap<&'a str, usize>,
    rows: Vec<(usize, Vec<&'a str>)>,
}

impl<'a> Csv<'a> {
    fn parse(path: &'a Path, text: &'a str) -> Result<Self, RenderError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(bad(path, 1, "empty file (no header)"));
        };
        let cols = header
            .split(',')
            .enumerate()
            .map(|(i, h)| (h.trim(), i))
            .collect::<HashMap<_, _>>();
        let n = header.split(',').count();
        let mut rows = Vec::new();
        for (i, l) in lines {
            let f: Vec<&str> = l.split(',').collect();
            if f.len() < n {
                return Err(bad(
                    path,
                    i + 1,
                    format!("{} field(s), the header has {n}", f.len()),
                ));
            }
            rows.push((i + 1, f));
        }
        Ok(Self { path, cols, rows })
    }

    fn col(&self, name: &str) -> Result<usize, RenderError> {
        self.cols
            .get(name)
            .copied()
            .ok_or_else(|| bad(self.path, 1, format!("missing column `{name}`")))
    }

    fn f64_at(&self, line: usize, f: &[&str], c: usize, name: &str) -> Result<f64, RenderError> {
        let s = f.get(c).copied().unwrap_or("").trim();
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(bad(
                self.path,
                line,
                format!("column `{name}`: {s:?} is not a finite number"),
            )),
        }
    }

    /// A number, or `None` for an empty cell (a quantity an estimator does
    /// not have, such as the bounds of one without a covariance).
    fn opt_f64_at(
        &self,
        line: usize,
        f: &[&str],
        c: usize,
        name: &str,
    ) -> Result<Option<f64>, RenderError> {
        if f.get(c).copied().unwrap_or("").trim().is_empty() {
            return Ok(None);
        }
        self.f64_at(line, f, c, name).map(Some)
    }

    fn usize_at(
        &self,
        line: usize,
        f: &[&str],
        c: usize,
        name: &str,
    ) -> Result<usize, RenderError> {
        let s = f.get(c).copied().unwrap_or("").trim();
        s.parse::<usize>().map_err(|_| {
            bad(
                self.path,
                line,
                format!("column `{name}`: {s:?} is not a non-negative integer"),
            )
        })
    }
}

fn pose(
    csv: &Csv<'_>,
    line: usize,
    f: &[&str],
    cols: &[(usize, &str); 7],
) -> Result<Isometry3<f64>, RenderError> {
    let mut v = [0.0; 7];
    for (slot, (c, name)) in v.iter_mut().zip(cols) {
        *slot = csv.f64_at(line, f, *c, name)?;
        if !slot.is_finite() {
            return Err(bad(
                csv.path,
                line,
                format!("column `{name}` is not finite"),
            ));
        }
    }
    let q = Quaternion::new(v[3], v[4], v[5], v[6]);
    if q.norm() < 1e-9 {
        return Err(bad(csv.path, line, "zero quaternion"));
    }
    Ok(Isometry3::from_parts(
        Translation3::from(Vector3::new(v[0], v[1], v[2])),
        UnitQuaternion::from_quaternion(q),
    ))
}

fn pose_cols<'n>(
    csv: &Csv<'_>,
    names: &'n [String; 7],
) -> Result<[(usize, &'n str); 7], RenderError> {
    let mut out = [(0, ""); 7];
    for (o, n) in out.iter_mut().zip(names) {
        *o = (csv.col(n)?, n.as_str());
    }
    Ok(out)
}

fn names(prefix: &str, cols: [&str; 7]) -> [String; 7] {
    cols.map(|c| format!("{prefix}{c}"))
}

/// Parse `trajectory.csv` for a robot of `sections` sections.
pub fn parse_trajectory(
    path: &Path,
    text: &str,
    sections: usize,
) -> Result<Vec<TrajRow>, RenderError> {
    let csv = Csv::parse(path, text)?;
    let pc = ["x", "y", "z", "qw", "qx", "qy", "qz"];
    let bn = names("bottom_", pc);
    let tn = names("top_", pc);
    let bc = pose_cols(&csv, &bn)?;
    let tc = pose_cols(&csv, &tn)?;
    let (cs, ct, cc, ca) = (
        csv.col("sample")?,
        csv.col("time")?,
        csv.col("cycle")?,
        csv.col("anchored")?,
    );
    let (ccontact, chalt) = (csv.col("contact")?, csv.col("halted")?);
    let mut lcols = Vec::new();
    for k in 1..=sections {
        let mut t = Vec::with_capacity(3);
        for i in 0..3 {
            let n = format!("s{k}_l{}", i + 1);
            t.push((csv.col(&n)?, n));
        }
        lcols.push(t);
    }
    let mut out = Vec::with_capacity(csv.rows.len());
    for (line, f) in &csv.rows {
        let line = *line;
        let anchored = match f[ca].trim() {
            "bottom" => End::Bottom,
            "top" => End::Top,
            other => {
                return Err(bad(
                    path,
                    line,
                    format!("anchored = {other:?}: must be bottom or top"),
                ));
            }
        };
        let mut tendons = Vec::with_capacity(sections);
        for t in &lcols {
            let mut l = [0.0; 3];
            for (x, (c, n)) in l.iter_mut().zip(t) {
                *x = csv.f64_at(line, f, *c, n)?;
                if !x.is_finite() || *x < 0.0 {
                    return Err(bad(
                        path,
                        line,
                        format!("column `{n}` must be a finite length ≥ 0"),
                    ));
                }
            }
            tendons.push(l);
        }
        out.push(TrajRow {
            sample: csv.usize_at(line, f, cs, "sample")?,
            time: csv.f64_at(line, f, ct, "time")?,
            cycle: csv.usize_at(line, f, cc, "cycle")?,
            anchored,
            bottom: pose(&csv, line, f, &bc)?,
            top: pose(&csv, line, f, &tc)?,
            tendons,
            contact: f[ccontact].trim() == "1",
            halted: f[chalt].trim() == "1",
        });
    }
    if out.is_empty() {
        return Err(bad(path, 2, "no samples"));
    }
    Ok(out)
}

/// Parse `events.csv`.
pub fn parse_events(path: &Path, text: &str) -> Result<Vec<EventRow>, RenderError> {
    let csv = Csv::parse(path, text)?;
    let (cs, cc, ce, cl) = (
        csv.col("sample")?,
        csv.col("cycle")?,
        csv.col("event")?,
        csv.col("link")?,
    );
    csv.rows
        .iter()
        .map(|(line, f)| {
            Ok(EventRow {
                sample: csv.usize_at(*line, f, cs, "sample")?,
                cycle: csv.usize_at(*line, f, cc, "cycle")?,
                kind: f[ce].trim().to_string(),
                link: f[cl].trim().to_string(),
            })
        })
        .collect()
}

/// Parse `clearance.csv`.
pub fn parse_clearance(path: &Path, text: &str) -> Result<Clearance, RenderError> {
    let csv = Csv::parse(path, text)?;
    let header = text.lines().next().unwrap_or("");
    let ids: Vec<String> = header
        .split(',')
        .skip(1)
        .map(|s| s.trim().to_string())
        .collect();
    let cs = csv.col("sample")?;
    let mut samples = Vec::with_capacity(csv.rows.len());
    let mut rows = Vec::with_capacity(csv.rows.len());
    for (line, f) in &csv.rows {
        samples.push(csv.usize_at(*line, f, cs, "sample")?);
        let mut r = Vec::with_capacity(ids.len());
        for (i, id) in ids.iter().enumerate() {
            let s = f.get(i + 1).copied().unwrap_or("").trim();
            r.push(if s.is_empty() {
                f64::NAN
            } else {
                csv.f64_at(*line, f, i + 1, id)?
            });
        }
        rows.push(r);
    }
    Ok(Clearance { ids, samples, rows })
}

/// Parse `estimates.csv` (columns `sample,time,estimator,x,y,z,qw,qx,qy,qz,
/// err_pos,err_rot_deg,sx3,sy3,sz3,srx3,sry3,srz3,nees`; the bounds and NEES
/// are empty for estimators without a covariance).
pub fn parse_estimates(path: &Path, text: &str) -> Result<Vec<EstimateRow>, RenderError> {
    let csv = Csv::parse(path, text)?;
    let pn = ["x", "y", "z", "qw", "qx", "qy", "qz"].map(String::from);
    let pc = pose_cols(&csv, &pn)?;
    let (cs, ct, ce) = (csv.col("sample")?, csv.col("time")?, csv.col("estimator")?);
    let sn = ["sx3", "sy3", "sz3", "srx3", "sry3", "srz3"];
    let sc: Vec<usize> = sn.iter().map(|n| csv.col(n)).collect::<Result<_, _>>()?;
    let (cep, cer, cn) = (
        csv.col("err_pos")?,
        csv.col("err_rot_deg")?,
        csv.col("nees")?,
    );
    let mut out = Vec::with_capacity(csv.rows.len());
    for (line, f) in &csv.rows {
        let line = *line;
        let mut cells = [None; 6];
        for (k, s) in cells.iter_mut().enumerate() {
            *s = csv.opt_f64_at(line, f, sc[k], sn[k])?;
        }
        let sigma3 = match cells {
            [Some(a), Some(b), Some(c), Some(d), Some(e), Some(g)] => Some([a, b, c, d, e, g]),
            [None, None, None, None, None, None] => None,
            _ => {
                return Err(bad(
                    path,
                    line,
                    "3σ columns sx3..srz3 must be all numbers or all empty",
                ));
            }
        };
        let name = f[ce].trim();
        if name.is_empty() {
            return Err(bad(path, line, "empty estimator name"));
        }
        out.push(EstimateRow {
            sample: csv.usize_at(line, f, cs, "sample")?,
            time: csv.f64_at(line, f, ct, "time")?,
            estimator: name.to_string(),
            pose: pose(&csv, line, f, &pc)?,
            err_pos: csv.f64_at(line, f, cep, "err_pos")?,
            err_rot_deg: csv.f64_at(line, f, cer, "err_rot_deg")?,
            sigma3,
            nees: csv.opt_f64_at(line, f, cn, "nees")?,
        });
    }
    Ok(out)
}

/// Parse `forces.csv` (columns `sample,time,body,normal,friction,
/// slip_speed,contact,penetration,px,py,pz,fx,fy,fz`).
pub fn parse_forces(path: &Path, text: &str) -> Result<Vec<ForceRow>, RenderError> {
    let csv = Csv::parse(path, text)?;
    let names = [
        "normal",
        "friction",
        "slip_speed",
        "penetration",
        "px",
        "py",
        "pz",
        "fx",
        "fy",
        "fz",
    ];
    let nc: Vec<usize> = names.iter().map(|n| csv.col(n)).collect::<Result<_, _>>()?;
    let (cs, ct, cb, cc) = (
        csv.col("sample")?,
        csv.col("time")?,
        csv.col("body")?,
        csv.col("contact")?,
    );
    let mut out = Vec::with_capacity(csv.rows.len());
    for (line, f) in &csv.rows {
        let line = *line;
        let mut v = [0.0; 10];
        for ((x, c), n) in v.iter_mut().zip(&nc).zip(names) {
            *x = csv.f64_at(line, f, *c, n)?;
        }
        let contact = match f[cc].trim() {
            "0" => false,
            "1" => true,
            other => {
                return Err(bad(
                    path,
                    line,
                    format!("column `contact`: {other:?} must be 0 or 1"),
                ));
            }
        };
        let body = f[cb].trim();
        if body.is_empty() {
            return Err(bad(path, line, "column `body`: empty body id"));
        }
        out.push(ForceRow {
            sample: csv.usize_at(line, f, cs, "sample")?,
            time: csv.f64_at(line, f, ct, "time")?,
            body: body.to_string(),
            normal: v[0],
            friction: v[1],
            slip_speed: v[2],
            contact,
            penetration: v[3],
            point: Point3::new(v[4], v[5], v[6]),
            force: Vector3::new(v[7], v[8], v[9]),
        });
    }
    Ok(out)
}

/// Which ends a body of `forces.csv` belongs to, `(bottom, top)`, for a
/// robot of `sections` sections, grouped as the dynamic model's
/// `PrbChain::end_bodies` groups them: the bottom end is `bottom` and
/// section 1's chord links, the top end the last section's chord links
/// and rigid link; `(false, false)` for the bodies in between.
pub fn body_ends(id: &str, sections: usize) -> (bool, bool) {
    if id == "bottom" {
        return (true, false);
    }
    let Some(rest) = id.strip_prefix('s') else {
        return (false, false);
    };
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    let Ok(k) = digits.parse::<usize>() else {
        return (false, false);
    };
    let kind = &rest[digits.len()..];
    let chord = kind.starts_with('a');
    let rigid = kind == "L";
    (chord && k == 1, k == sections && (chord || rigid))
}

impl RunData {
    /// Load a run folder written by `kresling run`.
    pub fn load(dir: &Path) -> Result<Self, RenderError> {
        let scene_path = dir.join("inputs").join("scene.toml");
        if !scene_path.is_file() {
            return Err(RenderError::Missing {
                path: scene_path,
                what: "the run's copy of its scene (written by `kresling run`)",
            });
        }
        let scene = Scene::load(&scene_path).map_err(RenderError::Input)?;
        let scene_text = read_text(&scene_path)?;
        let need = |name: &str| -> Result<(PathBuf, String), RenderError> {
            let p = dir.join(name);
            if !p.is_file() {
                return Err(RenderError::Missing {
                    path: p,
                    what: "a run output (written by `kresling run`)",
                });
            }
            let t = read_text(&p)?;
            Ok((p, t))
        };
        let (tp, tt) = need("trajectory.csv")?;
        let traj = parse_trajectory(&tp, &tt, scene.model.sections.len())?;
        let (ep, et) = need("events.csv")?;
        let events = parse_events(&ep, &et)?;
        let (cp, ct) = need("clearance.csv")?;
        let clearance = parse_clearance(&cp, &ct)?;
        let (sp, st) = need("summary.json")?;
        let summary: serde_json::Value =
            serde_json::from_str(&st).map_err(|e| RenderError::Csv {
                path: sp,
                line: e.line(),
                message: format!("not valid JSON: {e}"),
            })?;
        let est_path = dir.join("estimates.csv");
        let estimates = if est_path.is_file() {
            Some(parse_estimates(&est_path, &read_text(&est_path)?)?)
        } else {
            None
        };
        let forces_path = dir.join("forces.csv");
        let forces = if forces_path.is_file() {
            Some(parse_forces(&forces_path, &read_text(&forces_path)?)?)
        } else {
            None
        };
        let control_path = dir.join("control.csv");
        let control = if control_path.is_file() {
            Some(parse_control(
                &control_path,
                &read_text(&control_path)?,
                scene.model.sections.len(),
            )?)
        } else {
            None
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            scene,
            scene_text,
            traj,
            events,
            clearance,
            summary,
            estimates,
            forces,
            control,
        })
    }

    /// Height of a point along the scene's height axis (m).
    pub fn height(&self, p: &Point3<f64>) -> f64 {
        let (o, a) = self.scene.height_frame();
        (p - o).dot(&a)
    }

    /// Samples of `switch` events (cycle ends).
    pub fn switches(&self) -> Vec<usize> {
        self.events
            .iter()
            .filter(|e| e.kind == "switch")
            .map(|e| e.sample)
            .collect()
    }

    /// The cycle base points: where the free disk anchored at each switch.
    pub fn cycle_bases(&self) -> Vec<Point3<f64>> {
        self.switches()
            .iter()
            .filter_map(|s| self.row(*s))
            .map(|r| match r.anchored {
                End::Bottom => Point3::from(r.top.translation.vector),
                End::Top => Point3::from(r.bottom.translation.vector),
            })
            .collect()
    }

    /// The row of sample `s`.
    pub fn row(&self, s: usize) -> Option<&TrajRow> {
        self.traj
            .get(s)
            .filter(|r| r.sample == s)
            .or_else(|| self.traj.iter().find(|r| r.sample == s))
    }
}

#[cfg(test)]
mod tests;
