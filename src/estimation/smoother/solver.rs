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
//! Where Gauss–Newton converges only linearly (large residuals whose
//! curvature `Σ r ∇²r` it leaves out: an unmodelled AHRS bias, say), its
//! undamped steps keep (or flip) their direction and shrink by a steady
//! ratio `|r|`, and hundreds of steps would crawl to the minimum (measured:
//! `r = −0.9927`, overshooting, on `estimate-climb` with `ahrs_bias =
//! false`). Each such step also tries the **extrapolated** point
//! `x ⊕ δ/(1 − r)`, the limit of that geometric series (Aitken's Δ²
//! process along the step), and keeps it when its cost is lower ([`extrapolate`]; a cost evaluation, no extra
//! factorisation).
//!
//! Stops after an accepted step when
//! * the decrease `F − F'` is at most `relative_tolerance · F + absolute_tolerance`, or
//! * `‖δ‖∞ ≤ step_tolerance`,
//!
//! **and** the scaled gradient at the new point is small:
//! `maxⱼ |gⱼ| / √Hⱼⱼ ≤ gradient_tolerance`. `gⱼ/√Hⱼⱼ` is the distance to
//! the minimum along coordinate `j` in units of its conditional σ (for a
//! quadratic, `gⱼ = Hⱼⱼ Δⱼ + …`), so a slow descent, whose small steps and
//! decreases alone would stop it early, goes on while the gradient says the
//! minimum is still away. It also stops when `max_iterations` steps were
//! taken, or `λ` exceeds `max_lambda` (no decrease possible: a minimum to
//! working precision).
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
    /// Both stopping tests above also need `maxⱼ |gⱼ|/√Hⱼⱼ` ≤ this
    /// (whitened units: the distance to the minimum per coordinate in
    /// conditional σ; module docs). `f64::INFINITY` turns the test off.
    pub gradient_tolerance: f64,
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
            gradient_tolerance: 1e-3,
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
            && self.gradient_tolerance >= 0.0
            && !self.gradient_tolerance.is_nan()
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
                rule: "tolerances finite and ≥ 0 (the gradient's may be infinite), 0 ≤ initial_lambda ≤ max_lambda, max_lambda > 0"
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
    let mut previous: Vec<f64> = Vec::new();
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
        let (next, next_cost) = match extrapolate(problem, &x, &delta, &previous, lambda) {
            Some((cand, c)) if c < next_cost => (cand, c),
            _ => (next, next_cost),
        };
        std::mem::swap(&mut previous, &mut delta);
        delta.resize(previous.len(), 0.0);
        let decrease = cost - next_cost;
        let step = previous.iter().fold(0.0f64, |m, v| m.max(v.abs()));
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
        // the linearisation at the new point serves the gradient test and,
        // when it fails, the next step
        let lin_cost = problem.linearize(&x, &mut sys)?;
        if let Some(termination) = done
            && scaled_gradient(&sys) <= opts.gradient_tolerance
        {
            return Ok(LmReport {
                values: x,
                iterations,
                initial_cost,
                final_cost: cost,
                termination,
                cost_history: history,
            });
        }
        cost = lin_cost;
    }
}

/// The extrapolated candidate of a linearly converging Gauss–Newton
/// sequence (module docs): when the undamped step `δ` is nearly parallel
/// or anti-parallel to the previous one (|cosine| > 0.99), with the signed
/// ratio `r = ±‖δ‖/‖δ_prev‖`, `|r| ∈ [0.5, 0.999]`, the errors go as
/// `e_{k+1} = r e_k`, so the limit is `x ⊕ δ/(1 − r)` (Aitken's Δ² along
/// the step: an over-relaxation when the steps keep their direction, an
/// under-relaxation when they oscillate). The caller keeps it only if its
/// cost is lower than `x ⊕ δ`'s.
fn extrapolate<P: LeastSquares + ?Sized>(
    problem: &P,
    x: &Values,
    delta: &[f64],
    previous: &[f64],
    lambda: f64,
) -> Option<(Values, f64)> {
    if lambda != 0.0 || previous.len() != delta.len() {
        return None;
    }
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
    let (nd, np) = (dot(delta, delta).sqrt(), dot(previous, previous).sqrt());
    if !(nd > 0.0 && np > 0.0) {
        return None;
    }
    let cos = dot(delta, previous) / (nd * np);
    // the signed contraction ratio: the errors go as e_{k+1} = r e_k
    let r = cos.signum() * nd / np;
    if cos.abs() <= 0.99 || !(0.5..=0.999).contains(&r.abs()) {
        return None;
    }
    let scaled: Vec<f64> = delta.iter().map(|d| d / (1.0 - r)).collect();
    let cand = x.retract(&scaled)?;
    let c = problem.cost(&cand).ok()?;
    c.is_finite().then_some((cand, c))
}

/// `maxⱼ |gⱼ| / √Hⱼⱼ` of an assembled system (module docs); coordinates
/// without information (`Hⱼⱼ = 0`) count only when their gradient is not
/// zero.
pub fn scaled_gradient(sys: &BlockSystem) -> f64 {
    let d = sys.d;
    let mut worst = 0.0f64;
    for i in 0..sys.n {
        let diag = sys.diag_block(i);
        for j in 0..d {
            let g = sys.rhs[i * d + j].abs();
            let h = diag[j * d + j];
            let s = if h > 0.0 {
                g / h.sqrt()
            } else if g > 0.0 {
                f64::INFINITY
            } else {
                0.0
            };
            worst = worst.max(s);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Vector3};

    use super::*;
    use crate::estimation::smoother::variables::{Layout, SampleState};

    /// `F = ½ w Σᵢ (‖pᵦ,ᵢ − tᵢ‖² + ‖pₜ,ᵢ − tᵢ‖²)` on identity rotations: a
    /// quadratic with `H = w I` and `g = w (p − t)`, exact in the product
    /// retraction.
    struct Quadratic {
        target: Vec<Vector3<f64>>,
        w: f64,
        /// The linearisation reports `H = h_scale · w I` (1: exact; else
        /// a Gauss–Newton model with the wrong curvature, which converges
        /// linearly with ratio `1 − 1/h_scale`).
        h_scale: f64,
    }

    impl LeastSquares for Quadratic {
        fn samples(&self) -> usize {
            self.target.len()
        }
        fn block_dim(&self) -> usize {
            12
        }
        fn cost(&self, values: &Values) -> Result<f64, SmootherError> {
            Ok(values
                .samples
                .iter()
                .zip(&self.target)
                .map(|(s, t)| {
                    let a = (s.bottom.translation.vector - t).norm_squared();
                    let b = (s.top.translation.vector - t).norm_squared();
                    0.5 * self.w * (a + b)
                })
                .sum())
        }
        fn linearize(&self, values: &Values, sys: &mut BlockSystem) -> Result<f64, SmootherError> {
            sys.clear();
            for (i, (s, t)) in values.samples.iter().zip(&self.target).enumerate() {
                let d = sys.d;
                for j in 0..d {
                    sys.diag_block_mut(i)[j * d + j] = self.w * self.h_scale;
                }
                for (o, p) in [
                    (3, s.bottom.translation.vector),
                    (9, s.top.translation.vector),
                ] {
                    for k in 0..3 {
                        sys.rhs[i * d + o + k] = self.w * (p[k] - t[k]);
                    }
                }
            }
            self.cost(values)
        }
    }

    fn start(n: usize) -> Values {
        let id = Isometry3::identity();
        Values {
            layout: Layout::POSES,
            samples: vec![SampleState::new(id, id); n],
        }
    }

    /// A heavily damped start makes the first steps tiny, so the cost
    /// decrease alone stops LM far from the minimum; the gradient test goes
    /// on until it is reached.
    #[test]
    fn the_gradient_test_does_not_stop_a_slow_descent() {
        let p = Quadratic {
            target: vec![
                Vector3::new(1.0, 2.0, 3.0),
                Vector3::new(-1.0, 0.5, 0.0),
                Vector3::new(0.2, 0.0, -2.0),
            ],
            w: 4.0,
            h_scale: 1.0,
        };
        let damped = LmOptions {
            initial_lambda: 1e9,
            ..LmOptions::default()
        };
        let far = |v: &Values| {
            v.samples
                .iter()
                .zip(&p.target)
                .map(|(s, t)| (s.bottom.translation.vector - t).amax())
                .fold(0.0, f64::max)
        };
        let cost_only = levenberg_marquardt(
            &p,
            start(3),
            &LmOptions {
                gradient_tolerance: f64::INFINITY,
                ..damped
            },
        )
        .unwrap();
        assert_eq!(cost_only.termination, Termination::CostConverged);
        assert_eq!(cost_only.iterations, 1);
        assert!(far(&cost_only.values) > 2.9, "{}", far(&cost_only.values));
        let both = levenberg_marquardt(&p, start(3), &damped).unwrap();
        assert_eq!(both.termination, Termination::CostConverged);
        assert!(both.iterations > 10);
        assert!(far(&both.values) < 1e-9, "{}", far(&both.values));
        // the scaled gradient at the end is within the tolerance
        let mut sys = BlockSystem::zeros(3, 12);
        p.linearize(&both.values, &mut sys).unwrap();
        assert!(scaled_gradient(&sys) <= damped.gradient_tolerance);
    }

    /// A Gauss–Newton model with the wrong curvature converges only
    /// linearly: with `H` 1/1.99 of the true curvature the undamped steps
    /// overshoot and the error goes as `(−0.99)^k` (about 2,000 steps to
    /// 10⁻⁹), with `H` twice the truth as `0.5^k`. The Aitken candidate
    /// lands on the minimum after the second step either way.
    #[test]
    fn aitken_extrapolation_ends_a_linear_crawl() {
        for h_scale in [1.0 / 1.99, 2.0] {
            let p = Quadratic {
                target: vec![Vector3::new(1.0, 2.0, 3.0), Vector3::new(-1.0, 0.5, 0.0)],
                w: 4.0,
                h_scale,
            };
            let rep = levenberg_marquardt(&p, start(2), &LmOptions::default()).unwrap();
            assert!(
                rep.termination.converged(),
                "{h_scale}: {:?}",
                rep.termination
            );
            assert!(
                rep.iterations <= 5,
                "{h_scale}: {} iterations",
                rep.iterations
            );
            let err = rep
                .values
                .samples
                .iter()
                .zip(&p.target)
                .map(|(s, t)| (s.top.translation.vector - t).amax())
                .fold(0.0, f64::max);
            assert!(err < 1e-9, "{h_scale}: {err}");
        }
    }

    #[test]
    fn the_gradient_tolerance_may_be_infinite_not_nan() {
        let ok = LmOptions {
            gradient_tolerance: f64::INFINITY,
            ..LmOptions::default()
        };
        assert!(ok.validate().is_ok());
        let bad = LmOptions {
            gradient_tolerance: f64::NAN,
            ..LmOptions::default()
        };
        assert!(bad.validate().is_err());
    }
}
