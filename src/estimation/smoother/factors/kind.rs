//! What a factor is: its kind (keys and measurement, [`FactorKind`]), its
//! noise and robust kernel ([`Factor`]), its residual dimension and its
//! keys.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::config::model::SectionModel;
use crate::estimation::smoother::noise::Gaussian;
use crate::estimation::smoother::robust::Robust;
use crate::estimation::smoother::variables::{BiasKey, CalibKey, Key, PoseKey, WalkKey};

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
    /// `Log(FK_c(u + w)⁻¹ B⁻¹ T)`: the PCC coupling of the sections with
    /// the calibration variables `C_k(i)` applied, and the tendon walks
    /// `W_k(i)` added to the commanded lengths when `walk`
    /// ([`super::calib`]).
    CalibratedCoupling {
        /// `B(i)`.
        from: PoseKey,
        /// `T(i)`.
        to: PoseKey,
        /// The nominal sections (the calibration applies to them).
        sections: std::sync::Arc<Vec<SectionModel>>,
        /// Commanded lengths `u_i`, one triple per section (m).
        tendons: Vec<[f64; 3]>,
        /// The graph has walk variables (keys `W_k(i)` after the poses).
        walk: bool,
    },
    /// `c` (a calibration's prior, measured 0: the nominal model).
    PriorCalib {
        /// The calibration.
        key: CalibKey,
    },
    /// `c_to − c_from`.
    CalibStep {
        /// `C_k(i−1)`.
        from: CalibKey,
        /// `C_k(i)`.
        to: CalibKey,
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
    /// `d(X·o) − distance`.
    Wall {
        /// The pose of the disk the contact point is fixed to.
        key: PoseKey,
        /// The contact point `o` in that disk's frame (m; 0: its centre).
        offset: nalgebra::Vector3<f64>,
        /// Wanted distance of the point from the centreline (m): the pipe
        /// radius less the touching body's radius.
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

/// Residual dimension of a factor kind.
pub fn residual_dim(kind: &FactorKind) -> usize {
    match kind {
        FactorKind::PriorPose { .. }
        | FactorKind::BetweenPose { .. }
        | FactorKind::WalkCoupling { .. }
        | FactorKind::CalibratedCoupling { .. } => 6,
        FactorKind::PriorWalk { .. }
        | FactorKind::WalkStep { .. }
        | FactorKind::PriorCalib { .. }
        | FactorKind::CalibStep { .. } => 3,
        FactorKind::Rotation { .. }
        | FactorKind::AhrsRotation { .. }
        | FactorKind::Gyro { .. }
        | FactorKind::PriorBias { .. }
        | FactorKind::BiasWalk { .. } => 3,
        FactorKind::Wall { .. } => 1,
    }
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
            FactorKind::CalibratedCoupling {
                from,
                to,
                sections,
                walk,
                ..
            } => {
                let mut k = vec![Key::Pose(*from), Key::Pose(*to)];
                let sample = from.sample;
                if *walk {
                    k.extend(
                        (0..sections.len()).map(|section| Key::Walk(WalkKey { section, sample })),
                    );
                }
                k.extend(
                    (0..sections.len()).map(|section| Key::Calib(CalibKey { section, sample })),
                );
                k
            }
            FactorKind::PriorWalk { key } => vec![Key::Walk(*key)],
            FactorKind::WalkStep { from, to } => vec![Key::Walk(*from), Key::Walk(*to)],
            FactorKind::PriorCalib { key } => vec![Key::Calib(*key)],
            FactorKind::CalibStep { from, to } => vec![Key::Calib(*from), Key::Calib(*to)],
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
        self.map_samples(|s| s.saturating_sub(k));
    }

    /// Add `k` to the sample index of every key (the inverse of
    /// [`Factor::shift_samples`]).
    pub(crate) fn unshift_samples(&mut self, k: usize) {
        self.map_samples(|s| s + k);
    }

    fn map_samples(&mut self, f: impl Fn(usize) -> usize) {
        let p = |key: &mut PoseKey| key.sample = f(key.sample);
        let q = |key: &mut BiasKey| key.sample = f(key.sample);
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
            FactorKind::WalkCoupling { from, to, .. }
            | FactorKind::CalibratedCoupling { from, to, .. } => {
                p(from);
                p(to)
            }
            FactorKind::PriorCalib { key } => key.sample = f(key.sample),
            FactorKind::CalibStep { from, to } => {
                from.sample = f(from.sample);
                to.sample = f(to.sample);
            }
            FactorKind::PriorWalk { key } => key.sample = f(key.sample),
            FactorKind::WalkStep { from, to } => {
                from.sample = f(from.sample);
                to.sample = f(to.sample);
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

    /// Number of keys ([`Factor::keys`]'s length, without allocating).
    pub(super) fn key_count(&self) -> usize {
        match &self.kind {
            FactorKind::WalkCoupling { sections, .. } => 2 + sections.len(),
            FactorKind::CalibratedCoupling { sections, walk, .. } => {
                2 + sections.len() * if *walk { 2 } else { 1 }
            }
            FactorKind::WalkStep { .. } | FactorKind::CalibStep { .. } => 2,
            FactorKind::Gyro { .. } => 3,
            FactorKind::BetweenPose { .. }
            | FactorKind::BiasWalk { .. }
            | FactorKind::AhrsRotation { .. } => 2,
            _ => 1,
        }
    }
}
