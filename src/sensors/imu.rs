//! Synthetic IMUs on the bottom and top disks, from the true motion.
//!
//! IMU model files (`models/imu/*.toml`) hold data-sheet figures:
//!
//! ```toml
//! name = "bmi088"
//! description = "free text"
//! source = "which data sheet, which revision"
//! [gyro]
//! noise_density = 2.44e-4      # rad/s/√Hz
//! bias_instability = 9.7e-6    # rad/s
//! bias_initial = 1.7e-3        # rad/s, σ of the turn-on bias left after a still calibration
//! [accel]
//! noise_density = 1.72e-3      # m/s²/√Hz
//! bias_instability = 4.9e-4    # m/s²
//! bias_initial = 0.196         # m/s², σ of the turn-on (zero-g) offset
//! [ahrs]                       # the orientation output of an AHRS on this part
//! noise = [1.1e-3, 1.1e-3, 1.1e-3]   # rad, white per sample (roll, pitch, yaw axes)
//! bias = [5e-3, 5e-3, 1e-3]          # rad, σ of the turn-on bias
//! drift = [2.6e-5, 2.6e-5, 1.0e-3]   # rad/√s, random walk of the bias
//! ```
//!
//! Outputs, one reading per recorded sample `k` (period `dt`) and IMU, in
//! the IMU's frame `T_imu = T_disk · M` (`M` the mount pose):
//!
//! * `orientation` (an AHRS): `R̃ = Exp(b_k + n_k) · R_imu`, a world-frame
//!   error (x, y tilt; z heading) with white noise `n_k ~ N(0, noise²)` and a
//!   bias `b_k = b_{k−1} + N(0, drift² dt)`, `b_0 ~ N(0, bias²)`.
//! * `raw`: gyro `ω̃ = Log(R_{k−1}ᵀ R_k)/dt + b_g + n_g` (the body rate
//!   between consecutive true poses, `ω̃_0 = b_g + n_g`) and accelerometer
//!   `f̃ = R_kᵀ(a_k − g) + b_a + n_a` with `a_k = (p_{k+1} − 2p_k + p_{k−1})/dt²`
//!   (one-sided at the ends). White noise `σ = density/√dt` (the noise of a
//!   rate averaged over one period, so that the integrated angle has the
//!   data sheet's random walk `density·√t`); biases start at `N(0,
//!   bias_initial²)` and walk with `σ = bias_instability/√(100 s)` per √s
//!   (the bias instability is read as the spread the walk reaches in
//!   [`BIAS_TIME`]).
//!
//! Every draw comes from ChaCha8 streams of the scene seed: stream 1 is the
//! actuator's ([`crate::locomotion::sim`]); streams 2 and 3 the bottom and top AHRS,
//! 4 and 5 the bottom and top raw IMU, 6 the dropouts. A dropped sample is
//! all NaN (written empty in `imu.csv`); estimators skip it and count it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::input::{InputError, Problems, Table, read_toml};
use crate::geometry::lie;
use crate::locomotion::sim::Sample;

/// The bias instability is the σ a bias random walk reaches after this time (s).
pub const BIAS_TIME: f64 = 100.0;

/// Standard gravity (m/s²), the default `|g|`.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Noise figures of one inertial sensor (a gyroscope or an accelerometer).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SensorSpec {
    /// White-noise density (rad/s/√Hz or m/s²/√Hz).
    pub noise_density: f64,
    /// Bias instability (rad/s or m/s²).
    pub bias_instability: f64,
    /// σ of the turn-on bias (rad/s or m/s²).
    pub bias_initial: f64,
}

/// The orientation output of an AHRS, per world axis (x, y tilt; z heading).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AhrsSpec {
    /// White noise σ per sample (rad).
    pub noise: [f64; 3],
    /// σ of the turn-on bias (rad).
    pub bias: [f64; 3],
    /// Random walk of the bias (rad/√s).
    pub drift: [f64; 3],
}

impl AhrsSpec {
    /// Marginal variance of the error on each axis at time `t`:
    /// `noise² + bias² + drift² t`.
    pub fn variance(&self, t: f64) -> Vector3<f64> {
        Vector3::from_fn(|i, _| {
            self.noise[i].powi(2) + self.bias[i].powi(2) + self.drift[i].powi(2) * t
        })
    }
}

/// An IMU model file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ImuModel {
    /// Name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Where the figures come from.
    pub source: String,
    /// Gyroscope.
    pub gyro: SensorSpec,
    /// Accelerometer.
    pub accel: SensorSpec,
    /// AHRS orientation output.
    pub ahrs: AhrsSpec,
}

impl ImuModel {
    /// Load and validate an IMU model file (every problem at once).
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let table = read_toml(path)?;
        Self::from_table(path, &table)
    }

    /// Validate a parsed IMU model.
    pub fn from_table(path: &Path, table: &toml::Table) -> Result<Self, InputError> {
        let probs = Problems::new();
        let t = Table::root(&probs, table);
        let m = read_model(&t);
        t.finish();
        let m = probs.finish(path, m)?;
        m.ok_or_else(|| InputError::Invalid {
            path: path.to_path_buf(),
            problems: vec![],
        })
    }

    /// A perfect IMU (every figure zero), for tests.
    pub fn ideal() -> Self {
        let s = SensorSpec {
            noise_density: 0.0,
            bias_instability: 0.0,
            bias_initial: 0.0,
        };
        Self {
            name: "ideal".into(),
            description: "noise-free".into(),
            source: "none".into(),
            gyro: s,
            accel: s,
            ahrs: AhrsSpec {
                noise: [0.0; 3],
                bias: [0.0; 3],
                drift: [0.0; 3],
            },
        }
    }
}

fn read_sensor(t: &Table<'_>) -> Option<SensorSpec> {
    let n = t.f64_min("noise_density", false);
    let b = t.f64_min("bias_instability", false);
    let i = t.f64_min("bias_initial", false);
    t.finish();
    Some(SensorSpec {
        noise_density: n?,
        bias_instability: b?,
        bias_initial: i?,
    })
}

fn nonneg3(t: &Table<'_>, key: &'static str) -> Option<[f64; 3]> {
    if !t.has(key) {
        t.problem(key, "", "missing required field (3 numbers ≥ 0, rad)");
        return None;
    }
    let v = t.f64_array::<3>(key)?;
    if v.iter().any(|x| *x < 0.0) {
        t.problem(key, format!("{v:?}"), "every number must be ≥ 0");
        return None;
    }
    Some(v)
}

fn read_model(t: &Table<'_>) -> Option<ImuModel> {
    let name = t.str("name").map(str::to_string);
    let description = t.opt_str("description").unwrap_or("").to_string();
    let source = t.str("source").map(str::to_string);
    let sub = |key: &'static str| {
        let s = t.opt_table(key);
        if s.is_none() && !t.has(key) {
            t.problem(key, "", format!("missing required table [{key}]"));
        }
        s
    };
    let gyro = sub("gyro").and_then(|s| read_sensor(&s));
    let accel = sub("accel").and_then(|s| read_sensor(&s));
    let ahrs = sub("ahrs").and_then(|s| {
        let noise = nonneg3(&s, "noise");
        let bias = nonneg3(&s, "bias");
        let drift = nonneg3(&s, "drift");
        s.finish();
        Some(AhrsSpec {
            noise: noise?,
            bias: bias?,
            drift: drift?,
        })
    });
    Some(ImuModel {
        name: name?,
        description,
        source: source?,
        gyro: gyro?,
        accel: accel?,
        ahrs: ahrs?,
    })
}

/// Which outputs the IMUs give.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ImuKind {
    /// AHRS orientation only.
    Orientation,
    /// Gyroscope and accelerometer only.
    Raw,
    /// Both (independent streams).
    Both,
}

impl ImuKind {
    /// Name in scene files.
    pub fn name(self) -> &'static str {
        match self {
            ImuKind::Orientation => "orientation",
            ImuKind::Raw => "raw",
            ImuKind::Both => "both",
        }
    }

    /// True when the AHRS orientation is given.
    pub fn orientation(self) -> bool {
        matches!(self, ImuKind::Orientation | ImuKind::Both)
    }

    /// True when the gyroscope and accelerometer are given.
    pub fn raw(self) -> bool {
        matches!(self, ImuKind::Raw | ImuKind::Both)
    }
}

/// The scene's `[imu]` section.
///
/// ```toml
/// [imu]
/// model = "../models/imu/bmi088.toml"   # relative to the scene
/// kind = "orientation"                  # orientation | raw | both
/// gravity = [0.0, 0.0, -9.80665]        # world gravity (m/s²), default
/// dropout = 0.0                         # probability that a sample is lost (NaN)
/// [imu.bottom]                          # mount pose in the disk frame
/// position = [0.0, 0.0, 0.0]
/// rpy = [0.0, 0.0, 0.0]
/// [imu.top]
/// position = [0.0, 0.0, 0.0]
/// rpy = [0.0, 0.0, 0.0]
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ImuSpec {
    /// The model file (resolved).
    pub model_path: PathBuf,
    /// The IMU model (both IMUs are of this model).
    pub model: ImuModel,
    /// Outputs.
    pub kind: ImuKind,
    /// Mount of the bottom IMU in the bottom disk's frame.
    pub bottom: Isometry3<f64>,
    /// Mount of the top IMU in the top disk's frame.
    pub top: Isometry3<f64>,
    /// World gravity (m/s²).
    pub gravity: Vector3<f64>,
    /// Probability that a sample is lost.
    pub dropout: f64,
}

impl ImuSpec {
    /// A spec with identity mounts and standard gravity.
    pub fn new(model: ImuModel, kind: ImuKind) -> Self {
        Self {
            model_path: PathBuf::new(),
            model,
            kind,
            bottom: Isometry3::identity(),
            top: Isometry3::identity(),
            gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            dropout: 0.0,
        }
    }

    /// Mount of the IMU on `disk` (0 bottom, 1 top).
    pub fn mount(&self, disk: usize) -> &Isometry3<f64> {
        if disk == 0 { &self.bottom } else { &self.top }
    }
}

fn read_mount(t: &Table<'_>, key: &'static str) -> Isometry3<f64> {
    let Some(m) = t.opt_table(key) else {
        return Isometry3::identity();
    };
    let p = m.opt_f64_array::<3>("position").unwrap_or([0.0; 3]);
    let r = m.opt_f64_array::<3>("rpy").unwrap_or([0.0; 3]);
    m.finish();
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_euler_angles(r[0], r[1], r[2]),
    )
}

/// Read a scene's `[imu]` table (`dir`: the scene's folder).
pub fn read_spec(dir: &Path, t: &Table<'_>) -> Option<ImuSpec> {
    let path = t.str("model").map(|m| dir.join(m));
    let model = path.as_ref().and_then(|p| match ImuModel::load(p) {
        Ok(m) => Some(m),
        Err(e) => {
            t.problem(
                "model",
                format!("{:?}", p.display().to_string()),
                format!("IMU model: {e}"),
            );
            None
        }
    });
    let kind = match t.opt_choice("kind", &["orientation", "raw", "both"]) {
        Some("raw") => ImuKind::Raw,
        Some("both") => ImuKind::Both,
        _ => ImuKind::Orientation,
    };
    let gravity = t
        .opt_f64_array::<3>("gravity")
        .map(Vector3::from)
        .unwrap_or(Vector3::new(0.0, 0.0, -STANDARD_GRAVITY));
    let dropout = t.opt_f64_min("dropout", false).unwrap_or(0.0);
    if dropout >= 1.0 {
        t.problem(
            "dropout",
            crate::config::input::num(dropout),
            "must be below 1",
        );
    }
    let bottom = read_mount(t, "bottom");
    let top = read_mount(t, "top");
    Some(ImuSpec {
        model_path: path?,
        model: model?,
        kind,
        bottom,
        top,
        gravity,
        dropout: dropout.min(1.0),
    })
}

/// One reading of one IMU. Fields that the IMU kind does not give, and
/// every field of a lost sample, are NaN.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// AHRS orientation of the IMU, `[w, x, y, z]`.
    pub orientation: [f64; 4],
    /// Gyroscope (rad/s, IMU frame).
    pub gyro: [f64; 3],
    /// Accelerometer specific force (m/s², IMU frame).
    pub accel: [f64; 3],
}

impl Reading {
    /// All NaN.
    pub const LOST: Reading = Reading {
        orientation: [f64::NAN; 4],
        gyro: [f64::NAN; 3],
        accel: [f64::NAN; 3],
    };

    /// True when every field is NaN (a lost sample).
    pub fn is_lost(&self) -> bool {
        self.orientation
            .iter()
            .chain(&self.gyro)
            .chain(&self.accel)
            .all(|x| x.is_nan())
    }

    /// The orientation, if finite and of non-degenerate norm.
    pub fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        let [w, x, y, z] = self.orientation;
        let n = (w * w + x * x + y * y + z * z).sqrt();
        (n.is_finite() && n > 0.5)
            .then(|| UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)))
    }

    /// The gyroscope, if finite.
    pub fn gyro(&self) -> Option<Vector3<f64>> {
        self.gyro
            .iter()
            .all(|x| x.is_finite())
            .then(|| Vector3::from(self.gyro))
    }
}

/// The readings of both IMUs over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuData {
    /// Outputs given.
    pub kind: ImuKind,
    /// Bottom IMU, one reading per sample.
    pub bottom: Vec<Reading>,
    /// Top IMU, one reading per sample.
    pub top: Vec<Reading>,
}

impl ImuData {
    /// Readings of `disk` (0 bottom, 1 top).
    pub fn disk(&self, disk: usize) -> &[Reading] {
        if disk == 0 { &self.bottom } else { &self.top }
    }

    /// Readings lost (every field NaN), both IMUs.
    pub fn lost(&self) -> usize {
        self.bottom
            .iter()
            .chain(&self.top)
            .filter(|r| r.is_lost())
            .count()
    }
}

fn stream(seed: u64, s: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(s);
    r
}

fn normal3(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::from_fn(|_, _| StandardNormal.sample(rng))
}

/// Simulate both IMUs over the true poses of `samples` (period `dt`).
pub fn simulate(samples: &[Sample], spec: &ImuSpec, dt: f64, seed: u64) -> ImuData {
    let n = samples.len();
    let mut disks: [Vec<Reading>; 2] = [vec![Reading::LOST; n], vec![Reading::LOST; n]];
    for (d, out) in disks.iter_mut().enumerate() {
        let mount = spec.mount(d);
        let poses: Vec<Isometry3<f64>> = samples
            .iter()
            .map(|s| (if d == 0 { s.bottom } else { s.top }) * mount)
            .collect();
        if spec.kind.orientation() {
            let a = &spec.model.ahrs;
            let mut rng = stream(seed, 2 + d as u64);
            let sd = dt.sqrt();
            let mut b = normal3(&mut rng).component_mul(&Vector3::from(a.bias));
            for (k, (r, p)) in out.iter_mut().zip(&poses).enumerate() {
                if k > 0 {
                    b += normal3(&mut rng).component_mul(&Vector3::from(a.drift)) * sd;
                }
                let e = b + normal3(&mut rng).component_mul(&Vector3::from(a.noise));
                let q = lie::exp_so3(&e) * p.rotation;
                r.orientation = [q.w, q.i, q.j, q.k];
            }
        }
        if spec.kind.raw() {
            let m = &spec.model;
            let mut rng = stream(seed, 4 + d as u64);
            let walk = |s: &SensorSpec| s.bias_instability / BIAS_TIME.sqrt() * dt.sqrt();
            let white = |s: &SensorSpec| s.noise_density / dt.sqrt();
            let mut bg = normal3(&mut rng) * m.gyro.bias_initial;
            let mut ba = normal3(&mut rng) * m.accel.bias_initial;
            for k in 0..n {
                if k > 0 {
                    bg += normal3(&mut rng) * walk(&m.gyro);
                    ba += normal3(&mut rng) * walk(&m.accel);
                }
                let w = if k > 0 {
                    lie::log_so3(&(poses[k - 1].rotation.inverse() * poses[k].rotation)) / dt
                } else {
                    Vector3::zeros()
                };
                let acc = if n < 3 {
                    Vector3::zeros()
                } else {
                    let j = k.clamp(1, n - 2);
                    let p = |i: usize| poses[i].translation.vector;
                    (p(j + 1) - 2.0 * p(j) + p(j - 1)) / (dt * dt)
                };
                let f = poses[k].rotation.inverse() * (acc - spec.gravity);
                let g = w + bg + normal3(&mut rng) * white(&m.gyro);
                let a = f + ba + normal3(&mut rng) * white(&m.accel);
                out[k].gyro = [g.x, g.y, g.z];
                out[k].accel = [a.x, a.y, a.z];
            }
        }
    }
    if spec.dropout > 0.0 {
        let mut rng = stream(seed, 6);
        for k in 0..n {
            for out in disks.iter_mut() {
                if rng.random::<f64>() < spec.dropout {
                    out[k] = Reading::LOST;
                }
            }
        }
    }
    let [bottom, top] = disks;
    ImuData {
        kind: spec.kind,
        bottom,
        top,
    }
}

fn num(s: &mut String, x: f64) {
    if x.is_finite() {
        let _ = write!(s, ",{x}");
    } else {
        s.push(',');
    }
}

/// `imu.csv`: one row per sample and IMU
/// (`sample,time,imu,qw,qx,qy,qz,gx,gy,gz,ax,ay,az`; empty when not given or lost).
pub fn csv(data: &ImuData, dt: f64) -> String {
    let mut s = String::from("sample,time,imu,qw,qx,qy,qz,gx,gy,gz,ax,ay,az\n");
    for k in 0..data.bottom.len() {
        for (name, r) in [("bottom", &data.bottom[k]), ("top", &data.top[k])] {
            let _ = write!(s, "{k},{},{name}", k as f64 * dt);
            for x in r.orientation.iter().chain(&r.gyro).chain(&r.accel) {
                num(&mut s, *x);
            }
            s.push('\n');
        }
    }
    s
}
