//! The Gaussian prior a fixed-lag window keeps on its first sample after
//! marginalising older ones ([`MarginalPrior`]), with its cost and its
//! linearisation.

use nalgebra::{DMatrix, DVector};

use crate::estimation::smoother::variables::{SampleState, Values};
use crate::geometry::lie::jr_inv_so3;

/// A Gaussian prior on one sample's block left by marginalising the
/// samples before it (fixed-lag mode): cost `½ δᵀ H δ + gᵀ δ`,
/// `δ = x ⊖ x̄` (the product local coordinates of each variable at the
/// linearisation point `x̄`, [`SampleState::local`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MarginalPrior {
    /// `x̄`.
    pub lin: SampleState,
    /// `H` (`d × d`, symmetric positive semi-definite).
    pub h: DMatrix<f64>,
    /// `g` (`d`).
    pub g: DVector<f64>,
}

/// Cost `½ δᵀHδ + gᵀδ` of a marginal prior at `values` (sample 0).
pub(super) fn marginal_cost(m: &MarginalPrior, values: &Values) -> f64 {
    let delta = DVector::from_vec(values.samples[0].local(values.layout, &m.lin));
    0.5 * delta.dot(&(&m.h * &delta)) + m.g.dot(&delta)
}

/// Cost, `JᵀHJ` (column-major `d × d`) and `Jᵀ(Hδ + g)` of a marginal
/// prior at `values` (sample 0).
pub(super) fn marginal_terms(m: &MarginalPrior, values: &Values) -> (f64, Vec<f64>, Vec<f64>) {
    let layout = values.layout;
    let d = layout.dim();
    let x = &values.samples[0];
    let delta = DVector::from_vec(x.local(layout, &m.lin));
    let hd = &m.h * &delta;
    let cost = 0.5 * delta.dot(&hd) + m.g.dot(&delta);
    // J = blockdiag(J_r⁻¹(δφ), R̄ᵀR, …, I)
    let mut j = DMatrix::<f64>::identity(d, d);
    for (o, (xb, lb)) in [(0, (&x.bottom, &m.lin.bottom)), (6, (&x.top, &m.lin.top))] {
        let dphi = nalgebra::Vector3::new(delta[o], delta[o + 1], delta[o + 2]);
        j.view_mut((o, o), (3, 3)).copy_from(&jr_inv_so3(&dphi));
        let rr = (lb.rotation.inverse() * xb.rotation)
            .to_rotation_matrix()
            .into_inner();
        j.view_mut((o + 3, o + 3), (3, 3)).copy_from(&rr);
    }
    let hj = j.transpose() * &m.h * &j;
    let gj = j.transpose() * (hd + &m.g);
    (cost, hj.as_slice().to_vec(), gj.as_slice().to_vec())
}
