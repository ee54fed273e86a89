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
//! # dynamic only (model = "dynamic"):
//! friction = 0.5          # Coulomb μ of the wall contact
//! dt = 0.005              # rapier step (s), ≤ the sample period
//! substeps = 4            # solver substeps per step
//! anchor_force = 0.5      # N: the free end anchors at this wall normal force
//! release_force = 0.1     # N: a released end counts as lifted below this
//! release_samples = 20    # most samples a release may take
//! fall_distance = 0.02    # m: a drop without an anchor that is a fall
//! settle = 0.5            # s: placement and gravity ramp before sample 0
//!
//! [world]                 # optional (dynamic model)
//! gravity = [0.0, 0.0, -9.80665]   # m/s²
//! payload = 0.0           # kg on the top disk
//!
//! [outcome]               # optional: how the climb is judged (crate::output::outcome)
//! success_fraction = 0.5  # success: progress ≥ this × the reference progress
//! stall_samples = 2       # a cycle halted within this many samples stalled
//! reference_progress = 0.35  # m; default: the open-loop, noise-free run's
//!
//! [control]               # optional: closed-loop gait (crate::control)
//! law = "reach"           # adaptive bend gains + halt recovery + steering from the estimate
//! retreat = 0.0           # bend given up after a stalled cycle (retreat law: 0.5)
//! reach_step = 0.5        # gain increase after a cycle that did not touch
//! aim = 0.7               # stroke fraction at which the free disk should touch
//! max_gain = 2.0          # gains stay in [1/max_gain, max_gain]
//! steer = "estimate"      # or "none"
//!
//! [render]                # optional: see crate::config::render
//! azimuth = -1.2          # viewpoint (rad)
//! elevation = 0.3
//!
//! # Files
//! - `mod.rs`: the validated [`Scene`] and its parts ([`ScenePipe`], [`ContactSpec`],
//!   [`TruthSpec`]);
//! - `read.rs`: reading a scene table, section by section, in the order the problems are
//!   reported (top-level fields, `[pipe]`, `[initial]`, `[gait]`, `[contact]`, the fit check,
//!   `[truth]`, `[render]`, `[imu]`, `[estimators]`);
//! - `pipe.rs`, `gait.rs`, `contact.rs`, `truth.rs`: the `[pipe]`, `[gait]` (and tendon
//!   lists), `[contact]` and `[truth]` sections.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector3};

use crate::config::input::{InputError, Problems, Table, read_toml};
use crate::config::model::RobotModel;
use crate::contact::ModelKind;
use crate::estimation::config::EstimatorsSpec;
use crate::geometry::pipe::Pipe;
use crate::kinematics::Tendons;
use crate::locomotion::gait::Gait;
use crate::locomotion::sim::Rule;
use crate::sensors::imu::ImuSpec;

mod contact;
mod control;
mod gait;
mod outcome;
mod pipe;
mod read;
mod truth;
mod world;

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
    /// The dynamic model's options (used when `model` is dynamic).
    pub dynamic: DynamicSpec,
}

/// The dynamic contact model's options (`[contact]`, model `dynamic`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicSpec {
    /// Coulomb friction coefficient of the wall contact, μ.
    pub friction: f64,
    /// Rapier step (s).
    pub dt: f64,
    /// Solver substeps per rapier step.
    pub substeps: usize,
    /// Normal force at which the free end anchors (N).
    pub anchor_force: f64,
    /// Normal force below which a released end counts as lifted (N).
    pub release_force: f64,
    /// Largest number of release samples after a switch.
    pub release_samples: usize,
    /// Drop of the centre of mass without an anchor that counts as a fall (m).
    pub fall_distance: f64,
    /// Placement and gravity ramp before the first sample (s).
    pub settle: f64,
}

impl Default for DynamicSpec {
    fn default() -> Self {
        Self {
            friction: 0.5,
            dt: 0.005,
            substeps: 4,
            anchor_force: 0.5,
            release_force: 0.1,
            release_samples: 20,
            fall_distance: 0.02,
            settle: 0.5,
        }
    }
}

/// The `[outcome]` section: how a run's climb is judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutcomeSpec {
    /// A run succeeds when its progress is at least this fraction of the
    /// reference progress (default 0.5).
    pub success_fraction: f64,
    /// A cycle halted by contact within this many samples stalled (default 2).
    pub stall_samples: usize,
    /// The reference progress (m); `None`: the progress of the same scene
    /// run open loop without actuator noise.
    pub reference_progress: Option<f64>,
}

impl Default for OutcomeSpec {
    fn default() -> Self {
        Self {
            success_fraction: 0.5,
            stall_samples: 2,
            reference_progress: None,
        }
    }
}

/// The `[world]` section: gravity and the payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldSpec {
    /// Gravity (m/s², world frame).
    pub gravity: Vector3<f64>,
    /// Payload on the top disk (kg).
    pub payload: f64,
}

impl Default for WorldSpec {
    fn default() -> Self {
        Self {
            gravity: Vector3::new(0.0, 0.0, -9.80665),
            payload: 0.0,
        }
    }
}

/// Per-section truth parameters: tendon radius scale, arc length scale,
/// rigid link offset (m), one entry per section.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TruthParams {
    /// Tendon radius scale per section.
    pub tendon_radius_scale: Vec<f64>,
    /// Arc length scale per section.
    pub length_scale: Vec<f64>,
    /// Rigid link offset per section (m).
    pub link_offset: Vec<f64>,
}

/// The truth robot of a scene (`[truth]`): how the real robot differs
/// from its nominal model.
#[derive(Debug, Clone)]
pub struct TruthSpec {
    /// The true robot: the nominal model with each section's tendon radius
    /// and arc length scaled and its rigid link offset (for the scene's
    /// seed, when the parameters are drawn).
    pub model: RobotModel,
    /// The parameters as set in the file (the centres of the draws).
    pub params: TruthParams,
    /// `[truth.spread]`: half-widths of uniform draws around `params`, one
    /// draw per seed (`None`: the parameters are fixed).
    pub spread: Option<TruthParams>,
    /// The parameters of `model` (drawn for the seed, or `params`).
    pub drawn: TruthParams,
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
    /// Gravity and payload (`[world]`; the dynamic model uses them).
    pub world: WorldSpec,
    /// How the climb is judged (`[outcome]`; defaults when absent).
    pub outcome: OutcomeSpec,
    /// A closed-loop controller (`[control]`); `None`: the open-loop gait.
    pub control: Option<crate::control::ControlSpec>,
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

    /// Set `[estimators] run = names` in a parsed scene file (the
    /// `--estimators` override of `run` and `sweep`); [`Self::from_table`]
    /// then checks the names like any other field.
    pub fn override_estimators(table: &mut toml::Table, names: &[String]) {
        let entry = table
            .entry("estimators")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(t) = entry {
            t.insert(
                "run".into(),
                toml::Value::Array(names.iter().cloned().map(toml::Value::String).collect()),
            );
        }
    }

    /// Validate a parsed scene.
    pub fn from_table(path: &Path, table: &toml::Table) -> Result<Self, InputError> {
        let probs = Problems::new();
        let t = Table::root(&probs, table);
        let scene = read::read_scene(path, &t);
        t.finish();
        let scene = probs.finish(path, scene)?;
        scene.ok_or_else(|| InputError::Invalid {
            path: path.to_path_buf(),
            problems: vec![],
        })
    }

    /// The robot that really moves: the truth model, or the nominal one.
    /// Set the seed of every random draw, and redraw the truth robot when
    /// `[truth.spread]` draws its parameters per seed.
    pub fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
        if let Some(t) = self.truth.as_mut()
            && let Some(spread) = &t.spread
        {
            t.drawn = truth::draw(&t.params, spread, seed);
            t.model = truth::apply(&self.model, &t.drawn);
        }
    }

    /// The robot that moves: the truth's, or the nominal model.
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
