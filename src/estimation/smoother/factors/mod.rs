//! Factors: residuals and their analytic Jacobians.
//!
//! Every residual is written so that it equals GTSAM's for the same factor
//! (GTSAM 4.x built with `GTSAM_POSE3_EXPMAP` and `GTSAM_ROT3_EXPMAP` on,
//! the default of recent releases: `Local(Z, X) = Logmap(Z⁻¹ X)`), hence the
//! same cost function and the same optimum. (With the first-order / Cayley
//! charts GTSAM's errors differ from these at second order, and so does its
//! optimum, slightly.) Jacobians are with respect to the
//! product retraction `T ⊕ ξ = (R Exp φ, p + R ρ)` used by the solver;
//! its differential at `ξ = 0` equals that of GTSAM's `T · Exp(ξ)`
//! (`T Exp(ξ) = (R Exp φ, p + R J_l(φ) ρ)` differs only in `φ·ρ`, second
//! order), so the Jacobians, the Gauss–Newton information matrix and the
//! marginal covariances are the same in both charts too.
//!
//! | factor | keys | residual `r` | GTSAM |
//! |---|---|---|---|
//! | pose prior | `X` | `Log(Z⁻¹ X)` (6) | `PriorFactorPose3` |
//! | PCC coupling | `B(i), T(i)` | `Log(Z⁻¹ B⁻¹ T)`, `Z = FK(u_i)` (6) | `BetweenFactorPose3` |
//! | anchor | `X(i−1), X(i)` | `Log(X(i−1)⁻¹ X(i))`, `Z = I` (6) | `BetweenFactorPose3` |
//! | IMU orientation | `X` | `Log(R_Zᵀ R)` (3) | `PoseRotationPrior<Pose3>` |
//! | AHRS orientation with bias | `X, G` | `Log(Exp(b) R R_Zᵀ)` (3, world axes) | custom |
//! | gyro | `X(i−1), X(i), G(i−1)` | `Log(Exp((ω − b)dt)⁻¹ R_{i−1}ᵀ R_i)` (3) | custom |
//! | bias prior | `G` | `b − b̄` (3) | `PriorFactor<Vector3>` |
//! | bias random walk | `G(i−1), G(i)` | `b_i − b_{i−1}` (3) | `BetweenFactor<Vector3>`, `Z = 0` |
//! | wall contact | `X` | `d(p + R o) − (R_pipe − r_body)` (1), `o` the contact point in `X`'s frame | custom |
//! | walk coupling | `B(i), T(i), W_k(i)` | `Log(FK(u + w)⁻¹ B⁻¹ T)` (6) | custom |
//! | calibrated coupling | `B(i), T(i), [W_k(i)], C_k(i)` | `Log(FK_c(u + w)⁻¹ B⁻¹ T)` (6) | custom |
//! | walk, calibration prior | `W`, `C` | `w`, `c` (3) | `PriorFactor<Vector3>`, `Z = 0` |
//! | walk, calibration step | `W(i−1), W(i)`; `C(i−1), C(i)` | `w_i − w_{i−1}`, `c_i − c_{i−1}` (3) | `BetweenFactor<Vector3>`, `Z = 0` |
//!
//! `Log` is SE(3)'s (GTSAM `Pose3::Logmap`, see [`super::se3`]) or SO(3)'s;
//! `d(p)` is the distance of the disk centre from the pipe centreline.
//! Jacobians (`J_r⁻¹` the inverse right Jacobians, `E` the error
//! transform `exp(r)`):
//!
//! * between: `∂r/∂ξ_j = J_r⁻¹(r)`, `∂r/∂ξ_i = −J_r⁻¹(r) Ad(X_j⁻¹ X_i)`
//!   (GTSAM `BetweenFactor`); prior: `J_r⁻¹(r)`;
//! * IMU: `∂r/∂φ = J_r⁻¹(r)`, `∂r/∂ρ = 0`;
//! * AHRS with bias (`R_Z = Exp(b + n) R`, the world-frame error of
//!   [`crate::sensors::imu`]; `E = Exp(b) R R_Zᵀ`): `R Exp(δφ) R_Zᵀ =
//!   R R_Zᵀ Exp(R_Z δφ)` gives `∂r/∂φ = J_r⁻¹(r) R_Z`, and
//!   `Exp(b + δb) = Exp(b) Exp(J_r(b) δb)` gives
//!   `∂r/∂b = J_r⁻¹(r) R_Z Rᵀ J_r(b)`;
//! * gyro: `∂r/∂φ_{i−1} = −J_r⁻¹(r) R_iᵀ R_{i−1}`, `∂r/∂φ_i = J_r⁻¹(r)`,
//!   `∂r/∂b = J_r⁻¹(r) Eᵀ J_r((ω − b)dt) dt` (Forster et al., "On-manifold
//!   preintegration", T-RO 2017, for one step);
//! * wall: `∂r/∂ρ = nᵀ R`, `∂r/∂φ = −nᵀ R [o]×`, `n = (q − c)/‖q − c‖`
//!   with `q = p + R o` and `c` the closest centreline point (on the
//!   centreline itself a unit normal of its tangent, a subgradient).
//!
//! Layout of this module: [`FactorKind`] and [`Factor`] (what a factor is,
//! its keys) in `kind`; the residual and Jacobian of each family in its own
//! file (`pose`: priors and between factors; `walk`: the tendon-walk
//! coupling; `calib`: the calibrated coupling; `imu`: IMU and AHRS orientation; `gyro`; `vector`: priors and
//! random walks of bias and walk variables; `wall`); the shared Jacobian
//! containers in `jacobians`; and the evaluation of a factor at some
//! values (residual, Jacobians, whitening, robust weight) in `eval`.

mod calib;
mod eval;
mod gyro;
mod imu;
mod jacobians;
mod kind;
mod pose;
mod vector;
mod walk;
mod wall;

#[cfg(test)]
mod tests;

pub use calib::{CalibCouplingLin, calibrated_coupling};
pub use gyro::gyro;
pub use imu::{ahrs_rotation, rotation};
pub use jacobians::{JacobianBlocks, Jacobians, Linearized, MAX_KEYS};
pub use kind::{BetweenRole, Factor, FactorKind, residual_dim};
pub use pose::{between_pose, prior_pose};
pub use walk::{WalkCouplingLin, walk_coupling};
pub use wall::wall;
