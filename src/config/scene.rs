//! Scene files (`scenes/*.toml`): robot, pipe, initial pose, gait, contact
//! and seed. Every problem in a file is reported at once.
//!
//! ```toml
//! name = "climb-straight"
//! description = "free text"
//! robot = "../models/kresling-3.toml"   # relative to this file
//! seed = 1
//!
//! [pipe]                  # omit for free space
//! kind = "straight"       # straight | bent | mesh
//! radius = 0.02625        # inner radius (m)
//! start = [0.0, 0.0, -0.02]
//! axis = [0.0, 0.0, 1.0]  # any direction
//! length = 1.5            # straight only
//! # bent: toward = [1, 0, 0] and [[pipe.segments]] with `straight = L`
//! #       or `bend = angle, bend_radius = R, plane = 0.0`
//! # mesh: file = "../models/pipes/wall.obj" (physics only)
//!
//! [initial]               # pose of the bottom disk
//! position = [0.0, 0.0, 0.0]
//! rpy = [0.0, 0.0, 0.0]   # ZYX roll, pitch, yaw (rad); or quaternion = [w, x, y, z]
//! tendons = [[0.045, 0.045, 0.045], ...]   # default: the rest lengths
//!
//! [gait]
//! profile = "exact"       # exact | paper
//! samples_per_cycle = 100
//! sample_period = 0.01    # s
//! repeat = 3              # run the cycle list this many times
//! steer = "none"          # or "centreline": add the pipe's curvature to
//!                         # every section's target (a known pipe map)
//! [[gait.cycles]]
//! tendons = [[l1, l2, l3], ...]   # one triple per section (m)
//! samples = 100           # optional override
//!
//! [truth]                 # optional: how the real robot differs
//! tendon_radius_scale = 1.03   # one number, or one per section
//! length_scale = 0.98          # arc length scale, one or per section
//! link_offset = 0.001          # added to each rigid link (m)
//! actuator_noise = 2e-4        # white noise per sample (m)
//! actuator_walk = 1e-4         # random walk (m/√s): slack, creep
//!
//! [imu]                   # optional: IMUs on both end disks (crate::sensors::imu)
//! model = "../models/imu/bmi088.toml"
//! kind = "orientation"    # orientation | raw | both
//! [imu.top]               # mount pose in the disk frame (default identity)
//! position = [0.0, 0.0, 0.0]
//! rpy = [0.0, 0.0, 0.0]
//!
//! [estimators]            # optional (crate::estimation::config)
//! run = ["model_only", "imu_only", "ekf", "eskf"]
//! actuator_noise = 5e-6   # what the estimators assume
//!
//! [contact]
//! model = "physics"       # analytic | physics
//! bodies = "whole"        # tip | whole
//! refine = true           # bisect to the touching configuration
//! tolerance = 4e-5        # depth a disarmed body may sink (m); depths stay ≤ 2×
//! rearm = 5e-5            # clearance that re-arms a body that touched (m);
//!                         # physics: must be below prediction_distance
//! facets = 64             # physics: facets around the wall mesh
//! axial_step = 0.005      # physics: mesh ring spacing in bends (m; straight runs are one span)
//! prediction_distance = 1e-4    # physics: contact detection range (m)
//!
//! [render]                # optional: see crate::config::render
//! azimuth = -1.2          # viewpoint (rad)
//! elevation = 0.3
//! ```

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::config::input::{InputError, Problems, Table, read_toml};
use crate::config::model::RobotModel;
use crate::contact::ModelKind;
use crate::contact::analytic::AnalyticContact;
use crate::estimation::config::{self as estconfig, EstimatorsSpec};
use crate::geometry::pipe::{Centreline, Pipe, Segment};
use crate::kinematics::Tendons;
use crate::locomotion::body;
use crate::locomotion::gait::{self, Bodies, Cycle, End, Gait, Profile};
use crate::locomotion::sim::Rule;
use crate::sensors::imu::{self, ImuSpec};

/// The pipe of a scene.
#[derive(Debug, Clone)]
pub struct ScenePipe {
    /// `straight`, `bent` or `mesh`.
    pub kind: &'static str,
    /// Inner radius (m).
    pub radius: f64,
    /// Start of the centreline.
    pub start: Point3<f64>,
    /// Unit axis at the start ("height" is measured along it).
    pub axis: Vector3<f64>,
    /// The exact geometry (straight and bent pipes).
    pub geometry: Option<Pipe>,
    /// The wall mesh file (mesh pipes).
    pub mesh_file: Option<PathBuf>,
}

/// Contact options of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSpec {
    /// Which model.
    pub model: ModelKind,
    /// Halting rule and refinement.
    pub rule: Rule,
    /// Facets around the generated wall mesh.
    pub facets: usize,
    /// Ring spacing of the generated wall mesh in bends (m); straight runs are one span.
    pub axial_step: f64,
    /// rapier prediction distance (m).
    pub prediction_distance: f64,
}

/// The truth robot of a scene (`[truth]`): how the real robot differs
/// from its nominal model.
#[derive(Debug, Clone)]
pub struct TruthSpec {
    /// The true robot: the nominal model with each section's tendon radius
    /// and arc length scaled and its rigid link offset.
    pub model: RobotModel,
    /// Actuator white noise σ per sample (m).
    pub actuator_noise: f64,
    /// Actuator random walk σ per √s (m/√s).
    pub actuator_walk: f64,
}

/// A validated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Scene name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The scene file.
    pub path: PathBuf,
    /// The robot model file (resolved).
    pub robot_path: PathBuf,
    /// The nominal robot model (what the estimators know).
    pub model: RobotModel,
    /// The truth, if it differs from the model.
    pub truth: Option<TruthSpec>,
    /// The pipe, if any.
    pub pipe: Option<ScenePipe>,
    /// Initial pose of the bottom disk.
    pub initial: Isometry3<f64>,
    /// Initial tendon lengths.
    pub initial_tendons: Vec<Tendons>,
    /// The gait.
    pub gait: Gait,
    /// Contact options.
    pub contact: ContactSpec,
    /// Seed of every random draw.
    pub seed: u64,
    /// Render options (`[render]`; defaults when absent).
    pub render: crate::render::RenderSpec,
    /// IMUs on the end disks, if any.
    pub imu: Option<ImuSpec>,
    /// Estimators to run, if the scene says.
    pub estimators: Option<EstimatorsSpec>,
}

impl Scene {
    /// Load and validate a scene file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let table = read_toml(path)?;
        Self::from_table(path, &table)
    }

    /// Validate a parsed scene.
    pub fn from_table(path: &Path, table: &toml::Table) -> Result<Self, InputError> {
        let probs = Problems::new();
        let t = Table::root(&probs, table);
        let scene = read_scene(path, &t);
        t.finish();
        let scene = probs.finish(path, scene)?;
        scene.ok_or_else(|| InputError::Invalid {
            path: path.to_path_buf(),
            problems: vec![],
        })
    }

    /// The robot that really moves: the truth model, or the nominal one.
    pub fn truth_model(&self) -> &RobotModel {
        self.truth.as_ref().map_or(&self.model, |t| &t.model)
    }

    /// The contact rule.
    pub fn rule(&self) -> Rule {
        self.contact.rule
    }

    /// Origin and axis of "height": the pipe's start and axis, or the world
    /// origin and z in free space.
    pub fn height_frame(&self) -> (Point3<f64>, Vector3<f64>) {
        match &self.pipe {
            Some(p) => (p.start, p.axis),
            None => (Point3::origin(), Vector3::z()),
        }
    }
}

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

fn read_pipe(dir: &Path, t: &Table<'_>) -> Option<ScenePipe> {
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
    let kind = kind?;
    let mut geometry = None;
    let mut mesh_file = None;
    match kind {
        "straight" => {
            let length = t.f64_min("length", true);
            if let (Some(r), Some(s), Some(a), Some(l)) = (radius, start, axis, length) {
                match Pipe::straight(r, s, a, l) {
                    Ok(p) => geometry = Some(p),
                    Err(e) => t.problem("kind", "straight", e.to_string()),
                }
            }
        }
        "bent" => {
            let toward = t.opt_f64_array::<3>("toward").map(Vector3::from);
            let mut segs = Vec::new();
            let mut ok = true;
            for s in t.tables("segments").unwrap_or_default() {
                let straight = s.opt_f64_min("straight", true);
                let bend = s.opt_f64_min("bend", true);
                let br = s.opt_f64_min("bend_radius", true);
                let plane = s.opt_f64("plane").unwrap_or(0.0);
                match (s.has("straight"), s.has("bend")) {
                    (true, false) => match straight {
                        Some(length) => segs.push(Segment::Straight { length }),
                        None => ok = false,
                    },
                    (false, true) => match (bend, br) {
                        (Some(angle), Some(radius)) => segs.push(Segment::Bend {
                            radius,
                            angle,
                            plane_angle: plane,
                        }),
                        (Some(_), None) if !s.has("bend_radius") => {
                            s.problem("bend_radius", "", "missing: a bend needs bend_radius (m)");
                            ok = false;
                        }
                        _ => ok = false,
                    },
                    _ => {
                        s.problem(
                            "straight",
                            "",
                            "a segment has exactly one of `straight = length` or `bend = angle`",
                        );
                        ok = false;
                    }
                }
                s.finish();
            }
            if segs.is_empty() && ok {
                t.problem("segments", "[]", "a bent pipe needs at least one segment");
                ok = false;
            }
            if let (Some(r), Some(s), Some(a), true) = (radius, start, axis, ok) {
                let cl = match toward {
                    Some(n) => Centreline::with_normal(s, a, n, segs),
                    None => Centreline::new(s, a, segs),
                };
                match cl.and_then(|c| Pipe::new(r, c)) {
                    Ok(p) => geometry = Some(p),
                    Err(e) => t.problem("segments", "", e.to_string()),
                }
            }
        }
        _ => {
            if let Some(f) = t.str("file") {
                let p = dir.join(f);
                if !p.is_file() {
                    t.problem(
                        "file",
                        format!("{f:?}"),
                        format!("mesh file not found (looked for {})", p.display()),
                    );
                } else {
                    mesh_file = Some(p);
                }
            }
        }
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

fn read_tendon_list(
    t: &Table<'_>,
    key: &'static str,
    model: Option<&RobotModel>,
) -> Option<Vec<Tendons>> {
    let v = t.raw(key)?;
    let path = t.path(key);
    let toml::Value::Array(items) = v else {
        t.problems().push(
            path,
            crate::config::input::show(v),
            "must be an array of [l1, l2, l3] triples, one per section",
        );
        return None;
    };
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        out.push(t.f64_array_value::<3>(&format!("{path}[{i}]"), item)?);
    }
    if let Some(m) = model {
        if out.len() != m.sections.len() {
            t.problems().push(
                path,
                crate::config::input::show(v),
                format!(
                    "needs one [l1, l2, l3] triple per section: the robot has {}, got {}",
                    m.sections.len(),
                    out.len()
                ),
            );
            return None;
        }
        let mut ok = true;
        for (k, (sec, l)) in m.sections.iter().zip(&out).enumerate() {
            for (i, x) in l.iter().enumerate() {
                if *x < sec.tendon_range[0] || *x > sec.tendon_range[1] {
                    t.problems().push(
                        format!("{}[{k}][{i}]", t.path(key)),
                        x.to_string(),
                        format!(
                            "section {} tendon {} is outside the robot's tendon_range [{}, {}] m",
                            k + 1,
                            i + 1,
                            sec.tendon_range[0],
                            sec.tendon_range[1]
                        ),
                    );
                    ok = false;
                }
            }
        }
        if !ok {
            return None;
        }
    }
    Some(out)
}

/// A per-section list: one number for every section, or an array with one
/// entry per section.
fn per_section(t: &Table<'_>, key: &'static str, n: usize, default: f64) -> Option<Vec<f64>> {
    match t.raw(key) {
        None => Some(vec![default; n]),
        Some(toml::Value::Float(x)) if x.is_finite() => Some(vec![*x; n]),
        Some(toml::Value::Integer(i)) => Some(vec![*i as f64; n]),
        Some(toml::Value::Array(a)) => {
            let v: Option<Vec<f64>> = a
                .iter()
                .map(|x| match x {
                    toml::Value::Float(f) if f.is_finite() => Some(*f),
                    toml::Value::Integer(i) => Some(*i as f64),
                    _ => None,
                })
                .collect();
            match v {
                Some(v) if v.len() == n => Some(v),
                _ => {
                    t.problem(
                        key,
                        crate::config::input::show(&toml::Value::Array(a.clone())),
                        format!("must be a number or {n} finite numbers (one per section)"),
                    );
                    None
                }
            }
        }
        Some(v) => {
            t.problem(
                key,
                crate::config::input::show(v),
                format!("must be a number or {n} finite numbers (one per section)"),
            );
            None
        }
    }
}

fn read_truth(t: &Table<'_>, model: Option<&RobotModel>) -> Option<TruthSpec> {
    let n = model.map_or(1, |m| m.sections.len());
    let kr = per_section(t, "tendon_radius_scale", n, 1.0);
    let ks = per_section(t, "length_scale", n, 1.0);
    let dl = per_section(t, "link_offset", n, 0.0);
    let noise = t.opt_f64_min("actuator_noise", false).unwrap_or(0.0);
    let walk = t.opt_f64_min("actuator_walk", false).unwrap_or(0.0);
    let (kr, ks, dl, model) = (kr?, ks?, dl?, model?);
    let mut truth = model.clone();
    truth.name = format!("{} (truth)", model.name);
    let mut ok = true;
    for (k, s) in truth.sections.iter_mut().enumerate() {
        s.tendon_radius *= kr[k];
        s.length_scale *= ks[k];
        s.link_length += dl[k];
        if s.tendon_radius.is_nan() || s.tendon_radius <= 0.0 {
            t.problem(
                "tendon_radius_scale",
                kr[k].to_string(),
                format!(
                    "section {}: the true tendon radius must stay positive",
                    k + 1
                ),
            );
            ok = false;
        }
        if s.length_scale.is_nan() || s.length_scale <= 0.0 {
            t.problem(
                "length_scale",
                ks[k].to_string(),
                format!(
                    "section {}: the true length scale must stay positive",
                    k + 1
                ),
            );
            ok = false;
        }
        if s.link_length < 0.0 {
            t.problem(
                "link_offset",
                dl[k].to_string(),
                format!(
                    "section {}: the true link length {} m is negative",
                    k + 1,
                    s.link_length
                ),
            );
            ok = false;
        }
    }
    ok.then_some(TruthSpec {
        model: truth,
        actuator_noise: noise,
        actuator_walk: walk,
    })
}

fn read_scene(path: &Path, t: &Table<'_>) -> Option<Scene> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = t.opt_str("name").map(str::to_string).unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into())
    });
    let description = t.opt_str("description").unwrap_or("").to_string();
    let seed = t.opt_usize("seed").unwrap_or(0) as u64;
    let robot_path = t.str("robot").map(|r| dir.join(r));
    let model = robot_path.as_ref().and_then(|p| match RobotModel::load(p) {
        Ok(m) => Some(m),
        Err(e) => {
            t.problem(
                "robot",
                format!("{:?}", p.display().to_string()),
                format!("robot model: {e}"),
            );
            None
        }
    });

    let pipe = t.opt_table("pipe").and_then(|pt| {
        let p = read_pipe(dir, &pt);
        pt.finish();
        p
    });

    // initial pose
    let (initial, initial_tendons) = match t.opt_table("initial") {
        Some(it) => {
            let pos = it
                .opt_f64_array::<3>("position")
                .map(Vector3::from)
                .unwrap_or_else(Vector3::zeros);
            let rot = match (it.has("rpy"), it.has("quaternion")) {
                (true, true) => {
                    it.problem("rpy", "", "give either rpy or quaternion, not both");
                    UnitQuaternion::identity()
                }
                (_, true) => match it.opt_f64_array::<4>("quaternion") {
                    Some(q) => {
                        let qq = Quaternion::new(q[0], q[1], q[2], q[3]);
                        if qq.norm() < 1e-9 {
                            it.problem(
                                "quaternion",
                                format!("{q:?}"),
                                "must be a non-zero [w, x, y, z]",
                            );
                        }
                        UnitQuaternion::from_quaternion(qq)
                    }
                    None => UnitQuaternion::identity(),
                },
                _ => it
                    .opt_f64_array::<3>("rpy")
                    .map(|r| UnitQuaternion::from_euler_angles(r[0], r[1], r[2]))
                    .unwrap_or_else(UnitQuaternion::identity),
            };
            let tendons = read_tendon_list(&it, "tendons", model.as_ref());
            let had = it.has("tendons");
            it.finish();
            (
                Isometry3::from_parts(Translation3::from(pos), rot),
                if had {
                    tendons
                } else {
                    model.as_ref().map(|m| m.rest())
                },
            )
        }
        None => (Isometry3::identity(), model.as_ref().map(|m| m.rest())),
    };

    // gait
    let gait = t.opt_table("gait");
    if gait.is_none() {
        t.problem("gait", "", "missing required table [gait]");
    }
    let gait = gait.and_then(|g| {
        let profile = match g.opt_choice("profile", &["exact", "paper"]) {
            Some("paper") => Profile::Paper,
            _ => Profile::Exact,
        };
        let spc = g.usize_min("samples_per_cycle", 1);
        let steer = g.opt_choice("steer", &["none", "centreline"]) == Some("centreline");
        let dt = g.f64_min("sample_period", true);
        let repeat = match g.opt_usize("repeat") {
            Some(0) => {
                g.problem("repeat", "0", "must be at least 1");
                1
            }
            Some(n) => n,
            None => 1,
        };
        let mut cycles = Vec::new();
        let list = g.tables("cycles").unwrap_or_default();
        if list.is_empty() && g.has("cycles") {
            g.problem("cycles", "[]", "a gait needs at least one cycle");
        }
        let mut ok = true;
        for c in &list {
            if !c.has("tendons") {
                c.problem(
                    "tendons",
                    "",
                    "missing required field (one [l1, l2, l3] triple per section)",
                );
            }
            let tendons = read_tendon_list(c, "tendons", model.as_ref());
            let samples = match c.opt_usize("samples") {
                Some(0) => {
                    c.problem("samples", "0", "must be at least 1");
                    None
                }
                s => s,
            };
            c.finish();
            match (tendons, spc) {
                (Some(tendons), Some(n)) => cycles.push(Cycle {
                    tendons,
                    samples: samples.unwrap_or(n),
                }),
                _ => ok = false,
            }
        }
        g.finish();
        let base = cycles.clone();
        for _ in 1..repeat {
            cycles.extend(base.iter().cloned());
        }
        (ok && !cycles.is_empty() && spc.is_some()).then_some(Gait {
            profile,
            sample_period: dt?,
            cycles,
            steer,
        })
    });

    // contact
    let contact = {
        let ct = t.opt_table("contact");
        let spec = ct.as_ref().map(|c| {
            let model_kind = match c.opt_choice("model", &["analytic", "physics"]) {
                Some("physics") => ModelKind::Physics,
                _ => ModelKind::Analytic,
            };
            let bodies = match c.opt_choice("bodies", &["tip", "whole"]) {
                Some("whole") => Bodies::Whole,
                _ => Bodies::Tip,
            };
            let refine = match c.raw("refine") {
                None => true,
                Some(toml::Value::Boolean(b)) => *b,
                Some(v) => {
                    c.problem("refine", crate::config::input::show(v), "must be true or false");
                    true
                }
            };
            let tolerance = c.opt_f64_min("tolerance", false).unwrap_or(4e-5);
            let rearm = c.opt_f64_min("rearm", false).unwrap_or(5e-5);
            let facets = c.opt_usize("facets").unwrap_or(64);
            if facets < 8 {
                c.problem("facets", facets.to_string(), "must be at least 8");
            }
            let axial_step = c.opt_f64_min("axial_step", true).unwrap_or(0.005);
            let prediction_distance = c.opt_f64_min("prediction_distance", true).unwrap_or(1e-4);
            if model_kind == ModelKind::Physics && rearm >= prediction_distance {
                c.problem(
                    "rearm",
                    rearm.to_string(),
                    format!("must be below prediction_distance ({prediction_distance} m): rapier reports clearances only within it"),
                );
            }
            c.finish();
            ContactSpec {
                model: model_kind,
                rule: Rule {
                    bodies,
                    refine,
                    tolerance,
                    rearm,
                },
                facets,
                axial_step,
                prediction_distance,
            }
        });
        spec.unwrap_or(ContactSpec {
            model: ModelKind::Analytic,
            rule: Rule {
                bodies: Bodies::Tip,
                refine: true,
                tolerance: 4e-5,
                rearm: 5e-5,
            },
            facets: 64,
            axial_step: 0.005,
            prediction_distance: 1e-4,
        })
    };
    if contact.model == ModelKind::Analytic
        && let Some(p) = &pipe
        && p.geometry.is_none()
    {
        t.problem(
            "contact.model",
            "\"analytic\"",
            "a mesh pipe has no centreline: use the physics model",
        );
    }

    // fit check at the initial pose
    if let (Some(m), Some(p), Some(u)) = (&model, &pipe, &initial_tendons) {
        if m.max_body_radius() >= p.radius {
            t.problem(
                "pipe.radius",
                p.radius.to_string(),
                format!(
                    "the robot's body radius {} m does not fit a pipe of inner radius {} m",
                    m.max_body_radius(),
                    p.radius
                ),
            );
        } else if let Some(geom) = &p.geometry {
            let mut caps = Vec::new();
            gait::shape(m, Profile::Exact, End::Bottom, &initial, u, &mut caps);
            let ac = AnalyticContact::new(geom.clone());
            let layout = body::BodyLayout::new(m);
            let worst = caps
                .iter()
                .enumerate()
                .map(|(i, c)| (ac.clearance(c), i))
                .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a });
            if worst.0 < -1e-9 {
                t.problem(
                    "initial",
                    "",
                    format!(
                        "the robot does not fit the pipe at its initial pose: link {} penetrates the wall by {:.6} m",
                        layout.ids[worst.1], -worst.0
                    ),
                );
            }
        }
    }

    let truth = t.opt_table("truth").and_then(|tt| {
        let r = read_truth(&tt, model.as_ref());
        tt.finish();
        r
    });

    let render = t
        .opt_table("render")
        .map(|rt| {
            let r = crate::config::render::read(&rt);
            rt.finish();
            r
        })
        .unwrap_or_default();
    let imu = t.opt_table("imu").and_then(|it| {
        let r = imu::read_spec(dir, &it);
        it.finish();
        r
    });
    let estimators = t.opt_table("estimators").and_then(|et| {
        let r = estconfig::read(&et);
        et.finish();
        r
    });
    if (t.has("imu") || t.has("estimators"))
        && gait.as_ref().is_some_and(|g| g.profile == Profile::Paper)
    {
        t.problem(
            "gait.profile",
            "\"paper\"",
            "estimation ([imu], [estimators]) needs the exact profile: the paper's anchors are positions only",
        );
    }

    Some(Scene {
        imu,
        estimators,
        truth,
        name,
        description,
        path: path.to_path_buf(),
        robot_path: robot_path?,
        model: model?,
        pipe,
        initial,
        initial_tendons: initial_tendons?,
        gait: gait?,
        contact,
        seed,
        render,
    })
}
