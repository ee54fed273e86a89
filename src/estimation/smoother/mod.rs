//! Factor-graph smoother for the climbing robot (issue 5; the paper's
//! section III-C, made complete).
//!
//! **Variables** ([`variables`]): the SE(3) poses of the bottom and top disk
//! at every sample, `B(i)` and `T(i)`, and with raw gyros their biases
//! `G_b(i)`, `G_t(i)`. **Factors** ([`factors`]): a prior on `B(0)`; the PCC
//! coupling `T(i) ≈ B(i) · FK(u_i)` of the commanded lengths with the
//! actuator noise propagated through the FK Jacobian; the anchored disk
//! not moving from `i − 1` to `i`; robust IMU orientation factors on both
//! disks; optional gyro relative-rotation factors with bias random walks;
//! optional wall contact of an anchored disk. See [`graph`] for which
//! factor comes from which input.
//!
//! **Solver** ([`solver`]): Levenberg–Marquardt on the manifold over
//! [`block`]'s O(N) block-tridiagonal Cholesky; [`marginals`] gives every
//! pose's covariance from the same factor; [`robust`] kernels (Huber,
//! Cauchy) by reweighting; [`noise`] models. **Online** ([`fixed_lag`]): a
//! window of W samples, older ones marginalised into a Gaussian prior.
//! **Export** ([`export`]): the exact graph as JSON that GTSAM can rebuild.
//!
//! Conventions: SI units; quaternions `[w, x, y, z]`; pose tangents
//! rotation first `[φ; ρ]`, right (body-frame) perturbations
//! ([`crate::geometry::lie`]).
//!
//! ```no_run
//! # use kresling::estimation::smoother::*;
//! # fn demo(model: &kresling::RobotModel, samples: &[GraphSample]) -> Result<(), SmootherError> {
//! let cfg = SmootherConfig::default();
//! let graph = build_graph(model, samples, 0.02, &nalgebra::Isometry3::identity(), &cfg, None)?;
//! let sol = graph.optimize(&cfg.lm)?;
//! let cov = sol.marginals()?;
//! println!("{} iterations, cost {}, Σ_B(0) = {}", sol.iterations, sol.final_cost, cov.bottom(0).unwrap());
//! # Ok(()) }
//! ```

pub mod block;
pub mod export;
pub mod factors;
pub mod fixed_lag;
pub mod graph;
pub mod marginals;
pub mod noise;
pub mod robust;
pub mod se3;
pub mod solver;
pub mod variables;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::locomotion::gait::End;

pub use factors::{BetweenRole, Factor, FactorKind};
pub use fixed_lag::{Estimate, FixedLag};
pub use graph::{FactorGraph, MarginalPrior, build_graph};
pub use marginals::Marginals;
pub use noise::Gaussian;
pub use robust::Robust;
pub use solver::{LmOptions, LmReport, Termination};
pub use variables::{BiasKey, Key, Layout, PoseKey, SampleState, Values};

/// Parameters the graph takes as known whose uncertainty the covariances
/// should carry (consider analysis: see [`crate::estimation::consider`]).
/// The fixed-lag smoother propagates their effect through its
/// marginalisation ([`FixedLag::with_consider`]).
pub trait ConsiderModel: std::fmt::Debug + Send + Sync {
    /// Number of parameters.
    fn len(&self) -> usize;
    /// True without parameters.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Prior σ of parameter `k`.
    fn sigma(&self, k: usize) -> f64;
    /// Add `Jᵀ ∂r̃/∂p` of `factors` at `values` into `g` (rows: the
    /// tangent of `values`, one column per parameter); `offset` is the
    /// global index of `values`' first sample.
    fn accumulate(
        &self,
        factors: &[Factor],
        values: &Values,
        pipe: Option<&crate::geometry::pipe::Pipe>,
        offset: usize,
        g: &mut nalgebra::DMatrix<f64>,
    );
}

/// Errors of the smoother. Bad input is reported, never a panic.
#[derive(Debug, thiserror::Error)]
pub enum SmootherError {
    /// A sample's tendon triples do not match the model's sections.
    #[error("sample {sample}: expected tendon lengths for {expected} section(s), got {got}")]
    SectionCount {
        /// Sample index.
        sample: usize,
        /// Sections in the model.
        expected: usize,
        /// Triples given.
        got: usize,
    },
    /// A value breaks a rule.
    #[error("{what} = {value}: {rule}")]
    InvalidInput {
        /// What was wrong.
        what: String,
        /// The offending value.
        value: String,
        /// The rule it breaks.
        rule: String,
    },
    /// A factor's key does not fit the graph.
    #[error("factor {factor}, key {key}: {reason}")]
    BadKey {
        /// Factor index.
        factor: usize,
        /// The key(s).
        key: String,
        /// Why.
        reason: String,
    },
    /// No samples.
    #[error("the graph needs at least one sample")]
    Empty,
    /// The information matrix is singular (a variable is unconstrained).
    #[error(
        "information matrix not positive definite at sample {sample} (an unconstrained variable?)"
    )]
    NotPositiveDefinite {
        /// First sample block whose pivot failed.
        sample: usize,
    },
    /// A JSON document could not be read or does not follow the schema.
    #[error("graph JSON: {0}")]
    Json(String),
}

/// The inputs of one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphSample {
    /// The disk anchored to the wall at this sample. It has not moved since
    /// the previous sample: at a mode switch, the previously free disk has
    /// just reached the wall and becomes the anchor. (Unused at sample 0,
    /// which has no predecessor.)
    pub anchored: End,
    /// Commanded tendon lengths, one triple per section, bottom first (m).
    pub tendons: Vec<[f64; 3]>,
    /// Orientation reported by the bottom IMU (world frame), if any.
    pub imu_bottom: Option<UnitQuaternion<f64>>,
    /// Orientation reported by the top IMU, if any.
    pub imu_top: Option<UnitQuaternion<f64>>,
    /// Bottom gyro: mean body rate over the interval ending at this sample (rad/s).
    pub gyro_bottom: Option<Vector3<f64>>,
    /// Top gyro (rad/s).
    pub gyro_top: Option<Vector3<f64>>,
    /// The bottom disk presses on the pipe wall.
    pub wall_bottom: bool,
    /// The top disk presses on the pipe wall.
    pub wall_top: bool,
}

impl GraphSample {
    /// A sample with commanded lengths only (no sensors, no wall).
    pub fn new(anchored: End, tendons: Vec<[f64; 3]>) -> Self {
        GraphSample {
            anchored,
            tendons,
            imu_bottom: None,
            imu_top: None,
            gyro_bottom: None,
            gyro_top: None,
            wall_bottom: false,
            wall_top: false,
        }
    }
}

/// The AHRS orientation error as a slowly varying bias (the model of
/// [`crate::sensors::imu`]: `R̃ = Exp(b + n) R`, `b` a random walk), on
/// world axes (x, y tilt; z heading).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AhrsBias {
    /// σ of the initial bias (rad).
    pub prior: [f64; 3],
    /// Random walk of the bias (rad/√s).
    pub walk: [f64; 3],
}

/// Noise, kernels, solver options and window of the smoother.
#[derive(Debug, Clone, PartialEq)]
pub struct SmootherConfig {
    /// Prior on `B(0)`: rotation (rad) ×3 then position (m) ×3.
    pub prior_sigmas: [f64; 6],
    /// Actuator noise σ_u per tendon (m), propagated through the FK Jacobian.
    pub actuator_sigma: f64,
    /// Floor added to the coupling covariance (model mismatch), rotation (rad) then position (m).
    pub coupling_floor: [f64; 6],
    /// Prior σ of each section's calibration `[δr, δs, δL]` (relative
    /// tendon-radius error, relative arc-length error, link offset in m;
    /// [`crate::estimation::model`]), propagated into every coupling as
    /// `J_c Σ_c J_cᵀ`; `None`: the model is taken as exact.
    pub calibration: Option<[f64; 3]>,
    /// Robust kernel of the PCC coupling factors.
    pub coupling_robust: Robust,
    /// Anchor factor sigmas, rotation (rad) then position (m): tight.
    pub anchor_sigmas: [f64; 6],
    /// IMU orientation sigmas about the body axes (rad).
    pub imu_sigmas: [f64; 3],
    /// Robust kernel of the IMU orientation factors (default Huber with
    /// `k = 2.8 ≈ √χ²₃(0.95)`: the kernel acts on the norm of a 3-dof
    /// whitened residual, so 95 % of inliers keep full weight; see
    /// [`robust`]).
    pub imu_robust: Robust,
    /// Use gyro rates (adds bias variables: 18-dimensional sample blocks).
    pub use_gyro: bool,
    /// Estimate the AHRS orientation bias: the IMU factors become
    /// `AhrsRotation` factors on the pose and a bias variable per disk
    /// (18-dimensional blocks), with `imu_sigmas` the white noise on world
    /// axes. Exclusive with `use_gyro` (the bias slots hold one or the
    /// other).
    pub ahrs_bias: Option<AhrsBias>,
    /// Tendon-walk variables `W_k(i)` for every section (`walk_sections`
    /// of them, the model's section count): the walk's σ per √s (m/√s). The
    /// coupling becomes `T ≈ B·FK(u + w)`, `W_k(0) = 0` (σ 1e-9 m) and
    /// `W_k(i) − W_k(i−1) ~ N(0, walk² dt)`.
    pub walk: Option<f64>,
    /// Sections with walk variables (0 without; set with `walk`).
    pub walk_sections: usize,
    /// Gyro white-noise density (rad/s/√Hz): the rotation increment over
    /// `dt` has σ = density · √dt.
    pub gyro_noise_density: f64,
    /// Robust kernel of the gyro factors.
    pub gyro_robust: Robust,
    /// Prior σ of the initial biases (rad/s).
    pub bias_prior_sigma: f64,
    /// Bias random walk (rad/s/√s): σ per step = walk · √dt.
    pub bias_walk: f64,
    /// Wall-contact σ (m).
    pub wall_sigma: f64,
    /// Solver options of the batch solve.
    pub lm: LmOptions,
    /// Solver options of each fixed-lag update (warm-started, so a looser
    /// tolerance and a small cap suffice).
    pub lag_lm: LmOptions,
    /// Fixed-lag window W (samples, ≥ 2).
    pub window: usize,
}

impl Default for SmootherConfig {
    fn default() -> Self {
        let deg = std::f64::consts::PI / 180.0;
        SmootherConfig {
            prior_sigmas: [0.1 * deg, 0.1 * deg, 0.1 * deg, 1e-4, 1e-4, 1e-4],
            actuator_sigma: 2e-4,
            coupling_floor: [0.05 * deg, 0.05 * deg, 0.05 * deg, 5e-5, 5e-5, 5e-5],
            calibration: None,
            coupling_robust: Robust::None,
            anchor_sigmas: [1e-3 * deg, 1e-3 * deg, 1e-3 * deg, 1e-6, 1e-6, 1e-6],
            imu_sigmas: [1.0 * deg, 1.0 * deg, 1.0 * deg],
            imu_robust: Robust::Huber(2.8),
            use_gyro: false,
            ahrs_bias: None,
            walk: None,
            walk_sections: 0,
            gyro_noise_density: 3e-4,
            gyro_robust: Robust::None,
            bias_prior_sigma: 0.02,
            bias_walk: 1e-4,
            wall_sigma: 1e-3,
            lm: LmOptions::default(),
            lag_lm: LmOptions {
                max_iterations: 10,
                relative_tolerance: 1e-6,
                ..LmOptions::default()
            },
            window: 50,
        }
    }
}

impl SmootherConfig {
    /// The variable layout: bias variables with gyro or AHRS biases.
    pub fn layout(&self) -> Layout {
        Layout {
            bias: self.use_gyro || self.ahrs_bias.is_some(),
            walk: self.walk_sections,
        }
    }

    /// Check every field (sigmas finite and > 0, valid kernels, window ≥ 2).
    pub fn validate(&self) -> Result<(), SmootherError> {
        let pos = |v: &f64| v.is_finite() && *v > 0.0;
        let fail = |what: &str, value: String, rule: &str| {
            Err(SmootherError::InvalidInput {
                what: what.to_string(),
                value,
                rule: rule.to_string(),
            })
        };
        for (name, vals) in [
            ("prior_sigmas", &self.prior_sigmas[..]),
            ("coupling_floor", &self.coupling_floor[..]),
            ("anchor_sigmas", &self.anchor_sigmas[..]),
            ("imu_sigmas", &self.imu_sigmas[..]),
            (
                "scalar sigmas",
                &[
                    self.actuator_sigma,
                    self.gyro_noise_density,
                    self.bias_prior_sigma,
                    self.bias_walk,
                    self.wall_sigma,
                ][..],
            ),
        ] {
            if !vals.iter().all(pos) {
                return fail(
                    name,
                    format!("{vals:?}"),
                    "every sigma must be finite and > 0",
                );
            }
        }
        if let Some(c) = self.calibration
            && !c.iter().all(|v| v.is_finite() && *v >= 0.0)
        {
            return fail(
                "calibration",
                format!("{c:?}"),
                "every σ must be finite and ≥ 0",
            );
        }
        if let Some(a) = self.ahrs_bias {
            if self.use_gyro {
                return fail(
                    "ahrs_bias",
                    format!("{a:?}"),
                    "cannot be estimated together with gyro biases (use_gyro)",
                );
            }
            if !a.prior.iter().chain(&a.walk).all(pos) {
                return fail(
                    "ahrs_bias",
                    format!("{a:?}"),
                    "every sigma must be finite and > 0",
                );
            }
        }
        match self.walk {
            Some(w) if !(w.is_finite() && w > 0.0) => {
                return fail("walk", w.to_string(), "must be finite and > 0");
            }
            Some(_)
                if self.walk_sections == 0 || self.walk_sections > variables::MAX_WALK_SECTIONS =>
            {
                return fail(
                    "walk_sections",
                    self.walk_sections.to_string(),
                    "walk variables need 1 to 3 sections",
                );
            }
            None if self.walk_sections != 0 => {
                return fail(
                    "walk_sections",
                    self.walk_sections.to_string(),
                    "must be 0 without walk",
                );
            }
            _ => {}
        }
        for (name, k) in [
            ("coupling_robust", self.coupling_robust),
            ("imu_robust", self.imu_robust),
            ("gyro_robust", self.gyro_robust),
        ] {
            if !k.is_valid() {
                return fail(
                    name,
                    format!("{k:?}"),
                    "kernel parameter must be finite and > 0",
                );
            }
        }
        if self.window < 2 {
            return fail("window", self.window.to_string(), "must be ≥ 2 samples");
        }
        self.lm.validate()?;
        self.lag_lm.validate()
    }
}

/// The result of [`FactorGraph::optimize`].
#[derive(Debug, Clone)]
pub struct Solution<'g> {
    graph: &'g FactorGraph,
    /// Every optimised variable.
    pub values: Values,
    /// Optimised `B(i)`.
    pub bottom: Vec<Isometry3<f64>>,
    /// Optimised `T(i)`.
    pub top: Vec<Isometry3<f64>>,
    /// Accepted LM steps.
    pub iterations: usize,
    /// Cost at the initial values.
    pub initial_cost: f64,
    /// Cost at the optimum (`Σ ρ`, GTSAM's `graph.error`).
    pub final_cost: f64,
    /// Why the optimiser stopped.
    pub termination: Termination,
    /// Cost after each accepted step (first entry: the initial cost).
    pub cost_history: Vec<f64>,
}

impl<'g> Solution<'g> {
    pub(crate) fn new(graph: &'g FactorGraph, rep: LmReport) -> Self {
        Solution {
            graph,
            bottom: rep.values.samples.iter().map(|s| s.bottom).collect(),
            top: rep.values.samples.iter().map(|s| s.top).collect(),
            values: rep.values,
            iterations: rep.iterations,
            initial_cost: rep.initial_cost,
            final_cost: rep.final_cost,
            termination: rep.termination,
            cost_history: rep.cost_history,
        }
    }

    /// Marginal covariances of every variable at the optimum (6 × 6 per
    /// pose, rotation first; see [`Marginals`]).
    pub fn marginals(&self) -> Result<Marginals, SmootherError> {
        self.graph.marginals(&self.values)
    }

    /// The graph this solves.
    pub fn graph(&self) -> &'g FactorGraph {
        self.graph
    }
}
