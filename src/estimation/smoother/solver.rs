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
//! (`T ⊕ ξ = (R Exp φ, p + R ρ)`, [`crate::lie::retract`]); **local
//! coordinates** `T₂ ⊖ T₁ = [Log(R₁ᵀR₂); R₁ᵀ(p₂ − p₁)]` are its inverse. A
//! step is accepted when `F(x ⊕ δ) ≤ F(x)`, then `λ ← λ/10`; otherwise
//! `λ ← 10λ` and the step is recomputed. The chart only shapes the path:
//! the cost and hence the optimum are chart-independent.
//!
//! Stops after an accepted step when
//! * the decrease `F − F'` is at most `relative_tolerance · F + absolute_tolerance`, or
//! * `‖δ‖∞ ≤ step_tolerance`;
//!
//! or when `max_iterations` steps were taken, or `λ` exceeds `max_lambda`
//! (no decrease possible: a minimum to working precision).

use super::SmootherError;
use super::block::BlockSystem;
use super::graph::FactorGraph;
use super::variables::Values;

/// Options of the optimiser.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Cap on accepted steps.
    pub max_iterations: usize,
    /// Stop when the cost decrease is ≤ this × the cost (+ the absolute tolerance).
    pub relative_tolerance: f64,
    /// Absolute part of the decrease test.
    pub absolute_tolerance: f64,
    /// Stop when every step component is ≤ this (rad, m, rad/s).
    pub step_tolerance: f64,
    /// Initial damping λ.
    pub initial_lambda: f64,
    /// Give up raising λ beyond this.
    pub max_lambda: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 100,
            relative_tolerance: 1e-10,
            absolute_tolerance: 1e-12,
            step_tolerance: 1e-12,
            initial_lambda: 1e-5,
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
            && self.initial_lambda > 0.0
            && self.max_lambda.is_finite()
            && self.max_lambda >= self.initial_lambda;
        if ok {
            Ok(())
        } else {
            Err(SmootherError::InvalidInput {
                what: "LM options".into(),
                value: format!("{self:?}"),
                rule: "tolerances finite and ≥ 0, 0 < initial_lambda ≤ max_lambda".into(),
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
}

/// Minimise the graph's cost from `start` (module docs).
pub fn levenberg_marquardt(
    graph: &FactorGraph,
    start: Values,
    opts: &LmOptions,
) -> Result<LmReport, SmootherError> {
    opts.validate()?;
    let mut sys = BlockSystem::zeros(graph.len(), graph.layout().dim());
    let mut x = start;
    let mut cost = graph.linearize(&x, &mut sys)?;
    let initial_cost = cost;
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
    if sys.rhs.iter().all(|g| *g == 0.0) {
        return Ok(LmReport {
            values: x,
            iterations,
            initial_cost,
            final_cost: cost,
            termination: Termination::ZeroGradient,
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
            });
        }
        // find an acceptable step
        let (next, next_cost) = loop {
            if let Ok(f) = sys.factor(lambda) {
                for (d, g) in delta.iter_mut().zip(&sys.rhs) {
                    *d = -g;
                }
                f.solve_in_place(&mut delta);
                if let Some(cand) = x.retract(&delta) {
                    let c = graph.cost(&cand)?;
                    if c.is_finite() && c <= cost {
                        lambda = (lambda / 10.0).max(1e-12);
                        break (cand, c);
                    }
                }
            }
            lambda *= 10.0;
            if lambda > opts.max_lambda {
                return Ok(LmReport {
                    values: x,
                    iterations,
                    initial_cost,
                    final_cost: cost,
                    termination: Termination::LambdaLimit,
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
        if let Some(termination) = done {
            return Ok(LmReport {
                values: x,
                iterations,
                initial_cost,
                final_cost: cost,
                termination,
            });
        }
        cost = graph.linearize(&x, &mut sys)?;
    }
}
