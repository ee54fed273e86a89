//! The scene's `[estimators]` section: which estimators run, and what
//! they assume.
//!
//! ```toml
//! [estimators]
//! run = ["model_only", "imu_only", "ekf", "eskf"]  # default: every one the IMU allows
//! actuator_noise = 5e-6   # assumed white noise of the tendon lengths, σ per sample (m)
//! actuator_walk = 2e-5    # assumed random walk of the tendon lengths (m/√s)
//! [estimators.ekf]
//! prediction = "increment"  # increment | transport (see ekf::Ekf::predict)
//! q_scale = 1.0           # scales the process noise Q
//! r_scale = 1.0           # scales the measurement noise R
//! [estimators.eskf]
//! walk_states = true      # estimate the tendon-length walk (slack, creep)
//! calibration = [0.03, 0.02, 0.001]  # prior σ of each section's tendon-radius
//!                         # scale, arc-length scale and link offset (m); omit: none
//! calibration_common = [0.0, 0.0, 0.0]  # prior σ of the part shared by all sections
//! calibration_consider = true  # consider states: carried, never updated
//! model_sigma = [1e-4, 1e-5]    # white model error of the relative pose (rad, m)
//! use_gyro = true         # gyro propagation and bias states (raw IMU)
//! use_orientation = true  # AHRS orientation updates and bias states
//! [estimators.smoother]   # the batch and fixed-lag factor-graph smoothers
//! imu_sigma = [0.0035, 0.0035, 0.0035]  # σ of an IMU orientation factor (rad);
//!                         # omit: from the IMU model (see SmootherSpec)
//! kernel = "huber"        # huber | cauchy | none, on the IMU factors
//! kernel_k = 2.8          # the kernel's threshold (whitened units)
//! coupling_floor = [8.7e-4, 5e-5]  # σ added to every PCC coupling (rad, m)
//! prior_sigma = [1e-5, 1e-6]  # σ of the known initial bottom pose (rad, m)
//! calibration = [0.03, 0.02, 0.001]  # prior σ of the calibration (estimated
//!                         # with calibration_states, else consider or folded
//!                         # into every coupling; omit: [estimators.eskf]'s)
//! window = 50             # fixed-lag window (samples, ≥ 2)
//! max_iterations = 100    # LM cap of the batch solve
//! tolerance = 1e-8        # LM relative cost-decrease tolerance
//! gradient_tolerance = 1e-3  # and the scaled gradient max|g|/sqrt(H) it also needs
//! lag_iterations = 10     # relinearisation passes of each fixed-lag update
//! relinearize = 1e-3      # fixed-lag relinearisation threshold (rad, m)
//! use_gyro = true         # gyro factors and bias variables (raw IMU)
//! ahrs_bias = true        # estimate the AHRS orientation biases (random walks)
//! consider = true         # calibration, tendon walk, AHRS bias as consider parameters
//! walk_states = true      # tendon-walk variables in the graph
//! calibration_states = false  # calibration variables in the graph (estimated)
//! wall = false            # wall-contact factor on each body that halts a cycle
//! ```
//!
//! Without `[estimators]` (but with `[imu]`) every estimator runs with the
//! defaults below. Estimators that need an IMU output the scene does not
//! have are skipped (and listed as skipped): `imu_only` and `ekf` need the
//! orientation output, `eskf` runs on whatever the IMU gives (on the model
//! alone without an IMU).

use crate::config::input::Table;

/// An estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    /// Nominal PCC dead reckoning.
    ModelOnly,
    /// IMU orientation with the model's position.
    ImuOnly,
    /// The paper's EKF, done right.
    Ekf,
    /// Error-state EKF on SE(3).
    Eskf,
    /// Batch factor-graph smoother.
    Smoother,
    /// Fixed-lag (online) factor-graph smoother.
    FixedLag,
}

impl Kind {
    /// Every estimator, in output order.
    pub const ALL: [Kind; 6] = [
        Kind::ModelOnly,
        Kind::ImuOnly,
        Kind::Ekf,
        Kind::Eskf,
        Kind::Smoother,
        Kind::FixedLag,
    ];

    /// Name in scene files and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Kind::ModelOnly => "model_only",
            Kind::ImuOnly => "imu_only",
            Kind::Ekf => "ekf",
            Kind::Eskf => "eskf",
            Kind::Smoother => "smoother",
            Kind::FixedLag => "fixed_lag",
        }
    }
}

/// How the EKF carries its state from one sample to the next
/// ([`super::ekf::Ekf::predict`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prediction {
    /// The model's increment is applied to the state (default).
    Increment,
    /// The deviation from the model persists as a tendon error.
    Transport,
}

/// EKF tuning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfConfig {
    /// Prediction form.
    pub prediction: Prediction,
    /// Scale of the process noise.
    pub q_scale: f64,
    /// Scale of the measurement noise.
    pub r_scale: f64,
}

/// ESKF options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EskfConfig {
    /// Tendon-walk states.
    pub walk_states: bool,
    /// Prior σ of the calibration states `[δr, δs, δL]`, if any.
    pub calibration: Option<[f64; 3]>,
    /// Prior σ of the part of the calibration common to every section.
    pub calibration_common: [f64; 3],
    /// Carry the calibration as consider states (never updated).
    pub calibration_consider: bool,
    /// White model error of the relative pose `[rotation (rad), position (m)]`:
    /// what the linearized PCC model cannot represent (second-order terms,
    /// a one-section robot's missing degrees of freedom).
    pub model_sigma: [f64; 2],

    /// Use the gyroscope when the IMU gives raw output.
    pub use_gyro: bool,
    /// Use the AHRS orientation when the IMU gives it.
    pub use_orientation: bool,
}

/// Options of the factor-graph smoothers (`[estimators.smoother]`), mapped
/// onto [`SmootherConfig`](super::smoother::SmootherConfig) by
/// [`super::runner::smoothers::config`].
#[derive(Debug, Clone, PartialEq)]
pub struct SmootherSpec {
    /// σ of each IMU orientation factor (rad). `None`: from the IMU model:
    /// its white noise per world axis when the AHRS bias is estimated
    /// (`ahrs_bias`), else `√(noise² + bias² + drift²·T/3)` (`T` the run's
    /// duration: the bias and drift are slow, correlated errors that white
    /// factors cannot average away), largest axis.
    pub imu_sigma: Option<[f64; 3]>,
    /// Estimate each AHRS's orientation bias as a random walk (prior σ and
    /// walk from the IMU model). Ignored when gyro factors are used.
    pub ahrs_bias: bool,
    /// Tendon-walk variables in the graph (one 3-vector per section and
    /// sample, a random walk with `[estimators] actuator_walk`; at most 3
    /// sections): the coupling becomes `T ≈ B·FK(u + w)`. The walk then
    /// leaves the consider parameters.
    pub walk_states: bool,
    /// Calibration variables in the graph (one `[δr, δs, δL]` per section,
    /// with the prior σ of `calibration`, at most 3 sections): the
    /// coupling becomes `T ≈ B·FK_c(u)` and the smoothers estimate the
    /// calibration with the poses. The calibration then leaves the consider
    /// parameters. Without a calibration σ there is nothing to estimate.
    pub calibration_states: bool,
    /// Keep only the white noise in the graph and add the calibration, the
    /// tendon walk and the AHRS bias as consider parameters to the
    /// covariance ([`super::consider`]). Off: they are folded into the
    /// factors' σ (which then average away an error every sample shares).
    pub consider: bool,
    /// Robust kernel of the IMU factors.
    pub kernel: super::smoother::Robust,
    /// σ added to every coupling, rotation (rad) and position (m).
    pub coupling_floor: [f64; 2],
    /// σ of the prior on the initial bottom pose, rotation (rad) and
    /// position (m): the initial pose is known (as for the filters).
    pub prior_sigma: [f64; 2],
    /// Prior σ of the per-section calibration `[δr, δs, δL]` propagated into
    /// every coupling (`None`: `[estimators.eskf]`'s calibration, if any).
    pub calibration: Option<[f64; 3]>,
    /// Fixed-lag window (samples).
    pub window: usize,
    /// LM iteration cap of the batch solve.
    pub max_iterations: usize,
    /// LM relative cost-decrease tolerance.
    pub tolerance: f64,
    /// LM scaled-gradient tolerance, which the stop also needs
    /// ([`super::smoother::LmOptions::gradient_tolerance`]).
    pub gradient_tolerance: f64,
    /// Cap on the relinearisation passes of each fixed-lag update.
    pub lag_iterations: usize,
    /// Fixed-lag relinearisation threshold: a sample whose Gauss–Newton
    /// step has a component above it is relinearised (rad, m; 0: every
    /// update iterates on the whole window;
    /// [`super::smoother::SmootherConfig::relinearize`]).
    pub relinearize: f64,
    /// Gyro factors and bias variables when the IMU gives raw output.
    pub use_gyro: bool,
    /// Wall-contact factors at contact halts: the body whose new contact
    /// halted the cycle (the contact event names it: often an arc capsule,
    /// not the disk) lies `R_pipe − r_body` from the centreline, its
    /// centre placed by the nominal model in the frame of the disk that
    /// anchors there (`runner::smoothers::halt_contact`). Off by
    /// default; `estimate-climb-wall` turns it on.
    pub wall: bool,
}

impl Default for SmootherSpec {
    fn default() -> Self {
        Self {
            imu_sigma: None,
            ahrs_bias: true,
            consider: true,
            walk_states: true,
            calibration_states: false,
            kernel: super::smoother::Robust::Huber(2.8),
            coupling_floor: [0.05f64.to_radians(), 5e-5],
            prior_sigma: [1e-5, 1e-6],
            calibration: None,
            window: 50,
            max_iterations: 100,
            tolerance: 1e-8,
            gradient_tolerance: 1e-3,
            lag_iterations: 10,
            relinearize: 1e-3,
            use_gyro: true,
            wall: false,
        }
    }
}

/// The `[estimators]` section.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatorsSpec {
    /// Which estimators to run (output order).
    pub run: Vec<Kind>,
    /// Assumed actuator white noise σ (m).
    pub actuator_noise: f64,
    /// Assumed actuator random walk (m/√s).
    pub actuator_walk: f64,
    /// EKF tuning.
    pub ekf: EkfConfig,
    /// ESKF options.
    pub eskf: EskfConfig,
    /// Smoother options.
    pub smoother: SmootherSpec,
}

impl Default for EstimatorsSpec {
    fn default() -> Self {
        Self {
            run: Kind::ALL.to_vec(),
            actuator_noise: 1e-5,
            actuator_walk: 1e-5,
            ekf: EkfConfig {
                prediction: Prediction::Increment,
                q_scale: 1.0,
                r_scale: 1.0,
            },
            eskf: EskfConfig {
                walk_states: true,
                calibration: None,
                calibration_common: [0.0; 3],
                calibration_consider: true,
                model_sigma: [1e-4, 1e-5],
                use_gyro: true,
                use_orientation: true,
            },
            smoother: SmootherSpec::default(),
        }
    }
}

fn bool_field(t: &Table<'_>, key: &'static str, default: bool) -> bool {
    match t.raw(key) {
        None => default,
        Some(toml::Value::Boolean(b)) => *b,
        Some(v) => {
            t.problem(key, crate::config::input::show(v), "must be true or false");
            default
        }
    }
}

/// Read `[estimators]`.
pub fn read(t: &Table<'_>) -> Option<EstimatorsSpec> {
    let mut spec = EstimatorsSpec::default();
    if let Some(v) = t.raw("run") {
        let names: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
        match v {
            toml::Value::Array(items) => {
                let mut run = Vec::new();
                for (i, item) in items.iter().enumerate() {
                    match item
                        .as_str()
                        .and_then(|s| Kind::ALL.iter().find(|k| k.name() == s))
                    {
                        Some(k) if !run.contains(k) => run.push(*k),
                        Some(_) => t.problems().push(
                            format!("{}[{i}]", t.path("run")),
                            crate::config::input::show(item),
                            "listed twice",
                        ),
                        None => t.problems().push(
                            format!("{}[{i}]", t.path("run")),
                            crate::config::input::show(item),
                            format!("must be one of {}", names.join(", ")),
                        ),
                    }
                }
                run.sort();
                spec.run = run;
            }
            other => t.problem(
                "run",
                crate::config::input::show(other),
                format!("must be a list of estimator names ({})", names.join(", ")),
            ),
        }
    }
    if let Some(x) = t.opt_f64_min("actuator_noise", false) {
        spec.actuator_noise = x;
    }
    if let Some(x) = t.opt_f64_min("actuator_walk", false) {
        spec.actuator_walk = x;
    }
    if let Some(e) = t.opt_table("ekf") {
        if let Some(p) = e.opt_choice("prediction", &["increment", "transport"]) {
            spec.ekf.prediction = if p == "transport" {
                Prediction::Transport
            } else {
                Prediction::Increment
            };
        }
        if let Some(x) = e.opt_f64_min("q_scale", true) {
            spec.ekf.q_scale = x;
        }
        if let Some(x) = e.opt_f64_min("r_scale", true) {
            spec.ekf.r_scale = x;
        }
        e.finish();
    }
    if let Some(e) = t.opt_table("eskf") {
        spec.eskf.walk_states = bool_field(&e, "walk_states", true);
        spec.eskf.use_gyro = bool_field(&e, "use_gyro", true);
        spec.eskf.use_orientation = bool_field(&e, "use_orientation", true);
        spec.eskf.calibration_consider = bool_field(&e, "calibration_consider", true);
        if let Some(m) = e.opt_f64_array::<2>("model_sigma") {
            if m.iter().any(|x| *x < 0.0) {
                e.problem("model_sigma", format!("{m:?}"), "every σ must be ≥ 0");
            } else {
                spec.eskf.model_sigma = m;
            }
        }
        if let Some(c) = e.opt_f64_array::<3>("calibration_common") {
            if c.iter().any(|x| *x < 0.0) {
                e.problem(
                    "calibration_common",
                    format!("{c:?}"),
                    "every σ must be ≥ 0",
                );
            } else {
                spec.eskf.calibration_common = c;
            }
        }
        if let Some(c) = e.opt_f64_array::<3>("calibration") {
            if c.iter().any(|x| *x < 0.0) {
                e.problem("calibration", format!("{c:?}"), "every σ must be ≥ 0");
            } else {
                spec.eskf.calibration = Some(c);
            }
        }
        e.finish();
    }
    if let Some(e) = t.opt_table("smoother") {
        read_smoother(&e, &mut spec.smoother);
        e.finish();
    }
    Some(spec)
}

fn read_smoother(e: &Table<'_>, s: &mut SmootherSpec) {
    use super::smoother::Robust;
    let positive = |key: &'static str, v: &[f64]| {
        if v.iter().all(|x| x.is_finite() && *x > 0.0) {
            true
        } else {
            e.problem(key, format!("{v:?}"), "every σ must be finite and > 0");
            false
        }
    };
    if let Some(v) = e.opt_f64_array::<3>("imu_sigma")
        && positive("imu_sigma", &v)
    {
        s.imu_sigma = Some(v);
    }
    if let Some(v) = e.opt_f64_array::<2>("coupling_floor")
        && positive("coupling_floor", &v)
    {
        s.coupling_floor = v;
    }
    if let Some(v) = e.opt_f64_array::<2>("prior_sigma")
        && positive("prior_sigma", &v)
    {
        s.prior_sigma = v;
    }
    if let Some(v) = e.opt_f64_array::<3>("calibration") {
        if v.iter().all(|x| x.is_finite() && *x >= 0.0) {
            s.calibration = Some(v);
        } else {
            e.problem("calibration", format!("{v:?}"), "every σ must be ≥ 0");
        }
    }
    let k = e.opt_f64_min("kernel_k", true);
    match e.opt_choice("kernel", &["huber", "cauchy", "none"]) {
        Some("none") => s.kernel = Robust::None,
        Some("cauchy") => s.kernel = Robust::Cauchy(k.unwrap_or(2.8)),
        Some(_) => s.kernel = Robust::Huber(k.unwrap_or(2.8)),
        None => {
            if let Some(k) = k {
                s.kernel = match s.kernel {
                    Robust::Cauchy(_) => Robust::Cauchy(k),
                    _ => Robust::Huber(k),
                };
            }
        }
    }
    if let Some(w) = e.opt_usize("window") {
        if w >= 2 {
            s.window = w;
        } else {
            e.problem("window", w.to_string(), "must be ≥ 2 samples");
        }
    }
    for (key, slot) in [
        ("max_iterations", &mut s.max_iterations),
        ("lag_iterations", &mut s.lag_iterations),
    ] {
        if let Some(n) = e.opt_usize(key) {
            if n >= 1 {
                *slot = n;
            } else {
                e.problem(key, n.to_string(), "must be ≥ 1");
            }
        }
    }
    if let Some(x) = e.opt_f64_min("tolerance", true) {
        s.tolerance = x;
    }
    if let Some(x) = e.opt_f64_min("gradient_tolerance", true) {
        s.gradient_tolerance = x;
    }
    if let Some(x) = e.opt_f64_min("relinearize", false) {
        s.relinearize = x;
    }
    s.use_gyro = bool_field(e, "use_gyro", s.use_gyro);
    s.ahrs_bias = bool_field(e, "ahrs_bias", s.ahrs_bias);
    s.consider = bool_field(e, "consider", s.consider);
    s.walk_states = bool_field(e, "walk_states", s.walk_states);
    s.calibration_states = bool_field(e, "calibration_states", s.calibration_states);
    s.wall = bool_field(e, "wall", s.wall);
}
