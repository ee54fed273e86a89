//! State estimation from the robot's commanded tendon lengths and its IMUs.
//!
//! * [`smoother`]: the factor-graph smoother (batch Levenberg–Marquardt on
//!   SE(3), marginal covariances, fixed-lag online mode, GTSAM-compatible
//!   JSON export).

pub mod smoother;
