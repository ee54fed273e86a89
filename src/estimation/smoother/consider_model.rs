//! The consider-parameter interface ([`ConsiderModel`]): parameters the
//! graph takes as known whose uncertainty the covariances should carry.

use nalgebra::DMatrix;

use super::factors::Factor;
use super::variables::Values;
use crate::geometry::pipe::Pipe;

/// Parameters the graph takes as known whose uncertainty the covariances
/// should carry (consider analysis: see [`crate::estimation::consider`]).
/// The fixed-lag smoother propagates their effect through its
/// marginalisation ([`super::FixedLag::with_consider`]).
pub trait ConsiderModel: std::fmt::Debug + Send + Sync {
    /// Number of parameters.
    fn len(&self) -> usize;
    /// True without parameters.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Prior σ of parameter `k`.
    fn sigma(&self, k: usize) -> f64;
    /// Add `Jᵀ ∂r̃/∂p` of `factors` at `values` into `g` (rows: the
    /// tangent of `values`, one column per parameter); `offset` is the
    /// global index of `values`' first sample.
    fn accumulate(
        &self,
        factors: &[Factor],
        values: &Values,
        pipe: Option<&Pipe>,
        offset: usize,
        g: &mut DMatrix<f64>,
    );
}
