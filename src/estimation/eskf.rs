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
//! A step allocates nothing (buffers in `Scratch`). Every measurement is a
//! rotation (3-dimensional), so `H` is a list of 3 × 3 column blocks and
//! `S`, its Cholesky factor `L` and `L⁻¹` are fixed-size. `U = P Hᵀ` is
//! one pass over each of `P`'s columns that `H` touches (an identity block
//! adds its columns), and `P −= W Wᵀ` runs only over the runs of rows
//! where `W` is nonzero (`W Wᵀ` is zero elsewhere: after a prediction
//! without a gyro, `X` is uncorrelated with the anchored disk's states, so
//! that disk's AHRS update touches 12 of the 18 rows and columns), two
//! columns per pass so that `W`'s rows are loaded once per pair. The
//! prediction transforms only `Φ`'s nonzero columns (none without a gyro,
//! walk or calibration states: `X`'s rows are then reset to `Q`).

use std::ops::Range;

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix6, SMatrix, SVector, UnitQuaternion, Vector3,
    Vector6,
};

use super::config::EskfConfig;
use super::model::{Calib, Frames, TangentJac, calibrated, gram, jacobians_into};
use super::track::{Estimate, Inputs, Track};
use crate::config::model::SectionModel;
use crate::geometry::lie;
use crate::kinematics::Tendons;
use crate::locomotion::gait::End;
use crate::sensors::imu::{BIAS_TIME, ImuData, ImuSpec};

/// Where each block of the error state lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// State dimension.
    pub n: usize,
    /// AHRS biases (bottom 3, top 3).
    pub ahrs: Option<usize>,
    /// Gyro biases (bottom 3, top 3).
    pub gyro: Option<usize>,
    /// Tendon walk (3N).
    pub walk: Option<usize>,
    /// Calibration (3N).
    pub calib: Option<usize>,
}

impl Layout {
    /// Build a layout for `sections` sections.
    pub fn new(sections: usize, ahrs: bool, gyro: bool, walk: bool, calib: bool) -> Self {
        let mut n = 12;
        let mut take = |on: bool, w: usize| {
            on.then(|| {
                n += w;
                n - w
            })
        };
        let ahrs = take(ahrs, 6);
        let gyro = take(gyro, 6);
        let walk = take(walk, 3 * sections);
        let calib = take(calib, 3 * sections);
        Self {
            n,
            ahrs,
            gyro,
            walk,
            calib,
        }
    }
}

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
    fn empty() -> Self {
        Self {
            nu: Vector3::zeros(),
            h: Vec::new(),
            r: Matrix3::zeros(),
        }
    }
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
    /// The columns of `Φ_o P` in [`transform_rows`].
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

    /// Move the nominal `X` to the lengths `u` and return the rows of `Φ`
    /// for `δX` (6 × n; every other row of `Φ` is the identity's) and the
    /// tendon Jacobian of `X`'s model part (6 × 3N, rows `[φ; ρ]` of `δX`).
    ///
    /// `X` keeps no memory of the model's white actuator noise (carrying
    /// it from sample to sample, as `X ← X·g(u_{k−1})⁻¹g(u_k)` would, makes
    /// the filter read the noise's increments `n_k − n_{k−1}` as
    /// independent and grows spurious confidence in the walk):
    ///
    /// * without a gyro, `X ← g(u_k + w; θ)`, `δX = J δw + J_θ δθ + J n`;
    /// * with the free IMU's gyro `ω̃`, the rotation integrates it,
    ///   `R ← R Exp(M_R(ω̃ − β) dt)` (`δφ ← Exp(−ω dt) δφ − J_r(ω dt) M_R dt δβ`),
    ///   and the position is the model's, `p ← p(g(u_k + w; θ))`
    ///   (`δρ = R̂ᵀR_g (J_ρ δw + J_θρ δθ + J_ρ n)`).
    pub fn transition(
        &mut self,
        u: &[Tendons],
        gyro: Option<Vector3<f64>>,
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        self.transition_into(u, gyro);
        let jq = &self.scratch.jq;
        (
            self.scratch.phi.clone(),
            DMatrix::from_iterator(6, jq.ncols(), jq.iter().copied()),
        )
    }

    /// [`Self::transition`] into `scratch.phi` and `scratch.jq`.
    fn transition_into(&mut self, u: &[Tendons], gyro: Option<Vector3<f64>>) {
        let dt = self.asm.dt;
        let with_p = self.layout.calib.is_some();
        let g = self.model(u, with_p);
        let fd = self.free_disk();
        let Scratch { phi, jq, jpq, .. } = &mut self.scratch;
        jq.copy_from(&self.jt);
        if with_p {
            jpq.copy_from(&self.jp);
        }
        phi.as_mut_slice().fill(0.0);
        let gyro = match (self.layout.gyro, gyro, &self.imu) {
            (Some(b), Some(w), Some(s)) => Some((b, w, s.mount(fd).rotation)),
            _ => None,
        };
        self.last_gyro = gyro.is_some();
        match gyro {
            None => self.x = g,
            Some((b, w, m)) => {
                let mr = m.to_rotation_matrix().into_inner();
                let omega = mr * (w - self.gyro_bias[fd]) * dt;
                let e = lie::exp_so3(&omega);
                let rot = self.x.rotation * e;
                let et = e.inverse().to_rotation_matrix().into_inner();
                phi.fixed_view_mut::<3, 3>(0, 6).copy_from(&et);
                let d = -lie::jr_so3(&omega) * mr * dt;
                phi.fixed_view_mut::<3, 3>(0, b + 3 * fd).copy_from(&d);
                // the model's position, seen from the gyro's rotation
                let c = (rot.inverse() * g.rotation)
                    .to_rotation_matrix()
                    .into_inner();
                let fix = |j: &mut TangentJac| {
                    for mut col in j.column_iter_mut() {
                        let pos = c * col.fixed_rows::<3>(3);
                        col.fixed_rows_mut::<3>(3).copy_from(&pos);
                        col.fixed_rows_mut::<3>(0).fill(0.0);
                    }
                };
                fix(jq);
                if with_p {
                    fix(jpq);
                }
                self.x = Isometry3::from_parts(g.translation, rot);
            }
        }
        if let Some(w) = self.layout.walk {
            phi.view_mut((0, w), (6, jq.ncols())).copy_from(jq);
        }
        if let Some(c) = self.layout.calib {
            phi.view_mut((0, c), (6, jpq.ncols())).copy_from(jpq);
        }
    }

    /// Propagate to the commanded lengths `u`; `gyro`: the free IMU's gyro
    /// reading at this sample (used when the gyro blocks exist).
    /// `P ← Φ P Φᵀ + Q`, `Q`: the white actuator noise `J σ_n² Jᵀ` and the
    /// white model error (`model_sigma`) on `X`
    /// (plus the walk `J σ_w² dt Jᵀ` when it is not a state), the walk's
    /// step `ν` jointly on `w` and `X` (`δw += ν`, `δX += J ν`), the gyro's
    /// angle random walk, and the biases' random walks.
    pub fn predict(&mut self, u: &[Tendons], gyro: Option<Vector3<f64>>) {
        let dt = self.asm.dt;
        self.transition_into(u, gyro);
        let used_gyro = self.last_gyro;
        // P ← Φ P Φᵀ, Φ = I but for the rows of X
        let Scratch { phi, rt, jq, .. } = &mut self.scratch;
        transform_rows(&mut self.p, 6, phi, rt);
        let q = if self.layout.walk.is_some() {
            self.asm.noise.powi(2)
        } else {
            self.asm.noise.powi(2) + self.asm.walk.powi(2) * dt
        };
        let jj = gram(jq);
        let mut qx = jj * q;
        qx = (qx + qx.transpose()) * 0.5;
        if let (true, Some(s)) = (used_gyro, &self.imu) {
            let a = s.model.gyro.noise_density.powi(2) * dt;
            for i in 0..3 {
                qx[(i, i)] += a;
            }
        }
        for i in 0..6 {
            qx[(i, i)] += self.model_var[i / 3];
        }
        if let Some(w) = self.layout.walk {
            let a = self.asm.walk.powi(2) * dt;
            let xx = jj * a;
            qx += (xx + xx.transpose()) * 0.5;
            // δw += ν, δX += J ν: the cross term J σ_w² dt, both ways
            for (c, col) in jq.column_iter().enumerate() {
                for (i, x) in col.iter().enumerate() {
                    let v = x * a;
                    self.p[(6 + i, w + c)] += v;
                    self.p[(w + c, 6 + i)] += v;
                }
                self.p[(w + c, w + c)] += a;
            }
        }
        let mut px = self.p.fixed_view_mut::<6, 6>(6, 6);
        px += qx;
        if let (Some(b), Some(s)) = (self.layout.ahrs, &self.imu) {
            for d in 0..2 {
                for i in 0..3 {
                    self.p[(b + 3 * d + i, b + 3 * d + i)] += s.model.ahrs.drift[i].powi(2) * dt;
                }
            }
        }
        if let (Some(b), Some(s)) = (self.layout.gyro, &self.imu) {
            let a = s.model.gyro.bias_instability.powi(2) / BIAS_TIME * dt;
            for i in 0..6 {
                self.p[(b + i, b + i)] += a;
            }
        }
    }

    /// A generic update: innovation, `H` as column blocks, noise.
    ///
    /// `U = P Hᵀ`, `S = H U + R`, `K = U S⁻¹` with the consider rows set to
    /// zero (Schmidt); the Joseph form with that gain reduces to
    /// `P ← P − U S⁻¹ Uᵀ = P − W Wᵀ` (`W = U L⁻ᵀ`, `S = L Lᵀ`) everywhere
    /// but the consider block, which keeps its value. The products run
    /// over `H`'s blocks and the columns of `P` (slices, 3 × 3 fixed-size
    /// algebra for `S`), with no allocation.
    pub fn update(&mut self, m: &Measurement) -> bool {
        let n = self.layout.n;
        let Scratch { w, dx, live, .. } = &mut self.scratch;
        w.clear();
        w.resize(3 * n, 0.0);
        // U[:, j] = Σ_c P[:, c] H[j, c] (P symmetric, column-major), one
        // pass per column of P (an identity block adds its columns)
        let p = self.p.as_slice();
        let (u0, rest) = w.split_at_mut(n);
        let (u1, u2) = rest.split_at_mut(n);
        for (c, b) in &m.h {
            let identity = *b == Matrix3::identity();
            for l in 0..3 {
                let pc = &p[(c + l) * n..(c + l + 1) * n];
                if identity {
                    add(
                        match l {
                            0 => &mut *u0,
                            1 => &mut *u1,
                            _ => &mut *u2,
                        },
                        pc,
                    );
                } else {
                    axpy3(u0, u1, u2, [b[(0, l)], b[(1, l)], b[(2, l)]], pc);
                }
            }
        }
        // S = H U + R
        let mut s = m.r;
        for (c, b) in &m.h {
            let uc = Matrix3::from_fn(|i, j| w[j * n + c + i]);
            if *b == Matrix3::identity() {
                s += uc;
            } else {
                s += b * uc;
            }
        }
        let s = (s + s.transpose()) * 0.5;
        let Some(chol) = s.cholesky() else {
            return false;
        };
        // S = L Lᵀ, W = U L⁻ᵀ: U S⁻¹ Uᵀ = W Wᵀ and K ν = W L⁻¹ ν
        let Some(li) = chol.l().try_inverse() else {
            return false;
        };
        let z = li * m.nu;
        let (w0, rest) = w.split_at_mut(n);
        let (w0, (w1, w2)) = (w0, rest.split_at_mut(n));
        let (w1, w2) = (&mut w1[..n], &mut w2[..n]);
        dx.clear();
        dx.resize(n, 0.0);
        let dx = &mut dx[..n];
        for i in 0..n {
            // L⁻¹ is lower triangular
            let (a, b, c) = (w0[i], w1[i], w2[i]);
            w0[i] = a * li[(0, 0)];
            w1[i] = a * li[(1, 0)] + b * li[(1, 1)];
            w2[i] = a * li[(2, 0)] + b * li[(2, 1)] + c * li[(2, 2)];
            dx[i] = w0[i] * z[0] + w1[i] * z[1] + w2[i] * z[2];
        }
        // P −= W Wᵀ (the consider block, Schmidt, keeps its value)
        let consider = match (self.layout.calib, self.consider) {
            (Some(c), true) => c..c + 3 * self.calib.len(),
            _ => n..n,
        };
        live_rows(w0, w1, w2, &consider, live);
        downdate(self.p.as_mut_slice(), n, [w0, w1, w2], live);
        for x in &mut dx[consider.start.min(n)..consider.end.min(n)] {
            *x = 0.0;
        }
        let dx = std::mem::take(&mut self.scratch.dx);
        self.inject_slice(&dx);
        self.scratch.dx = dx;
        true
    }

    /// Build a measurement in the reused buffer (`build` returns false when
    /// there is none) and update with it.
    fn update_with(&mut self, build: impl FnOnce(&mut Self, &mut Measurement) -> bool) -> bool {
        let mut m = std::mem::replace(&mut self.scratch.meas, Measurement::empty());
        let ok = build(self, &mut m) && self.update(&m);
        self.scratch.meas = m;
        ok
    }

    /// Add a correction to the nominal state.
    pub fn inject(&mut self, dx: &DVector<f64>) {
        self.inject_slice(dx.as_slice());
    }

    fn inject_slice(&mut self, dx: &[f64]) {
        let v6 = |o: usize| Vector6::from_fn(|i, _| dx[o + i]);
        // a zero correction is skipped (exactly the identity: an update that
        // does not reach X, such as the anchored disk's AHRS after a
        // prediction without a gyro)
        let (da, dxx) = (v6(0), v6(6));
        if da != Vector6::zeros() {
            self.anchor = lie::retract(&self.anchor, &da);
        }
        if dxx != Vector6::zeros() {
            self.x = lie::retract(&self.x, &dxx);
        }
        if let Some(b) = self.layout.ahrs {
            for d in 0..2 {
                self.ahrs_bias[d] += Vector3::from_fn(|i, _| dx[b + 3 * d + i]);
            }
        }
        if let Some(b) = self.layout.gyro {
            for d in 0..2 {
                self.gyro_bias[d] += Vector3::from_fn(|i, _| dx[b + 3 * d + i]);
            }
        }
        if let Some(w) = self.layout.walk {
            for (k, t) in self.walk.iter_mut().enumerate() {
                for i in 0..3 {
                    t[i] += dx[w + 3 * k + i];
                }
            }
        }
        if let Some(c) = self.layout.calib {
            for (k, t) in self.calib.iter_mut().enumerate() {
                for i in 0..3 {
                    t[i] += dx[c + 3 * k + i];
                }
            }
        }
    }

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

    /// The mode switch: `A ← A·X`, `X ← X⁻¹`, `P ← G P Gᵀ`.
    pub fn rebase(&mut self) {
        let g = rebase_jacobian(&self.x);
        let n = self.layout.n;
        let mut rows = DMatrix::zeros(12, n);
        rows.view_mut((0, 0), (12, 12))
            .copy_from(&DMatrix::from_iterator(12, 12, g.iter().copied()));
        transform_rows::<12>(&mut self.p, 0, &rows, &mut Vec::new());
        self.anchor *= self.x;
        self.x = self.x.inverse();
        self.anchored = self.anchored.other();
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

/// The runs of rows `i` where `W`'s row is nonzero (`W Wᵀ` is zero on
/// every other row and column; after a prediction without a gyro, the
/// rows of `X` are uncorrelated with the anchored disk's AHRS states, for
/// example), split at the bounds of `consider` and marked when inside it.
fn live_rows(
    w0: &[f64],
    w1: &[f64],
    w2: &[f64],
    consider: &Range<usize>,
    live: &mut Vec<(Range<usize>, bool)>,
) {
    live.clear();
    // a run of rows, split at the bounds of `consider`
    let mut push = |r: Range<usize>| {
        let cuts = [consider.start, consider.end];
        let mut s = r.start;
        for c in cuts {
            if s < c && c < r.end {
                live.push((s..c, consider.contains(&s)));
                s = c;
            }
        }
        live.push((s..r.end, consider.contains(&s)));
    };
    let mut start = None;
    for (i, ((a, b), c)) in w0.iter().zip(w1).zip(w2).enumerate() {
        let on = (*a != 0.0) | (*b != 0.0) | (*c != 0.0);
        match (on, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        push(s..w0.len());
    }
}

/// `P −= W Wᵀ` over the live rows and columns ([`live_rows`]), but not on
/// the consider × consider block. Entries `(i, j)` and `(j, i)` are the
/// same three products summed in the same order, so `P` stays exactly
/// symmetric.
fn downdate(ps: &mut [f64], n: usize, w: [&[f64]; 3], live: &[(Range<usize>, bool)]) {
    for (cols, cc) in live {
        for (rows, rc) in live {
            if !(*cc && *rc) {
                downdate_block(ps, n, w, cols.clone(), rows.clone());
            }
        }
    }
}

/// `P[rows, cols] −= W[rows] W[cols]ᵀ`, two columns per pass
/// ([`sub3x2`]: `W`'s rows loaded once per pair).
fn downdate_block(
    ps: &mut [f64],
    n: usize,
    w: [&[f64]; 3],
    cols: Range<usize>,
    rows: Range<usize>,
) {
    let r = rows.clone();
    let (w0, w1, w2) = (&w[0][r.clone()], &w[1][r.clone()], &w[2][r]);
    let a = |j: usize| [w[0][j], w[1][j], w[2][j]];
    let block = &mut ps[cols.start * n..cols.end * n];
    let mut pairs = block.chunks_exact_mut(2 * n);
    let mut j = cols.start;
    for pair in &mut pairs {
        let (y, z) = pair.split_at_mut(n);
        sub3x2(
            &mut y[rows.clone()],
            &mut z[rows.clone()],
            w0,
            w1,
            w2,
            a(j),
            a(j + 1),
        );
        j += 2;
    }
    let rest = pairs.into_remainder();
    if !rest.is_empty() {
        sub3(&mut rest[rows], w0, w1, w2, a(j));
    }
}

/// `u_j += f_j x` for the three columns `u_j` of `U`, in one pass over `x`.
// not inlined: its slices keep their no-alias guarantee (no runtime
// overlap checks before the vector loop)
#[inline(never)]
fn axpy3(u0: &mut [f64], u1: &mut [f64], u2: &mut [f64], f: [f64; 3], x: &[f64]) {
    let it = u0.iter_mut().zip(u1.iter_mut()).zip(u2.iter_mut());
    for (((a, b), c), x) in it.zip(x) {
        *a += f[0] * x;
        *b += f[1] * x;
        *c += f[2] * x;
    }
}

/// `y −= W a`, `z −= W b` for the columns `w_r` of `W` (`W` read once).
/// Each entry is `y_i − (w0_i a₀ + w1_i a₁ + w2_i a₂)`, as in [`sub3`].
// not inlined: its slices keep their no-alias guarantee (no runtime
// overlap checks before the vector loop)
#[inline(never)]
fn sub3x2(
    y: &mut [f64],
    z: &mut [f64],
    w0: &[f64],
    w1: &[f64],
    w2: &[f64],
    a: [f64; 3],
    b: [f64; 3],
) {
    let it = y.iter_mut().zip(z.iter_mut()).zip(w0).zip(w1).zip(w2);
    for ((((y, z), c0), c1), c2) in it {
        *y -= c0 * a[0] + c1 * a[1] + c2 * a[2];
        *z -= c0 * b[0] + c1 * b[1] + c2 * b[2];
    }
}

/// `y −= b0 a₀ + b1 a₁ + b2 a₂` on the first `y.len()` entries.
// not inlined: its slices keep their no-alias guarantee (no runtime
// overlap checks before the vector loop)
#[inline(never)]
fn sub3(y: &mut [f64], b0: &[f64], b1: &[f64], b2: &[f64], a: [f64; 3]) {
    for (((y, c0), c1), c2) in y.iter_mut().zip(b0).zip(b1).zip(b2) {
        *y -= c0 * a[0] + c1 * a[1] + c2 * a[2];
    }
}

/// `y += x`.
// not inlined: its slices keep their no-alias guarantee
#[inline(never)]
fn add(y: &mut [f64], x: &[f64]) {
    y.iter_mut().zip(x).for_each(|(y, x)| *y += x);
}

/// `P ← Φ P Φᵀ` for `Φ` the identity but for `K` rows from `o`, given as
/// `phi` (K × n): `R = Φ_o P` replaces those rows and (by symmetry)
/// columns, and the `K × K` block becomes `R Φ_oᵀ`, symmetrized. `P` stays
/// exactly symmetric. `rt` is scratch (`rt[j] = R[:, j]`).
///
/// `Φ_o` is sparse (the model's column blocks; all zero when `X` is the
/// model's, without a gyro): `R[:, j] = Σ_c Φ_o[:, c] P[j, c]` and
/// `R Φ_oᵀ = Σ_c R[:, c] Φ_o[:, c]ᵀ` run over its nonzero columns only
/// (`P[c, j] = P[j, c]`, `P` symmetric), as fixed-size K-vectors.
fn transform_rows<const K: usize>(
    p: &mut DMatrix<f64>,
    o: usize,
    phi: &DMatrix<f64>,
    rt: &mut Vec<SVector<f64, K>>,
) {
    let n = p.ncols();
    assert_eq!(phi.nrows(), K, "transform_rows: Φ_o has K rows");
    let nonzero = || {
        phi.as_slice()
            .chunks_exact(K)
            .enumerate()
            .filter(|(_, f)| f.iter().any(|&x| x != 0.0))
            .map(|(c, f)| (c, SVector::<f64, K>::from_column_slice(f)))
    };
    let ps = p.as_mut_slice();
    if nonzero().next().is_none() {
        // Φ_o = 0 (X is the model's): the rows and columns are zero
        ps[o * n..(o + K) * n].fill(0.0);
        for col in ps.chunks_exact_mut(n) {
            col[o..o + K].fill(0.0);
        }
        return;
    }
    rt.clear();
    rt.resize(n, SVector::zeros());
    for (c, f) in nonzero() {
        for (r, x) in rt.iter_mut().zip(&ps[c * n..(c + 1) * n]) {
            *r += f * *x;
        }
    }
    let mut blk = SMatrix::<f64, K, K>::zeros();
    for (c, f) in nonzero() {
        blk += rt[c] * f.transpose();
    }
    // the rows o.. (K contiguous entries of each column), then the columns
    for (col, r) in ps.chunks_exact_mut(n).zip(rt.iter()) {
        col[o..o + K].copy_from_slice(r.as_slice());
    }
    for i in 0..K {
        for (x, r) in ps[(o + i) * n..(o + i + 1) * n].iter_mut().zip(rt.iter()) {
            *x = r[i];
        }
    }
    for j in 0..K {
        for i in 0..K {
            ps[(o + j) * n + o + i] = 0.5 * (blk[(i, j)] + blk[(j, i)]);
        }
    }
}

/// The 12 × 12 Jacobian of the rebase on `[δA; δX]`:
/// `[[J_l(X), I], [0, J_inv(X)]]`.
pub fn rebase_jacobian(x: &Isometry3<f64>) -> nalgebra::SMatrix<f64, 12, 12> {
    let mut g = nalgebra::SMatrix::<f64, 12, 12>::zeros();
    g.fixed_view_mut::<6, 6>(0, 0)
        .copy_from(&lie::compose_jac_left(x));
    g.fixed_view_mut::<6, 6>(0, 6)
        .copy_from(&Matrix6::identity());
    g.fixed_view_mut::<6, 6>(6, 6)
        .copy_from(&lie::inverse_jac(x));
    g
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotModel;
    use crate::sensors::imu::{ImuKind, ImuModel};
    use std::path::Path;

    fn filter<'a>(m: &'a RobotModel, spec: &ImuSpec, anchored: End) -> Eskf<'a> {
        let cfg = EskfConfig {
            walk_states: true,
            calibration: Some([0.03, 0.02, 0.001]),
            calibration_common: [0.0; 3],
            calibration_consider: true,
            model_sigma: [1e-4, 1e-5],
            use_gyro: true,
            use_orientation: true,
        };
        let asm = Assumptions {
            noise: 5e-6,
            walk: 2e-5,
            dt: 0.05,
        };
        let u = vec![
            [0.050, 0.055, 0.052],
            [0.045, 0.041, 0.047],
            [0.060, 0.058, 0.052],
        ];
        let mut f = Eskf::new(
            &m.sections,
            &cfg,
            asm,
            Some(spec),
            anchored,
            &u,
            Isometry3::identity(),
        );
        // a generic nominal state
        f.anchor = Isometry3::new(Vector3::new(0.01, -0.02, 0.3), Vector3::new(0.1, -0.2, 0.3));
        f.walk = vec![[1e-4, -2e-4, 5e-5], [3e-5, 0.0, -1e-4], [-6e-5, 2e-4, 1e-4]];
        f.calib = vec![[0.02, -0.01, 5e-4], [-0.01, 0.02, 0.0], [0.03, 0.0, -5e-4]];
        f.gyro_bias = [
            Vector3::new(1e-3, -2e-3, 5e-4),
            Vector3::new(-1e-3, 0.0, 2e-3),
        ];
        f.ahrs_bias = [
            Vector3::new(2e-3, 1e-3, -3e-3),
            Vector3::new(0.0, -1e-3, 4e-3),
        ];
        let g = f.model(&u, true);
        f.x = lie::retract(&g, &Vector6::new(0.01, -0.02, 0.005, 1e-3, -2e-3, 5e-4));
        f
    }

    fn setup() -> (RobotModel, ImuSpec) {
        let m = RobotModel::load(Path::new("models/kresling-3.toml")).unwrap();
        let imu = ImuModel::load(Path::new("models/imu/bmi088.toml")).unwrap();
        let mut spec = ImuSpec::new(imu, ImuKind::Both);
        spec.top = Isometry3::new(Vector3::new(0.0, 0.0, 0.002), Vector3::new(0.0, 0.0, 0.7));
        (m, spec)
    }

    /// A full, generic SPD matrix `A Aᵀ` (entries of `A` ~ `scale`, its
    /// diagonal 10 `scale` more).
    fn generic_covariance(n: usize, scale: f64) -> DMatrix<f64> {
        let a = DMatrix::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 * scale + if i == j { 10.0 * scale } else { 0.0 }
        });
        &a * a.transpose()
    }

    fn unit(n: usize, i: usize, h: f64) -> DVector<f64> {
        let mut v = DVector::zeros(n);
        v[i] = h;
        v
    }

    #[test]
    fn transition_matches_central_differences() {
        let (m, spec) = setup();
        for (end, gyro) in [
            (End::Bottom, None),
            (End::Top, None),
            (End::Bottom, Some(Vector3::new(0.2, -0.1, 0.05))),
        ] {
            let f0 = filter(&m, &spec, end);
            let u = vec![
                [0.051, 0.054, 0.053],
                [0.046, 0.040, 0.047],
                [0.059, 0.059, 0.051],
            ];
            let mut a = f0.clone();
            let (phi, _) = a.transition(&u, gyro);
            let n = f0.layout.n;
            let h = 1e-6;
            for i in 0..n {
                let mut p = f0.clone();
                p.inject(&unit(n, i, h));
                p.transition(&u, gyro);
                let mut q = f0.clone();
                q.inject(&unit(n, i, -h));
                q.transition(&u, gyro);
                let d = (lie::local(&a.x, &p.x) - lie::local(&a.x, &q.x)) / (2.0 * h);
                for r in 0..6 {
                    assert!(
                        (d[r] - phi[(r, i)]).abs() < 1e-5 * (1.0 + phi[(r, i)].abs()),
                        "{end:?} gyro {} column {i} row {r}: {} vs {}",
                        gyro.is_some(),
                        d[r],
                        phi[(r, i)]
                    );
                }
            }
        }
    }

    fn dense(m: &Measurement, n: usize) -> DMatrix<f64> {
        let mut h = DMatrix::zeros(m.nu.len(), n);
        for (c, b) in &m.h {
            let mut v = h.view_mut((0, *c), (b.nrows(), b.ncols()));
            v += b;
        }
        h
    }

    #[test]
    fn measurements_match_central_differences() {
        let (m, spec) = setup();
        let u = vec![
            [0.050, 0.055, 0.052],
            [0.045, 0.041, 0.047],
            [0.060, 0.058, 0.052],
        ];
        for end in [End::Bottom, End::Top] {
            let f0 = filter(&m, &spec, end);
            let n = f0.layout.n;
            let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.1, -0.2, 0.35));
            type Meas<'b> = Box<dyn Fn(&mut Eskf<'b>) -> Measurement + 'b>;
            let cases: Vec<(&str, Meas)> = vec![
                ("model", {
                    let u = u.clone();
                    Box::new(move |f: &mut Eskf| f.model_measurement(&u))
                }),
                (
                    "ahrs bottom",
                    Box::new(move |f: &mut Eskf| f.ahrs_measurement(0, &q).unwrap()),
                ),
                (
                    "ahrs top",
                    Box::new(move |f: &mut Eskf| f.ahrs_measurement(1, &q).unwrap()),
                ),
            ];
            for (name, meas) in &cases {
                let mut a = f0.clone();
                let m0 = meas(&mut a);
                let hm = dense(&m0, n);
                let h = 1e-6;
                for i in 0..n {
                    let mut p = f0.clone();
                    p.inject(&unit(n, i, h));
                    let mut q = f0.clone();
                    q.inject(&unit(n, i, -h));
                    // ν(x ⊕ δ) ≈ ν(x) − H δ
                    let d = -(meas(&mut p).nu - meas(&mut q).nu) / (2.0 * h);
                    for r in 0..d.len() {
                        assert!(
                            (d[r] - hm[(r, i)]).abs() < 1e-5 * (1.0 + hm[(r, i)].abs()),
                            "{name} {end:?} column {i} row {r}: {} vs {}",
                            d[r],
                            hm[(r, i)]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn update_equals_the_dense_schmidt_joseph_form() {
        // P' = (I − K H) P (I − K H)ᵀ + K R Kᵀ and δx = K ν with
        // K = P Hᵀ S⁻¹, its consider rows set to zero, all dense
        let (m, spec) = setup();
        let u = vec![
            [0.051, 0.054, 0.053],
            [0.046, 0.040, 0.047],
            [0.059, 0.059, 0.051],
        ];
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.1, -0.2, 0.35));
        for (end, consider) in [(End::Bottom, true), (End::Top, true), (End::Bottom, false)] {
            for which in 0..3 {
                let mut f = filter(&m, &spec, end);
                f.consider = consider;
                let n = f.layout.n;
                f.p = generic_covariance(n, 1e-3);
                let meas = match which {
                    0 | 1 => f.ahrs_measurement(which, &q).unwrap(),
                    _ => f.model_measurement(&u),
                };
                let h = dense(&meas, n);
                let r = DMatrix::from_iterator(3, 3, meas.r.iter().copied());
                let p = f.p.clone();
                let s = &h * &p * h.transpose() + &r;
                let mut k = &p * h.transpose() * s.try_inverse().unwrap();
                let (c, cw) = (f.layout.calib.unwrap(), 3 * f.calib.len());
                if consider {
                    k.rows_mut(c, cw).fill(0.0);
                }
                let ikh = DMatrix::identity(n, n) - &k * &h;
                let expect = &ikh * &p * ikh.transpose() + &k * &r * k.transpose();
                let dx = &k * DVector::from_iterator(3, meas.nu.iter().copied());
                let before = f.clone();
                assert!(f.update(&meas));
                let err = (&f.p - &expect).amax() / p.amax();
                assert!(
                    err < 1e-12,
                    "{end:?} {which} consider {consider}: P off by {err:e}"
                );
                assert!(
                    (&f.p - f.p.transpose()).amax() == 0.0,
                    "P exactly symmetric"
                );
                if consider {
                    assert_eq!(
                        f.p.view((c, c), (cw, cw)),
                        p.view((c, c), (cw, cw)),
                        "the consider block keeps its value"
                    );
                }
                // the nominal state moved by δx = K ν
                let mut got = DVector::zeros(n);
                got.rows_mut(0, 6)
                    .copy_from(&lie::local(&before.anchor, &f.anchor));
                got.rows_mut(6, 6).copy_from(&lie::local(&before.x, &f.x));
                let (b, g) = (f.layout.ahrs.unwrap(), f.layout.gyro.unwrap());
                for d in 0..2 {
                    got.rows_mut(b + 3 * d, 3)
                        .copy_from(&(f.ahrs_bias[d] - before.ahrs_bias[d]));
                    got.rows_mut(g + 3 * d, 3)
                        .copy_from(&(f.gyro_bias[d] - before.gyro_bias[d]));
                }
                let w = f.layout.walk.unwrap();
                for s in 0..f.walk.len() {
                    for i in 0..3 {
                        got[w + 3 * s + i] = f.walk[s][i] - before.walk[s][i];
                        got[c + 3 * s + i] = f.calib[s][i] - before.calib[s][i];
                    }
                }
                let err = (&got - &dx).amax() / dx.amax();
                assert!(err < 1e-9, "{end:?} {which}: δx off by {err:e}");
                assert!(dx.amax() > 1e-6, "a correction that could be wrong");
            }
        }
    }

    #[test]
    fn rebase_then_inverse_rebase_is_the_identity() {
        let (m, spec) = setup();
        let mut f = filter(&m, &spec, End::Bottom);
        // a full, generic covariance
        let n = f.layout.n;
        f.p = generic_covariance(n, 1e-4);
        let (x0, a0, p0) = (f.x, f.anchor, f.p.clone());
        f.rebase();
        assert!(
            (f.p.clone() - &p0).amax() > 1e-9,
            "the rebase changes the covariance"
        );
        f.rebase();
        assert!(lie::local(&x0, &f.x).amax() < 1e-12);
        assert!(lie::local(&a0, &f.anchor).amax() < 1e-12);
        assert!(
            (f.p.clone() - p0).amax() < 1e-15,
            "{}",
            (f.p.clone() - &f.p).amax()
        );
        assert_eq!(f.anchored, End::Bottom);
    }

    #[test]
    fn covariance_stays_symmetric_positive_definite_over_a_million_steps() {
        // every block (42 states), every update, a rebase every 100 steps and
        // the gyro on every other one
        let (m, spec) = setup();
        let mut f = filter(&m, &spec, End::Bottom);
        assert_eq!(f.layout.n, 42);
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(1e-3, -2e-3, 5e-4));
        for k in 0..1_000_000usize {
            let t = k as f64 * 0.05;
            let u: Vec<Tendons> = (0..3)
                .map(|s| {
                    let mut l = [0.0; 3];
                    for (i, x) in l.iter_mut().enumerate() {
                        *x = 0.045
                            + 0.01 * (0.3 * t * (1.0 + 0.2 * s as f64) + 2.1 * i as f64).sin();
                    }
                    l
                })
                .collect();
            if k % 100 == 99 {
                f.rebase();
            }
            let gyro = (k % 2 == 0).then_some(Vector3::new(1e-3, 0.0, -2e-3));
            f.predict(&u, gyro);
            f.update_model(&u);
            f.update_ahrs(0, &q);
            f.update_ahrs(1, &q);
            f.update_zupt(&Vector3::new(0.0, 1e-3, 0.0));
            if k % 1000 == 999 {
                let p = f.p.clone();
                assert!((&p - p.transpose()).amax() == 0.0, "step {k}");
                assert!(p.cholesky().is_some(), "step {k}: not positive definite");
                let (a, b) = f.world();
                assert!(a.cov.unwrap().cholesky().is_some() && b.cov.unwrap().cholesky().is_some());
            }
        }
    }

    #[test]
    fn rebase_jacobian_matches_central_differences() {
        let a = Isometry3::new(Vector3::new(0.01, -0.02, 0.3), Vector3::new(0.1, -0.2, 0.3));
        let x = Isometry3::new(Vector3::new(0.02, 0.01, 0.15), Vector3::new(-0.3, 0.2, 0.1));
        let g = rebase_jacobian(&x);
        let h = 1e-6;
        for i in 0..12 {
            let mut e = Vector6::zeros();
            e[i % 6] = h;
            let f = |s: f64| {
                let (aa, xx) = if i < 6 {
                    (lie::retract(&a, &(e * s)), x)
                } else {
                    (a, lie::retract(&x, &(e * s)))
                };
                (aa * xx, xx.inverse())
            };
            let (ap, xp) = f(1.0);
            let (am, xm) = f(-1.0);
            let da = (lie::local(&(a * x), &ap) - lie::local(&(a * x), &am)) / (2.0 * h);
            let dx = (lie::local(&x.inverse(), &xp) - lie::local(&x.inverse(), &xm)) / (2.0 * h);
            for r in 0..6 {
                assert!((da[r] - g[(r, i)]).abs() < 1e-7);
                assert!((dx[r] - g[(6 + r, i)]).abs() < 1e-7);
            }
        }
    }

    #[test]
    fn live_rows_are_the_nonzero_runs_split_at_the_consider_bounds() {
        // rows 1-2, 4-8 and 10 are nonzero (in one column or another)
        let mut w = [vec![0.0; 11], vec![0.0; 11], vec![0.0; 11]];
        for (k, i) in [1, 2, 4, 5, 6, 7, 8, 10].into_iter().enumerate() {
            w[k % 3][i] = 1.0 + i as f64;
        }
        let mut live = Vec::new();
        live_rows(&w[0], &w[1], &w[2], &(5..7), &mut live);
        let want = [
            (1..3, false),
            (4..5, false),
            (5..7, true),
            (7..9, false),
            (10..11, false),
        ];
        assert_eq!(live, want);
        // no consider block; a run reaching the last row
        live_rows(&w[0], &w[1], &w[2], &(11..11), &mut live);
        assert_eq!(live, [(1..3, false), (4..9, false), (10..11, false)]);
        // a consider block covering a whole run and cutting another
        live_rows(&w[0], &w[1], &w[2], &(0..5), &mut live);
        assert_eq!(
            live,
            [(1..3, true), (4..5, true), (5..9, false), (10..11, false)]
        );
    }
}
