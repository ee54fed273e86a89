//! The containers a factor's evaluation fills: Jacobian blocks per key
//! ([`Jacobians`], [`JacobianBlocks`]), the whitened linearisation
//! ([`Linearized`]), and the padding of 3-dimensional residuals and blocks
//! into the 6-dimensional slots every factor uses.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::estimation::smoother::variables::{Key, MAX_WALK_SECTIONS};

/// Up to three `(key, 6 × 6 block)` pairs.
pub type JacobianBlocks = [Option<(Key, Matrix6<f64>)>; MAX_KEYS];

/// Most keys of one factor: the calibrated coupling's two poses, a walk
/// and a calibration per section.
pub const MAX_KEYS: usize = 2 + 2 * MAX_WALK_SECTIONS;

/// One factor linearised at some values: whitened, robust-weighted
/// residual `√w r̃` and Jacobian blocks `√w L⁻¹ J` (rows beyond `dim` zero;
/// bias blocks use the first 3 columns).
#[derive(Debug, Clone)]
pub struct Linearized {
    /// Residual dimension.
    pub dim: usize,
    /// `√w L⁻¹ r`.
    pub r: Vector6<f64>,
    /// Up to three `(key, √w L⁻¹ ∂r/∂ξ)` blocks.
    pub blocks: JacobianBlocks,
    /// `ρ(‖L⁻¹ r‖)`.
    pub loss: f64,
}

/// Keys and Jacobian blocks of one factor, filled in place by
/// [`super::Factor::raw_into`] (bias blocks use the first 3 columns, rows beyond
/// the residual dimension are zero).
#[derive(Debug, Clone, Default)]
pub struct Jacobians {
    /// The keys, in [`super::Factor::keys`] order.
    pub keys: [Option<Key>; MAX_KEYS],
    /// `∂r/∂ξ` per key.
    pub blocks: [Matrix6<f64>; MAX_KEYS],
}

impl Jacobians {
    /// Key `k` with block `j` in slot `i`.
    pub(super) fn set(&mut self, i: usize, k: Key, j: Matrix6<f64>) {
        self.keys[i] = Some(k);
        self.blocks[i] = j;
    }

    /// Clear the keys of slots `n..` (a factor with `n` keys).
    pub(super) fn clear_from(&mut self, n: usize) {
        for k in self.keys.iter_mut().skip(n) {
            *k = None;
        }
    }
}

/// A 3-vector into the first rows of a 6-vector.
pub(super) fn pad3(v: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0)
}

/// A 3 × 3 block into the top-left corner of a 6 × 6 matrix.
pub(super) fn pad33(m: &Matrix3<f64>) -> Matrix6<f64> {
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(m);
    out
}
