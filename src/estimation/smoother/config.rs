//! Configuration of the smoother ([`SmootherConfig`]): noise models,
//! robust kernels, the optional bias and tendon-walk variables, solver
//! options and the fixed-lag window, with their defaults and validation.

use super::error::SmootherError;
use super::robust::Robust;
use super::solver::LmOptions;
use super::variables::{self, Layout};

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
    /// Calibration variables `C_k(i)` for every section (`calib_sections`
    /// of them, the model's section count), with this prior σ of
    /// `[δr, δs, δL]`: the coupling becomes `T ≈ B·FK_c(u)`, the sections
    /// with the calibration applied ([`super::factors`]), and the
    /// calibration is estimated with the poses instead of being folded
    /// into the couplings' σ (exclusive with `calibration`). A per-sample
    /// copy tied by tight steps ([`super::graph::CALIB_STEP`]) keeps the
    /// normal equations block-tridiagonal.
    pub calibration_variables: Option<[f64; 3]>,
    /// Sections with calibration variables (0 without; set with
    /// `calibration_variables`).
    pub calib_sections: usize,
    /// Robust kernel of the PCC coupling factors.
    pub coupling_robust: Robust,
    /// Anchor factor sigmas, rotation (rad) then position (m): tight.
    pub anchor_sigmas: [f64; 6],
    /// IMU orientation sigmas about the body axes (rad).
    pub imu_sigmas: [f64; 3],
    /// Robust kernel of the IMU orientation factors (default Huber with
    /// `k = 2.8 ≈ √χ²₃(0.95)`: the kernel acts on the norm of a 3-dof
    /// whitened residual, so 95 % of inliers keep full weight; see
    /// [`super::robust`]).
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
    /// Options of each fixed-lag update: `max_iterations` caps its
    /// relinearisation passes ([`super::fixed_lag`]; the other fields are
    /// the batch solver's and unused there).
    pub lag_lm: LmOptions,
    /// Fixed-lag window W (samples, ≥ 2).
    pub window: usize,
    /// Fixed-lag relinearisation threshold: a sample is relinearised when
    /// a component of its step exceeds it (rad, m, rad/s or rad for the
    /// biases, m for the walks; [`super::fixed_lag`]). 0: every update
    /// iterates Gauss–Newton on the whole window.
    pub relinearize: f64,
}

impl Default for SmootherConfig {
    fn default() -> Self {
        let deg = std::f64::consts::PI / 180.0;
        SmootherConfig {
            prior_sigmas: [0.1 * deg, 0.1 * deg, 0.1 * deg, 1e-4, 1e-4, 1e-4],
            actuator_sigma: 2e-4,
            coupling_floor: [0.05 * deg, 0.05 * deg, 0.05 * deg, 5e-5, 5e-5, 5e-5],
            calibration: None,
            calibration_variables: None,
            calib_sections: 0,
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
            relinearize: 1e-3,
        }
    }
}

impl SmootherConfig {
    /// The variable layout: bias variables with gyro or AHRS biases.
    pub fn layout(&self) -> Layout {
        Layout {
            bias: self.use_gyro || self.ahrs_bias.is_some(),
            walk: self.walk_sections,
            calib: self.calib_sections,
        }
    }

    /// Check every field (sigmas finite and > 0, valid kernels, window ≥ 2).
    pub fn validate(&self) -> Result<(), SmootherError> {
        self.check_sigmas()?;
        self.check_bias_and_walk()?;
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
        if !(self.relinearize.is_finite() && self.relinearize >= 0.0) {
            return fail(
                "relinearize",
                self.relinearize.to_string(),
                "must be finite and ≥ 0",
            );
        }
        if self.window < 2 {
            return fail("window", self.window.to_string(), "must be ≥ 2 samples");
        }
        self.lm.validate()?;
        self.lag_lm.validate()
    }

    /// Every noise σ finite and > 0; calibration σ finite and ≥ 0.
    fn check_sigmas(&self) -> Result<(), SmootherError> {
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
            if !vals.iter().all(positive) {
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
        match self.calibration_variables {
            Some(c) if !c.iter().all(positive) => fail(
                "calibration_variables",
                format!("{c:?}"),
                "every σ must be finite and > 0",
            ),
            Some(c) if self.calibration.is_some() => fail(
                "calibration_variables",
                format!("{c:?}"),
                "cannot be estimated and folded into the couplings (calibration) at once",
            ),
            Some(_)
                if self.calib_sections == 0
                    || self.calib_sections > variables::MAX_WALK_SECTIONS =>
            {
                fail(
                    "calib_sections",
                    self.calib_sections.to_string(),
                    "calibration variables need 1 to 3 sections",
                )
            }
            None if self.calib_sections != 0 => fail(
                "calib_sections",
                self.calib_sections.to_string(),
                "must be 0 without calibration_variables",
            ),
            _ => Ok(()),
        }
    }

    /// The AHRS bias (not with gyro biases, positive σ) and the tendon walk
    /// (positive σ, 1 to 3 sections; no sections without it).
    fn check_bias_and_walk(&self) -> Result<(), SmootherError> {
        if let Some(a) = self.ahrs_bias {
            if self.use_gyro {
                return fail(
                    "ahrs_bias",
                    format!("{a:?}"),
                    "cannot be estimated together with gyro biases (use_gyro)",
                );
            }
            if !a.prior.iter().chain(&a.walk).all(positive) {
                return fail(
                    "ahrs_bias",
                    format!("{a:?}"),
                    "every sigma must be finite and > 0",
                );
            }
        }
        match self.walk {
            Some(w) if !(w.is_finite() && w > 0.0) => {
                fail("walk", w.to_string(), "must be finite and > 0")
            }
            Some(_)
                if self.walk_sections == 0 || self.walk_sections > variables::MAX_WALK_SECTIONS =>
            {
                fail(
                    "walk_sections",
                    self.walk_sections.to_string(),
                    "walk variables need 1 to 3 sections",
                )
            }
            None if self.walk_sections != 0 => fail(
                "walk_sections",
                self.walk_sections.to_string(),
                "must be 0 without walk",
            ),
            _ => Ok(()),
        }
    }
}

/// Finite and > 0.
fn positive(v: &f64) -> bool {
    v.is_finite() && *v > 0.0
}

/// An [`SmootherError::InvalidInput`] for field `what`.
fn fail(what: &str, value: String, rule: &str) -> Result<(), SmootherError> {
    Err(SmootherError::InvalidInput {
        what: what.to_string(),
        value,
        rule: rule.to_string(),
    })
}
