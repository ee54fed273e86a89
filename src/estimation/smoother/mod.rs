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
//! **Inputs** ([`GraphSample`], [`SmootherConfig`]) and the
//! [`SmootherError`] type live in small private modules and are re-exported
//! here, as is [`ConsiderModel`] (parameters whose uncertainty the
//! covariances carry, [`crate::estimation::consider`]).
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

mod config;
mod consider_model;
mod error;
mod sample;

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

pub use config::{AhrsBias, SmootherConfig};
pub use consider_model::ConsiderModel;
pub use error::SmootherError;
pub use factors::{BetweenRole, Factor, FactorKind};
pub use fixed_lag::{Estimate, FixedLag};
pub use graph::{FactorGraph, MarginalPrior, Solution, build_graph};
pub use marginals::Marginals;
pub use noise::Gaussian;
pub use robust::Robust;
pub use sample::{GraphSample, WallContact};
pub use solver::{LmOptions, LmReport, Termination};
pub use variables::{BiasKey, Key, Layout, PoseKey, SampleState, Values};
