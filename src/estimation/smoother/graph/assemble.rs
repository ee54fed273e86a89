//! Assembly of the block-tridiagonal normal equations: every factor
//! linearised (whitened, robust-weighted) at some values, and the marginal
//! prior, accumulated into a [`BlockSystem`].

use nalgebra::{Matrix6, Vector6};

use super::marginal_prior::{MarginalPrior, marginal_terms};
use crate::estimation::smoother::block::BlockSystem;
use crate::estimation::smoother::factors::{Factor, Jacobians};
use crate::estimation::smoother::variables::{Key, Layout, Values};
use crate::geometry::pipe::Pipe;

/// Accumulate `factors` (and a marginal prior on sample 0) linearised at
/// `values` into a cleared `sys` of matching size; returns the cost.
pub(crate) fn linearize_into(
    factors: &[Factor],
    marginal: Option<&MarginalPrior>,
    pipe: Option<&Pipe>,
    values: &Values,
    sys: &mut BlockSystem,
) -> f64 {
    let layout = values.layout;
    let d = layout.dim();
    let mut cost = 0.0;
    let mut jac = Jacobians::default();
    for f in factors {
        if let Some((r, loss)) = f.linearize_into(values, pipe, &mut jac) {
            cost += loss;
            accumulate(sys, layout, f.noise.dim(), &r, &jac);
        }
    }
    if let Some(m) = marginal {
        let (c, hm, gm) = marginal_terms(m, values);
        cost += c;
        let blk = sys.diag_block_mut(0);
        for (dst, src) in blk.iter_mut().zip(hm.iter()) {
            *dst += src;
        }
        for (dst, src) in sys.rhs[..d].iter_mut().zip(gm.iter()) {
            *dst += src;
        }
    }
    cost
}

/// Add one linearised factor into the block system: `J̃ₐᵀ r̃` into the
/// gradient, `J̃ₐᵀ J̃_b` into the diagonal block (same sample) or the upper
/// block `E` (consecutive samples). Residuals of dimension ≤ 3 use only the
/// first three Jacobian rows.
fn accumulate(
    sys: &mut BlockSystem,
    layout: Layout,
    dim: usize,
    r: &Vector6<f64>,
    jac: &Jacobians,
) {
    if dim <= 3 {
        let r3 = r.fixed_rows::<3>(0);
        accumulate_rows(
            sys,
            layout,
            jac,
            |j: &Matrix6<f64>| j.fixed_rows::<3>(0).tr_mul(&r3),
            |a, b| a.fixed_rows::<3>(0).tr_mul(&b.fixed_rows::<3>(0)),
        );
    } else {
        accumulate_rows(
            sys,
            layout,
            jac,
            |j: &Matrix6<f64>| j.tr_mul(r),
            |a, b| a.tr_mul(b),
        );
    }
}

fn accumulate_rows(
    sys: &mut BlockSystem,
    layout: Layout,
    jac: &Jacobians,
    grad: impl Fn(&Matrix6<f64>) -> Vector6<f64>,
    prod: impl Fn(&Matrix6<f64>, &Matrix6<f64>) -> Matrix6<f64>,
) {
    let d = layout.dim();
    let dd = d * d;
    let slot = |k: &Key| (k.sample(), layout.offset(k).unwrap_or(0), k.dim());
    for (a, (ka, ja)) in jac.keys.iter().zip(&jac.blocks).enumerate() {
        let Some(ka) = ka else { continue };
        let (sa, oa, wa) = slot(ka);
        let g = grad(ja);
        for (dst, v) in sys.rhs[sa * d + oa..sa * d + oa + wa]
            .iter_mut()
            .zip(g.iter())
        {
            *dst += v;
        }
        // pairs (a, b) with b ≥ a; a same-sample pair also fills its mirror
        for (kb, jb) in jac.keys.iter().zip(&jac.blocks).skip(a) {
            let Some(kb) = kb else { continue };
            let (sb, ob, wb) = slot(kb);
            let p = prod(ja, jb);
            let add =
                |buf: &mut [f64], (o1, w1): (usize, usize), (o2, w2): (usize, usize), tr: bool| {
                    for q in 0..w2 {
                        let col = &mut buf[(o2 + q) * d + o1..(o2 + q) * d + o1 + w1];
                        for (r, dst) in col.iter_mut().enumerate() {
                            *dst += if tr { p[(q, r)] } else { p[(r, q)] };
                        }
                    }
                };
            if sa == sb {
                let buf = &mut sys.diag[sb * dd..(sb + 1) * dd];
                add(buf, (oa, wa), (ob, wb), false);
                if oa != ob {
                    add(buf, (ob, wb), (oa, wa), true);
                }
            } else if sa + 1 == sb {
                add(
                    &mut sys.upper[sb * dd..(sb + 1) * dd],
                    (oa, wa),
                    (ob, wb),
                    false,
                );
            } else if sb + 1 == sa {
                add(
                    &mut sys.upper[sa * dd..(sa + 1) * dd],
                    (ob, wb),
                    (oa, wa),
                    true,
                );
            }
        }
    }
}
