//! Online fixed-lag smoother (the paper's "iSAM2 for real time"): a sliding
//! window solved incrementally.
//!
//! The window holds the newest `W` samples. Each sample `j` keeps its
//! linearisation point `x̄_j`, its factors split into the **unary** ones
//! (its own variables only) and the **binary** ones (with sample `j − 1`:
//! anchor, walk and bias steps), each group's linearised contribution
//! (`J̃ᵀJ̃`, `J̃ᵀr̃`, whitened and robust-weighted, [`super::graph`]) and
//! its block of the factor `H = L Lᵀ` of the window's block-tridiagonal
//! information matrix ([`super::block`]): `Uⱼ`, `Lⱼ⁻¹` and the forward
//! sweep `yⱼ = Lⱼ⁻¹(bⱼ − Uⱼᵀ y_{j−1})`.
//!
//! Ordered oldest to newest, block `j` of the factor depends only on the
//! blocks before it, so a change at sample `k` refactors blocks `k − 1 …`
//! and nothing older. At each [`FixedLag::push`] (Kaess et al., "iSAM2",
//! IJRR 2012, §V: fluid relinearisation, in the block-tridiagonal setting
//! of a chain):
//!
//! 1. the new sample's variables are dead-reckoned from the previous
//!    estimate, its factors linearised there, and the last two blocks of
//!    the factor recomputed (its binary factors change `D_{n−2}`);
//! 2. the Gauss–Newton step `δ = −H⁻¹ b` of every sample is one backward
//!    sweep; the estimate is `x̄ ⊕ δ`;
//! 3. every sample whose step has `‖δⱼ‖∞ > relinearize` (and all newer
//!    ones: they are refactored anyway) is **relinearised**: `x̄ⱼ ← x̄ⱼ ⊕ δⱼ`,
//!    its groups re-linearised, the factor recomputed from the oldest of
//!    them; back to 2, at most `lag_lm.max_iterations` times. Samples whose
//!    step stays below the threshold keep their linearisation; their
//!    estimate still moves with `δ`, exact to first order (the error is
//!    second order in a step below the threshold);
//! 4. the newest sample's estimate and its marginal covariance
//!    `(L_{n−1} L_{n−1}ᵀ)⁻¹` (the last block of the factor) are emitted;
//! 5. when the window holds more than `W` samples the oldest is
//!    **marginalised**. Its elimination is block 0 of the factor already:
//!    the prior it leaves on sample 1 is `H' = D₁ᵇ − U₁ᵀU₁`,
//!    `g' = g₁ᵇ − U₁ᵀ y₀` (`ᵇ`: sample 1's binary factors, the only ones
//!    that touch sample 0), cost `½ δᵀH'δ + g'ᵀδ`, `δ = x₁ ⊖ x̄₁` at the
//!    fixed linearisation point `x̄₁` ([`super::graph::MarginalPrior`]).
//!    Block 1's factor, `y₁` and everything newer stay valid as they are.
//!
//! A step costs `O(d³)` per refactored block plus `O(W d²)` per backward
//! sweep, instead of `O(W d³)` per LM iteration for re-solving the window.
//! With `relinearize = 0` every sample is relinearised until the steps
//! vanish (Gauss–Newton on the whole window), and with `W ≥ N` the last
//! window is then the batch solution.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix6};

use super::block::{
    BlockSystem, backward_block, dot, factor_block, forward_block, schur_update, solve_spd,
};
use super::config::SmootherConfig;
use super::consider_model::ConsiderModel;
use super::error::SmootherError;
use super::factors::Factor;
use super::graph::{
    FactorGraph, MarginalPrior, SampleContext, append_sample, linearize_into, predict,
    prior_factors,
};
use super::sample::GraphSample;
use super::variables::{Layout, SampleState, Values};
use crate::config::model::RobotModel;
use crate::geometry::pipe::Pipe;

/// One online estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Global sample index.
    pub index: usize,
    /// `B(index)`.
    pub bottom: Isometry3<f64>,
    /// `T(index)`.
    pub top: Isometry3<f64>,
    /// 6 × 6 covariance of `B(index)`, rotation first.
    pub cov_bottom: Matrix6<f64>,
    /// 6 × 6 covariance of `T(index)`, rotation first.
    pub cov_top: Matrix6<f64>,
    /// Relinearisation passes of this update (module docs, step 3).
    pub iterations: usize,
    /// Samples relinearised in this update, summed over its passes (the
    /// new sample's first linearisation not counted).
    pub relinearized: usize,
}

/// The fixed-lag smoother (module docs).
#[derive(Debug, Clone)]
pub struct FixedLag {
    model: RobotModel,
    cfg: SmootherConfig,
    dt: f64,
    prior: Isometry3<f64>,
    pipe: Option<Pipe>,
    layout: Layout,
    /// The window, oldest first.
    slots: Vec<Slot>,
    /// Prior left on the window's first sample by marginalisation.
    marginal: Option<MarginalPrior>,
    /// Global index of the window's first sample.
    offset: usize,
    skipped: usize,
    /// Consider parameters, if any.
    consider: Option<ConsiderState>,
    /// Buffers reused between updates.
    scratch: Scratch,
}

/// Work buffers of [`FixedLag`]: the block being factored, a gradient
/// block, a consider block, and the last marginalised slot (its buffers
/// serve the next new sample).
#[derive(Debug, Clone, Default)]
struct Scratch {
    s: Vec<f64>,
    b: Vec<f64>,
    gz: DMatrix<f64>,
    spare: Option<Slot>,
}

/// One sample of the window (module docs).
#[derive(Debug, Clone)]
struct Slot {
    /// Linearisation point `x̄`.
    lin: SampleState,
    /// Factors on this sample only (key sample 0).
    unary: Vec<Factor>,
    /// Factors with the previous sample (key samples 0 = previous,
    /// 1 = this); empty at the window's first sample.
    binary: Vec<Factor>,
    /// The unary factors (and at the first sample the marginal prior)
    /// linearised at `x̄` (one block).
    un: BlockSystem,
    /// The binary factors linearised at `(x̄_{j−1}, x̄_j)` (two blocks).
    bin: BlockSystem,
    /// Consider sensitivities `Jᵀ ∂r̃/∂p` of the unary (`d × p`) and
    /// binary (`2d × p`) factors at the same points.
    g_un: DMatrix<f64>,
    g_bin: DMatrix<f64>,
    /// Factor blocks `Uⱼ` (unused at the first sample) and `Lⱼ⁻¹`.
    u: Vec<f64>,
    linv: Vec<f64>,
    /// Forward sweep `yⱼ` of the gradient, and of the consider
    /// sensitivities (`d × p`).
    y: Vec<f64>,
    z: DMatrix<f64>,
    /// Backward sweep `xⱼ = (H⁻¹ b)ⱼ`: the step is `δⱼ = −xⱼ`.
    x: Vec<f64>,
}

#[derive(Debug, Clone)]
struct ConsiderState {
    model: std::sync::Arc<dyn ConsiderModel>,
    /// The consider sensitivity the marginal prior carries (rows: the
    /// window's first sample's block).
    prior: DMatrix<f64>,
}

impl FixedLag {
    /// A smoother with window `cfg.window` for a robot starting with its
    /// bottom disk near `prior`.
    pub fn new(
        model: &RobotModel,
        dt: f64,
        prior: &Isometry3<f64>,
        cfg: &SmootherConfig,
        pipe: Option<&Pipe>,
    ) -> Result<Self, SmootherError> {
        cfg.validate()?;
        super::graph::check_sections(cfg, model)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SmootherError::InvalidInput {
                what: "dt".into(),
                value: dt.to_string(),
                rule: "must be finite and > 0".into(),
            });
        }
        Ok(FixedLag {
            model: model.clone(),
            cfg: cfg.clone(),
            dt,
            prior: *prior,
            pipe: pipe.cloned(),
            layout: cfg.layout(),
            slots: Vec::new(),
            marginal: None,
            offset: 0,
            skipped: 0,
            consider: None,
            scratch: Scratch::default(),
        })
    }

    /// Carry the uncertainty of `model`'s parameters in every emitted
    /// covariance: the consider sensitivities `G = Jᵀ ∂r̃/∂p` of each
    /// sample's factors are kept with their linearisation and swept forward
    /// with the gradient (`Zⱼ = Lⱼ⁻¹(Gⱼ − UⱼᵀZ_{j−1})`); marginalisation
    /// keeps their Schur complement (`G' = G₁ᵇ − U₁ᵀ Z₀`, like `g'`). The
    /// newest sample's sensitivity is `s = L_{n−1}⁻ᵀ Z_{n−1}` (the newest
    /// block of `H⁻¹ G`), and its consider covariance `Σ_k σ_k² s_k s_kᵀ`.
    /// Call before the first push.
    pub fn with_consider(mut self, model: std::sync::Arc<dyn ConsiderModel>) -> Self {
        let p = model.len();
        let d = self.layout.dim();
        self.consider = Some(ConsiderState {
            model,
            prior: DMatrix::zeros(d, p),
        });
        self
    }

    /// Samples pushed so far.
    pub fn len(&self) -> usize {
        self.offset + self.slots.len()
    }

    /// True before the first push.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Non-finite sensor readings skipped so far.
    pub fn skipped(&self) -> usize {
        self.skipped
    }

    /// Global index of the window's first sample.
    pub fn window_start(&self) -> usize {
        self.offset
    }

    /// Samples in the window.
    pub fn window_len(&self) -> usize {
        self.slots.len()
    }

    /// The window's current estimates `x̄ ⊕ δ`, oldest first.
    pub fn window_values(&self) -> Values {
        Values {
            layout: self.layout,
            samples: self.slots.iter().map(|s| self.estimate_of(s)).collect(),
        }
    }

    /// The window as a factor graph: its factors (re-indexed from the
    /// window's first sample), its marginal prior, and its current
    /// estimates as the initial values. Its optimum is what the incremental
    /// updates approximate (for checks and export).
    pub fn window_graph(&self) -> Result<Option<FactorGraph>, SmootherError> {
        if self.slots.is_empty() {
            return Ok(None);
        }
        let mut factors = Vec::new();
        for (j, s) in self.slots.iter().enumerate() {
            factors.extend(s.unary.iter().cloned().map(|mut f| {
                f.unshift_samples(j);
                f
            }));
            if j > 0 {
                factors.extend(s.binary.iter().cloned().map(|mut f| {
                    f.unshift_samples(j - 1);
                    f
                }));
            }
        }
        FactorGraph::new(
            self.window_values(),
            factors,
            self.marginal.clone(),
            self.pipe.clone(),
            self.dt,
        )
        .map(Some)
    }

    /// The window's marginal prior (none before the first marginalisation).
    pub fn marginal_prior(&self) -> Option<&MarginalPrior> {
        self.marginal.as_ref()
    }

    /// Add a sample, update the window and return the newest estimate.
    /// After an error the smoother is left in an unspecified state: start
    /// a new one.
    pub fn push(&mut self, sample: &GraphSample) -> Result<Estimate, SmootherError> {
        self.add_slot(sample)?;
        let n = self.slots.len();
        let thr = self.cfg.relinearize;
        let eps = 0.1 * thr;
        let mut relinearized = self.settle_newest(thr)?;
        let mut changed = n.saturating_sub(2);
        self.refactor_from(changed)?;
        self.back_substitute(changed, eps);
        let mut iterations = 0;
        while iterations < self.cfg.lag_lm.max_iterations {
            let Some(k) = self
                .slots
                .iter()
                .position(|s| s.x.iter().any(|v| v.abs() > thr))
            else {
                break;
            };
            for j in k..n {
                let s = &mut self.slots[j];
                let step: Vec<f64> = s.x.iter().map(|v| -v).collect();
                s.lin = s.lin.retract(self.layout, &step);
            }
            for j in k..n {
                self.linearize(j, true)?;
            }
            let from = k.saturating_sub(1);
            changed = changed.min(from);
            self.refactor_from(from)?;
            self.back_substitute(from, eps);
            iterations += 1;
            relinearized += n - k;
        }
        self.consider_forward(changed);
        let est = self.emit(iterations, relinearized);
        if n > self.cfg.window {
            self.marginalize_oldest();
        }
        Ok(est)
    }

    /// Gauss–Newton on the new sample alone, its predecessor held at its
    /// linearisation point, until its step is below `thr` (at most
    /// `lag_lm.max_iterations` times; returns how many): a cheap first
    /// relinearisation of what the dead reckoning got wrong (mostly the
    /// free disk's pull toward its IMU), which then rarely needs the
    /// refactoring of steps 2–3 (module docs). It moves only the
    /// linearisation point: the estimate is still the window's solution.
    fn settle_newest(&mut self, thr: f64) -> Result<usize, SmootherError> {
        let d = self.layout.dim();
        let dd = d * d;
        let j = self.slots.len() - 1;
        let mut s = vec![0.0; dd];
        let mut x = vec![0.0; d];
        let mut passes = 0;
        while passes < self.cfg.lag_lm.max_iterations {
            let cur = &self.slots[j];
            s.copy_from_slice(&cur.un.diag[..dd]);
            x.copy_from_slice(&cur.un.rhs[..d]);
            if j > 0 {
                add(&mut s, &cur.bin.diag[dd..]);
                add(&mut x, &cur.bin.rhs[d..]);
            }
            // not determined alone (e.g. no IMU): leave it to the window
            if !solve_spd(&mut s, d, &mut x) || !x.iter().any(|v| v.abs() > thr) {
                break;
            }
            let step: Vec<f64> = x.iter().map(|v| -v).collect();
            let cur = &mut self.slots[j];
            cur.lin = cur.lin.retract(self.layout, &step);
            self.linearize(j, false)?;
            passes += 1;
        }
        self.linearize_consider(j);
        Ok(passes)
    }

    /// `x̄ ⊕ δ` of a slot.
    fn estimate_of(&self, s: &Slot) -> SampleState {
        let step: Vec<f64> = s.x.iter().map(|v| -v).collect();
        s.lin.retract(self.layout, &step)
    }

    /// Append `sample`'s slot: its factors, its variables dead-reckoned from
    /// the previous estimate (at the first sample, the prior factors), and
    /// its linearisation.
    fn add_slot(&mut self, sample: &GraphSample) -> Result<(), SmootherError> {
        let ctx = SampleContext {
            model: &self.model,
            cfg: &self.cfg,
            dt: self.dt,
            pipe: self.pipe.as_ref(),
            layout: self.layout,
        };
        let i = self.slots.len();
        let mut factors = Vec::new();
        if i == 0 && self.offset == 0 {
            prior_factors(&self.prior, &self.cfg, self.layout, &mut factors)?;
        }
        let (fk, skipped) = append_sample(&ctx, i, sample, &mut factors)?;
        self.skipped += skipped;
        let lin = match self.slots.last() {
            None => SampleState::new(self.prior, self.prior * fk),
            // warm start: the previous sample is already an estimate, so no
            // IMU re-seeding at a switch (pass "no switch")
            Some(prev) => predict(&mut self.estimate_of(prev), sample.anchored, sample, &fk),
        };
        let (mut binary, mut unary): (Vec<_>, Vec<_>) = factors
            .into_iter()
            .partition(|f| i > 0 && f.keys().iter().any(|k| k.sample() + 1 == i));
        for f in &mut binary {
            f.shift_samples(i - 1);
        }
        for f in &mut unary {
            f.shift_samples(i);
        }
        let d = self.layout.dim();
        let p = self.consider.as_ref().map_or(0, |c| c.model.len());
        let slot = match self.scratch.spare.take() {
            Some(mut s) => {
                s.lin = lin;
                s.unary = unary;
                s.binary = binary;
                s.x.fill(0.0);
                s
            }
            None => Slot {
                lin,
                unary,
                binary,
                un: BlockSystem::zeros(1, d),
                bin: BlockSystem::zeros(2, d),
                g_un: DMatrix::zeros(d, p),
                g_bin: DMatrix::zeros(2 * d, p),
                u: vec![0.0; d * d],
                linv: vec![0.0; d * d],
                y: vec![0.0; d],
                z: DMatrix::zeros(d, p),
                x: vec![0.0; d],
            },
        };
        self.slots.push(slot);
        self.linearize(i, false)
    }

    /// Linearise slot `j`'s unary and binary groups (and at `j = 0` the
    /// marginal prior) at the current linearisation points, with their
    /// consider sensitivities when `consider`.
    fn linearize(&mut self, j: usize, consider: bool) -> Result<(), SmootherError> {
        let layout = self.layout;
        let dd = layout.dim() * layout.dim();
        let pipe = self.pipe.as_ref();
        let (own, pair) = self.points(j);
        let marginal = if j == 0 { self.marginal.as_ref() } else { None };
        let s = &mut self.slots[j];
        // (the one-block system's E and the two-block one's E₀ are unused)
        s.un.diag.fill(0.0);
        s.un.rhs.fill(0.0);
        let mut cost = linearize_into(&s.unary, marginal, pipe, &own, &mut s.un);
        if let Some(pair) = &pair {
            s.bin.diag.fill(0.0);
            s.bin.upper[dd..].fill(0.0);
            s.bin.rhs.fill(0.0);
            cost += linearize_into(&s.binary, None, pipe, pair, &mut s.bin);
        }
        if !cost.is_finite() {
            return Err(SmootherError::InvalidInput {
                what: format!("fixed-lag sample {}", self.offset + j),
                value: cost.to_string(),
                rule: "the cost must be finite".into(),
            });
        }
        if consider {
            self.linearize_consider(j);
        }
        Ok(())
    }

    /// Slot `j`'s linearisation point, alone and with its predecessor's.
    fn points(&self, j: usize) -> (Values, Option<Values>) {
        let layout = self.layout;
        let own = Values {
            layout,
            samples: vec![self.slots[j].lin],
        };
        let pair = (j > 0).then(|| Values {
            layout,
            samples: vec![self.slots[j - 1].lin, self.slots[j].lin],
        });
        (own, pair)
    }

    /// Slot `j`'s consider sensitivities at its linearisation point.
    fn linearize_consider(&mut self, j: usize) {
        let Some(c) = &self.consider else { return };
        let (own, pair) = self.points(j);
        let pipe = self.pipe.as_ref();
        let global = self.offset + j;
        let s = &mut self.slots[j];
        s.g_un.fill(0.0);
        c.model
            .accumulate(&s.unary, &own, pipe, global, &mut s.g_un);
        if let Some(pair) = &pair {
            s.g_bin.fill(0.0);
            c.model
                .accumulate(&s.binary, pair, pipe, global - 1, &mut s.g_bin);
        }
    }

    /// Recompute the factor and the gradient's forward sweep from block `k`
    /// on.
    fn refactor_from(&mut self, k: usize) -> Result<(), SmootherError> {
        let d = self.layout.dim();
        let dd = d * d;
        let mut s = std::mem::take(&mut self.scratch.s);
        let mut b = std::mem::take(&mut self.scratch.b);
        s.resize(dd, 0.0);
        b.resize(d, 0.0);
        let mut res = Ok(());
        for j in k..self.slots.len() {
            let (done, rest) = self.slots.split_at_mut(j);
            let (cur, later) = rest.split_first_mut().expect("slot j");
            let next = later.first();
            // Dⱼ and bⱼ: own unary, own binary (this side), next binary
            // (its previous side)
            s.copy_from_slice(&cur.un.diag[..dd]);
            b.copy_from_slice(&cur.un.rhs[..d]);
            if j > 0 {
                add(&mut s, &cur.bin.diag[dd..]);
                add(&mut b, &cur.bin.rhs[d..]);
            }
            if let Some(nx) = next {
                add(&mut s, &nx.bin.diag[..dd]);
                add(&mut b, &nx.bin.rhs[..d]);
            }
            let prev = done.last();
            let pf = prev.map(|pv| (pv.linv.as_slice(), &cur.bin.upper[dd..]));
            if !factor_block(d, &mut s, pf, &mut cur.u, &mut cur.linv) {
                res = Err(SmootherError::NotPositiveDefinite {
                    sample: self.offset + j,
                });
                break;
            }
            let py = prev.map(|pv| (cur.u.as_slice(), pv.y.as_slice()));
            forward_block(d, &cur.linv, py, &mut b);
            cur.y.copy_from_slice(&b);
        }
        self.scratch.s = s;
        self.scratch.b = b;
        res
    }

    /// The consider sensitivities' forward sweep `Zⱼ` from block `k` on
    /// (after the factor is final: once per update).
    fn consider_forward(&mut self, k: usize) {
        let Some(c) = &self.consider else { return };
        let d = self.layout.dim();
        let p = c.model.len();
        let mut gz = std::mem::take(&mut self.scratch.gz);
        if gz.shape() != (d, p) {
            gz = DMatrix::zeros(d, p);
        }
        for j in k..self.slots.len() {
            let (done, rest) = self.slots.split_at_mut(j);
            let (cur, later) = rest.split_first_mut().expect("slot j");
            gz.copy_from(&cur.g_un);
            if j > 0 {
                gz += cur.g_bin.rows(d, d);
            } else {
                gz += &c.prior;
            }
            if let Some(nx) = later.first() {
                gz += nx.g_bin.rows(0, d);
            }
            let prev = done.last();
            for col in 0..p {
                let pz =
                    prev.map(|pv| (cur.u.as_slice(), &pv.z.as_slice()[col * d..(col + 1) * d]));
                forward_block(
                    d,
                    &cur.linv,
                    pz,
                    &mut gz.as_mut_slice()[col * d..(col + 1) * d],
                );
            }
            cur.z.copy_from(&gz);
        }
        self.scratch.gz = gz;
    }

    /// The backward sweep `xⱼ = (H⁻¹ b)ⱼ`, newest first. Blocks older
    /// than `changed` (the oldest block whose factor or forward sweep
    /// changed) see the change only through `x_{j+1}`; the sweep stops at
    /// the first of them whose step moved by less than `eps` in every
    /// component (iSAM2's partial back-substitution), leaving the older
    /// steps as they were (stale by less than `eps`, roughly: a change
    /// reaches older samples through `Uⱼ` and does not grow there).
    fn back_substitute(&mut self, changed: usize, eps: f64) {
        let d = self.layout.dim();
        let n = self.slots.len();
        let mut v = std::mem::take(&mut self.scratch.b);
        v.resize(d, 0.0);
        for j in (0..n).rev() {
            let (head, tail) = self.slots.split_at_mut(j + 1);
            let cur = &mut head[j];
            v.copy_from_slice(&cur.y);
            let next = tail.first().map(|nx| (nx.u.as_slice(), nx.x.as_slice()));
            backward_block(d, &cur.linv, next, &mut v);
            let moved = cur
                .x
                .iter()
                .zip(&v)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            cur.x.copy_from_slice(&v);
            if j < changed && moved < eps {
                break;
            }
        }
        self.scratch.b = v;
    }

    /// The newest sample's estimate and covariance (plus the consider
    /// part).
    fn emit(&self, iterations: usize, relinearized: usize) -> Estimate {
        let d = self.layout.dim();
        let n = self.slots.len();
        let last = &self.slots[n - 1];
        let state = self.estimate_of(last);
        // (L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹, its pose rows only: entry (r, c) is
        // Σ_k L⁻¹(k, r) L⁻¹(k, c), columns r and c of L⁻¹
        let col = |r: usize| &last.linv[r * d..(r + 1) * d];
        let cov = |o: usize| Matrix6::from_fn(|r, c| dot(col(o + r), col(o + c)));
        let mut est = Estimate {
            index: self.offset + n - 1,
            bottom: state.bottom,
            top: state.top,
            cov_bottom: cov(0),
            cov_top: cov(6),
            iterations,
            relinearized,
        };
        if let Some(c) = &self.consider {
            // s_k = (L⁻ᵀ z_k), pose rows: s_k(r) = column r of L⁻¹ · z_k
            for k in 0..c.model.len() {
                let s2 = c.model.sigma(k).powi(2);
                let z = &last.z.as_slice()[k * d..(k + 1) * d];
                let b = nalgebra::Vector6::from_fn(|r, _| dot(col(r), z));
                let t = nalgebra::Vector6::from_fn(|r, _| dot(col(6 + r), z));
                est.cov_bottom += b * b.transpose() * s2;
                est.cov_top += t * t.transpose() * s2;
            }
        }
        est
    }

    /// Replace sample 0 of the window by a Gaussian prior on sample 1
    /// (module docs, step 5).
    fn marginalize_oldest(&mut self) {
        let d = self.layout.dim();
        let dd = d * d;
        let old = self.slots.remove(0);
        let first = &mut self.slots[0];
        // H' = D₁ᵇ − U₁ᵀU₁, g' = g₁ᵇ − U₁ᵀ y₀, G' = G₁ᵇ − U₁ᵀ Z₀ (entry
        // (r, c) of UᵀV: column r of U · column c of V)
        let mut hs = first.bin.diag[dd..].to_vec();
        let mut gs = first.bin.rhs[d..].to_vec();
        schur_update(d, &mut hs, &mut gs, &first.u, &old.y);
        let h = DMatrix::from_vec(d, d, hs);
        let g = DVector::from_vec(gs);
        let u = |r: usize| &first.u[r * d..(r + 1) * d];
        if let Some(c) = &mut self.consider {
            let zo = old.z.as_slice();
            c.prior = DMatrix::from_fn(d, zo.len() / d, |r, k| {
                first.g_bin[(d + r, k)] - dot(u(r), &zo[k * d..(k + 1) * d])
            });
        }
        self.scratch.spare = Some(old);
        // the prior enters the first sample's unary block, at δ = 0
        add(&mut first.un.diag[..dd], h.as_slice());
        add(&mut first.un.rhs[..d], g.as_slice());
        first.binary.clear();
        first.bin.clear();
        first.g_bin.fill(0.0);
        self.marginal = Some(MarginalPrior {
            lin: first.lin,
            h,
            g,
        });
        self.offset += 1;
    }
}

/// `a += b` elementwise.
fn add(a: &mut [f64], b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}
