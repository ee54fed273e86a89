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
//! | wall contact | `X` | `d(p) − (R_pipe − r_body)` (1) | custom |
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
//! * wall: `∂r/∂ρ = nᵀ R`, `n = (p − c)/‖p − c‖` with `c` the closest
//!   centreline point (zero on the centreline itself).

use nalgebra::{Isometry3, Matrix3, Matrix6, Point3, UnitQuaternion, Vector3, Vector6};

use super::noise::Gaussian;
use super::robust::Robust;
use super::se3;
use super::variables::{BiasKey, Key, MAX_WALK_SECTIONS, PoseKey, Values, WalkKey};
use crate::config::model::SectionModel;
use crate::geometry::lie::{exp_so3, jr_inv_so3, jr_so3, log_so3};
use crate::geometry::pipe::Pipe;

/// Why a pose–pose between factor exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BetweenRole {
    /// PCC coupling `T(i) ≈ B(i) · FK(u_i)`.
    Coupling,
    /// The anchored disk does not move from `i − 1` to `i`.
    Anchor,
}

impl BetweenRole {
    /// Name in exports.
    pub fn name(self) -> &'static str {
        match self {
            BetweenRole::Coupling => "pcc_coupling",
            BetweenRole::Anchor => "anchor",
        }
    }
}

/// The measurement part of a factor: its keys and measured value.
#[derive(Debug, Clone, PartialEq)]
pub enum FactorKind {
    /// `Log(Z⁻¹ X)`.
    PriorPose {
        /// The pose.
        key: PoseKey,
        /// `Z`.
        measured: Isometry3<f64>,
    },
    /// `Log(Z⁻¹ X_from⁻¹ X_to)`.
    BetweenPose {
        /// Why it exists.
        role: BetweenRole,
        /// `X_i`.
        from: PoseKey,
        /// `X_j`.
        to: PoseKey,
        /// `Z`, the pose of `to` in `from`'s frame.
        measured: Isometry3<f64>,
    },
    /// `Log(FK(u + w)⁻¹ B⁻¹ T)`: the PCC coupling with the tendon-walk
    /// variables `W_k(i)` of every section added to the commanded lengths.
    WalkCoupling {
        /// `B(i)`.
        from: PoseKey,
        /// `T(i)`.
        to: PoseKey,
        /// The nominal sections (the model the coupling uses).
        sections: std::sync::Arc<Vec<SectionModel>>,
        /// Commanded lengths `u_i`, one triple per section (m).
        tendons: Vec<[f64; 3]>,
    },
    /// `w` (a walk's prior, measured 0).
    PriorWalk {
        /// The walk.
        key: WalkKey,
    },
    /// `w_to − w_from`.
    WalkStep {
        /// `W_k(i−1)`.
        from: WalkKey,
        /// `W_k(i)`.
        to: WalkKey,
    },
    /// `Log(R_Zᵀ R)`.
    Rotation {
        /// The pose.
        key: PoseKey,
        /// The measured orientation (world frame).
        measured: UnitQuaternion<f64>,
    },
    /// `Log(Exp(b) R R_Zᵀ)`: an AHRS orientation with a slowly varying
    /// world-frame bias `b` (a bias variable).
    AhrsRotation {
        /// The pose.
        key: PoseKey,
        /// The AHRS bias at this sample.
        bias: BiasKey,
        /// The measured orientation (world frame).
        measured: UnitQuaternion<f64>,
    },
    /// `Log(Exp((ω − b)dt)⁻¹ R_fromᵀ R_to)`.
    Gyro {
        /// `X(i−1)`.
        from: PoseKey,
        /// `X(i)`.
        to: PoseKey,
        /// `G(i−1)`.
        bias: BiasKey,
        /// Mean body rate over the interval (rad/s).
        omega: Vector3<f64>,
        /// The interval (s).
        dt: f64,
    },
    /// `b − b̄`.
    PriorBias {
        /// The bias.
        key: BiasKey,
        /// `b̄` (rad/s).
        measured: Vector3<f64>,
    },
    /// `b_to − b_from`.
    BiasWalk {
        /// `G(i−1)`.
        from: BiasKey,
        /// `G(i)`.
        to: BiasKey,
    },
    /// `d(p) − distance`.
    Wall {
        /// The anchored disk's pose.
        key: PoseKey,
        /// Wanted distance of its centre from the centreline (m).
        distance: f64,
    },
}

/// A factor: measurement, Gaussian noise and robust kernel.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    /// Keys and measurement.
    pub kind: FactorKind,
    /// Noise model (its dimension equals the residual's).
    pub noise: Gaussian,
    /// Robust kernel on the whitened residual norm.
    pub robust: Robust,
}

/// Up to three `(key, 6 × 6 block)` pairs.
pub type JacobianBlocks = [Option<(Key, Matrix6<f64>)>; MAX_KEYS];

/// Most keys of one factor: the walk coupling's two poses and a walk per
/// section.
pub const MAX_KEYS: usize = 2 + MAX_WALK_SECTIONS;

/// One factor linearised at some values: whitened, robust-weighted
/// residual `√w r̃` and Jacobian blocks `√w L⁻¹ J` (rows beyond `dim` zero;
/// bias blocks use the first 3 columns).
#[derive(Debug, Clone)]
pub struct Linearized {
    /// Residual dimension.
    pub dim: usize,
    /// `√w L⁻¹ r`.
    pub r: Vector6<f64>,
    /// Up to three `(key, √w L⁻¹ ∂r/∂ξ)` blocks.
    pub blocks: JacobianBlocks,
    /// `ρ(‖L⁻¹ r‖)`.
    pub loss: f64,
}

/// Keys and Jacobian blocks of one factor, filled in place by
/// [`Factor::raw_into`] (bias blocks use the first 3 columns, rows beyond
/// the residual dimension are zero).
#[derive(Debug, Clone, Default)]
pub struct Jacobians {
    /// The keys, in [`Factor::keys`] order.
    pub keys: [Option<Key>; MAX_KEYS],
    /// `∂r/∂ξ` per key.
    pub blocks: [Matrix6<f64>; MAX_KEYS],
}

/// Residual dimension of a factor kind.
pub fn residual_dim(kind: &FactorKind) -> usize {
    match kind {
        FactorKind::PriorPose { .. }
        | FactorKind::BetweenPose { .. }
        | FactorKind::WalkCoupling { .. } => 6,
        FactorKind::PriorWalk { .. } | FactorKind::WalkStep { .. } => 3,
        FactorKind::Rotation { .. }
        | FactorKind::AhrsRotation { .. }
        | FactorKind::Gyro { .. }
        | FactorKind::PriorBias { .. }
        | FactorKind::BiasWalk { .. } => 3,
        FactorKind::Wall { .. } => 1,
    }
}

/// Pose prior: `r = Log(Z⁻¹ X)`, `∂r/∂ξ = J_r⁻¹(r)`.
pub fn prior_pose(x: &Isometry3<f64>, z: &Isometry3<f64>) -> (Vector6<f64>, Matrix6<f64>) {
    let r = se3::log(&(z.inverse() * x));
    (r, se3::jr_inv(&r))
}

/// Between: `r = Log(Z⁻¹ X_i⁻¹ X_j)`; returns `(r, ∂r/∂ξ_i, ∂r/∂ξ_j)`.
pub fn between_pose(
    xi: &Isometry3<f64>,
    xj: &Isometry3<f64>,
    z: &Isometry3<f64>,
) -> (Vector6<f64>, Matrix6<f64>, Matrix6<f64>) {
    let rel = xi.inverse() * xj;
    let r = se3::log(&(z.inverse() * rel));
    let jj = se3::jr_inv(&r);
    let ji = -jj * se3::adjoint(&rel.inverse());
    (r, ji, jj)
}

/// `(r, ∂r/∂ξ_B, ∂r/∂ξ_T, ∂r/∂w per section)` of [`walk_coupling`].
pub type WalkCouplingLin = (
    Vector6<f64>,
    Matrix6<f64>,
    Matrix6<f64>,
    Vec<nalgebra::SMatrix<f64, 6, 3>>,
);

/// Walk coupling: `r = Log(Z⁻¹ B⁻¹ T)` with `Z = FK(u + w)`; returns `(r,
/// ∂r/∂ξ_B, ∂r/∂ξ_T, ∂r/∂w)` with `∂r/∂w = −J_l⁻¹(r) J_u` (6 × 3 per
/// section, `J_u = [Rᵀ J_ω; Rᵀ J_v]` the body-frame tendon Jacobian of
/// `Z`: `FK(u + w + δ) = Z Exp(J_u δ)`, and `Log(Exp(−a) Exp(r)) ≈ r −
/// J_l⁻¹(r) a`); `None` when the lengths do not fit the sections.
pub fn walk_coupling(
    b: &Isometry3<f64>,
    t: &Isometry3<f64>,
    sections: &[SectionModel],
    u: &[[f64; 3]],
    w: &[Vector3<f64>],
) -> Option<WalkCouplingLin> {
    let lengths: Vec<[f64; 3]> = u
        .iter()
        .zip(w)
        .map(|(l, d)| [l[0] + d.x, l[1] + d.y, l[2] + d.z])
        .collect();
    let (z, j) =
        crate::kinematics::tip_jacobian(sections, &lengths, &Isometry3::identity()).ok()?;
    let (r, jb, jt) = between_pose(b, t, &z);
    let rt = z.rotation.inverse().to_rotation_matrix().into_inner();
    let jl_inv = se3::jr_inv(&(-r));
    let mut jw = Vec::with_capacity(sections.len());
    for k in 0..sections.len() {
        let mut ju = nalgebra::SMatrix::<f64, 6, 3>::zeros();
        for c in 0..3 {
            let col = 3 * k + c;
            let v = Vector3::new(j[(0, col)], j[(1, col)], j[(2, col)]);
            let om = Vector3::new(j[(3, col)], j[(4, col)], j[(5, col)]);
            ju.fixed_view_mut::<3, 1>(0, c).copy_from(&(rt * om));
            ju.fixed_view_mut::<3, 1>(3, c).copy_from(&(rt * v));
        }
        jw.push(-jl_inv * ju);
    }
    Some((r, jb, jt, jw))
}

/// IMU orientation: `r = Log(R_Zᵀ R)`; returns `(r, ∂r/∂φ)` (`∂r/∂ρ = 0`).
pub fn rotation(x: &Isometry3<f64>, z: &UnitQuaternion<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let r = log_so3(&(z.inverse() * x.rotation));
    (r, jr_inv_so3(&r))
}

/// AHRS with bias: `r = Log(Exp(b) R R_Zᵀ)`; returns `(r, ∂r/∂φ, ∂r/∂b)`
/// (`∂r/∂ρ = 0`).
pub fn ahrs_rotation(
    x: &Isometry3<f64>,
    bias: &Vector3<f64>,
    z: &UnitQuaternion<f64>,
) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let rel = x.rotation * z.inverse();
    let r = log_so3(&(exp_so3(bias) * rel));
    let jri = jr_inv_so3(&r);
    let rz = z.to_rotation_matrix().into_inner();
    let rel_t = rel.inverse().to_rotation_matrix().into_inner();
    (r, jri * rz, jri * rel_t * jr_so3(bias))
}

/// Gyro: `r = Log(Exp((ω − b)dt)⁻¹ R_iᵀ R_j)`; returns
/// `(r, ∂r/∂φ_i, ∂r/∂φ_j, ∂r/∂b)`.
pub fn gyro(
    xi: &Isometry3<f64>,
    xj: &Isometry3<f64>,
    bias: &Vector3<f64>,
    omega: &Vector3<f64>,
    dt: f64,
) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let theta = (omega - bias) * dt;
    let delta = xi.rotation.inverse() * xj.rotation;
    let e = exp_so3(&theta).inverse() * delta;
    let r = log_so3(&e);
    let jri = jr_inv_so3(&r);
    let delta_t = delta.inverse().to_rotation_matrix().into_inner();
    let e_t = e.inverse().to_rotation_matrix().into_inner();
    (r, -jri * delta_t, jri, jri * e_t * jr_so3(&theta) * dt)
}

/// Wall contact: `r = d(p) − distance`; returns `(r, ∂r/∂ρ)` (`∂r/∂φ = 0`).
pub fn wall(x: &Isometry3<f64>, pipe: &Pipe, distance: f64) -> (f64, Vector3<f64>) {
    let p = Point3::from(x.translation.vector);
    let c = pipe.closest(&p);
    let n = if c.distance > 0.0 {
        (p - c.point) / c.distance
    } else {
        Vector3::zeros()
    };
    (
        c.distance - distance,
        x.rotation.to_rotation_matrix().into_inner().transpose() * n,
    )
}

/// The walks `W_0(i) … W_{n−1}(i)` of sample `i` (`None` when one is missing).
fn walks_at(values: &Values, i: usize, n: usize) -> Option<Vec<Vector3<f64>>> {
    (0..n)
        .map(|section| values.walk(&WalkKey { section, sample: i }).copied())
        .collect()
}

fn pad3(v: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0)
}

/// A 3 × 3 block into the top-left corner of a 6 × 6 matrix.
fn pad33(m: &Matrix3<f64>) -> Matrix6<f64> {
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(m);
    out
}

impl Factor {
    /// Keys, in the order of the Jacobian blocks.
    pub fn keys(&self) -> Vec<Key> {
        match &self.kind {
            FactorKind::PriorPose { key, .. }
            | FactorKind::Rotation { key, .. }
            | FactorKind::Wall { key, .. } => vec![Key::Pose(*key)],
            FactorKind::BetweenPose { from, to, .. } => vec![Key::Pose(*from), Key::Pose(*to)],
            FactorKind::WalkCoupling {
                from, to, sections, ..
            } => {
                let mut k = vec![Key::Pose(*from), Key::Pose(*to)];
                for section in 0..sections.len() {
                    k.push(Key::Walk(WalkKey {
                        section,
                        sample: from.sample,
                    }));
                }
                k
            }
            FactorKind::PriorWalk { key } => vec![Key::Walk(*key)],
            FactorKind::WalkStep { from, to } => vec![Key::Walk(*from), Key::Walk(*to)],
            FactorKind::AhrsRotation { key, bias, .. } => vec![Key::Pose(*key), Key::Bias(*bias)],
            FactorKind::Gyro { from, to, bias, .. } => {
                vec![Key::Pose(*from), Key::Pose(*to), Key::Bias(*bias)]
            }
            FactorKind::PriorBias { key, .. } => vec![Key::Bias(*key)],
            FactorKind::BiasWalk { from, to } => vec![Key::Bias(*from), Key::Bias(*to)],
        }
    }

    /// Subtract `k` from the sample index of every key (fixed-lag
    /// re-indexing after the oldest samples are dropped; indices below `k`
    /// saturate at 0 and must not occur).
    pub(crate) fn shift_samples(&mut self, k: usize) {
        let p = |key: &mut PoseKey| key.sample = key.sample.saturating_sub(k);
        let q = |key: &mut BiasKey| key.sample = key.sample.saturating_sub(k);
        match &mut self.kind {
            FactorKind::PriorPose { key, .. }
            | FactorKind::Rotation { key, .. }
            | FactorKind::Wall { key, .. } => p(key),
            FactorKind::BetweenPose { from, to, .. } => {
                p(from);
                p(to)
            }
            FactorKind::AhrsRotation { key, bias, .. } => {
                p(key);
                q(bias)
            }
            FactorKind::WalkCoupling { from, to, .. } => {
                p(from);
                p(to)
            }
            FactorKind::PriorWalk { key } => key.sample = key.sample.saturating_sub(k),
            FactorKind::WalkStep { from, to } => {
                from.sample = from.sample.saturating_sub(k);
                to.sample = to.sample.saturating_sub(k);
            }
            FactorKind::Gyro { from, to, bias, .. } => {
                p(from);
                p(to);
                q(bias)
            }
            FactorKind::PriorBias { key, .. } => q(key),
            FactorKind::BiasWalk { from, to } => {
                q(from);
                q(to)
            }
        }
    }

    /// Unwhitened residual and Jacobian blocks (in [`Factor::keys`] order)
    /// at `values`; `None` when a key is missing (or a wall factor has no
    /// pipe).
    pub fn raw(
        &self,
        values: &Values,
        pipe: Option<&Pipe>,
    ) -> Option<(Vector6<f64>, JacobianBlocks)> {
        let mut jac = Jacobians::default();
        let r = self.raw_into(values, pipe, &mut jac)?;
        let pick = |i: usize| jac.keys[i].map(|k| (k, jac.blocks[i]));
        Some((r, std::array::from_fn(pick)))
    }

    /// [`Factor::raw`] writing the Jacobians into `jac` (no allocation, no
    /// large return values: the hot path of the linearisation).
    pub fn raw_into(
        &self,
        values: &Values,
        pipe: Option<&Pipe>,
        jac: &mut Jacobians,
    ) -> Option<Vector6<f64>> {
        let pose = |k: &PoseKey| values.pose(k);
        let mut set = |i: usize, k: Key, j: Matrix6<f64>| {
            jac.keys[i] = Some(k);
            jac.blocks[i] = j;
        };
        let r = match &self.kind {
            FactorKind::PriorPose { key, measured } => {
                let (r, j) = prior_pose(pose(key)?, measured);
                set(0, Key::Pose(*key), j);
                r
            }
            FactorKind::BetweenPose {
                from, to, measured, ..
            } => {
                let (r, ji, jj) = between_pose(pose(from)?, pose(to)?, measured);
                set(0, Key::Pose(*from), ji);
                set(1, Key::Pose(*to), jj);
                r
            }
            FactorKind::Rotation { key, measured } => {
                let (r, j) = rotation(pose(key)?, measured);
                set(0, Key::Pose(*key), pad33(&j));
                pad3(&r)
            }
            FactorKind::WalkCoupling {
                from,
                to,
                sections,
                tendons,
            } => {
                let w = walks_at(values, from.sample, sections.len())?;
                let (r, jb, jt, jw) = walk_coupling(pose(from)?, pose(to)?, sections, tendons, &w)?;
                set(0, Key::Pose(*from), jb);
                set(1, Key::Pose(*to), jt);
                for (section, j) in jw.iter().enumerate() {
                    let mut m = Matrix6::zeros();
                    m.fixed_view_mut::<6, 3>(0, 0).copy_from(j);
                    set(
                        2 + section,
                        Key::Walk(WalkKey {
                            section,
                            sample: from.sample,
                        }),
                        m,
                    );
                }
                r
            }
            FactorKind::PriorWalk { key } => {
                let r = *values.walk(key)?;
                set(0, Key::Walk(*key), pad33(&Matrix3::identity()));
                pad3(&r)
            }
            FactorKind::WalkStep { from, to } => {
                let r = values.walk(to)? - values.walk(from)?;
                set(0, Key::Walk(*from), pad33(&-Matrix3::identity()));
                set(1, Key::Walk(*to), pad33(&Matrix3::identity()));
                pad3(&r)
            }
            FactorKind::AhrsRotation {
                key,
                bias,
                measured,
            } => {
                let (r, jp, jb) = ahrs_rotation(pose(key)?, values.bias(bias)?, measured);
                set(0, Key::Pose(*key), pad33(&jp));
                set(1, Key::Bias(*bias), pad33(&jb));
                pad3(&r)
            }
            FactorKind::Gyro {
                from,
                to,
                bias,
                omega,
                dt,
            } => {
                let (r, ji, jj, jb) = gyro(pose(from)?, pose(to)?, values.bias(bias)?, omega, *dt);
                set(0, Key::Pose(*from), pad33(&ji));
                set(1, Key::Pose(*to), pad33(&jj));
                set(2, Key::Bias(*bias), pad33(&jb));
                pad3(&r)
            }
            FactorKind::PriorBias { key, measured } => {
                let r = values.bias(key)? - measured;
                set(0, Key::Bias(*key), pad33(&Matrix3::identity()));
                pad3(&r)
            }
            FactorKind::BiasWalk { from, to } => {
                let r = values.bias(to)? - values.bias(from)?;
                set(0, Key::Bias(*from), pad33(&-Matrix3::identity()));
                set(1, Key::Bias(*to), pad33(&Matrix3::identity()));
                pad3(&r)
            }
            FactorKind::Wall { key, distance } => {
                let (r, j) = wall(pose(key)?, pipe?, *distance);
                let mut jm = Matrix6::zeros();
                for c in 0..3 {
                    jm[(0, 3 + c)] = j[c];
                }
                set(0, Key::Pose(*key), jm);
                Vector6::new(r, 0.0, 0.0, 0.0, 0.0, 0.0)
            }
        };
        let n = match &self.kind {
            FactorKind::WalkCoupling { sections, .. } => 2 + sections.len(),
            FactorKind::WalkStep { .. } => 2,
            FactorKind::Gyro { .. } => 3,
            FactorKind::BetweenPose { .. }
            | FactorKind::BiasWalk { .. }
            | FactorKind::AhrsRotation { .. } => 2,
            _ => 1,
        };
        for k in jac.keys.iter_mut().skip(n) {
            *k = None;
        }
        Some(r)
    }

    /// The unwhitened residual alone (no Jacobians; what the cost needs).
    pub fn residual(&self, values: &Values, pipe: Option<&Pipe>) -> Option<Vector6<f64>> {
        let pose = |k: &PoseKey| values.pose(k);
        Some(match &self.kind {
            FactorKind::PriorPose { key, measured } => se3::log(&(measured.inverse() * pose(key)?)),
            FactorKind::BetweenPose {
                from, to, measured, ..
            } => se3::log(&(measured.inverse() * (pose(from)?.inverse() * pose(to)?))),
            FactorKind::Rotation { key, measured } => {
                pad3(&log_so3(&(measured.inverse() * pose(key)?.rotation)))
            }
            FactorKind::WalkCoupling {
                from,
                to,
                sections,
                tendons,
            } => {
                let w = walks_at(values, from.sample, sections.len())?;
                walk_coupling(pose(from)?, pose(to)?, sections, tendons, &w)?.0
            }
            FactorKind::PriorWalk { key } => pad3(values.walk(key)?),
            FactorKind::WalkStep { from, to } => pad3(&(values.walk(to)? - values.walk(from)?)),
            FactorKind::AhrsRotation {
                key,
                bias,
                measured,
            } => pad3(&log_so3(
                &(exp_so3(values.bias(bias)?) * pose(key)?.rotation * measured.inverse()),
            )),
            FactorKind::Gyro {
                from,
                to,
                bias,
                omega,
                dt,
            } => {
                let theta = (omega - values.bias(bias)?) * *dt;
                let delta = pose(from)?.rotation.inverse() * pose(to)?.rotation;
                pad3(&log_so3(&(exp_so3(&theta).inverse() * delta)))
            }
            FactorKind::PriorBias { key, measured } => pad3(&(values.bias(key)? - measured)),
            FactorKind::BiasWalk { from, to } => pad3(&(values.bias(to)? - values.bias(from)?)),
            FactorKind::Wall { key, distance } => {
                let p = Point3::from(pose(key)?.translation.vector);
                Vector6::new(
                    pipe?.closest(&p).distance - distance,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                )
            }
        })
    }

    /// Whitened, robust-weighted linearisation (see [`Linearized`]).
    pub fn linearize(&self, values: &Values, pipe: Option<&Pipe>) -> Option<Linearized> {
        let mut jac = Jacobians::default();
        let (r, loss) = self.linearize_into(values, pipe, &mut jac)?;
        let pick = |i: usize| jac.keys[i].map(|k| (k, jac.blocks[i]));
        Some(Linearized {
            dim: self.noise.dim(),
            r,
            blocks: std::array::from_fn(pick),
            loss,
        })
    }

    /// [`Factor::linearize`] in place: `jac` receives `√w L⁻¹ J`; returns
    /// `(√w L⁻¹ r, ρ)`.
    pub fn linearize_into(
        &self,
        values: &Values,
        pipe: Option<&Pipe>,
        jac: &mut Jacobians,
    ) -> Option<(Vector6<f64>, f64)> {
        let r = self.raw_into(values, pipe, jac)?;
        let rw = self.noise.whiten(&r);
        let e = rw.norm();
        let loss = self.robust.loss(e);
        let s = self.robust.weight(e).sqrt();
        for (k, j) in jac.keys.iter().zip(jac.blocks.iter_mut()) {
            if k.is_some() {
                *j = self.noise.whiten_jacobian(j) * s;
            }
        }
        Some((rw * s, loss))
    }

    /// `ρ(‖L⁻¹ r‖)` at `values`.
    pub fn loss(&self, values: &Values, pipe: Option<&Pipe>) -> Option<f64> {
        let r = self.residual(values, pipe)?;
        Some(self.robust.loss(self.noise.whiten(&r).norm()))
    }

    /// The whitened residual `L⁻¹ r` (no robust weight), `dim` entries.
    pub fn whitened(&self, values: &Values, pipe: Option<&Pipe>) -> Option<Vec<f64>> {
        let r = self.residual(values, pipe)?;
        Some(self.noise.whiten(&r).as_slice()[..self.noise.dim()].to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::lie::retract;
    use crate::locomotion::gait::End;

    fn pose(a: [f64; 6]) -> Isometry3<f64> {
        Isometry3::new(
            Vector3::new(a[3], a[4], a[5]),
            Vector3::new(a[0], a[1], a[2]),
        )
    }

    const H: f64 = 1e-6;

    fn e6(c: usize) -> Vector6<f64> {
        let mut e = Vector6::zeros();
        e[c] = H;
        e
    }

    /// Central differences of `f` under right perturbations `x ⊕ ξ`.
    fn num_pose<const R: usize>(
        x: &Isometry3<f64>,
        f: impl Fn(&Isometry3<f64>) -> nalgebra::SVector<f64, R>,
    ) -> nalgebra::SMatrix<f64, R, 6> {
        let mut j = nalgebra::SMatrix::<f64, R, 6>::zeros();
        for c in 0..6 {
            let d = (f(&retract(x, &e6(c))) - f(&retract(x, &(-e6(c))))) / (2.0 * H);
            j.set_column(c, &d);
        }
        j
    }

    fn num_vec(b: &Vector3<f64>, f: impl Fn(&Vector3<f64>) -> Vector3<f64>) -> Matrix3<f64> {
        let mut j = Matrix3::zeros();
        for c in 0..3 {
            let mut e = Vector3::zeros();
            e[c] = H;
            j.set_column(c, &((f(&(b + e)) - f(&(b - e))) / (2.0 * H)));
        }
        j
    }

    fn poses() -> Vec<(Isometry3<f64>, Isometry3<f64>, Isometry3<f64>)> {
        vec![
            (
                pose([0.3, -0.2, 1.1, 0.5, -1.0, 2.0]),
                pose([-0.7, 0.4, 0.2, 0.1, 0.3, -0.6]),
                pose([0.1, 0.9, -0.3, 0.2, 0.2, 0.1]),
            ),
            // nearly consistent (small residual, the usual case)
            {
                let a = pose([0.2, 0.1, -0.4, 0.01, 0.02, 0.1]);
                let z = pose([0.05, -0.1, 0.02, 0.003, -0.002, 0.06]);
                (a, a * z * pose([1e-5, -2e-5, 1e-5, 1e-6, 0.0, -2e-6]), z)
            },
            // exactly consistent (zero residual)
            {
                let a = pose([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
                let z = pose([0.3, 0.0, 0.0, 0.0, 0.0, 0.05]);
                (a, a * z, z)
            },
        ]
    }

    #[test]
    fn prior_pose_jacobian() {
        for (x, _, z) in poses() {
            let (_, j) = prior_pose(&x, &z);
            let n = num_pose(&x, |x| prior_pose(x, &z).0);
            assert!((j - n).amax() < 1e-8, "{}", (j - n).amax());
        }
    }

    #[test]
    fn between_pose_jacobians() {
        for (xi, xj, z) in poses() {
            let (_, ji, jj) = between_pose(&xi, &xj, &z);
            let ni = num_pose(&xi, |x| between_pose(x, &xj, &z).0);
            let nj = num_pose(&xj, |x| between_pose(&xi, x, &z).0);
            assert!((ji - ni).amax() < 1e-8, "{}", (ji - ni).amax());
            assert!((jj - nj).amax() < 1e-8, "{}", (jj - nj).amax());
        }
    }

    #[test]
    fn between_matches_gtsam_definition() {
        // Independent: log of meas⁻¹·(Xi⁻¹ Xj) via the matrix exponential test of se3.
        let (xi, xj, z) = poses().remove(0);
        let (r, _, _) = between_pose(&xi, &xj, &z);
        let back = se3::exp(&r);
        let want = z.inverse() * xi.inverse() * xj;
        assert!((back.to_homogeneous() - want.to_homogeneous()).amax() < 1e-12);
    }

    #[test]
    fn rotation_jacobian() {
        for (x, _, z) in poses() {
            let q = z.rotation;
            let (_, j) = rotation(&x, &q);
            let n = num_pose(&x, |x| rotation(x, &q).0);
            assert!((n.fixed_view::<3, 3>(0, 0) - j).amax() < 1e-8);
            assert!(n.fixed_view::<3, 3>(0, 3).amax() < 1e-9);
        }
    }

    #[test]
    fn gyro_jacobians() {
        let omega = Vector3::new(0.4, -1.2, 0.7);
        let dt = 0.05;
        for (xi, xj, _) in poses() {
            for bias in [Vector3::new(0.01, 0.02, -0.03), Vector3::zeros()] {
                let (_, ji, jj, jb) = gyro(&xi, &xj, &bias, &omega, dt);
                let ni = num_pose(&xi, |x| gyro(x, &xj, &bias, &omega, dt).0);
                let nj = num_pose(&xj, |x| gyro(&xi, x, &bias, &omega, dt).0);
                let nb = num_vec(&bias, |b| gyro(&xi, &xj, b, &omega, dt).0);
                assert!((ni.fixed_view::<3, 3>(0, 0) - ji).amax() < 1e-8);
                assert!((nj.fixed_view::<3, 3>(0, 0) - jj).amax() < 1e-8);
                assert!(ni.fixed_view::<3, 3>(0, 3).amax() < 1e-9);
                assert!(nj.fixed_view::<3, 3>(0, 3).amax() < 1e-9);
                assert!((nb - jb).amax() < 1e-8, "{}", (nb - jb).amax());
            }
        }
    }

    #[test]
    fn walk_coupling_jacobians() {
        let m = crate::RobotModel::load(std::path::Path::new("models/kresling-3.toml")).unwrap();
        let u = [
            [0.05, 0.06, 0.045],
            [0.045, 0.046, 0.044],
            [0.04, 0.05, 0.06],
        ];
        let w0 = [
            Vector3::new(1e-4, -2e-4, 5e-5),
            Vector3::new(0.0, 3e-4, -1e-4),
            Vector3::new(-2e-4, 0.0, 1e-4),
        ];
        for (b, t, _) in poses() {
            let (_, jb, jt, jw) = walk_coupling(&b, &t, &m.sections, &u, &w0).unwrap();
            let f = |b: &Isometry3<f64>, t: &Isometry3<f64>, w: &[Vector3<f64>]| {
                walk_coupling(b, t, &m.sections, &u, w).unwrap().0
            };
            let nb = num_pose(&b, |x| f(x, &t, &w0));
            let nt = num_pose(&t, |x| f(&b, x, &w0));
            assert!((nb - jb).amax() < 1e-7, "{}", (nb - jb).amax());
            assert!((nt - jt).amax() < 1e-7, "{}", (nt - jt).amax());
            for (k, j) in jw.iter().enumerate() {
                for c in 0..3 {
                    let mut wp = w0;
                    let mut wm = w0;
                    wp[k][c] += H;
                    wm[k][c] -= H;
                    let d = (f(&b, &t, &wp) - f(&b, &t, &wm)) / (2.0 * H);
                    let err = (d - j.column(c)).amax();
                    assert!(
                        err < 1e-6 * (1.0 + d.amax()),
                        "section {k} tendon {c}: {err}"
                    );
                }
            }
        }
    }

    #[test]
    fn ahrs_rotation_jacobians() {
        for (x, _, z) in poses() {
            for bias in [Vector3::new(0.01, 0.02, -0.03), Vector3::zeros()] {
                let (_, jp, jb) = ahrs_rotation(&x, &bias, &z.rotation);
                let np = num_pose(&x, |x| ahrs_rotation(x, &bias, &z.rotation).0);
                let nb = num_vec(&bias, |b| ahrs_rotation(&x, b, &z.rotation).0);
                assert!((np.fixed_view::<3, 3>(0, 0) - jp).amax() < 1e-8);
                assert!(np.fixed_view::<3, 3>(0, 3).amax() < 1e-9);
                assert!((nb - jb).amax() < 1e-8, "{}", (nb - jb).amax());
            }
        }
    }

    #[test]
    fn ahrs_residual_is_minus_the_noise_at_the_true_bias() {
        // R̃ = Exp(b + n) R: at the true pose and bias the residual is −n,
        // up to the BCH term ½ b × n (~1e-6 here)
        let x = pose([0.2, -0.1, 0.3, 0.0, 0.0, 0.0]);
        let b = Vector3::new(0.002, -0.001, 0.004);
        let n = Vector3::new(1e-4, 2e-4, -3e-4);
        let z = exp_so3(&(b + n)) * x.rotation;
        let (r, _, _) = ahrs_rotation(&x, &b, &z);
        assert!((r + n).amax() < 2e-6, "{r:?}");
        assert!(
            (r + n).amax() > 1e-9,
            "the BCH term is there: not a tautology"
        );
    }

    #[test]
    fn gyro_residual_is_zero_for_consistent_rates() {
        let xi = pose([0.2, -0.1, 0.3, 0.0, 0.0, 0.0]);
        let omega = Vector3::new(0.5, 0.1, -0.2);
        let bias = Vector3::new(0.01, -0.02, 0.005);
        let dt = 0.02;
        let xj = Isometry3::from_parts(
            xi.translation,
            xi.rotation * exp_so3(&((omega - bias) * dt)),
        );
        assert!(gyro(&xi, &xj, &bias, &omega, dt).0.amax() < 1e-15);
    }

    fn pipes() -> Vec<Pipe> {
        vec![
            Pipe::straight(
                0.05,
                Point3::new(0.01, -0.02, 0.0),
                Vector3::new(0.1, 0.0, 1.0),
                2.0,
            )
            .unwrap(),
            Pipe::elbow(
                0.05,
                Point3::origin(),
                Vector3::z(),
                Vector3::x(),
                crate::geometry::pipe::ElbowSpec {
                    run_in: 0.3,
                    bend_radius: 0.2,
                    angle: std::f64::consts::FRAC_PI_2,
                    run_out: 0.3,
                },
            )
            .unwrap(),
        ]
    }

    #[test]
    fn wall_jacobian() {
        for pipe in pipes() {
            for x in [
                pose([0.3, -0.2, 1.1, 0.02, -0.01, 0.1]),
                pose([-0.5, 0.1, 0.2, 0.1, 0.03, 0.45]),
            ] {
                let (_, j) = wall(&x, &pipe, 0.03);
                let n = num_pose(&x, |x| {
                    nalgebra::SVector::<f64, 1>::new(wall(x, &pipe, 0.03).0)
                });
                assert!(n.fixed_view::<1, 3>(0, 0).amax() < 1e-9);
                for c in 0..3 {
                    assert!((n[(0, 3 + c)] - j[c]).abs() < 1e-8, "{n:?} {j:?}");
                }
            }
        }
    }

    #[test]
    fn residual_alone_equals_the_linearised_residual() {
        let (xi, xj, z) = poses().remove(0);
        let mut st = super::super::variables::SampleState::new(xi, xj);
        st.bias_bottom = Vector3::new(0.01, -0.02, 0.03);
        let v = Values {
            layout: super::super::variables::Layout {
                bias: true,
                walk: 0,
            },
            samples: vec![st, super::super::variables::SampleState::new(xj, xi)],
        };
        let pipe = pipes().remove(1);
        let kinds = vec![
            FactorKind::PriorPose {
                key: PoseKey::new(End::Top, 1),
                measured: z,
            },
            FactorKind::BetweenPose {
                role: BetweenRole::Anchor,
                from: PoseKey::new(End::Bottom, 0),
                to: PoseKey::new(End::Bottom, 1),
                measured: z,
            },
            FactorKind::Rotation {
                key: PoseKey::new(End::Bottom, 0),
                measured: z.rotation,
            },
            FactorKind::Gyro {
                from: PoseKey::new(End::Bottom, 0),
                to: PoseKey::new(End::Bottom, 1),
                bias: BiasKey {
                    disk: End::Bottom,
                    sample: 0,
                },
                omega: Vector3::new(0.3, 0.1, -0.2),
                dt: 0.1,
            },
            FactorKind::PriorBias {
                key: BiasKey {
                    disk: End::Bottom,
                    sample: 0,
                },
                measured: Vector3::new(0.1, 0.0, 0.0),
            },
            FactorKind::BiasWalk {
                from: BiasKey {
                    disk: End::Bottom,
                    sample: 0,
                },
                to: BiasKey {
                    disk: End::Top,
                    sample: 1,
                },
            },
            FactorKind::Wall {
                key: PoseKey::new(End::Top, 0),
                distance: 0.02,
            },
        ];
        for kind in kinds {
            let m = residual_dim(&kind);
            let f = Factor {
                kind,
                noise: Gaussian::isotropic(m, 0.1).unwrap(),
                robust: Robust::None,
            };
            let a = f.residual(&v, Some(&pipe)).unwrap();
            let b = f.raw(&v, Some(&pipe)).unwrap().0;
            assert!((a - b).amax() < 1e-15, "{:?}", f.kind);
            assert!(a.amax() > 0.0);
        }
    }

    /// Every factor kind through the [`Factor`] interface: each Jacobian
    /// block against central differences of the residual under the
    /// variable's own perturbation (pose: `x ⊕ ξ`; bias: `b + δ`).
    #[test]
    fn every_factor_kind_jacobian_through_the_factor_interface() {
        use super::super::variables::{Layout, SampleState};
        let (xi, xj, z) = poses().remove(0);
        let layout = Layout {
            bias: true,
            walk: 0,
        };
        let mut s0 = SampleState::new(xi, xj);
        s0.bias_bottom = Vector3::new(0.01, -0.02, 0.03);
        s0.bias_top = Vector3::new(-0.03, 0.01, 0.02);
        let mut s1 = SampleState::new(xj * z, xi * z.inverse());
        s1.bias_bottom = Vector3::new(0.02, 0.0, -0.01);
        s1.bias_top = Vector3::new(0.0, 0.04, 0.01);
        let v = Values {
            layout,
            samples: vec![s0, s1],
        };
        let pipe = pipes().remove(1);
        let bb = |i| BiasKey {
            disk: End::Bottom,
            sample: i,
        };
        let kinds = vec![
            FactorKind::PriorPose {
                key: PoseKey::new(End::Bottom, 0),
                measured: z,
            },
            FactorKind::BetweenPose {
                role: BetweenRole::Coupling,
                from: PoseKey::new(End::Bottom, 1),
                to: PoseKey::new(End::Top, 1),
                measured: z,
            },
            FactorKind::BetweenPose {
                role: BetweenRole::Anchor,
                from: PoseKey::new(End::Top, 0),
                to: PoseKey::new(End::Top, 1),
                measured: Isometry3::identity(),
            },
            FactorKind::Rotation {
                key: PoseKey::new(End::Top, 1),
                measured: z.rotation,
            },
            FactorKind::Gyro {
                from: PoseKey::new(End::Bottom, 0),
                to: PoseKey::new(End::Bottom, 1),
                bias: bb(0),
                omega: Vector3::new(0.3, 0.1, -0.2),
                dt: 0.1,
            },
            FactorKind::PriorBias {
                key: bb(1),
                measured: Vector3::new(0.1, 0.0, 0.0),
            },
            FactorKind::BiasWalk {
                from: bb(0),
                to: bb(1),
            },
            FactorKind::Wall {
                key: PoseKey::new(End::Top, 0),
                distance: 0.02,
            },
        ];
        for kind in kinds {
            let m = residual_dim(&kind);
            let f = Factor {
                kind,
                noise: Gaussian::isotropic(m, 0.1).unwrap(),
                robust: Robust::None,
            };
            let (_, blocks) = f.raw(&v, Some(&pipe)).unwrap();
            assert_eq!(blocks.iter().flatten().count(), f.keys().len());
            for ((key, j), k2) in blocks.iter().flatten().zip(f.keys()) {
                assert_eq!(*key, k2);
                let o = layout.offset(key).unwrap();
                for c in 0..key.dim() {
                    let at = |h: f64| {
                        let mut delta = vec![0.0; 18];
                        delta[o + c] = h;
                        let mut w = v.clone();
                        let i = key.sample();
                        w.samples[i] = w.samples[i].retract(layout, &delta);
                        f.residual(&w, Some(&pipe)).unwrap()
                    };
                    let num = (at(H) - at(-H)) / (2.0 * H);
                    let err = (num - j.column(c)).amax();
                    assert!(err < 1e-8, "{:?} key {key} column {c}: {err}", f.kind);
                }
                for c in key.dim()..6 {
                    assert_eq!(j.column(c).amax(), 0.0);
                }
            }
        }
    }

    #[test]
    fn linearize_whitens_weights_and_keeps_keys() {
        let (xi, xj, z) = poses().remove(0);
        let mut v = Values {
            layout: super::super::variables::Layout {
                bias: false,
                walk: 0,
            },
            samples: vec![super::super::variables::SampleState::new(xi, xj)],
        };
        v.samples[0].top = xj;
        let f = Factor {
            kind: FactorKind::BetweenPose {
                role: BetweenRole::Coupling,
                from: PoseKey::new(End::Bottom, 0),
                to: PoseKey::new(End::Top, 0),
                measured: z,
            },
            noise: Gaussian::isotropic(6, 0.5).unwrap(),
            robust: Robust::Huber(1.0),
        };
        let lin = f.linearize(&v, None).unwrap();
        let (r, ji, jj) = between_pose(&xi, &xj, &z);
        let e = (r / 0.5).norm();
        assert!(e > 1.0, "the test needs the Huber branch");
        let s = (1.0 / e).sqrt();
        assert!((lin.r - r / 0.5 * s).amax() < 1e-12);
        assert!((lin.blocks[0].unwrap().1 - ji / 0.5 * s).amax() < 1e-12);
        assert!((lin.blocks[1].unwrap().1 - jj / 0.5 * s).amax() < 1e-12);
        assert!((lin.loss - (e - 0.5)).abs() < 1e-12);
        assert_eq!(
            f.keys(),
            vec![
                Key::Pose(PoseKey::new(End::Bottom, 0)),
                Key::Pose(PoseKey::new(End::Top, 0))
            ]
        );
    }
}
