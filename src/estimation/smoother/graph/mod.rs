//! The factor graph: construction from samples ([`build_graph`]),
//! validation, and the assembly of the block-tridiagonal normal equations.
//!
//! Per sample `i` (see [`super::GraphSample`] for the inputs):
//!
//! * `i = 0`: pose prior on `B(0)`; with gyro factors, bias priors on
//!   `G_b(0)`, `G_t(0)`;
//! * PCC coupling `B(i) → T(i)`, measurement `FK(u_i)` of the commanded
//!   lengths, covariance `J_u σ_u² J_uᵀ + diag(floor²)` (below);
//! * `i ≥ 1`: anchor `A(i−1) → A(i)` on the disk `A` anchored at sample `i`
//!   (identity measurement, tight);
//! * IMU orientation on `B(i)` and `T(i)` when given (robust);
//! * with gyro factors, `i ≥ 1`: gyro `X(i−1), X(i), G(i−1)` for each disk
//!   whose rate is given, and the bias random walks `G(i−1) → G(i)`;
//! * wall contact on each disk flagged as on the wall (with a pipe): its
//!   centre's distance from the centreline is `R_pipe − r_body`, with the
//!   body radius of the first section for the bottom disk and of the last
//!   section for the top disk.
//!
//! **Coupling covariance.** `kinematics::tip_jacobian` gives
//! `J = [J_v; J_ω]` (linear then angular velocity, in the bottom disk's
//! frame). A tendon error `δu` moves the top to `FK(u + δu) ≈ (Exp([J_ω δu]×)
//! R, p + J_v δu)`, i.e. the right perturbation `ξ = [Rᵀ J_ω; Rᵀ J_v] δu`
//! (rotation first, body frame, `R` the rotation of `FK(u)`). Hence
//! `J_u = [Rᵀ J_ω; Rᵀ J_v]` and `Σ = J_u σ_u² J_uᵀ + diag(floor²)`; the
//! floor covers model mismatch and keeps `Σ` positive definite when
//! `3N < 6`. With a calibration prior `σ_c` ([`super::SmootherConfig::calibration`])
//! the coupling also carries `J_c diag(σ_c²) J_cᵀ`, `J_c` the body-frame
//! calibration Jacobian of [`crate::estimation::model::relative_jacobians`]
//! (treated as independent per sample: a conservative "consider" term, not
//! estimated).
//!
//! **Initial values** are IMU-aided dead reckoning ([`predict`]):
//! `B(0)` = the prior, `T(0) = B(0) FK(u₀)`; then the anchored disk keeps
//! its pose and the free one follows the coupling (`T = B FK(u)` or
//! `B = T FK(u)⁻¹`), except that a disk becoming the anchor takes its IMU
//! orientation. (Plain dead reckoning lets the orientation drift by
//! several degrees over a climb; the long chain then makes the first
//! Gauss–Newton steps far from quadratic.)
//!
//! Layout of this module: the graph itself, its accessors, cost and solve
//! ([`FactorGraph`], [`Solution`]) in `factor_graph`; the checks of
//! [`FactorGraph::new`] in `validate`; the fixed-lag marginal prior
//! ([`MarginalPrior`]) in `marginal_prior`; the assembly of the normal
//! equations in `assemble`; and the construction from samples
//! ([`build_graph`], [`coupling`], [`predict`]) in `build`.

mod assemble;
mod build;
mod factor_graph;
mod marginal_prior;
mod validate;

#[cfg(test)]
mod tests;

pub(crate) use assemble::linearize_into;
pub use build::{CALIB_STEP, build_graph, coupling, predict};
pub(crate) use build::{SampleContext, append_sample, check_sections, prior_factors};
pub use factor_graph::{FactorGraph, Solution};
pub use marginal_prior::MarginalPrior;
