//! Marginal covariances: the diagonal blocks of `H⁻¹`, from the
//! block-tridiagonal Cholesky factor in O(N), without the dense inverse.
//!
//! With `H = L Lᵀ` ([`super::block`]: diagonal blocks `Lᵢ`, sub-diagonal
//! blocks `Uᵢᵀ`) and `Σ = H⁻¹`, the identity `Lᵀ Σ = L⁻¹` (whose right side
//! is block lower triangular with diagonal blocks `Lᵢ⁻¹`) read block-row by
//! block-row on and above the diagonal gives the backward recursion
//! (Rauch–Tung–Striebel in information form; Golub and Plemmons, "Large
//! scale geodetic least squares", 1980):
//!
//! * `Σ_{N−1,N−1} = L_{N−1}⁻ᵀ L_{N−1}⁻¹`;
//! * `Mᵢ = Lᵢ⁻ᵀ U_{i+1}`, `Σ_{i,i+1} = −Mᵢ Σ_{i+1,i+1}`,
//!   `Σᵢᵢ = Lᵢ⁻ᵀ Lᵢ⁻¹ + Mᵢ Σ_{i+1,i+1} Mᵢᵀ`.
//!
//! Cost `O(N d³)`. The covariances are of the tangent perturbation
//! `ξ = [φ; ρ]` (rotation first) at the estimate, `X_true = X̂ ⊕ ξ`; to
//! first order this is also GTSAM's `Marginals` convention
//! (`X_true = X̂ · Exp(ξ)`).

use nalgebra::{DMatrix, Matrix3, Matrix6};

use super::block::{BlockCholesky, by_block_size, dot, fixed};
use super::variables::Layout;

/// Marginal covariances of every sample's block.
#[derive(Debug, Clone, PartialEq)]
pub struct Marginals {
    layout: Layout,
    n: usize,
    /// `Σᵢᵢ`, column-major, `d²` per sample.
    blocks: Vec<f64>,
}

/// `(L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹` from `L⁻¹` (column-major `d × d`).
fn inv_llt(linv: &[f64], d: usize) -> Vec<f64> {
    let mut out = vec![0.0; d * d];
    for c in 0..d {
        for r in c..d {
            let v = dot(&linv[r * d..(r + 1) * d], &linv[c * d..(c + 1) * d]);
            out[c * d + r] = v;
            out[r * d + c] = v;
        }
    }
    out
}

/// Covariance of the last block only, `(L_{N−1} L_{N−1}ᵀ)⁻¹`
/// (column-major `d × d`): the filtering marginal of the newest sample.
pub fn last_block(f: &BlockCholesky) -> Vec<f64> {
    if f.n == 0 {
        return Vec::new();
    }
    inv_llt(f.linv_block(f.n - 1), f.d)
}

/// The recursion on column-major slices (any block size).
fn recursion_slices(f: &BlockCholesky) -> Vec<f64> {
    let (n, d) = (f.n, f.d);
    let dd = d * d;
    let mut blocks = vec![0.0; n * dd];
    if n == 0 {
        return blocks;
    }
    blocks[(n - 1) * dd..].copy_from_slice(&last_block(f));
    for i in (0..n - 1).rev() {
        let li = f.linv_block(i);
        let ui = f.u_block(i + 1);
        // Mᵢ = Lᵢ⁻ᵀ U_{i+1}: M(r, c) = Σ_k L⁻¹(k, r) U(k, c)
        let mut m = vec![0.0; dd];
        for c in 0..d {
            for r in 0..d {
                m[c * d + r] = dot(&li[r * d..(r + 1) * d], &ui[c * d..(c + 1) * d]);
            }
        }
        let next = &blocks[(i + 1) * dd..(i + 2) * dd];
        let mut s = inv_llt(li, d);
        // + Mᵢ Σ Mᵢᵀ
        for c in 0..d {
            for r in 0..d {
                let mut acc = 0.0;
                for k in 0..d {
                    for l in 0..d {
                        acc += m[k * d + r] * next[l * d + k] * m[l * d + c];
                    }
                }
                s[c * d + r] += acc;
            }
        }
        for c in 0..d {
            for r in c + 1..d {
                let v = 0.5 * (s[c * d + r] + s[r * d + c]);
                s[c * d + r] = v;
                s[r * d + c] = v;
            }
        }
        blocks[i * dd..(i + 1) * dd].copy_from_slice(&s);
    }
    blocks
}

/// The recursion with fixed-size kernels (the layouts' block sizes).
#[allow(clippy::needless_range_loop)] // (r, c) index pairs of symmetric blocks
fn recursion_fixed<const D: usize>(f: &BlockCholesky) -> Vec<f64> {
    let n = f.n;
    let dd = D * D;
    let mut blocks = vec![0.0; n * dd];
    if n == 0 {
        return blocks;
    }
    // (L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹ into `out`
    let inv_llt = |li: &[[f64; D]; D], out: &mut [[f64; D]; D]| {
        for c in 0..D {
            for r in c..D {
                let v = fixed::dot(&li[r], &li[c]);
                out[c][r] = v;
                out[r][c] = v;
            }
        }
    };
    inv_llt(
        fixed::block::<D>(f.linv_block(n - 1)),
        fixed::block_mut::<D>(&mut blocks[(n - 1) * dd..]),
    );
    for i in (0..n - 1).rev() {
        let (cur, later) = blocks.split_at_mut((i + 1) * dd);
        let next = fixed::block::<D>(&later[..dd]);
        let s = fixed::block_mut::<D>(&mut cur[i * dd..]);
        let li = fixed::block::<D>(f.linv_block(i));
        let ui = fixed::block::<D>(f.u_block(i + 1));
        // Mᵢ = Lᵢ⁻ᵀ U_{i+1}: M(r, c) = L⁻¹ column r · U column c
        let mut m = [[0.0; D]; D];
        for (mc, uc) in m.iter_mut().zip(ui.iter()) {
            for (r, lr) in li.iter().enumerate() {
                mc[r] = fixed::dot(lr, uc);
            }
        }
        // A = M Σ_{i+1}: column c = Σ_k M_col_k Σ(k, c)
        let mut a = [[0.0; D]; D];
        for (ac, nc) in a.iter_mut().zip(next.iter()) {
            *ac = fixed::mul_vec(&m, nc);
        }
        inv_llt(li, s);
        // Σᵢᵢ += A Mᵀ: column c = Σ_k A_col_k M(c, k)
        for c in 0..D {
            let mut row = [0.0; D];
            for k in 0..D {
                row[k] = m[k][c];
            }
            let col = fixed::mul_vec(&a, &row);
            fixed::axpy(&mut s[c], 1.0, &col);
        }
        for c in 0..D {
            for r in c + 1..D {
                let v = 0.5 * (s[c][r] + s[r][c]);
                s[c][r] = v;
                s[r][c] = v;
            }
        }
    }
    blocks
}

impl Marginals {
    /// Run the backward recursion on a factor of the information matrix.
    pub fn from_factor(layout: Layout, f: &BlockCholesky) -> Self {
        let blocks = by_block_size!(f.d, D => recursion_fixed::<D>(f), _ => recursion_slices(f));
        Marginals {
            layout,
            n: f.n,
            blocks,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The full `d × d` covariance of sample `i`'s block (both poses and
    /// any biases, with their cross-covariances), [`Layout`] order.
    pub fn sample(&self, i: usize) -> Option<DMatrix<f64>> {
        let d = self.layout.dim();
        (i < self.n)
            .then(|| DMatrix::from_column_slice(d, d, &self.blocks[i * d * d..(i + 1) * d * d]))
    }

    fn sub6(&self, i: usize, o: usize) -> Option<Matrix6<f64>> {
        let d = self.layout.dim();
        let b = self.blocks.get(i * d * d..(i + 1) * d * d)?;
        Some(Matrix6::from_fn(|r, c| b[(o + c) * d + o + r]))
    }

    /// 6 × 6 covariance of `B(i)`, rotation first.
    pub fn bottom(&self, i: usize) -> Option<Matrix6<f64>> {
        self.sub6(i, 0)
    }

    /// 6 × 6 covariance of `T(i)`, rotation first.
    pub fn top(&self, i: usize) -> Option<Matrix6<f64>> {
        self.sub6(i, 6)
    }

    /// 3 × 3 covariance of a gyro bias (`None` without biases).
    pub fn bias(&self, i: usize, disk: crate::locomotion::gait::End) -> Option<Matrix3<f64>> {
        if !self.layout.bias || i >= self.n {
            return None;
        }
        let d = self.layout.dim();
        let o = if disk == crate::locomotion::gait::End::Bottom {
            12
        } else {
            15
        };
        let b = &self.blocks[i * d * d..(i + 1) * d * d];
        Some(Matrix3::from_fn(|r, c| b[(o + c) * d + o + r]))
    }
}

#[cfg(test)]
mod tests;
