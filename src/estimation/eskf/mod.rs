//! Error-state EKF on SE(3).
//!
//! Nominal state: the anchored disk's world pose `A` and the free disk's
//! pose `X` in the anchored disk's frame (isometries, unit quaternions),
//! plus vectors: AHRS orientation biases `b_d` and gyro biases `β_d` of
//! both IMUs, the tendon-length walk `w` (slack, creep; one per tendon) and
//! the calibration `θ` (per section `[δr, δs, δL]`, [`super::model`]).
//! Error state (dimension 12 + 6 + 6 + 3N + 3N, the optional blocks
//! present when enabled and fed): `[δA; δX; δb; δβ; δw; δθ]` with
//! `A_true = A ⊕ δA`, `X_true = X ⊕ δX` ([`lie::retract`], rotation
//! first). No Euler angles anywhere, so no singularity.
//!
//! * Propagation, each sample: `X` keeps no memory of the model's white
//!   actuator noise. Without a gyro `X ← g(u_k + w; θ)` (so
//!   `δX = J δw + J_θ δθ + J n`); with the free IMU's gyro the rotation
//!   integrates it, `R ← R Exp(M_R(ω̃ − β) dt)`, and the position is the
//!   model's ([`Eskf::transition`]). `A` is fixed (anchored), the biases
//!   and the walk are random walks, `θ` is constant.
//! * Updates, each sample: each IMU's AHRS orientation
//!   `Log(R̃_d R̂_dᵀ) = b_d + R̂_d δφ_d + n` (world frame, absolute: both
//!   disks); with a gyro, the PCC model as a measurement of the rotation,
//!   `0 = Log(R(g(u + w; θ))ᵀ R_X) − J n`, and the anchored IMU's gyro reads
//!   its bias (`ω̃ = β + n`, the disk is still).
//! * Rebase at a switch: `A ← A·X`, `X ← X⁻¹`, and the error state maps
//!   exactly by `δA' = J_l(X) δA + δX`, `δX' = J_inv(X) δX`
//!   ([`lie::inverse_jac`]), keeping every correlation.
//! * World estimates: anchored disk `A` (covariance `P_AA`); free disk
//!   `A·X` with `[J_l(X) I] P_{AX,AX} [J_l(X) I]ᵀ`.
//!
//! `X` also carries a white model error (`model_sigma`: what the
//! linearized PCC model cannot represent). Covariance updates are
//! `P ← P − U S⁻¹ Uᵀ = P − W Wᵀ` (`U = P Hᵀ`, `H` kept as column blocks,
//! `W = U L⁻ᵀ`), and predictions and rebases transform only the rows (and,
//! by symmetry, columns) they touch, so `P` stays exactly symmetric. With
//! `calibration_consider` (default) the
//! calibration states are *consider* states (Schmidt–Kalman): their rows
//! of `K` are zero, so they are never updated but their uncertainty and
//! correlations are carried (the Joseph form with that gain leaves their
//! block of `P` as it was); the calibration is observable only weakly
//! (through products with the walk) and an EKF estimate of it is biased.
//!
//! # Performance
//!
//! A step allocates nothing (buffers in `Scratch`) and runs fixed-size
//! kernels over the parts of `P` it touches: the update's in `update.rs`,
//! the prediction's in `predict.rs` (their module docs say how).
//!
//! # Files
//!
//! `state.rs`: where each error-state block lives ([`Layout`]) and the
//! injection of a correction; `predict.rs`: the transition and
//! [`Eskf::predict`]; `measurements.rs`: the model, AHRS and gyro
//! measurements ([`Measurement`]); `update.rs`: the Schmidt update
//! [`Eskf::update`] and its kernels; `rebase.rs`: [`Eskf::rebase`]; this
//! file: the filter ([`Eskf`]: its start, the PCC model it evaluates,
//! its world estimates) and [`run`].

use std::ops::Range;

use nalgebra::{DMatrix, Isometry3, Matrix6, SVector, Vector3};

use super::config::EskfConfig;
use super::model::{Calib, Frames, TangentJac, calibrated, jacobians_into};
use super::track::{Estimate, Inputs, Track};
use crate::config::model::SectionModel;
use crate::geometry::lie;
use crate::kinematics::Tendons;
use crate::locomotion::gait::End;
use crate::sensors::imu::{ImuData, ImuSpec};

mod measurements;
mod predict;
mod rebase;
mod state;
#[cfg(test)]
mod tests;
mod update;

pub use measurements::{Block, Measurement};
pub use rebase::rebase_jacobian;
pub use state::Layout;

/// What the ESKF assumes about its sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assumptions {
    /// Actuator white noise σ (m).
    pub noise: f64,
    /// Actuator random walk (m/√s).
    pub walk: f64,
    /// Sample period (s).
    pub dt: f64,
}

/// Buffers of a step, allocated once: a predict or an update allocates
/// nothing.
#[derive(Debug, Clone)]
struct Scratch {
    /// `U = P Hᵀ`, then `W = U L⁻ᵀ` (n × 3, column-major).
    w: Vec<f64>,
    /// The correction `δx` (n).
    dx: Vec<f64>,
    /// The rows of `Φ` for `δX` (6 × n).
    phi: DMatrix<f64>,
    /// The columns of `Φ_o P` in [`Eskf::transform_rows`].
    rt: Vec<SVector<f64, 6>>,
    /// The runs of rows where `W` is nonzero, and whether they are
    /// consider rows.
    live: Vec<(Range<usize>, bool)>,
    /// The tendon Jacobian of `X`'s model part (after the gyro's fix).
    jq: TangentJac,
    /// The calibration Jacobian of `X`'s model part (after the gyro's fix).
    jpq: TangentJac,
    /// A measurement being built.
    meas: Measurement,
}

impl Scratch {
    fn new(n: usize, sections: usize) -> Self {
        Self {
            w: Vec::with_capacity(3 * n),
            dx: Vec::with_capacity(n),
            phi: DMatrix::zeros(6, n),
            rt: Vec::with_capacity(n),
            live: Vec::with_capacity(n),
            jq: TangentJac::zeros(3 * sections),
            jpq: TangentJac::zeros(3 * sections),
            meas: Measurement {
                h: Vec::with_capacity(2 + 2 * sections),
                ..Measurement::empty()
            },
        }
    }
}

/// The error-state EKF.
#[derive(Debug, Clone)]
pub struct Eskf<'a> {
    nominal: &'a [SectionModel],
    secs: Vec<SectionModel>,
    /// State layout.
    pub layout: Layout,
    /// Anchored disk's world pose.
    pub anchor: Isometry3<f64>,
    /// Free disk in the anchored disk's frame.
    pub x: Isometry3<f64>,
    /// Which disk is anchored.
    pub anchored: End,
    /// AHRS biases (world rotation vectors), bottom and top.
    pub ahrs_bias: [Vector3<f64>; 2],
    /// Gyro biases (IMU frames), bottom and top.
    pub gyro_bias: [Vector3<f64>; 2],
    /// Tendon walk estimate (m).
    pub walk: Vec<Tendons>,
    /// Calibration estimate.
    pub calib: Vec<Calib>,
    /// Error-state covariance.
    pub p: DMatrix<f64>,
    asm: Assumptions,
    consider: bool,
    last_gyro: bool,
    model_var: [f64; 2],
    imu: Option<ImuSpec>,
    jt: TangentJac,
    jp: TangentJac,
    tmp: Vec<Tendons>,
    frames: Frames,
    scratch: Scratch,
    /// The inputs and pose of the last [`Self::model`] evaluation.
    last_model: Option<(End, bool, Isometry3<f64>)>,
    last_lengths: Vec<Tendons>,
    last_calib: Vec<Calib>,
}

const FLOOR: f64 = 1e-14;

impl<'a> Eskf<'a> {
    /// Start with the bottom/top anchored at `anchor` and lengths `u0`.
    /// `imu`: the IMU spec when readings will be given (which blocks exist
    /// follows `cfg` and the IMU kind).
    pub fn new(
        nominal: &'a [SectionModel],
        cfg: &EskfConfig,
        asm: Assumptions,
        imu: Option<&ImuSpec>,
        anchored: End,
        u0: &[Tendons],
        anchor: Isometry3<f64>,
    ) -> Self {
        let ns = nominal.len();
        let ahrs = imu.is_some_and(|s| s.kind.orientation()) && cfg.use_orientation;
        let gyro = imu.is_some_and(|s| s.kind.raw()) && cfg.use_gyro;
        let layout = Layout::new(
            ns,
            ahrs,
            gyro,
            cfg.walk_states && asm.walk > 0.0,
            cfg.calibration.is_some(),
        );
        let mut e = Self {
            nominal,
            secs: nominal.to_vec(),
            layout,
            anchor,
            x: Isometry3::identity(),
            anchored,
            ahrs_bias: [Vector3::zeros(); 2],
            gyro_bias: [Vector3::zeros(); 2],
            walk: vec![[0.0; 3]; ns],
            calib: vec![[0.0; 3]; ns],
            p: DMatrix::zeros(layout.n, layout.n),
            asm,
            consider: cfg.calibration_consider,
            last_gyro: false,
            model_var: [
                cfg.model_sigma[0].powi(2) + FLOOR * 1e-2,
                cfg.model_sigma[1].powi(2) + FLOOR * 1e-2,
            ],
            imu: imu.cloned(),
            jt: TangentJac::zeros(3 * ns),
            jp: TangentJac::zeros(3 * ns),
            tmp: Vec::with_capacity(ns),
            frames: Vec::with_capacity(ns),
            scratch: Scratch::new(layout.n, ns),
            last_model: None,
            last_lengths: Vec::with_capacity(ns),
            last_calib: Vec::with_capacity(ns),
        };
        let n2 = asm.noise * asm.noise;
        let with_p = layout.calib.is_some();
        let g = e.model(u0, with_p);
        e.x = g;
        // δX = J n + J_θ δθ at the start (the walk starts at zero)
        let jt = DMatrix::from_iterator(6, 3 * ns, e.jt.iter().copied());
        e.p.view_mut((6, 6), (6, 6))
            .copy_from(&(&jt * jt.transpose() * n2));
        for i in 0..6 {
            e.p[(6 + i, 6 + i)] += e.model_var[i / 3];
        }
        if let (Some(c), Some(sig)) = (layout.calib, cfg.calibration) {
            // per-section σ² on the diagonal, the common part's σ² between sections
            let com = cfg.calibration_common;
            let mut s = DMatrix::zeros(3 * ns, 3 * ns);
            for k in 0..ns {
                for j in 0..ns {
                    for i in 0..3 {
                        s[(3 * k + i, 3 * j + i)] =
                            com[i] * com[i] + if k == j { sig[i] * sig[i] } else { 0.0 };
                    }
                }
            }
            let jp = DMatrix::from_iterator(6, 3 * ns, e.jp.iter().copied());
            let pxt = &jp * &s;
            let pxx = &pxt * jp.transpose();
            let cur = e.p.view((6, 6), (6, 6)).clone_owned();
            e.p.view_mut((6, 6), (6, 6)).copy_from(&(cur + pxx));
            e.p.view_mut((6, c), (6, 3 * ns)).copy_from(&pxt);
            e.p.view_mut((c, 6), (3 * ns, 6))
                .copy_from(&pxt.transpose());
            e.p.view_mut((c, c), (3 * ns, 3 * ns)).copy_from(&s);
        }
        if let (Some(b), Some(s)) = (layout.ahrs, imu) {
            for d in 0..2 {
                for i in 0..3 {
                    e.p[(b + 3 * d + i, b + 3 * d + i)] = s.model.ahrs.bias[i].powi(2);
                }
            }
        }
        if let (Some(b), Some(s)) = (layout.gyro, imu) {
            for i in 0..6 {
                e.p[(b + i, b + i)] = s.model.gyro.bias_initial.powi(2);
            }
        }
        for i in 0..layout.n {
            e.p[(i, i)] += FLOOR;
        }
        e.p = (&e.p + e.p.transpose()) * 0.5;
        e
    }

    /// `g(u + w; θ)` with its Jacobians in `self.jt` (and `self.jp`).
    /// The last evaluation is reused when its inputs are the same bit for
    /// bit (the PCC model as a measurement right after the prediction to
    /// the same lengths).
    fn model(&mut self, u: &[Tendons], with_params: bool) -> Isometry3<f64> {
        self.tmp.clear();
        self.tmp.extend(
            u.iter()
                .zip(&self.walk)
                .map(|(a, w)| [a[0] + w[0], a[1] + w[1], a[2] + w[2]]),
        );
        if let Some((end, params, g)) = self.last_model
            && end == self.anchored
            && (params || !with_params)
            && self.last_lengths == self.tmp
            && self.last_calib == self.calib
        {
            return g;
        }
        calibrated(self.nominal, &self.calib, &mut self.secs);
        let jp = with_params.then_some(&mut self.jp);
        let g = jacobians_into(
            &self.secs,
            self.anchored,
            &self.tmp,
            &self.calib,
            &mut self.jt,
            jp,
            &mut self.frames,
        );
        self.last_model = Some((self.anchored, with_params, g));
        self.last_lengths.clone_from(&self.tmp);
        self.last_calib.clone_from(&self.calib);
        g
    }

    fn free_disk(&self) -> usize {
        match self.anchored {
            End::Bottom => 1,
            End::Top => 0,
        }
    }

    /// World estimates of the anchored and the free disk.
    pub fn world(&self) -> (Estimate, Estimate) {
        let paa = Matrix6::from_fn(|i, j| 0.5 * (self.p[(i, j)] + self.p[(j, i)]));
        let mut b = nalgebra::SMatrix::<f64, 6, 12>::zeros();
        b.fixed_view_mut::<6, 6>(0, 0)
            .copy_from(&lie::compose_jac_left(&self.x));
        b.fixed_view_mut::<6, 6>(0, 6)
            .copy_from(&Matrix6::identity());
        let pax = nalgebra::SMatrix::<f64, 12, 12>::from_fn(|i, j| self.p[(i, j)]);
        let pf = b * pax * b.transpose();
        let pf = 0.5 * (pf + pf.transpose());
        (
            Estimate {
                pose: self.anchor,
                cov: Some(paa),
            },
            Estimate {
                pose: self.anchor * self.x,
                cov: Some(pf),
            },
        )
    }
}

/// Run the ESKF over a run (IMU optional).
pub fn run(
    sections: &[SectionModel],
    inputs: &Inputs,
    imu: Option<(&ImuSpec, &ImuData)>,
    asm: Assumptions,
    cfg: &EskfConfig,
) -> Track {
    let mut track = Track::new("eskf", inputs.steps.len());
    let Some(first) = inputs.steps.first() else {
        return track;
    };
    let mut f = Eskf::new(
        sections,
        cfg,
        asm,
        imu.map(|i| i.0),
        first.anchored,
        &first.commanded,
        inputs.initial,
    );
    for (k, step) in inputs.steps.iter().enumerate() {
        let reading = |d: usize| imu.and_then(|(_, data)| data.disk(d).get(k).copied());
        if k > 0 {
            if step.anchored != f.anchored {
                f.rebase();
            }
            let gyro = reading(f.free_disk()).and_then(|r| r.gyro());
            if f.layout.gyro.is_some() && gyro.is_none() {
                track.skipped += 1;
            }
            f.predict(&step.commanded, gyro);
        }
        f.update_model(&step.commanded);
        if let Some((spec, _)) = imu {
            if f.layout.ahrs.is_some() {
                for d in 0..2 {
                    match reading(d).and_then(|r| r.orientation()) {
                        Some(q) => {
                            let q = super::baseline::disk_orientation(&q, spec.mount(d));
                            f.update_ahrs(d, &q);
                        }
                        None => track.skipped += 1,
                    }
                }
            }
            if f.layout.gyro.is_some() {
                let a = 1 - f.free_disk();
                match reading(a).and_then(|r| r.gyro()) {
                    Some(w) => {
                        f.update_zupt(&w);
                    }
                    None => track.skipped += 1,
                }
            }
        }
        let (ea, ef) = f.world();
        track.push(f.anchored, ea, ef);
    }
    track
}
