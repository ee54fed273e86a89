//! Pose estimation from the commanded tendon lengths and the IMUs.
//!
//! Every estimator sees only what the robot knows: the nominal model, the
//! commanded lengths, which disk is anchored (the gait's mode), the known
//! initial pose and the IMU readings ([`track::Inputs`]). It tracks the
//! pose of the free disk relative to the anchored one, rebases at every
//! mode switch, and reports both disks' world poses ([`track::Track`]),
//! which [`metrics`] scores against the truth.
//!
//! * [`ekf`]: the paper-form EKF on the relative pose; [`eskf`]: an SE(3)
//!   error-state filter with IMU bias, walk and calibration states;
//!   [`baseline`]: model-only and IMU-only.
//! * [`smoother`]: the factor-graph smoother (batch Levenberg–Marquardt on
//!   SE(3), marginal covariances, fixed-lag online mode, GTSAM-compatible
//!   JSON export); [`runner`] runs every estimator a scene asks for on a simulated run
//!   and scores them; [`runner::smoothers`] runs the smoothers (batch and fixed-lag).

pub mod baseline;
pub mod config;
pub mod consider;
pub mod ekf;
pub mod eskf;
pub mod metrics;
pub mod model;
pub mod runner;
pub mod smoother;
pub mod track;
