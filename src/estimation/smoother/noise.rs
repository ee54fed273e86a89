//! Gaussian noise models: diagonal (sigmas) or full covariance.
//!
//! A factor with residual `r(x)` (dimension `m ≤ 6`) and covariance `Σ`
//! contributes `½ ‖r‖²_Σ = ½ rᵀ Σ⁻¹ r`. With the Cholesky factor
//! `Σ = L Lᵀ`, the **whitened** residual is `r̃ = L⁻¹ r`, so
//! `‖r‖²_Σ = ‖r̃‖²`, and the whitened Jacobian is `L⁻¹ J`. This is GTSAM's
//! `noiseModel::Gaussian` (which whitens with `R = chol(Σ⁻¹)`; `‖R r‖ =
//! ‖L⁻¹ r‖`, so norms, costs and robust weights agree).
//!
//! Residuals of dimension `m < 6` live in the first `m` rows of a
//! [`Vector6`]; the whitening matrix is zero outside its `m × m` block, so
//! the unused rows stay zero.

use nalgebra::{DMatrix, Matrix6, Vector6};

use super::error::SmootherError;

/// A Gaussian noise model of dimension 1 to 6.
#[derive(Debug, Clone, PartialEq)]
pub struct Gaussian {
    dim: usize,
    /// `Some(σ)` for a diagonal model.
    sigmas: Option<Vec<f64>>,
    /// `Σ` (zero outside `dim × dim`).
    cov: Matrix6<f64>,
    /// `L⁻¹` with `Σ = L Lᵀ` (zero outside `dim × dim`).
    whiten: Matrix6<f64>,
    /// `1/σ` (zero beyond `dim`) for a diagonal model: whitening by scaling.
    inv_sigmas: Option<Vector6<f64>>,
}

fn bad(what: &str, value: impl std::fmt::Debug, rule: &str) -> SmootherError {
    SmootherError::InvalidInput {
        what: what.to_string(),
        value: format!("{value:?}"),
        rule: rule.to_string(),
    }
}

impl Gaussian {
    /// Diagonal model `Σ = diag(σ²)` (GTSAM `noiseModel::Diagonal::Sigmas`).
    /// Rules: 1 to 6 sigmas, each finite and > 0.
    pub fn from_sigmas(sigmas: &[f64]) -> Result<Self, SmootherError> {
        let m = sigmas.len();
        if !(1..=6).contains(&m) {
            return Err(bad("sigmas", sigmas, "1 to 6 sigmas"));
        }
        if !sigmas.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(bad("sigmas", sigmas, "every sigma must be finite and > 0"));
        }
        let mut cov = Matrix6::zeros();
        let mut whiten = Matrix6::zeros();
        let mut inv = Vector6::zeros();
        for (i, s) in sigmas.iter().enumerate() {
            cov[(i, i)] = s * s;
            whiten[(i, i)] = 1.0 / s;
            inv[i] = 1.0 / s;
        }
        Ok(Gaussian {
            dim: m,
            sigmas: Some(sigmas.to_vec()),
            cov,
            whiten,
            inv_sigmas: Some(inv),
        })
    }

    /// Isotropic model `σ² I_m`.
    pub fn isotropic(m: usize, sigma: f64) -> Result<Self, SmootherError> {
        Self::from_sigmas(&vec![sigma; m])
    }

    /// Full covariance (GTSAM `noiseModel::Gaussian::Covariance`). Rules:
    /// square, 1 to 6 rows, finite, symmetric (to 1e-9 relative) and
    /// positive definite.
    pub fn from_covariance(cov: &DMatrix<f64>) -> Result<Self, SmootherError> {
        let m = cov.nrows();
        if !(1..=6).contains(&m) || cov.ncols() != m {
            return Err(bad(
                "covariance",
                (cov.nrows(), cov.ncols()),
                "square, 1 to 6 rows",
            ));
        }
        if !cov.iter().all(|v| v.is_finite()) {
            return Err(bad("covariance", cov.as_slice(), "entries must be finite"));
        }
        let scale = cov.amax().max(f64::MIN_POSITIVE);
        if (cov - cov.transpose()).amax() > 1e-9 * scale {
            return Err(bad("covariance", cov.as_slice(), "must be symmetric"));
        }
        let sym = (cov + cov.transpose()) * 0.5;
        let chol = sym
            .clone()
            .cholesky()
            .ok_or_else(|| bad("covariance", cov.as_slice(), "must be positive definite"))?;
        let linv = chol
            .l()
            .solve_lower_triangular(&DMatrix::identity(m, m))
            .ok_or_else(|| bad("covariance", cov.as_slice(), "must be positive definite"))?;
        let mut c = Matrix6::zeros();
        let mut w = Matrix6::zeros();
        c.view_mut((0, 0), (m, m)).copy_from(&sym);
        w.view_mut((0, 0), (m, m)).copy_from(&linv);
        Ok(Gaussian {
            dim: m,
            sigmas: None,
            cov: c,
            whiten: w,
            inv_sigmas: None,
        })
    }

    /// Residual dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The sigmas of a diagonal model.
    pub fn sigmas(&self) -> Option<&[f64]> {
        self.sigmas.as_deref()
    }

    /// `√diag(Σ)` for any model.
    pub fn marginal_sigmas(&self) -> Vec<f64> {
        (0..self.dim).map(|i| self.cov[(i, i)].sqrt()).collect()
    }

    /// `Σ` as a `dim × dim` matrix.
    pub fn covariance(&self) -> DMatrix<f64> {
        self.cov.view((0, 0), (self.dim, self.dim)).into_owned()
    }

    /// `L⁻¹` padded to 6 × 6.
    pub fn whitening(&self) -> &Matrix6<f64> {
        &self.whiten
    }

    /// `r̃ = L⁻¹ r`.
    #[inline]
    pub fn whiten(&self, r: &Vector6<f64>) -> Vector6<f64> {
        match &self.inv_sigmas {
            Some(inv) => r.component_mul(inv),
            None => self.whiten * r,
        }
    }

    /// `L⁻¹ J`.
    #[inline]
    pub fn whiten_jacobian(&self, j: &Matrix6<f64>) -> Matrix6<f64> {
        match &self.inv_sigmas {
            Some(inv) => {
                let mut out = *j;
                for (mut row, s) in out.row_iter_mut().zip(inv.iter()) {
                    row *= *s;
                }
                out
            }
            None => self.whiten * j,
        }
    }
}

#[cfg(test)]
mod tests;
