//! Reading a scene table: [`read_scene`] reads the sections one after the other, in the order
//! their problems are reported: the top-level fields and the robot model, `[pipe]`,
//! `[initial]`, `[gait]`, `[contact]`, the fit check at the initial pose, `[truth]`,
//! `[render]`, `[imu]` and `[estimators]` (and whether the gait profile allows estimation).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::config::input::{Table, num};
use crate::config::model::RobotModel;
use crate::contact::analytic::AnalyticContact;
use crate::estimation::config as estconfig;
use crate::kinematics::Tendons;
use crate::locomotion::body;
use crate::locomotion::gait::{self, End, Gait, Profile};
use crate::sensors::imu;

use super::ContactSpec;
use super::contact::{check_mesh_needs_physics, read_contact};
use super::control::read_control;
use super::gait::{read_gait, read_tendon_list};
use super::outcome::read_outcome;
use super::pipe::read_pipe;
use super::truth::read_truth;
use super::world::read_world;
use super::{Scene, ScenePipe};
use crate::contact::ModelKind;

/// The scene of a root table, `None` when a problem leaves a required part missing.
pub(super) fn read_scene(path: &Path, t: &Table<'_>) -> Option<Scene> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = t.opt_str("name").map(str::to_string).unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into())
    });
    let description = t.opt_str("description").unwrap_or("").to_string();
    let seed = t.opt_usize("seed").unwrap_or(0) as u64;
    let (robot_path, model) = read_robot(dir, t);

    let pipe = t.opt_table("pipe").and_then(|pt| {
        let p = read_pipe(dir, &pt);
        pt.finish();
        p
    });
    let (initial, initial_tendons) = read_initial(t, model.as_ref());
    let gait = read_gait(t, model.as_ref());
    let contact = read_contact(t);
    let world = read_world(t);
    let outcome = read_outcome(t);
    let control = read_control(t, gait.as_ref(), outcome.stall_samples);
    check_mesh_needs_physics(t, &contact, pipe.as_ref());
    // The dynamic model places a pressing shape with its bends relaxed until
    // it fits (`locomotion::dynamic`): the straight body must fit.
    let fit_tendons = match (contact.model, initial_tendons.as_deref()) {
        (ModelKind::Dynamic, Some(u)) => Some(straightened(u)),
        (_, u) => u.map(<[Tendons]>::to_vec),
    };
    check_fit(
        t,
        model.as_ref(),
        pipe.as_ref(),
        &initial,
        fit_tendons.as_deref(),
    );
    check_dynamic(t, &contact, gait.as_ref());

    let truth = t.opt_table("truth").and_then(|tt| {
        let r = read_truth(&tt, model.as_ref(), seed);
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
    check_estimation_profile(t, gait.as_ref());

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
        world,
        outcome,
        control,
        seed,
        render,
    })
}

/// The required `robot` field (relative to the scene's directory `dir`) and the model it names.
fn read_robot(dir: &Path, t: &Table<'_>) -> (Option<PathBuf>, Option<RobotModel>) {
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
    (robot_path, model)
}

/// The optional `[initial]` table: the bottom disk's pose (identity by default) and the initial
/// tendon lengths (the model's rest lengths by default).
fn read_initial(
    t: &Table<'_>,
    model: Option<&RobotModel>,
) -> (Isometry3<f64>, Option<Vec<Tendons>>) {
    match t.opt_table("initial") {
        Some(it) => {
            let pos = it
                .opt_f64_array::<3>("position")
                .map(Vector3::from)
                .unwrap_or_else(Vector3::zeros);
            let rot = read_rotation(&it);
            let tendons = read_tendon_list(&it, "tendons", model);
            let had = it.has("tendons");
            it.finish();
            (
                Isometry3::from_parts(Translation3::from(pos), rot),
                if had {
                    tendons
                } else {
                    model.map(|m| m.rest())
                },
            )
        }
        None => (Isometry3::identity(), model.map(|m| m.rest())),
    }
}

/// The initial orientation: `rpy` (ZYX roll, pitch, yaw) or `quaternion` (`[w, x, y, z]`),
/// not both; identity by default.
fn read_rotation(it: &Table<'_>) -> UnitQuaternion<f64> {
    match (it.has("rpy"), it.has("quaternion")) {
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
    }
}

/// Fit check at the initial pose: the robot's body must be thinner than the pipe, and (with a
/// centreline) no link may penetrate the wall.
fn check_fit(
    t: &Table<'_>,
    model: Option<&RobotModel>,
    pipe: Option<&ScenePipe>,
    initial: &Isometry3<f64>,
    initial_tendons: Option<&[Tendons]>,
) {
    let (Some(m), Some(p), Some(u)) = (model, pipe, initial_tendons) else {
        return;
    };
    if m.max_body_radius() >= p.radius {
        t.problem(
            "pipe.radius",
            num(p.radius),
            format!(
                "the robot's body radius {} m does not fit a pipe of inner radius {} m",
                num(m.max_body_radius()),
                num(p.radius)
            ),
        );
    } else if let (None, Some(file)) = (&p.geometry, &p.mesh_file) {
        check_mesh_fit(t, m, file, initial, u);
    } else if let Some(geom) = &p.geometry {
        let mut caps = Vec::new();
        gait::shape(m, Profile::Exact, End::Bottom, initial, u, &mut caps);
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
        // The body must start inside the pipe's length: outside it there is
        // no wall, and a run would "climb" through the air.
        let length = geom.centreline.length();
        let outside = caps.iter().enumerate().find_map(|(i, c)| {
            [c.a, c.b]
                .into_iter()
                .map(|q| geom.axial_coordinate(&q))
                .find(|s| !(-1e-9..=length + 1e-9).contains(s))
                .map(|s| (i, s))
        });
        if let Some((i, s)) = outside {
            t.problem(
                "initial.position",
                "",
                format!(
                    "the robot starts outside the pipe's length: link {} reaches {} m along the centreline, and the pipe spans 0 … {} m from its start",
                    layout.ids[i],
                    num(s),
                    num(length)
                ),
            );
        }
    }
}

/// Fit check against a wall mesh file (already validated by the `[pipe]`
/// reader): no link may penetrate the mesh at the initial pose, by the
/// physics model's exact distances.
fn check_mesh_fit(
    t: &Table<'_>,
    m: &RobotModel,
    file: &Path,
    initial: &Isometry3<f64>,
    u: &[Tendons],
) {
    use crate::contact::physics::{PhysicsContact, PhysicsOptions};
    let Ok(mesh) = crate::geometry::pipe::load_obj(file) else {
        return; // reported by the `[pipe]` reader
    };
    let mut caps = Vec::new();
    gait::shape(m, Profile::Exact, End::Bottom, initial, u, &mut caps);
    let Ok(mut pc) = PhysicsContact::new(&mesh, &caps, &PhysicsOptions::default()) else {
        return;
    };
    let mut out = Vec::new();
    if pc.evaluate(&caps, &mut out).is_err() {
        return;
    }
    let layout = body::BodyLayout::new(m);
    if let Some((i, c)) = out
        .iter()
        .enumerate()
        .filter(|(_, c)| c.penetration > 1e-9)
        .max_by(|a, b| a.1.penetration.total_cmp(&b.1.penetration))
    {
        t.problem(
            "initial",
            "",
            format!(
                "the robot does not fit the mesh pipe {} at its initial pose: link {} penetrates the wall by {:.6} m",
                file.display(),
                layout.ids[i],
                c.penetration
            ),
        );
    }
}

/// Estimation (`[imu]`, `[estimators]`) needs the exact gait profile.
/// Every section straight at its mean tendon length.
fn straightened(u: &[Tendons]) -> Vec<Tendons> {
    u.iter()
        .map(|l| {
            let m = (l[0] + l[1] + l[2]) / 3.0;
            [m, m, m]
        })
        .collect()
}

/// The dynamic model needs the exact gait profile and a rapier step no
/// longer than a sample.
fn check_dynamic(t: &Table<'_>, contact: &ContactSpec, gait: Option<&Gait>) {
    if contact.model != ModelKind::Dynamic {
        return;
    }
    let Some(g) = gait else {
        return;
    };
    if g.profile == Profile::Paper {
        t.problem(
            "gait.profile",
            "\"paper\"",
            "the dynamic contact model needs the exact profile (the paper's is kinematic by construction)",
        );
    }
    if contact.dynamic.dt > g.sample_period {
        t.problem(
            "contact.dt",
            num(contact.dynamic.dt),
            format!(
                "must not exceed gait.sample_period ({} s)",
                num(g.sample_period)
            ),
        );
    }
}

fn check_estimation_profile(t: &Table<'_>, gait: Option<&Gait>) {
    if (t.has("imu") || t.has("estimators")) && gait.is_some_and(|g| g.profile == Profile::Paper) {
        t.problem(
            "gait.profile",
            "\"paper\"",
            "estimation ([imu], [estimators]) needs the exact profile: the paper's anchors are positions only",
        );
    }
}
