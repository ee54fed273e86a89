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
//! `3N < 6`. With a calibration prior `σ_c` ([`SmootherConfig::calibration`])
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

use nalgebra::{DMatrix, DVector, Isometry3, Matrix6, Vector6};

use super::block::BlockSystem;
use super::factors::{BetweenRole, Factor, FactorKind, Jacobians, residual_dim};
use super::marginals::Marginals;
use super::noise::Gaussian;
use super::robust::Robust;
use super::solver::{LmOptions, LmReport, levenberg_marquardt};
use super::variables::{Key, Layout, PoseKey, SampleState, Values, WalkKey, b, g, t};
use super::{GraphSample, SmootherConfig, SmootherError, Solution};
use crate::config::model::RobotModel;
use crate::geometry::lie::jr_inv_so3;
use crate::geometry::pipe::Pipe;
use crate::kinematics;
use crate::locomotion::gait::End;

/// A Gaussian prior on one sample's block left by marginalising the
/// samples before it (fixed-lag mode): cost `½ δᵀ H δ + gᵀ δ`,
/// `δ = x ⊖ x̄` (the product local coordinates of each variable at the
/// linearisation point `x̄`, [`SampleState::local`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MarginalPrior {
    /// `x̄`.
    pub lin: SampleState,
    /// `H` (`d × d`, symmetric positive semi-definite).
    pub h: DMatrix<f64>,
    /// `g` (`d`).
    pub g: DVector<f64>,
}

/// A factor graph over `N` samples (module docs).
#[derive(Debug, Clone)]
pub struct FactorGraph {
    initial: Values,
    factors: Vec<Factor>,
    marginal: Option<MarginalPrior>,
    pipe: Option<Pipe>,
    dt: f64,
}

fn bad(what: impl Into<String>, value: impl std::fmt::Debug, rule: &str) -> SmootherError {
    SmootherError::InvalidInput {
        what: what.into(),
        value: format!("{value:?}"),
        rule: rule.to_string(),
    }
}

fn iso_finite(x: &Isometry3<f64>) -> bool {
    x.translation.vector.iter().all(|v| v.is_finite())
        && x.rotation.coords.iter().all(|v| v.is_finite())
}

impl FactorGraph {
    /// A graph from its parts, validated: every key exists in `initial`'s
    /// layout and sample range, every factor touches one sample or two
    /// consecutive ones, noise dimensions match residuals, measurements are
    /// finite, robust parameters positive, wall factors have a pipe.
    pub fn new(
        initial: Values,
        factors: Vec<Factor>,
        marginal: Option<MarginalPrior>,
        pipe: Option<Pipe>,
        dt: f64,
    ) -> Result<Self, SmootherError> {
        if initial.is_empty() {
            return Err(SmootherError::Empty);
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad("dt", dt, "must be finite and > 0"));
        }
        let n = initial.len();
        for (i, s) in initial.samples.iter().enumerate() {
            if !(iso_finite(&s.bottom)
                && iso_finite(&s.top)
                && s.bias_bottom
                    .iter()
                    .chain(s.bias_top.iter())
                    .all(|v| v.is_finite()))
            {
                return Err(bad(
                    format!("initial values of sample {i}"),
                    s,
                    "must be finite",
                ));
            }
        }
        for (fi, f) in factors.iter().enumerate() {
            let keys = f.keys();
            let lo = keys.iter().map(Key::sample).min().unwrap_or(0);
            let hi = keys.iter().map(Key::sample).max().unwrap_or(0);
            for k in &keys {
                if k.sample() >= n {
                    return Err(SmootherError::BadKey {
                        factor: fi,
                        key: k.to_string(),
                        reason: format!("the graph has {n} sample(s)"),
                    });
                }
                if initial.layout.offset(k).is_none() {
                    return Err(SmootherError::BadKey {
                        factor: fi,
                        key: k.to_string(),
                        reason: "the graph has no gyro-bias variables".into(),
                    });
                }
            }
            if hi - lo > 1 {
                return Err(SmootherError::BadKey {
                    factor: fi,
                    key: keys
                        .iter()
                        .map(Key::to_string)
                        .collect::<Vec<_>>()
                        .join(","),
                    reason: "a factor may only join one sample or two consecutive ones".into(),
                });
            }
            if f.noise.dim() != residual_dim(&f.kind) {
                return Err(bad(
                    format!("factor {fi} noise"),
                    f.noise.dim(),
                    "noise dimension must equal the residual dimension",
                ));
            }
            if !f.robust.is_valid() {
                return Err(bad(
                    format!("factor {fi} robust"),
                    f.robust,
                    "parameter must be finite and > 0",
                ));
            }
            let finite = match &f.kind {
                FactorKind::PriorPose { measured, .. }
                | FactorKind::BetweenPose { measured, .. } => iso_finite(measured),
                FactorKind::Rotation { measured, .. }
                | FactorKind::AhrsRotation { measured, .. } => {
                    measured.coords.iter().all(|v| v.is_finite())
                }
                FactorKind::Gyro { omega, dt, .. } => {
                    omega.iter().all(|v| v.is_finite()) && dt.is_finite() && *dt > 0.0
                }
                FactorKind::PriorBias { measured, .. } => measured.iter().all(|v| v.is_finite()),
                FactorKind::BiasWalk { .. }
                | FactorKind::PriorWalk { .. }
                | FactorKind::WalkStep { .. } => true,
                FactorKind::WalkCoupling {
                    tendons, sections, ..
                } => {
                    tendons.len() == sections.len()
                        && tendons.iter().flatten().all(|v| v.is_finite())
                }
                FactorKind::Wall { distance, .. } => {
                    if pipe.is_none() {
                        return Err(bad(
                            format!("factor {fi}"),
                            "wall",
                            "a wall factor needs a pipe",
                        ));
                    }
                    distance.is_finite()
                }
            };
            if !finite {
                return Err(bad(
                    format!("factor {fi} measurement"),
                    &f.kind,
                    "must be finite",
                ));
            }
        }
        if let Some(m) = &marginal {
            let d = initial.layout.dim();
            if m.h.nrows() != d || m.h.ncols() != d || m.g.len() != d {
                return Err(bad(
                    "marginal prior",
                    (m.h.shape(), m.g.len()),
                    "must match the block size",
                ));
            }
            if !(m.h.iter().chain(m.g.iter()).all(|v| v.is_finite())
                && iso_finite(&m.lin.bottom)
                && iso_finite(&m.lin.top))
            {
                return Err(bad("marginal prior", "", "must be finite"));
            }
        }
        Ok(FactorGraph {
            initial,
            factors,
            marginal,
            pipe,
            dt,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.initial.len()
    }

    /// True when the graph has no samples (never, for a validated graph).
    pub fn is_empty(&self) -> bool {
        self.initial.is_empty()
    }

    /// Which variables each sample holds.
    pub fn layout(&self) -> Layout {
        self.initial.layout
    }

    /// The initial values (dead reckoning for [`build_graph`]).
    pub fn initial(&self) -> &Values {
        &self.initial
    }

    /// The factors.
    pub fn factors(&self) -> &[Factor] {
        &self.factors
    }

    /// The marginal prior on sample 0 (fixed-lag windows only).
    pub fn marginal_prior(&self) -> Option<&MarginalPrior> {
        self.marginal.as_ref()
    }

    /// The pipe used by wall factors.
    pub fn pipe(&self) -> Option<&Pipe> {
        self.pipe.as_ref()
    }

    /// Sample period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Total tangent dimension `N d`.
    pub fn dim(&self) -> usize {
        self.initial.dim()
    }

    pub(crate) fn parts_mut(
        &mut self,
    ) -> (&mut Values, &mut Vec<Factor>, &mut Option<MarginalPrior>) {
        (&mut self.initial, &mut self.factors, &mut self.marginal)
    }

    fn check_values(&self, values: &Values) -> Result<(), SmootherError> {
        if values.layout != self.layout() || values.len() != self.len() {
            return Err(bad(
                "values",
                (values.layout, values.len()),
                "must have the graph's layout and sample count",
            ));
        }
        Ok(())
    }

    /// Total cost `Σ ρ(‖r̃‖)` (`½‖r̃‖²` for Gaussian factors), plus the
    /// marginal prior's; GTSAM's `graph.error(values)`.
    pub fn cost(&self, values: &Values) -> Result<f64, SmootherError> {
        self.check_values(values)?;
        let pipe = self.pipe.as_ref();
        let mut c: f64 = self
            .factors
            .iter()
            .map(|f| f.loss(values, pipe).unwrap_or(0.0))
            .sum();
        if let Some(m) = &self.marginal {
            c += marginal_cost(m, values);
        }
        Ok(c)
    }

    /// All whitened residuals `L⁻¹ r` (no robust weights), factor by factor
    /// (for reference solvers and diagnostics).
    pub fn whitened_residuals(&self, values: &Values) -> Result<Vec<f64>, SmootherError> {
        self.check_values(values)?;
        let pipe = self.pipe.as_ref();
        Ok(self
            .factors
            .iter()
            .flat_map(|f| f.whitened(values, pipe).unwrap_or_default())
            .collect())
    }

    /// Assemble `H = Σ J̃ᵀ J̃` and `g = Σ J̃ᵀ r̃` (whitened, robust-weighted)
    /// at `values` into `sys`; returns the cost.
    pub fn linearize(&self, values: &Values, sys: &mut BlockSystem) -> Result<f64, SmootherError> {
        self.check_values(values)?;
        let d = self.layout().dim();
        if sys.n != self.len() || sys.d != d {
            *sys = BlockSystem::zeros(self.len(), d);
        } else {
            sys.clear();
        }
        Ok(linearize_into(
            &self.factors,
            self.marginal.as_ref(),
            self.pipe.as_ref(),
            values,
            sys,
        ))
    }

    /// Optimise from the initial values (Levenberg–Marquardt,
    /// [`super::solver`]).
    pub fn optimize(&self, opts: &LmOptions) -> Result<Solution<'_>, SmootherError> {
        self.optimize_from(self.initial.clone(), opts)
    }

    /// Optimise from `start`.
    pub fn optimize_from(
        &self,
        start: Values,
        opts: &LmOptions,
    ) -> Result<Solution<'_>, SmootherError> {
        self.check_values(&start)?;
        let rep = levenberg_marquardt(self, start, opts)?;
        Ok(Solution::new(self, rep))
    }

    /// Run the optimiser and return its report only.
    pub(crate) fn solve(&self, start: Values, opts: &LmOptions) -> Result<LmReport, SmootherError> {
        self.check_values(&start)?;
        levenberg_marquardt(self, start, opts)
    }

    /// Marginal covariances at `values` (normally the optimum): the diagonal
    /// blocks of the inverse of the undamped information matrix.
    pub fn marginals(&self, values: &Values) -> Result<Marginals, SmootherError> {
        let mut sys = BlockSystem::zeros(self.len(), self.layout().dim());
        self.linearize(values, &mut sys)?;
        let f = sys
            .factor(0.0)
            .map_err(|sample| SmootherError::NotPositiveDefinite { sample })?;
        Ok(Marginals::from_factor(self.layout(), &f))
    }
}

/// Accumulate `factors` (and a marginal prior on sample 0) linearised at
/// `values` into a cleared `sys` of matching size; returns the cost.
pub(crate) fn linearize_into(
    factors: &[Factor],
    marginal: Option<&MarginalPrior>,
    pipe: Option<&Pipe>,
    values: &Values,
    sys: &mut BlockSystem,
) -> f64 {
    let layout = values.layout;
    let d = layout.dim();
    let mut cost = 0.0;
    let mut jac = Jacobians::default();
    for f in factors {
        if let Some((r, loss)) = f.linearize_into(values, pipe, &mut jac) {
            cost += loss;
            accumulate(sys, layout, f.noise.dim(), &r, &jac);
        }
    }
    if let Some(m) = marginal {
        let (c, hm, gm) = marginal_terms(m, values);
        cost += c;
        let blk = sys.diag_block_mut(0);
        for (dst, src) in blk.iter_mut().zip(hm.iter()) {
            *dst += src;
        }
        for (dst, src) in sys.rhs[..d].iter_mut().zip(gm.iter()) {
            *dst += src;
        }
    }
    cost
}

/// Add one linearised factor into the block system: `J̃ₐᵀ r̃` into the
/// gradient, `J̃ₐᵀ J̃_b` into the diagonal block (same sample) or the upper
/// block `E` (consecutive samples). Residuals of dimension ≤ 3 use only the
/// first three Jacobian rows.
fn accumulate(
    sys: &mut BlockSystem,
    layout: Layout,
    dim: usize,
    r: &Vector6<f64>,
    jac: &Jacobians,
) {
    if dim <= 3 {
        let r3 = r.fixed_rows::<3>(0);
        accumulate_rows(
            sys,
            layout,
            jac,
            |j: &Matrix6<f64>| j.fixed_rows::<3>(0).tr_mul(&r3),
            |a, b| a.fixed_rows::<3>(0).tr_mul(&b.fixed_rows::<3>(0)),
        );
    } else {
        accumulate_rows(
            sys,
            layout,
            jac,
            |j: &Matrix6<f64>| j.tr_mul(r),
            |a, b| a.tr_mul(b),
        );
    }
}

fn accumulate_rows(
    sys: &mut BlockSystem,
    layout: Layout,
    jac: &Jacobians,
    grad: impl Fn(&Matrix6<f64>) -> Vector6<f64>,
    prod: impl Fn(&Matrix6<f64>, &Matrix6<f64>) -> Matrix6<f64>,
) {
    let d = layout.dim();
    let dd = d * d;
    let slot = |k: &Key| (k.sample(), layout.offset(k).unwrap_or(0), k.dim());
    for (a, (ka, ja)) in jac.keys.iter().zip(&jac.blocks).enumerate() {
        let Some(ka) = ka else { continue };
        let (sa, oa, wa) = slot(ka);
        let g = grad(ja);
        for (dst, v) in sys.rhs[sa * d + oa..sa * d + oa + wa]
            .iter_mut()
            .zip(g.iter())
        {
            *dst += v;
        }
        // pairs (a, b) with b ≥ a; a same-sample pair also fills its mirror
        for (kb, jb) in jac.keys.iter().zip(&jac.blocks).skip(a) {
            let Some(kb) = kb else { continue };
            let (sb, ob, wb) = slot(kb);
            let p = prod(ja, jb);
            let add =
                |buf: &mut [f64], (o1, w1): (usize, usize), (o2, w2): (usize, usize), tr: bool| {
                    for q in 0..w2 {
                        let col = &mut buf[(o2 + q) * d + o1..(o2 + q) * d + o1 + w1];
                        for (r, dst) in col.iter_mut().enumerate() {
                            *dst += if tr { p[(q, r)] } else { p[(r, q)] };
                        }
                    }
                };
            if sa == sb {
                let buf = &mut sys.diag[sb * dd..(sb + 1) * dd];
                add(buf, (oa, wa), (ob, wb), false);
                if oa != ob {
                    add(buf, (ob, wb), (oa, wa), true);
                }
            } else if sa + 1 == sb {
                add(
                    &mut sys.upper[sb * dd..(sb + 1) * dd],
                    (oa, wa),
                    (ob, wb),
                    false,
                );
            } else if sb + 1 == sa {
                add(
                    &mut sys.upper[sa * dd..(sa + 1) * dd],
                    (ob, wb),
                    (oa, wa),
                    true,
                );
            }
        }
    }
}

/// Cost `½ δᵀHδ + gᵀδ` of a marginal prior at `values` (sample 0).
fn marginal_cost(m: &MarginalPrior, values: &Values) -> f64 {
    let delta = DVector::from_vec(values.samples[0].local(values.layout, &m.lin));
    0.5 * delta.dot(&(&m.h * &delta)) + m.g.dot(&delta)
}

/// Cost, `JᵀHJ` (column-major `d × d`) and `Jᵀ(Hδ + g)` of a marginal
/// prior at `values` (sample 0).
fn marginal_terms(m: &MarginalPrior, values: &Values) -> (f64, Vec<f64>, Vec<f64>) {
    let layout = values.layout;
    let d = layout.dim();
    let x = &values.samples[0];
    let delta = DVector::from_vec(x.local(layout, &m.lin));
    let hd = &m.h * &delta;
    let cost = 0.5 * delta.dot(&hd) + m.g.dot(&delta);
    // J = blockdiag(J_r⁻¹(δφ), R̄ᵀR, …, I)
    let mut j = DMatrix::<f64>::identity(d, d);
    for (o, (xb, lb)) in [(0, (&x.bottom, &m.lin.bottom)), (6, (&x.top, &m.lin.top))] {
        let dphi = nalgebra::Vector3::new(delta[o], delta[o + 1], delta[o + 2]);
        j.view_mut((o, o), (3, 3)).copy_from(&jr_inv_so3(&dphi));
        let rr = (lb.rotation.inverse() * xb.rotation)
            .to_rotation_matrix()
            .into_inner();
        j.view_mut((o + 3, o + 3), (3, 3)).copy_from(&rr);
    }
    let hj = j.transpose() * &m.h * &j;
    let gj = j.transpose() * (hd + &m.g);
    (cost, hj.as_slice().to_vec(), gj.as_slice().to_vec())
}

/// The PCC coupling measurement `FK(u)` and its covariance (module docs).
pub fn coupling(
    model: &RobotModel,
    tendons: &[[f64; 3]],
    cfg: &SmootherConfig,
) -> Result<(Isometry3<f64>, Gaussian), SmootherError> {
    let (fk, j) = kinematics::tip_jacobian(&model.sections, tendons, &Isometry3::identity())
        .map_err(|e| bad("tendons", tendons.len(), &e.to_string()))?;
    let rt = fk.rotation.inverse().to_rotation_matrix().into_inner();
    let cols = j.ncols();
    let mut ju = DMatrix::<f64>::zeros(6, cols);
    for c in 0..cols {
        let v = nalgebra::Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
        let w = nalgebra::Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
        let (wb, vb) = (rt * w, rt * v);
        for r in 0..3 {
            ju[(r, c)] = wb[r];
            ju[(3 + r, c)] = vb[r];
        }
    }
    let s2 = cfg.actuator_sigma * cfg.actuator_sigma;
    let mut cov = &ju * ju.transpose() * s2;
    for (k, f) in cfg.coupling_floor.iter().enumerate() {
        cov[(k, k)] += f * f;
    }
    if let Some(c) = cfg.calibration {
        let n = model.sections.len();
        let mut jt = crate::estimation::model::TangentJac::zeros(3 * n);
        let mut jc = crate::estimation::model::TangentJac::zeros(3 * n);
        crate::estimation::model::relative_jacobians(
            &model.sections,
            End::Bottom,
            tendons,
            &[],
            &mut jt,
            Some(&mut jc),
        );
        for col in 0..3 * n {
            let v = jc.column(col);
            cov += v * v.transpose() * (c[col % 3] * c[col % 3]);
        }
    }
    Ok((fk, Gaussian::from_covariance(&cov)?))
}

/// IMU-aided dead-reckoning step (the initial values): the anchored disk
/// keeps its pose and the free one follows `FK(u)`. When the anchored end
/// changes (`previous` is the end anchored at the previous sample), the
/// new anchor takes its IMU orientation (if finite) at its dead-reckoned
/// position, at this sample and, so that the anchor factor holds, in
/// `prev`; orientation drift then does not accumulate across cycles and the
/// first linearisation is close to the optimum.
pub fn predict(
    prev: &mut SampleState,
    previous: End,
    s: &GraphSample,
    fk: &Isometry3<f64>,
) -> SampleState {
    let imu = match s.anchored {
        End::Bottom => s.imu_bottom,
        End::Top => s.imu_top,
    };
    if s.anchored != previous
        && let Some(q) = imu.filter(finite_quat)
    {
        match s.anchored {
            End::Bottom => prev.bottom.rotation = q,
            End::Top => prev.top.rotation = q,
        }
    }
    let mut out = *prev;
    match s.anchored {
        End::Bottom => out.top = out.bottom * fk,
        End::Top => out.bottom = out.top * fk.inverse(),
    }
    out
}

fn finite_quat(q: &nalgebra::UnitQuaternion<f64>) -> bool {
    q.coords.iter().all(|v| v.is_finite())
}

/// Everything [`append_sample`] needs besides the sample.
pub(crate) struct SampleContext<'a> {
    pub model: &'a RobotModel,
    pub cfg: &'a SmootherConfig,
    pub dt: f64,
    pub pipe: Option<&'a Pipe>,
    pub layout: Layout,
}

/// Check a sample's shape and values.
pub(crate) fn check_sample(
    model: &RobotModel,
    i: usize,
    s: &GraphSample,
) -> Result<(), SmootherError> {
    if model.sections.is_empty() {
        return Err(bad(
            "model",
            &model.name,
            "a robot needs at least one section",
        ));
    }
    if s.tendons.len() != model.sections.len() {
        return Err(SmootherError::SectionCount {
            sample: i,
            expected: model.sections.len(),
            got: s.tendons.len(),
        });
    }
    if !s.tendons.iter().flatten().all(|v| v.is_finite()) {
        return Err(bad(
            format!("sample {i} tendons"),
            &s.tendons,
            "lengths must be finite",
        ));
    }
    Ok(())
}

/// Append the factors of sample `i` (local index; `i = 0` has no
/// predecessor and gets no anchor or gyro factors). Returns `FK(u_i)` and
/// the number of skipped (non-finite) sensor readings.
pub(crate) fn append_sample(
    ctx: &SampleContext<'_>,
    i: usize,
    s: &GraphSample,
    out: &mut Vec<Factor>,
) -> Result<(Isometry3<f64>, usize), SmootherError> {
    let cfg = ctx.cfg;
    check_sample(ctx.model, i, s)?;
    let mut skipped = 0;
    let (fk, noise) = coupling(ctx.model, &s.tendons, cfg)?;
    let kind = if ctx.layout.walk > 0 {
        FactorKind::WalkCoupling {
            from: b(i),
            to: t(i),
            sections: std::sync::Arc::new(ctx.model.sections.clone()),
            tendons: s.tendons.clone(),
        }
    } else {
        FactorKind::BetweenPose {
            role: BetweenRole::Coupling,
            from: b(i),
            to: t(i),
            measured: fk,
        }
    };
    out.push(Factor {
        kind,
        noise,
        robust: cfg.coupling_robust,
    });
    if let (Some(walk), true) = (cfg.walk, i > 0) {
        let step = Gaussian::isotropic(3, walk * ctx.dt.sqrt())?;
        for section in 0..ctx.layout.walk {
            out.push(Factor {
                kind: FactorKind::WalkStep {
                    from: WalkKey {
                        section,
                        sample: i - 1,
                    },
                    to: WalkKey { section, sample: i },
                },
                noise: step.clone(),
                robust: Robust::None,
            });
        }
    }
    if i > 0 {
        let a = s.anchored;
        out.push(Factor {
            kind: FactorKind::BetweenPose {
                role: BetweenRole::Anchor,
                from: PoseKey::new(a, i - 1),
                to: PoseKey::new(a, i),
                measured: Isometry3::identity(),
            },
            noise: Gaussian::from_sigmas(&cfg.anchor_sigmas)?,
            robust: Robust::None,
        });
    }
    for (disk, q) in [(End::Bottom, &s.imu_bottom), (End::Top, &s.imu_top)] {
        if let Some(q) = q {
            if finite_quat(q) {
                let key = PoseKey::new(disk, i);
                out.push(Factor {
                    kind: match cfg.ahrs_bias {
                        Some(_) => FactorKind::AhrsRotation {
                            key,
                            bias: g(disk, i),
                            measured: *q,
                        },
                        None => FactorKind::Rotation { key, measured: *q },
                    },
                    noise: Gaussian::from_sigmas(&cfg.imu_sigmas)?,
                    robust: cfg.imu_robust,
                });
            } else {
                skipped += 1;
            }
        }
    }
    if ctx.layout.bias && i > 0 {
        let gyro_sigma = cfg.gyro_noise_density * ctx.dt.sqrt();
        let walk = match cfg.ahrs_bias {
            Some(a) => Gaussian::from_sigmas(&a.walk.map(|w| w * ctx.dt.sqrt()))?,
            None => Gaussian::isotropic(3, cfg.bias_walk * ctx.dt.sqrt())?,
        };
        for (disk, w) in [(End::Bottom, &s.gyro_bottom), (End::Top, &s.gyro_top)] {
            if let Some(w) = w {
                if w.iter().all(|v| v.is_finite()) {
                    out.push(Factor {
                        kind: FactorKind::Gyro {
                            from: PoseKey::new(disk, i - 1),
                            to: PoseKey::new(disk, i),
                            bias: g(disk, i - 1),
                            omega: *w,
                            dt: ctx.dt,
                        },
                        noise: Gaussian::isotropic(3, gyro_sigma)?,
                        robust: cfg.gyro_robust,
                    });
                } else {
                    skipped += 1;
                }
            }
            out.push(Factor {
                kind: FactorKind::BiasWalk {
                    from: g(disk, i - 1),
                    to: g(disk, i),
                },
                noise: walk.clone(),
                robust: Robust::None,
            });
        }
    }
    if let Some(pipe) = ctx.pipe {
        let n = ctx.model.sections.len();
        for (disk, on, sec) in [
            (End::Bottom, s.wall_bottom, 0),
            (End::Top, s.wall_top, n - 1),
        ] {
            if on {
                out.push(Factor {
                    kind: FactorKind::Wall {
                        key: PoseKey::new(disk, i),
                        distance: pipe.radius - ctx.model.sections[sec].body_radius,
                    },
                    noise: Gaussian::isotropic(1, cfg.wall_sigma)?,
                    robust: Robust::None,
                });
            }
        }
    }
    Ok((fk, skipped))
}

/// The prior factors of the first sample: `B(0)` pose prior and, with
/// biases, zero-mean bias priors.
pub(crate) fn prior_factors(
    prior: &Isometry3<f64>,
    cfg: &SmootherConfig,
    layout: Layout,
    out: &mut Vec<Factor>,
) -> Result<(), SmootherError> {
    if !iso_finite(prior) {
        return Err(bad("prior", prior, "must be finite"));
    }
    out.push(Factor {
        kind: FactorKind::PriorPose {
            key: b(0),
            measured: *prior,
        },
        noise: Gaussian::from_sigmas(&cfg.prior_sigmas)?,
        robust: Robust::None,
    });
    for section in 0..layout.walk {
        // the walk starts at zero: the commanded lengths are exact at first
        out.push(Factor {
            kind: FactorKind::PriorWalk {
                key: WalkKey { section, sample: 0 },
            },
            noise: Gaussian::isotropic(3, 1e-9)?,
            robust: Robust::None,
        });
    }
    if layout.bias {
        for disk in [End::Bottom, End::Top] {
            out.push(Factor {
                kind: FactorKind::PriorBias {
                    key: g(disk, 0),
                    measured: nalgebra::Vector3::zeros(),
                },
                noise: match cfg.ahrs_bias {
                    Some(a) => Gaussian::from_sigmas(&a.prior)?,
                    None => Gaussian::isotropic(3, cfg.bias_prior_sigma)?,
                },
                robust: Robust::None,
            });
        }
    }
    Ok(())
}

/// Build the smoother's factor graph (module docs) for `samples` taken
/// every `dt` seconds, with the prior `prior` on the first bottom pose.
/// Wall factors need `pipe`; without one, the wall flags are ignored.
/// Non-finite IMU readings are skipped.
pub fn build_graph(
    model: &RobotModel,
    samples: &[GraphSample],
    dt: f64,
    prior: &Isometry3<f64>,
    cfg: &SmootherConfig,
    pipe: Option<&Pipe>,
) -> Result<FactorGraph, SmootherError> {
    cfg.validate()?;
    if samples.is_empty() {
        return Err(SmootherError::Empty);
    }
    if cfg.walk.is_some() && cfg.walk_sections != model.sections.len() {
        return Err(bad(
            "walk_sections",
            cfg.walk_sections,
            "must equal the model's number of sections",
        ));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(bad("dt", dt, "must be finite and > 0"));
    }
    let layout = cfg.layout();
    let ctx = SampleContext {
        model,
        cfg,
        dt,
        pipe,
        layout,
    };
    let mut factors = Vec::with_capacity(samples.len() * 6);
    prior_factors(prior, cfg, layout, &mut factors)?;
    let mut states: Vec<SampleState> = Vec::with_capacity(samples.len());
    for (i, s) in samples.iter().enumerate() {
        let (fk, _) = append_sample(&ctx, i, s, &mut factors)?;
        let state = match states.last_mut() {
            None => SampleState::new(*prior, prior * fk),
            Some(prev) => predict(prev, samples[i - 1].anchored, s, &fk),
        };
        states.push(state);
    }
    FactorGraph::new(
        Values {
            layout,
            samples: states,
        },
        factors,
        None,
        pipe.cloned(),
        dt,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector3, Vector6};

    /// The marginal prior's gradient (the `Jᵀ(Hδ + g)` the fixed-lag
    /// smoother relies on) against central differences of its cost.
    #[test]
    fn marginal_prior_gradient_against_central_differences() {
        for (bias, walk) in [(false, 0), (true, 0), (true, 3)] {
            let layout = Layout { bias, walk };
            let d = layout.dim();
            let lin = SampleState {
                bottom: Isometry3::new(Vector3::new(0.1, 0.0, 0.2), Vector3::new(0.2, -0.1, 0.3)),
                top: Isometry3::new(Vector3::new(0.0, 0.1, 0.35), Vector3::new(-0.3, 0.2, 0.1)),
                bias_bottom: Vector3::new(0.01, 0.0, 0.0),
                bias_top: Vector3::new(0.0, -0.01, 0.0),
                walk: [Vector3::new(1e-4, 0.0, 0.0); 3],
            };
            let a = DMatrix::from_fn(d, d, |r, c| ((r * 7 + c * 3) % 11) as f64 / 11.0 - 0.4);
            let h = &a * a.transpose() + DMatrix::identity(d, d);
            let g = DVector::from_fn(d, |r, _| 0.1 * r as f64 - 0.5);
            let mut x = lin;
            x.bottom = crate::geometry::lie::retract(
                &x.bottom,
                &Vector6::new(0.2, -0.1, 0.3, 0.01, 0.02, -0.01),
            );
            x.top = crate::geometry::lie::retract(
                &x.top,
                &Vector6::new(-0.1, 0.25, 0.05, -0.02, 0.0, 0.03),
            );
            x.bias_bottom += Vector3::new(0.001, 0.002, -0.001);
            let values = Values {
                layout,
                samples: vec![x],
            };
            let graph = FactorGraph::new(
                values.clone(),
                Vec::new(),
                Some(MarginalPrior { lin, h, g }),
                None,
                0.02,
            )
            .unwrap();
            let mut sys = BlockSystem::zeros(1, d);
            graph.linearize(&values, &mut sys).unwrap();
            let step = 1e-6;
            for k in 0..d {
                let mut delta = vec![0.0; d];
                delta[k] = step;
                let fp = graph.cost(&values.retract(&delta).unwrap()).unwrap();
                delta[k] = -step;
                let fm = graph.cost(&values.retract(&delta).unwrap()).unwrap();
                let num = (fp - fm) / (2.0 * step);
                assert!(
                    (num - sys.rhs[k]).abs() < 1e-6 * (1.0 + num.abs()),
                    "bias {bias} k {k}: {num} vs {}",
                    sys.rhs[k]
                );
            }
        }
    }
}
