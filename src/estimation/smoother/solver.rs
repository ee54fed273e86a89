//! Levenberg–Marquardt on the manifold.
//!
//! Minimises `F(x) = Σ ρ(‖r̃(x)‖)` over poses and biases. Each iteration
//! linearises every factor at `x` in the tangent space
//! ([`super::variables`]: `ξ = [φ; ρ]` per pose, additive per bias) and
//! solves the damped normal equations
//!
//! `(H + λ D) δ = −g`, `H = Σ w J̃ᵀ J̃`, `g = Σ w J̃ᵀ r̃`,
//! `D = diag(clamp(Hⱼⱼ, 10⁻⁶, 10³²))`
//!
//! (Marquardt's scaling, so metres and radians need no common unit; the
//! clamp is GTSAM's) with the block-tridiagonal Cholesky of
//! [`super::block`]. The candidate is the **retraction** `x ⊕ δ`
//! (`T ⊕ ξ = (R Exp φ, p + R ρ)`, [`crate::geometry::lie::retract`]); **local
//! coordinates** `T₂ ⊖ T₁ = [Log(R₁ᵀR₂); R₁ᵀ(p₂ − p₁)]` are its inverse. A
//! step is accepted when `F(x ⊕ δ) ≤ F(x)`, then `λ ← λ/10` (and `λ ← 0`,
//! the plain Gauss–Newton step, below 10⁻⁹); otherwise `λ ← 10λ` (from 0:
//! `λ ← 10⁻⁶`) and the step is recomputed. The chart only shapes the path:
//! the cost and hence the optimum are chart-independent.
//!
//! Why start undamped (`initial_lambda = 0`): the anchor factors are tight
//! (σ ≈ 1 µm), so `D` holds entries near 10¹² while the long chain's
//! collective position modes have curvatures many orders smaller. Any
//! `λ D` that is not tiny then freezes those modes, and LM crawls
//! (linear convergence, 25 iterations at N = 10⁴ with `λ ≥ 10⁻¹²`); the
//! undamped step converges in a handful.
//!
//! Stops after an accepted step when
//! * the decrease `F − F'` is at most `relative_tolerance · F + absolute_tolerance`, or
//! * `‖δ‖∞ ≤ step_tolerance`;
//!
//! or when `max_iterations` steps were taken, or `λ` exceeds `max_lambda`
//! (no decrease possible: a minimum to working precision).
//!
//! The optimiser sees its problem through [`LeastSquares`] (sample count,
//! block size, cost, linearisation); [`super::graph::FactorGraph`]
//! implements it, so this module does not depend on the graph.

use super::block::{BlockCholesky, BlockSystem};
use super::error::SmootherError;
use super::variables::Values;

/// What [`levenberg_marquardt`] needs of a problem: `N` samples of `d`
/// tangent dimensions each, whose normal equations are block-tridiagonal.
pub trait LeastSquares {
    /// Number of samples `N`.
    fn samples(&self) -> usize;
    /// Tangent dimension `d` of one sample's block.
    fn block_dim(&self) -> usize;
    /// Total cost `Σ ρ(‖r̃‖)` at `values`.
    fn cost(&self, values: &Values) -> Result<f64, SmootherError>;
    /// Assemble `H` and `g` at `values` into `sys` (of `N` blocks of size
    /// `d`); returns the cost.
    fn linearize(&self, values: &Values, sys: &mut BlockSystem) -> Result<f64, SmootherError>;
}

/// Options of the optimiser.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Cap on accepted steps.
    pub max_iterations: usize,
    /// Stop when the cost decrease is ≤ this × the cost (+ the absolute
    /// tolerance). The default 10⁻⁸ leaves each sample within ~10⁻³ σ of the
    /// optimum (the remaining decrease is about `½‖δ‖²` in whitened units);
    /// GTSAM's default is 10⁻⁵.
    pub relative_tolerance: f64,
    /// Absolute part of the decrease test.
    pub absolute_tolerance: f64,
    /// Stop when every step component is ≤ this (rad, m, rad/s).
    pub step_tolerance: f64,
    /// Initial damping λ (0: start with the Gauss–Newton step).
    pub initial_lambda: f64,
    /// Give up raising λ beyond this.
    pub max_lambda: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 100,
            relative_tolerance: 1e-8,
            absolute_tolerance: 1e-12,
            step_tolerance: 1e-12,
            initial_lambda: 0.0,
            max_lambda: 1e10,
        }
    }
}

impl LmOptions {
    /// Check the options (finite, non-negative tolerances, positive λ).
    pub fn validate(&self) -> Result<(), SmootherError> {
        let ok = [
            self.relative_tolerance,
            self.absolute_tolerance,
            self.step_tolerance,
        ]
        .iter()
        .all(|v| v.is_finite() && *v >= 0.0)
            && self.initial_lambda.is_finite()
            && self.initial_lambda >= 0.0
            && self.max_lambda.is_finite()
            && self.max_lambda > 0.0
            && self.max_lambda >= self.initial_lambda;
        if ok {
            Ok(())
        } else {
            Err(SmootherError::InvalidInput {
                what: "LM options".into(),
                value: format!("{self:?}"),
                rule: "tolerances finite and ≥ 0, 0 ≤ initial_lambda ≤ max_lambda, max_lambda > 0"
                    .into(),
            })
        }
    }
}

/// Why the optimiser stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The cost decrease fell below the tolerances.
    CostConverged,
    /// The step fell below `step_tolerance`.
    StepConverged,
    /// The gradient is exactly zero at the start.
    ZeroGradient,
    /// `max_iterations` reached.
    MaxIterations,
    /// No decrease possible up to `max_lambda`.
    LambdaLimit,
}

impl Termination {
    /// True unless the iteration cap stopped it.
    pub fn converged(self) -> bool {
        self != Termination::MaxIterations
    }
}

/// What the optimiser returns.
#[derive(Debug, Clone)]
pub struct LmReport {
    /// The optimised values.
    pub values: Values,
    /// Accepted steps.
    pub iterations: usize,
    /// Cost at the start.
    pub initial_cost: f64,
    /// Cost at the end.
    pub final_cost: f64,
    /// Why it stopped.
    pub termination: Termination,
    /// Cost after each accepted step (first entry: the initial cost).
    pub cost_history: Vec<f64>,
}

/// Minimise the problem's cost from `start` (module docs).
pub fn levenberg_marquardt<P: LeastSquares + ?Sized>(
    problem: &P,
    start: Values,
    opts: &LmOptions,
) -> Result<LmReport, SmootherError> {
    opts.validate()?;
    let mut sys = BlockSystem::zeros(problem.samples(), problem.block_dim());
    let mut x = start;
    let mut cost = problem.linearize(&x, &mut sys)?;
    let initial_cost = cost;
    let mut history = vec![cost];
    if !cost.is_finite() {
        return Err(SmootherError::InvalidInput {
            what: "initial values".into(),
            value: cost.to_string(),
            rule: "the initial cost must be finite".into(),
        });
    }
    let mut lambda = opts.initial_lambda;
    let mut iterations = 0;
    let mut delta = vec![0.0; sys.rhs.len()];
    let mut chol = BlockCholesky::empty();
    if sys.rhs.iter().all(|g| *g == 0.0) {
        return Ok(LmReport {
            values: x,
            iterations,
            initial_cost,
            final_cost: cost,
            termination: Termination::ZeroGradient,
            cost_history: history,
        });
    }
    loop {
        if iterations >= opts.max_iterations {
            return Ok(LmReport {
                values: x,
                iterations,
                initial_cost,
                final_cost: cost,
                termination: Termination::MaxIterations,
                cost_history: history,
            });
        }
        // find an acceptable step
        let (next, next_cost) = loop {
            if sys.factor_into(lambda, &mut chol).is_ok() {
                for (d, g) in delta.iter_mut().zip(&sys.rhs) {
                    *d = -g;
                }
                chol.solve_in_place(&mut delta);
                if let Some(cand) = x.retract(&delta) {
                    let c = problem.cost(&cand)?;
                    if c.is_finite() && c <= cost {
                        lambda = if lambda < 1e-9 { 0.0 } else { lambda / 10.0 };
                        break (cand, c);
                    }
                }
            }
            lambda = if lambda == 0.0 { 1e-6 } else { lambda * 10.0 };
            if lambda > opts.max_lambda {
                return Ok(LmReport {
                    values: x,
                    iterations,
                    initial_cost,
                    final_cost: cost,
                    termination: Termination::LambdaLimit,
                    cost_history: history,
                });
            }
        };
        iterations += 1;
        let decrease = cost - next_cost;
        let step = delta.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let done = if decrease <= opts.relative_tolerance * cost + opts.absolute_tolerance {
            Some(Termination::CostConverged)
        } else if step <= opts.step_tolerance {
            Some(Termination::StepConverged)
        } else {
            None
        };
        x = next;
        cost = next_cost;
        history.push(cost);
        if let Some(termination) = done {
            return Ok(LmReport {
                values: x,
                iterations,
                initial_cost,
                final_cost: cost,
                termination,
                cost_history: history,
            });
        }
        cost = problem.linearize(&x, &mut sys)?;
    }
}
