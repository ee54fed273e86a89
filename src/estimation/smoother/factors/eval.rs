//! Evaluating a factor at some values: the unwhitened residual and its
//! Jacobian blocks ([`Factor::raw_into`], one step per factor family), the
//! residual alone (the cost), and the whitened, robust-weighted
//! linearisation the solver assembles ([`Factor::linearize_into`]).

use nalgebra::{Point3, Vector6};

use super::calib::{calibrated_coupling_at, calibrated_coupling_into};
use super::gyro::gyro_into;
use super::imu::{ahrs_rotation_into, rotation_into};
use super::jacobians::{JacobianBlocks, Jacobians, Linearized, pad3};
use super::kind::{Factor, FactorKind};
use super::pose::{between_pose_into, prior_pose_into};
use super::vector::{
    bias_walk_into, calib_step_into, prior_bias_into, prior_calib_into, prior_walk_into,
    walk_step_into,
};
use super::walk::{walk_coupling, walk_coupling_into, walks_at};
use super::wall::wall_into;
use crate::estimation::smoother::se3;
use crate::estimation::smoother::variables::{PoseKey, Values};
use crate::geometry::lie::{exp_so3, log_so3};
use crate::geometry::pipe::Pipe;

impl Factor {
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
        let r = match &self.kind {
            FactorKind::PriorPose { key, measured } => prior_pose_into(values, key, measured, jac)?,
            FactorKind::BetweenPose {
                from, to, measured, ..
            } => between_pose_into(values, from, to, measured, jac)?,
            FactorKind::Rotation { key, measured } => rotation_into(values, key, measured, jac)?,
            FactorKind::WalkCoupling {
                from,
                to,
                sections,
                tendons,
            } => walk_coupling_into(values, from, to, sections, tendons, jac)?,
            FactorKind::CalibratedCoupling {
                from,
                to,
                sections,
                tendons,
                walk,
            } => calibrated_coupling_into(values, from, to, sections, tendons, *walk, jac)?,
            FactorKind::PriorCalib { key } => prior_calib_into(values, key, jac)?,
            FactorKind::CalibStep { from, to } => calib_step_into(values, from, to, jac)?,
            FactorKind::PriorWalk { key } => prior_walk_into(values, key, jac)?,
            FactorKind::WalkStep { from, to } => walk_step_into(values, from, to, jac)?,
            FactorKind::AhrsRotation {
                key,
                bias,
                measured,
            } => ahrs_rotation_into(values, key, bias, measured, jac)?,
            FactorKind::Gyro {
                from,
                to,
                bias,
                omega,
                dt,
            } => gyro_into(values, (from, to, bias), omega, *dt, jac)?,
            FactorKind::PriorBias { key, measured } => prior_bias_into(values, key, measured, jac)?,
            FactorKind::BiasWalk { from, to } => bias_walk_into(values, from, to, jac)?,
            FactorKind::Wall {
                key,
                offset,
                distance,
            } => wall_into(values, key, offset, pipe, *distance, jac)?,
        };
        jac.clear_from(self.key_count());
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
            FactorKind::CalibratedCoupling {
                from,
                to,
                sections,
                tendons,
                walk,
            } => calibrated_coupling_at(values, from, to, sections, tendons, *walk)?.r,
            FactorKind::PriorCalib { key } => pad3(values.calib(key)?),
            FactorKind::CalibStep { from, to } => pad3(&(values.calib(to)? - values.calib(from)?)),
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
            FactorKind::Wall {
                key,
                offset,
                distance,
            } => {
                let x = pose(key)?;
                let p = Point3::from(x.translation.vector + x.rotation * offset);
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
