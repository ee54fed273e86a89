//! The paper's EKF (sections III-B and III-D), done right.
//!
//! * State `μ = [x, y, z, roll, pitch, yaw]` (ZYX): the free disk's pose in
//!   the anchored disk's frame, `X(μ) = (R(rpy), p)`.
//! * Control: the commanded tendon lengths `u_k`.
//! * Prediction from the nominal PCC model (not the paper's eq. 4, which
//!   adds bend angles to Euler angles and ignores the state):
//!   `X(μ⁻) = X(μ) · Δ_k`, `Δ_k = g(u_{k−1})⁻¹ g(u_k)` ([`super::model`]). Its
//!   Jacobian, from world-frame rotation perturbations `ω = E(rpy) δrpy`
//!   ([`lie::euler_rate`]):
//!   `F = [[I, −[R Δp]× E(rpy)], [0, E(rpy⁻)⁻¹ E(rpy)]]`.
//! * Process noise `W Q Wᵀ`: a tendon error `δu` at step k perturbs
//!   `g(u_k)` by `J δu` (body frame), so `W = [[R⁻ J_ρ], [E(rpy⁻)⁻¹ R⁻ J_φ]]`
//!   and `Q = (2σ_n² + σ_w² dt) q_scale · I` (the change of white noise
//!   `σ_n` and of a random walk `σ_w` over one step).
//! * Measurement: the free disk's IMU orientation relative to the anchored
//!   disk's IMU, `z = rpy(R̃_Aᵀ R̃_F)`, `h(μ) = rpy`, `H = [0 I]`, with
//!   angle-wrapped innovations and `R = E⁻¹ R_Aᵀ (Σ_A + Σ_F) R_A E⁻ᵀ`
//!   (`Σ` the AHRS error variance `noise² + bias² + drift² t`, world axes,
//!   times `r_scale`); Joseph form `Σ = (I − KH)Σ⁻(I − KH)ᵀ + K R Kᵀ`
//!   (eq. 9). The position is corrected through the cross-covariance that
//!   `F` and `W` build (the paper's diagonal Σ never moved it).
//! * Rebase at a switch (III-D): the new state is `T⁻¹` with `T = X(μ)`
//!   (the old anchor seen from the new one), covariance `G Σ Gᵀ` with the
//!   exact Jacobian of the inversion
//!   `G = [[−Rᵀ, −Rᵀ[p]× E], [0, −E(rpy')⁻¹ Rᵀ E]]` (the paper rotates Σ by
//!   `diag(Rᵀ, Rᵀ)`, missing the coupling and the sign). The new anchor is
//!   `A · T` with covariance `J_A P_A J_Aᵀ + J_μ Σ J_μᵀ`
//!   ([`lie::compose_jac_left`]; `J_μ` maps Euler coordinates to the
//!   tangent). As in the paper, the state and the anchor are kept
//!   independent: the correlation a rebase creates between them is
//!   dropped (one reason this filter is not consistent; the ESKF keeps it).

use nalgebra::{Isometry3, Matrix3, Matrix6, SMatrix, Translation3, Vector3, Vector6};

use super::config::EkfConfig;
pub use super::config::Prediction;
use super::model::{Frames, TangentJac, gram, relative_jacobians, relative_tendon_jacobian};
use super::track::{Estimate, Inputs, Track};
use crate::config::model::SectionModel;
use crate::geometry::lie;
use crate::kinematics::Tendons;
use crate::locomotion::gait::End;
use crate::sensors::imu::{ImuData, ImuSpec};

/// Pose of an Euler state `[x, y, z, roll, pitch, yaw]`.
pub fn pose_of(mu: &Vector6<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(mu[0], mu[1], mu[2]),
        lie::from_rpy(&Vector3::new(mu[3], mu[4], mu[5])),
    )
}

/// Euler state of a pose.
pub fn state_of(p: &Isometry3<f64>) -> Vector6<f64> {
    let a = lie::rpy(&p.rotation);
    let t = p.translation.vector;
    Vector6::new(t.x, t.y, t.z, a.x, a.y, a.z)
}

fn rot(mu: &Vector6<f64>) -> Matrix3<f64> {
    pose_of(mu).rotation.to_rotation_matrix().into_inner()
}

fn rpy_of(mu: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(mu[3], mu[4], mu[5])
}

/// `J_μ`: Euler-coordinate perturbation → right tangent `[φ; ρ]`:
/// `φ = Rᵀ E δrpy`, `ρ = Rᵀ δp`.
pub fn to_tangent(mu: &Vector6<f64>) -> Matrix6<f64> {
    let rt = rot(mu).transpose();
    let mut t = Matrix6::zeros();
    t.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(rt * lie::euler_rate(&rpy_of(mu))));
    t.fixed_view_mut::<3, 3>(3, 0).copy_from(&rt);
    t
}

/// `J_μ⁻¹`: `δp = R ρ`, `δrpy = E⁻¹ R φ`.
pub fn from_tangent(mu: &Vector6<f64>) -> Matrix6<f64> {
    let r = rot(mu);
    let mut t = Matrix6::zeros();
    t.fixed_view_mut::<3, 3>(0, 3).copy_from(&r);
    t.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(lie::euler_rate_inv(&rpy_of(mu)) * r));
    t
}

/// The rebase `μ ↦ state_of(X(μ)⁻¹)` and its Jacobian `G`.
pub fn rebase_state(mu: &Vector6<f64>) -> (Vector6<f64>, Matrix6<f64>) {
    let x = pose_of(mu);
    let new = state_of(&x.inverse());
    let rt = rot(mu).transpose();
    let e = lie::euler_rate(&rpy_of(mu));
    let p = x.translation.vector;
    let mut g = Matrix6::zeros();
    g.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-rt));
    g.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-rt * lie::hat(&p) * e));
    g.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(-lie::euler_rate_inv(&rpy_of(&new)) * rt * e));
    (new, g)
}

/// The prediction `μ⁻ = state_of(X(μ) Δ)` and its Jacobian `F`.
pub fn predict_state(mu: &Vector6<f64>, delta: &Isometry3<f64>) -> (Vector6<f64>, Matrix6<f64>) {
    let x = pose_of(mu);
    let new = state_of(&(x * delta));
    let r = rot(mu);
    let e = lie::euler_rate(&rpy_of(mu));
    let mut f = Matrix6::identity();
    f.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-lie::hat(&(r * delta.translation.vector)) * e));
    f.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(lie::euler_rate_inv(&rpy_of(&new)) * e));
    (new, f)
}

/// `R(rpy)`, `E(rpy)` and `E(rpy)⁻¹` ([`lie::from_rpy`], [`lie::euler_rate`],
/// [`lie::euler_rate_inv`]) from one set of sines and cosines: the filter's
/// step needs all three at the same state, and the trigonometry was most of
/// its cost. `R = Rz(ψ) Ry(θ) Rx(φ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerFrame {
    /// Rotation matrix.
    pub r: Matrix3<f64>,
    /// Euler-rate matrix.
    pub e: Matrix3<f64>,
    /// Its inverse.
    pub ei: Matrix3<f64>,
}

impl EulerFrame {
    /// The frame of the Euler angles `[roll, pitch, yaw]` of a state.
    pub fn of(mu: &Vector6<f64>) -> Self {
        let (sr, cr) = mu[3].sin_cos();
        let (st, ct) = mu[4].sin_cos();
        let (sp, cp) = mu[5].sin_cos();
        #[rustfmt::skip]
        let r = Matrix3::new(
            cp * ct, cp * st * sr - sp * cr, cp * st * cr + sp * sr,
            sp * ct, sp * st * sr + cp * cr, sp * st * cr - cp * sr,
            -st,     ct * sr,                ct * cr,
        );
        let e = Matrix3::new(cp * ct, -sp, 0.0, sp * ct, cp, 0.0, -st, 0.0, 1.0);
        #[rustfmt::skip]
        let ei = Matrix3::new(
            cp / ct,      sp / ct,      0.0,
            -sp,          cp,           0.0,
            cp * st / ct, sp * st / ct, 1.0,
        );
        Self { r, e, ei }
    }
}

/// [`predict_state`] with the state's [`EulerFrame`] `fo` given, returning
/// the new state's frame too: `X(μ⁻) = X(μ) Δ` in rotation matrices,
/// `F = [[I, −[R Δp]× E], [0, E⁻(rpy⁻) E]]`.
pub fn predict_state_in(
    mu: &Vector6<f64>,
    fo: &EulerFrame,
    delta: &Isometry3<f64>,
) -> (Vector6<f64>, Matrix6<f64>, EulerFrame) {
    let rdp = fo.r * delta.translation.vector;
    let rn = fo.r * delta.rotation.to_rotation_matrix().into_inner();
    let (roll, pitch, yaw) = nalgebra::Rotation3::from_matrix_unchecked(rn).euler_angles();
    let new = Vector6::new(
        mu[0] + rdp.x,
        mu[1] + rdp.y,
        mu[2] + rdp.z,
        roll,
        pitch,
        yaw,
    );
    let fne = EulerFrame::of(&new);
    let mut f = Matrix6::identity();
    f.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-lie::hat(&rdp) * fo.e));
    f.fixed_view_mut::<3, 3>(3, 3).copy_from(&(fne.ei * fo.e));
    (new, f, fne)
}

/// `∂(g ⊕ ξ)/∂ξ` as a right perturbation of the result (product
/// retraction): `[[J_r(φ), 0], [0, Exp(φ)ᵀ]]`.
pub fn retract_jac(xi: &Vector6<f64>) -> Matrix6<f64> {
    let phi = Vector3::new(xi[0], xi[1], xi[2]);
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&lie::jr_so3(&phi));
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(
        &lie::exp_so3(&phi)
            .inverse()
            .to_rotation_matrix()
            .into_inner(),
    );
    m
}

/// Least-norm pseudo-inverse `Jᵀ(JJᵀ + λI)⁻¹` of a 6 × k tendon Jacobian
/// (`λ = 1e-10 · max diag(JJᵀ)`, so a one-section robot's rank-3 Jacobian
/// is handled too).
pub fn pinv(j: &TangentJac) -> nalgebra::OMatrix<f64, nalgebra::Dyn, nalgebra::U6> {
    let jjt = j * j.transpose();
    let mut a = Matrix6::from_fn(|r, c| jjt[(r, c)]);
    let lam = 1e-10 * (0..6).map(|i| a[(i, i)]).fold(0.0, f64::max);
    for i in 0..6 {
        a[(i, i)] += lam.max(1e-300);
    }
    let inv = a
        .cholesky()
        .map(|c| c.inverse())
        .unwrap_or_else(Matrix6::zeros);
    j.transpose() * inv
}

/// `M P Mᵀ` for `M = [[I, a], [0, b]]` (3 × 3 blocks) and a symmetric `P`,
/// the shape of both `F` and the Joseph factor `I − K H` (`H = [0 I]`), in 6
/// block products (the lower-left block is the transpose of the upper-right).
pub fn sandwich(p: &Matrix6<f64>, a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix6<f64> {
    let blk = |r: usize, c: usize| -> Matrix3<f64> { p.fixed_view::<3, 3>(r, c).into_owned() };
    let (ppp, ppa, pap, paa) = (blk(0, 0), blk(0, 3), blk(3, 0), blk(3, 3));
    // X = M P (top rows and bottom-right block)
    let xpp = ppp + a * pap;
    let xpa = ppa + a * paa;
    let xaa = b * paa;
    // X Mᵀ, Mᵀ = [[I, 0], [aᵀ, bᵀ]]
    let at = a.transpose();
    let bt = b.transpose();
    let upper = xpa * bt;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(xpp + xpa * at));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&upper);
    out.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&upper.transpose());
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(xaa * bt));
    out
}

/// `J_μ⁻¹ G J_μ⁻ᵀ` for a tangent covariance `G` (rows `[φ; ρ]`), with
/// `J_μ⁻¹ = [[0, R], [E⁻¹R, 0]]`: the Euler-coordinate covariance.
pub fn tangent_to_state(mu: &Vector6<f64>, g: &Matrix6<f64>) -> Matrix6<f64> {
    let fr = EulerFrame {
        r: rot(mu),
        e: Matrix3::zeros(), // unused
        ei: lie::euler_rate_inv(&rpy_of(mu)),
    };
    tangent_to_state_in(&fr, g)
}

/// [`tangent_to_state`] at a state of frame `fr`.
pub fn tangent_to_state_in(fr: &EulerFrame, g: &Matrix6<f64>) -> Matrix6<f64> {
    let r = fr.r;
    let er = fr.ei * r;
    let blk = |o: usize, c: usize| -> Matrix3<f64> { g.fixed_view::<3, 3>(o, c).into_owned() };
    let (gff, gfr, grr) = (blk(0, 0), blk(0, 3), blk(3, 3));
    let mut out = Matrix6::zeros();
    let pp = r * grr * r.transpose();
    let pa = r * gfr.transpose() * er.transpose();
    let aa = er * gff * er.transpose();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&pp);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&pa);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&pa.transpose());
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&aa);
    out
}

/// Wrap the angles of a state (entries 3..6) to (−π, π].
fn wrap_state(mu: &mut Vector6<f64>) {
    for i in 3..6 {
        mu[i] = lie::wrap(mu[i]);
    }
}

fn symmetrize(p: &mut Matrix6<f64>) {
    *p = 0.5 * (*p + p.transpose());
}

/// The paper-form EKF.
#[derive(Debug, Clone)]
pub struct Ekf<'a> {
    /// Prediction form.
    pub prediction: Prediction,
    prev_jt: TangentJac,
    sections: &'a [SectionModel],
    /// Per-step tendon-increment variance `(2σ_n² + σ_w² dt) q_scale` (m²).
    q: f64,
    r_scale: f64,
    /// State `[x, y, z, roll, pitch, yaw]` of the free disk in the anchor's frame.
    pub mu: Vector6<f64>,
    /// Its covariance.
    pub p: Matrix6<f64>,
    /// Estimated world pose of the anchored disk.
    pub anchor: Isometry3<f64>,
    /// Its covariance (tangent of a right perturbation).
    pub p_anchor: Matrix6<f64>,
    /// The anchored disk.
    pub anchored: End,
    prev_g: Isometry3<f64>,
    jt: TangentJac,
    frames: Frames,
    /// The [`EulerFrame`] of the state it was computed at (reused while `mu`
    /// is unchanged: from a prediction to the update that follows it).
    frame: Option<(Vector6<f64>, EulerFrame)>,
}

impl<'a> Ekf<'a> {
    /// Start at the model pose of `u0` with covariance from the actuator
    /// white noise `noise` (m) through the tendon Jacobian.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sections: &'a [SectionModel],
        anchored: End,
        u0: &[Tendons],
        anchor: Isometry3<f64>,
        noise: f64,
        walk: f64,
        dt: f64,
        cfg: &EkfConfig,
    ) -> Self {
        let mut jt = TangentJac::zeros(3 * sections.len());
        let g = relative_jacobians(sections, anchored, u0, &[], &mut jt, None);
        let mu = state_of(&g);
        let w = from_tangent(&mu) * &jt;
        let mut p: Matrix6<f64> = (&w * w.transpose()).fixed_view::<6, 6>(0, 0) * (noise * noise);
        p += Matrix6::identity() * 1e-14;
        Self {
            prediction: cfg.prediction,
            prev_jt: jt.clone(),
            sections,
            q: (2.0 * noise * noise + walk * walk * dt) * cfg.q_scale,
            r_scale: cfg.r_scale,
            mu,
            p,
            anchor,
            p_anchor: Matrix6::zeros(),
            anchored,
            prev_g: g,
            jt,
            frames: Vec::with_capacity(sections.len()),
            frame: None,
        }
    }

    /// The [`EulerFrame`] of the current state (cached).
    fn frame(&mut self) -> EulerFrame {
        match self.frame {
            Some((mu, f)) if mu == self.mu => f,
            _ => {
                let f = EulerFrame::of(&self.mu);
                self.frame = Some((self.mu, f));
                f
            }
        }
    }

    /// Predict to the commanded lengths `u`.
    ///
    /// [`Prediction::Increment`] (default): `X(μ⁻) = X(μ) · g(u_{k−1})⁻¹ g(u_k)`
    /// with `F` of [`predict_state`].
    /// [`Prediction::Transport`]: the state's deviation from the model,
    /// `δ = local(g(u_{k−1}), X(μ))`, is read as the tendon error
    /// `ê = J⁺_{k−1} δ` (least-norm, `J⁺ = Jᵀ(JJᵀ + λI)⁻¹`) that persists:
    /// `X(μ⁻) = g(u_k) ⊕ J_k ê`, so a correction follows the configuration
    /// (a tendon error tilts and shifts the disk differently extended and
    /// contracted); `F = J_μ⁻¹(μ⁻) D_⊕ J_k J⁺_{k−1} D_⊖ J_μ(μ)`. On
    /// `estimate-climb` it corrects the position more but the orientation
    /// less: a small yaw correction reads as a large S-shaped tendon error
    /// (yaw is only weakly produced by bending), which the next
    /// configuration turns into tilt and shift.
    pub fn predict(&mut self, u: &[Tendons]) {
        let g = relative_tendon_jacobian(
            self.sections,
            self.anchored,
            u,
            &mut self.jt,
            &mut self.frames,
        );
        let (mu, f, fr) = match self.prediction {
            Prediction::Increment => {
                let delta = self.prev_g.inverse() * g;
                let fo = self.frame();
                predict_state_in(&self.mu, &fo, &delta)
            }
            Prediction::Transport => {
                let x = pose_of(&self.mu);
                let d = lie::local(&self.prev_g, &x);
                let (_, db) = lie::local_jacobians(&self.prev_g, &x);
                let jp = pinv(&self.prev_jt);
                let e = &jp * d;
                let xi: Vector6<f64> = (&self.jt * &e).fixed_rows::<6>(0).into_owned();
                let new = lie::retract(&g, &xi);
                let mu = state_of(&new);
                let jjp = &self.jt * &jp;
                let jjp = Matrix6::from_fn(|i, j| jjp[(i, j)]);
                let f = from_tangent(&mu) * retract_jac(&xi) * jjp * db * to_tangent(&self.mu);
                (mu, f, EulerFrame::of(&mu))
            }
        };
        // W Q Wᵀ = q J_μ⁻¹ (J Jᵀ) J_μ⁻ᵀ; F P Fᵀ by blocks (F = [[I, a], [0, b]])
        let wq = tangent_to_state_in(&fr, &gram(&self.jt)) * self.q;
        let fa = f.fixed_view::<3, 3>(0, 3).into_owned();
        let fb = f.fixed_view::<3, 3>(3, 3).into_owned();
        self.p = sandwich(&self.p, &fa, &fb) + wq;
        for i in 0..6 {
            self.p[(i, i)] += 1e-16;
        }
        symmetrize(&mut self.p);
        self.mu = mu;
        self.frame = Some((mu, fr));
        self.prev_g = g;
        if self.prediction == Prediction::Transport {
            self.prev_jt.copy_from(&self.jt);
        }
    }

    /// Update with the measured relative orientation `z` (the free disk's
    /// orientation in the anchored disk's frame) whose rotation error (a
    /// world-frame rotation vector in the anchor's frame) has covariance
    /// `sigma`. Joseph form.
    pub fn update(&mut self, z: &Vector3<f64>, sigma: &Matrix3<f64>) {
        let ei = self.frame().ei;
        let r = ei * sigma * ei.transpose() * self.r_scale;
        let nu = Vector3::from_fn(|i, _| lie::wrap(z[i] - self.mu[3 + i]));
        // H = [0 I]: H P Hᵀ and P Hᵀ are blocks of P.
        let pht: SMatrix<f64, 6, 3> = self.p.fixed_view::<6, 3>(0, 3).into_owned();
        let s = pht.fixed_view::<3, 3>(3, 0) + r;
        let Some(si) = s.try_inverse() else {
            return;
        };
        let k = pht * si;
        self.mu += k * nu;
        wrap_state(&mut self.mu);
        // Joseph: (I − KH) Σ (I − KH)ᵀ + K R Kᵀ, I − KH = [[I, −K_p], [0, I − K_a]]
        let kp = -k.fixed_view::<3, 3>(0, 0).into_owned();
        let ka = Matrix3::identity() - k.fixed_view::<3, 3>(3, 0);
        self.p = sandwich(&self.p, &kp, &ka) + k * r * k.transpose();
        symmetrize(&mut self.p);
    }

    /// Update from the two disks' IMU orientations (disk frames, world):
    /// `z = rpy(R̃_Aᵀ R̃_F)`, error covariance `R_Aᵀ(Σ_A + Σ_F)R_A`.
    pub fn update_imu(
        &mut self,
        anchored_q: &nalgebra::UnitQuaternion<f64>,
        free_q: &nalgebra::UnitQuaternion<f64>,
        sigma_world: &Matrix3<f64>,
    ) {
        let z = lie::rpy(&(anchored_q.inverse() * free_q));
        let ra = self.anchor.rotation.to_rotation_matrix().into_inner();
        let s = ra.transpose() * sigma_world * ra;
        self.update(&z, &s);
    }

    /// The mode switch: the free disk anchors; rebase.
    pub fn rebase(&mut self) {
        let x = pose_of(&self.mu);
        let jm = to_tangent(&self.mu);
        let ja = lie::compose_jac_left(&x);
        self.p_anchor = ja * self.p_anchor * ja.transpose() + jm * self.p * jm.transpose();
        symmetrize(&mut self.p_anchor);
        self.anchor *= x;
        let (mu, g) = rebase_state(&self.mu);
        self.mu = mu;
        self.p = g * self.p * g.transpose();
        symmetrize(&mut self.p);
        self.anchored = self.anchored.other();
        if self.prediction == Prediction::Transport {
            self.prev_jt = lie::inverse_jac(&self.prev_g) * &self.prev_jt;
        }
        self.prev_g = self.prev_g.inverse();
    }

    /// World estimates of the anchored and the free disk.
    pub fn world(&self) -> (Estimate, Estimate) {
        let x = pose_of(&self.mu);
        let jm = to_tangent(&self.mu);
        let ja = lie::compose_jac_left(&x);
        let mut c = ja * self.p_anchor * ja.transpose() + jm * self.p * jm.transpose();
        symmetrize(&mut c);
        (
            Estimate {
                pose: self.anchor,
                cov: Some(self.p_anchor),
            },
            Estimate {
                pose: self.anchor * x,
                cov: Some(c),
            },
        )
    }
}

/// Run the EKF over a run (needs the IMU orientation output).
pub fn run(
    sections: &[SectionModel],
    inputs: &Inputs,
    spec: &ImuSpec,
    data: &ImuData,
    noise: f64,
    walk: f64,
    cfg: &EkfConfig,
) -> Track {
    let mut track = Track::new("ekf", inputs.steps.len());
    let Some(first) = inputs.steps.first() else {
        return track;
    };
    let mut ekf = Ekf::new(
        sections,
        first.anchored,
        &first.commanded,
        inputs.initial,
        noise,
        walk,
        inputs.dt,
        cfg,
    );
    let ahrs = &spec.model.ahrs;
    for (k, step) in inputs.steps.iter().enumerate() {
        if k > 0 {
            if step.anchored != ekf.anchored {
                ekf.rebase();
            }
            ekf.predict(&step.commanded);
        }
        let (a, f) = match ekf.anchored {
            End::Bottom => (0, 1),
            End::Top => (1, 0),
        };
        let qa = data.disk(a).get(k).and_then(|r| r.orientation());
        let qf = data.disk(f).get(k).and_then(|r| r.orientation());
        match (qa, qf) {
            (Some(qa), Some(qf)) => {
                let qa = super::baseline::disk_orientation(&qa, spec.mount(a));
                let qf = super::baseline::disk_orientation(&qf, spec.mount(f));
                let t = k as f64 * inputs.dt;
                let s = Matrix3::from_diagonal(&(ahrs.variance(t) * 2.0));
                ekf.update_imu(&qa, &qf, &s);
            }
            _ => track.skipped += 1,
        }
        let (ea, ef) = ekf.world();
        track.push(ekf.anchored, ea, ef);
    }
    track
}

#[cfg(test)]
mod tests;
