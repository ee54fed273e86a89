//! Robust kernels, applied by iterative reweighting.
//!
//! A robust factor contributes `ρ(e)` instead of `½ e²`, with `e = ‖r̃‖` the
//! norm of its whitened residual. Each linearisation weights the whitened
//! residual and Jacobian by `√w(e)`, `w(e) = ρ'(e)/e`, so that the gradient
//! `w J̃ᵀ r̃` is the exact gradient of `ρ` (iteratively reweighted least
//! squares, as GTSAM's `noiseModel::Robust` does). Formulas as in GTSAM's
//! `noiseModel::mEstimator` (Zhang, "Parameter estimation techniques",
//! 1997):
//!
//! | kernel | `ρ(e)` | `w(e)` |
//! |---|---|---|
//! | none | `e²/2` | `1` |
//! | Huber(k) | `e²/2` for `e ≤ k`, `k(e − k/2)` beyond | `1` for `e ≤ k`, `k/e` beyond |
//! | Cauchy(k) | `(k²/2) ln(1 + e²/k²)` | `1/(1 + e²/k²)` |
//!
//! `k` is in whitened units (sigmas). The classic constants, Huber
//! `k = 1.345` and Cauchy `k = 2.385` (95 % efficiency on Gaussian data),
//! are for **scalar** residuals. On the norm of an `m`-dof residual the
//! same `k` down-weights many inliers (for `m = 3`, `‖r̃‖ > 1.345` for 61 %
//! of Gaussian samples), which costs information and makes the iterative
//! reweighting converge slowly; `k = √χ²ₘ(0.95)` (2.8 for `m = 3`) leaves
//! 95 % of inliers at full weight. The smoother's default for the 3-dof IMU
//! factors is Huber(2.8).

/// A robust kernel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Robust {
    /// Plain least squares.
    #[default]
    None,
    /// Huber with threshold `k` (> 0).
    Huber(f64),
    /// Cauchy with scale `k` (> 0).
    Cauchy(f64),
}

impl Robust {
    /// `ρ(e)` (table in the module docs).
    pub fn loss(&self, e: f64) -> f64 {
        match *self {
            Robust::None => 0.5 * e * e,
            Robust::Huber(k) => {
                if e <= k {
                    0.5 * e * e
                } else {
                    k * (e - 0.5 * k)
                }
            }
            Robust::Cauchy(k) => 0.5 * k * k * (e * e / (k * k)).ln_1p(),
        }
    }

    /// `w(e) = ρ'(e)/e`.
    pub fn weight(&self, e: f64) -> f64 {
        match *self {
            Robust::None => 1.0,
            Robust::Huber(k) => {
                if e <= k {
                    1.0
                } else {
                    k / e
                }
            }
            Robust::Cauchy(k) => 1.0 / (1.0 + e * e / (k * k)),
        }
    }

    /// The kernel's name in exports (`none`, `huber`, `cauchy`).
    pub fn name(&self) -> &'static str {
        match self {
            Robust::None => "none",
            Robust::Huber(_) => "huber",
            Robust::Cauchy(_) => "cauchy",
        }
    }

    /// The kernel's parameter `k` (`None` for plain least squares).
    pub fn parameter(&self) -> Option<f64> {
        match *self {
            Robust::None => None,
            Robust::Huber(k) | Robust::Cauchy(k) => Some(k),
        }
    }

    /// True when the parameter is finite and > 0 (always for `None`).
    pub fn is_valid(&self) -> bool {
        self.parameter().is_none_or(|k| k.is_finite() && k > 0.0)
    }
}

#[cfg(test)]
mod tests;
