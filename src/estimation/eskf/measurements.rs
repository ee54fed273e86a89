//! The measurements, each of a rotation ([`Measurement`]: innovation,
//! `H` as 3 × 3 column blocks, noise), and the updates with them.
//!
//! * Each IMU's AHRS orientation `Log(R̃_d R̂_dᵀ) = b_d + R̂_d δφ_d + n`
//!   (world frame, absolute: both disks; [`Eskf::ahrs_measurement`]).
//! * With a gyro, the PCC model as a measurement of the rotation,
//!   `0 = Log(R(g(u + w; θ))ᵀ R_X) − J n` ([`Eskf::model_measurement`]),
//!   and the anchored IMU's gyro reads its bias (`ω̃ = β + n`, the disk
//!   is still; [`Eskf::update_zupt`]).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::{Eskf, FLOOR};
use crate::geometry::lie;
use crate::kinematics::Tendons;

/// A 3 × 3 column block of a measurement Jacobian: first column, block.
pub type Block = (usize, Matrix3<f64>);

/// A linearized measurement of a rotation (every measurement of this
/// filter is 3-dimensional): innovation `ν = z − h(x̂)`, `H` (3 × 3 column
/// blocks, `ν ≈ H δx + noise`) and the noise covariance `R`.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Innovation.
    pub nu: Vector3<f64>,
    /// Jacobian blocks.
    pub h: Vec<Block>,
    /// Noise covariance.
    pub r: Matrix3<f64>,
}

impl Measurement {
    pub(super) fn empty() -> Self {
        Self {
            nu: Vector3::zeros(),
            h: Vec::new(),
            r: Matrix3::zeros(),
        }
    }
}

impl Eskf<'_> {
    /// The PCC model as a measurement of `X`'s rotation at the commanded
    /// lengths `u` (when a gyro carries the rotation; otherwise `X` is the
    /// model's and this adds nothing): `ν = −Log(R_gᵀ R_X)`,
    /// `H = [D_b on δX, D_a J on δw, D_a J_θ on δθ]` (rotation rows of
    /// [`lie::local_jacobians`]), `R = D_a J σ_n² Jᵀ D_aᵀ`.
    pub fn model_measurement(&mut self, u: &[Tendons]) -> Measurement {
        let mut m = Measurement::empty();
        self.model_measurement_into(u, &mut m);
        m
    }

    fn model_measurement_into(&mut self, u: &[Tendons], m: &mut Measurement) {
        let with_p = self.layout.calib.is_some();
        let g = self.model(u, with_p);
        let (da, db) = lie::local_jacobians(&g, &self.x);
        let res = lie::local(&g, &self.x);
        m.nu = -res.fixed_rows::<3>(0);
        m.h.clear();
        m.h.push((6, db.fixed_view::<3, 3>(0, 0).into_owned()));
        m.h.push((9, db.fixed_view::<3, 3>(0, 3).into_owned()));
        let dr = da.fixed_rows::<3>(0);
        let mut r = Matrix3::zeros();
        for k in 0..self.walk.len() {
            let b = dr * self.jt.fixed_columns::<3>(3 * k);
            r += b * b.transpose();
            if let Some(w) = self.layout.walk {
                m.h.push((w + 3 * k, b));
            }
        }
        if let Some(c) = self.layout.calib {
            for k in 0..self.calib.len() {
                m.h.push((c + 3 * k, dr * self.jp.fixed_columns::<3>(3 * k)));
            }
        }
        m.r = r * self.asm.noise.powi(2) + Matrix3::identity() * FLOOR;
    }

    /// The PCC model as a measurement (see [`Self::model_measurement`]);
    /// skipped unless the gyro carried `X` in the last prediction.
    pub fn update_model(&mut self, u: &[Tendons]) -> bool {
        if !self.last_gyro {
            return false;
        }
        self.update_with(|f, m| {
            f.model_measurement_into(u, m);
            true
        })
    }

    /// World orientation estimate of disk `d` (0 bottom, 1 top).
    fn disk_rotation(&self, d: usize) -> UnitQuaternion<f64> {
        if d == self.free_disk() {
            self.anchor.rotation * self.x.rotation
        } else {
            self.anchor.rotation
        }
    }

    /// An AHRS orientation `q` of disk `d` (disk frame, world):
    /// `ν = Log(q R̂_dᵀ) − b_d`, `H = [J R̂_A on δφ_A, J R̂_d on δφ_X (free disk),
    /// I on δb_d]` with `J = J_r⁻¹(Log(q R̂_dᵀ))`.
    pub fn ahrs_measurement(&self, d: usize, q: &UnitQuaternion<f64>) -> Option<Measurement> {
        let mut m = Measurement::empty();
        self.ahrs_measurement_into(d, q, &mut m).then_some(m)
    }

    fn ahrs_measurement_into(
        &self,
        d: usize,
        q: &UnitQuaternion<f64>,
        m: &mut Measurement,
    ) -> bool {
        let (Some(b), Some(s)) = (self.layout.ahrs, &self.imu) else {
            return false;
        };
        let noise = s.model.ahrs.noise;
        let rd = self.disk_rotation(d);
        let r0 = lie::log_so3(&(q * rd.inverse()));
        m.nu = r0 - self.ahrs_bias[d];
        let ji = lie::jr_inv_so3(&r0);
        m.h.clear();
        m.h.push((
            0,
            ji * self.anchor.rotation.to_rotation_matrix().into_inner(),
        ));
        m.h.push((b + 3 * d, Matrix3::identity()));
        if d == self.free_disk() {
            m.h.push((6, ji * rd.to_rotation_matrix().into_inner()));
        }
        m.r = Matrix3::from_diagonal(&Vector3::from(noise.map(|x| x * x + FLOOR)));
        true
    }

    /// An AHRS orientation of disk `d` (see [`Self::ahrs_measurement`]).
    pub fn update_ahrs(&mut self, d: usize, q: &UnitQuaternion<f64>) -> bool {
        self.update_with(|f, m| f.ahrs_measurement_into(d, q, m))
    }

    /// The anchored IMU's gyro reads its bias: `ω̃ = β + n`.
    pub fn update_zupt(&mut self, w: &Vector3<f64>) -> bool {
        let (Some(b), Some(s)) = (self.layout.gyro, &self.imu) else {
            return false;
        };
        let d = 1 - self.free_disk();
        let sg = s.model.gyro.noise_density.powi(2) / self.asm.dt + FLOOR;
        self.update_with(|f, m| {
            m.nu = w - f.gyro_bias[d];
            m.h.clear();
            m.h.push((b + 3 * d, Matrix3::identity()));
            m.r = Matrix3::identity() * sg;
            true
        })
    }
}
