//! Online fixed-lag smoother (the paper's "iSAM2 for real time", done as a
//! sliding window).
//!
//! The window holds the newest `W` samples' variables and every factor
//! between them. At each [`FixedLag::push`]:
//!
//! 1. the new sample's factors are added and its variables initialised by
//!    dead reckoning from the previous estimate;
//! 2. the window is optimised with Levenberg–Marquardt, warm-started;
//! 3. the newest sample's estimate and its marginal covariance
//!    (`(L_{W−1} L_{W−1}ᵀ)⁻¹`, the last block of the window's factor) are
//!    emitted;
//! 4. when the window holds more than `W` samples, the oldest, `k`, is
//!    **marginalised**: the factors touching it (and the previous marginal
//!    prior) are linearised at the current estimate into
//!    `[[D_k, E], [Eᵀ, D_{k+1}]]`, `[g_k; g_{k+1}]`, and replaced by the
//!    Gaussian prior on sample `k+1` given by the Schur complement
//!    `H' = D_{k+1} − Eᵀ D_k⁻¹ E`, `g' = g_{k+1} − Eᵀ D_k⁻¹ g_k`,
//!    cost `½ δᵀ H' δ + g'ᵀ δ`, `δ = x_{k+1} ⊖ x̄_{k+1}` at the fixed
//!    linearisation point `x̄` ([`super::graph::MarginalPrior`]).
//!
//! With `W ≥ N` nothing is marginalised and the last emitted window equals
//! the batch solution. The cost per sample is `O(W d³)` per LM iteration.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix6};

use super::block::{BlockCholesky, BlockSystem, cholesky_in_place, dot, forward};
use super::config::SmootherConfig;
use super::consider_model::ConsiderModel;
use super::error::SmootherError;
use super::graph::{
    FactorGraph, MarginalPrior, SampleContext, append_sample, linearize_into, predict,
    prior_factors,
};
use super::marginals::last_block;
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
    /// LM steps taken for this update.
    pub iterations: usize,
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
    window: Option<FactorGraph>,
    /// Global index of the window's first sample.
    offset: usize,
    skipped: usize,
    /// Consider parameters, if any, with `Jᵀ ∂r̃/∂p` of the window's
    /// factors (rows: the window's tangent) and of the marginal prior
    /// (rows: its sample's block).
    consider: Option<ConsiderState>,
}

#[derive(Debug, Clone)]
struct ConsiderState {
    model: std::sync::Arc<dyn ConsiderModel>,
    window: DMatrix<f64>,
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
        if cfg.walk.is_some() && cfg.walk_sections != model.sections.len() {
            return Err(SmootherError::InvalidInput {
                what: "walk_sections".into(),
                value: cfg.walk_sections.to_string(),
                rule: "must equal the model's number of sections".into(),
            });
        }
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
            window: None,
            offset: 0,
            skipped: 0,
            consider: None,
        })
    }

    /// Carry the uncertainty of `model`'s parameters in every emitted
    /// covariance: after each update the window's `G = Jᵀ ∂r̃/∂p` is
    /// assembled at the new estimate, plus the marginal prior's part, which
    /// marginalisation keeps as the Schur complement of the gradient's
    /// sensitivity (`G' = G₁ − Uᵀ L₀⁻¹ G₀`, like the prior's `g'`); the
    /// newest sample's consider covariance is `Σ_k σ_k² s_k s_kᵀ`, `s_k` the
    /// newest block of `H⁻¹ G_k` (from the newest rows of `H⁻¹`: 12 solves).
    pub fn with_consider(mut self, model: std::sync::Arc<dyn ConsiderModel>) -> Self {
        let p = model.len();
        let d = self.layout.dim();
        self.consider = Some(ConsiderState {
            model,
            window: DMatrix::zeros(0, p),
            prior: DMatrix::zeros(d, p),
        });
        self
    }

    /// Samples pushed so far.
    pub fn len(&self) -> usize {
        self.offset + self.window.as_ref().map_or(0, |w| w.len())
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

    /// The current window (its "initial" values are the current estimate).
    pub fn window(&self) -> Option<&FactorGraph> {
        self.window.as_ref()
    }

    /// Add a sample, update the window and return the newest estimate.
    pub fn push(&mut self, sample: &GraphSample) -> Result<Estimate, SmootherError> {
        let mut window = self.grow_window(sample)?;
        let rep = match window.solve(window.initial().clone(), &self.cfg.lag_lm) {
            Ok(r) => r,
            Err(e) => {
                self.window = Some(window);
                return Err(e);
            }
        };
        window.parts_mut().0.clone_from(&rep.values);
        let n = window.len();
        let d = self.layout.dim();
        let mut sys = BlockSystem::zeros(n, d);
        window.linearize(&rep.values, &mut sys)?;
        let chol = sys
            .factor(0.0)
            .map_err(|s| SmootherError::NotPositiveDefinite {
                sample: self.offset + s,
            });
        let chol = match chol {
            Ok(c) => c,
            Err(e) => {
                self.window = Some(window);
                return Err(e);
            }
        };
        let cov = last_block(&chol);
        let sub = |o: usize| Matrix6::from_fn(|r, c| cov[(o + c) * d + o + r]);
        let newest = rep.values.samples[n - 1];
        let mut est = Estimate {
            index: self.offset + n - 1,
            bottom: newest.bottom,
            top: newest.top,
            cov_bottom: sub(0),
            cov_top: sub(6),
            iterations: rep.iterations,
        };
        if let Some(c) = &mut self.consider {
            let at = Window {
                graph: &window,
                values: &rep.values,
                chol: &chol,
                pipe: self.pipe.as_ref(),
                offset: self.offset,
            };
            c.add_covariance(&at, d, &mut est);
        }
        let res = if n > self.cfg.window {
            self.marginalize_oldest(&mut window)
        } else {
            Ok(())
        };
        self.window = Some(window);
        res.map(|_| est)
    }

    /// Take the window out and add `sample` to it: its factors, and its
    /// variables dead-reckoned from the previous estimate (at the first
    /// sample, a new window with the prior factors). On error the window is
    /// left as it was.
    fn grow_window(&mut self, sample: &GraphSample) -> Result<FactorGraph, SmootherError> {
        let ctx = SampleContext {
            model: &self.model,
            cfg: &self.cfg,
            dt: self.dt,
            pipe: self.pipe.as_ref(),
            layout: self.layout,
        };
        Ok(match self.window.take() {
            None => {
                let mut factors = Vec::new();
                prior_factors(&self.prior, &self.cfg, self.layout, &mut factors)?;
                let (fk, skipped) = append_sample(&ctx, 0, sample, &mut factors)?;
                self.skipped += skipped;
                let values = Values {
                    layout: self.layout,
                    samples: vec![SampleState::new(self.prior, self.prior * fk)],
                };
                FactorGraph::new(values, factors, None, self.pipe.clone(), self.dt)?
            }
            Some(mut w) => {
                let i = w.len();
                let mut new = Vec::new();
                let res = append_sample(&ctx, i, sample, &mut new);
                let (fk, skipped) = match res {
                    Ok(v) => v,
                    Err(e) => {
                        self.window = Some(w);
                        return Err(e);
                    }
                };
                self.skipped += skipped;
                let (values, factors, _) = w.parts_mut();
                // warm start: the previous sample is already an estimate, so
                // no IMU re-seeding at a switch (pass "no switch")
                let next = predict(&mut values.samples[i - 1], sample.anchored, sample, &fk);
                values.samples.push(next);
                factors.extend(new);
                w
            }
        })
    }

    /// Replace sample 0 of the window by a Gaussian prior on sample 1
    /// (module docs).
    fn marginalize_oldest(&mut self, window: &mut FactorGraph) -> Result<(), SmootherError> {
        let d = self.layout.dim();
        let dd = d * d;
        let pipe = self.pipe.clone();
        let (values, factors, marginal) = window.parts_mut();
        let (old, mut keep): (Vec<_>, Vec<_>) = std::mem::take(factors)
            .into_iter()
            .partition(|f| f.keys().iter().any(|k| k.sample() == 0));
        let pair = Values {
            layout: self.layout,
            samples: values.samples[..2].to_vec(),
        };
        let mut sys = BlockSystem::zeros(2, d);
        linearize_into(&old, marginal.as_ref(), pipe.as_ref(), &pair, &mut sys);
        // L₀ = chol(D₀), U = L₀⁻¹ E₁, H' = D₁ − UᵀU, g' = g₁ − Uᵀ L₀⁻¹ g₀
        let mut l0 = sys.diag[..dd].to_vec();
        if !cholesky_in_place(&mut l0, d) {
            // leave the window as it was
            let mut all = old;
            all.append(&mut keep);
            *factors = all;
            return Err(SmootherError::NotPositiveDefinite {
                sample: self.offset,
            });
        }
        let mut u = sys.upper[dd..].to_vec();
        for col in u.chunks_exact_mut(d) {
            forward(&l0, d, col);
        }
        let mut y0 = sys.rhs[..d].to_vec();
        forward(&l0, d, &mut y0);
        let mut h = DMatrix::from_column_slice(d, d, &sys.diag[dd..]);
        let mut g = DVector::from_column_slice(&sys.rhs[d..]);
        for c in 0..d {
            let uc = &u[c * d..(c + 1) * d];
            for r in 0..d {
                h[(r, c)] -= dot(&u[r * d..(r + 1) * d], uc);
            }
            g[c] -= dot(uc, &y0);
        }
        let h = (&h + h.transpose()) * 0.5;
        if let Some(c) = &mut self.consider {
            // the old factors' part of the sensitivity, at the current values
            let p = c.model.len();
            let mut old_g = DMatrix::zeros(2 * d, p);
            c.model
                .accumulate(&old, &pair, pipe.as_ref(), self.offset, &mut old_g);
            let mut prior = DMatrix::zeros(d, p);
            for k in 0..p {
                let mut g0: Vec<f64> = (0..d).map(|r| old_g[(r, k)] + c.prior[(r, k)]).collect();
                forward(&l0, d, &mut g0);
                for cc in 0..d {
                    prior[(cc, k)] = old_g[(d + cc, k)] - dot(&u[cc * d..(cc + 1) * d], &g0);
                }
            }
            // (the window's part is reassembled at the next update)
            c.prior = prior;
        }
        *marginal = Some(MarginalPrior {
            lin: values.samples[1],
            h,
            g,
        });
        values.samples.remove(0);
        for f in &mut keep {
            f.shift_samples(1);
        }
        *factors = keep;
        self.offset += 1;
        Ok(())
    }
}

/// The solved window of one update, as the consider step reads it.
struct Window<'a> {
    graph: &'a FactorGraph,
    /// The window's estimate.
    values: &'a Values,
    /// The factor of its information matrix at `values`.
    chol: &'a BlockCholesky,
    pipe: Option<&'a Pipe>,
    /// Global index of the window's first sample.
    offset: usize,
}

impl ConsiderState {
    /// Reassemble the window's `G = Jᵀ ∂r̃/∂p` at the new estimate and add
    /// the newest sample's consider covariance `Σ_k σ_k² s_k s_kᵀ` to `est`
    /// ([`FixedLag::with_consider`]); `d` is the block size.
    fn add_covariance(&mut self, at: &Window<'_>, d: usize, est: &mut Estimate) {
        let n = at.graph.len();
        let p = self.model.len();
        let mut grown = DMatrix::zeros(n * d, p);
        self.model.accumulate(
            at.graph.factors(),
            at.values,
            at.pipe,
            at.offset,
            &mut grown,
        );
        self.window = grown;
        // the newest poses' rows of H⁻¹ (12 solves, by symmetry its
        // columns), then s = (H⁻¹)_{newest, :} G for every parameter
        let o = (n - 1) * d;
        let mut rows = DMatrix::zeros(n * d, 12);
        let mut col = vec![0.0; n * d];
        for r in 0..12 {
            col.fill(0.0);
            col[o + r] = 1.0;
            at.chol.solve_in_place(&mut col);
            rows.column_mut(r).copy_from_slice(&col);
        }
        let mut g = self.window.clone();
        for k in 0..p {
            for r in 0..d {
                g[(r, k)] += self.prior[(r, k)];
            }
        }
        let sens = rows.transpose() * g;
        for k in 0..p {
            let s2 = self.model.sigma(k).powi(2);
            let b = nalgebra::Vector6::from_fn(|r, _| sens[(r, k)]);
            let t = nalgebra::Vector6::from_fn(|r, _| sens[(6 + r, k)]);
            est.cov_bottom += b * b.transpose() * s2;
            est.cov_top += t * t.transpose() * s2;
        }
    }
}
