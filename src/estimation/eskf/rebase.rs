//! The rebase at a mode switch: `A ← A·X`, `X ← X⁻¹`, and the error state
//! maps exactly by `δA' = J_l(X) δA + δX`, `δX' = J_inv(X) δX`
//! ([`lie::inverse_jac`], [`rebase_jacobian`]), keeping every
//! correlation. Only the rows (and, by symmetry, columns) of `[δA; δX]`
//! change ([`Eskf::transform_rows`]), so `P` stays exactly symmetric.

use nalgebra::{DMatrix, Isometry3, Matrix6};

use super::Eskf;
use crate::geometry::lie;

impl Eskf<'_> {
    /// The mode switch: `A ← A·X`, `X ← X⁻¹`, `P ← G P Gᵀ`.
    pub fn rebase(&mut self) {
        let g = rebase_jacobian(&self.x);
        let n = self.layout.n;
        let mut rows = DMatrix::zeros(12, n);
        rows.view_mut((0, 0), (12, 12))
            .copy_from(&DMatrix::from_iterator(12, 12, g.iter().copied()));
        Self::transform_rows::<12>(&mut self.p, 0, &rows, &mut Vec::new());
        self.anchor *= self.x;
        self.x = self.x.inverse();
        self.anchored = self.anchored.other();
    }
}

/// The 12 × 12 Jacobian of the rebase on `[δA; δX]`:
/// `[[J_l(X), I], [0, J_inv(X)]]`.
pub fn rebase_jacobian(x: &Isometry3<f64>) -> nalgebra::SMatrix<f64, 12, 12> {
    let mut g = nalgebra::SMatrix::<f64, 12, 12>::zeros();
    g.fixed_view_mut::<6, 6>(0, 0)
        .copy_from(&lie::compose_jac_left(x));
    g.fixed_view_mut::<6, 6>(0, 6)
        .copy_from(&Matrix6::identity());
    g.fixed_view_mut::<6, 6>(6, 6)
        .copy_from(&lie::inverse_jac(x));
    g
}
