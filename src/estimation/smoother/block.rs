//! Block-tridiagonal normal equations and their O(N) Cholesky factor.
//!
//! With the variables ordered by sample (block size `d`, 12 or 18), the
//! Gauss–Newton information matrix is
//!
//! ```text
//!     | D₀  E₁            |
//! H = | E₁ᵀ D₁  E₂        |      Dᵢ = Hᵢᵢ,  Eᵢ = H_{i−1,i}
//!     |     E₂ᵀ D₂  ⋱     |
//!     |         ⋱   ⋱     |
//! ```
//!
//! and its Cholesky factor `H = L Lᵀ` is block lower-bidiagonal with
//! diagonal blocks `Lᵢ` (lower triangular) and sub-diagonal blocks `Uᵢᵀ`:
//!
//! * `U₀ = 0`, `L₀ L₀ᵀ = D₀`;
//! * `Uᵢ = L_{i−1}⁻¹ Eᵢ`, `Lᵢ Lᵢᵀ = Dᵢ − Uᵢᵀ Uᵢ` (the Schur complement of
//!   the eliminated past, Golub and Van Loan, *Matrix Computations*, §4.5).
//!
//! `H x = b` is then a forward sweep `yᵢ = Lᵢ⁻¹(bᵢ − Uᵢᵀ y_{i−1})` and a
//! backward sweep `xᵢ = Lᵢ⁻ᵀ(yᵢ − U_{i+1} x_{i+1})`. Cost `O(N d³)`, memory
//! `2 N d²`, exact (no fill outside the band). Blocks are stored
//! column-major in flat buffers.
//!
//! A hand-written solver instead of faer / factrs / tiny-solver: factrs and
//! tiny-solver offer neither marginal covariances nor an incremental mode,
//! and both pull in a second nalgebra version; a general sparse Cholesky
//! (faer) would rediscover this band at the cost of a symbolic analysis.
//! The banded block solve is about a hundred lines, exact for this chain
//! structure, and its factor gives the marginals
//! ([`super::marginals`]) and the fixed-lag Schur complement
//! ([`super::fixed_lag`]) directly.

/// The symmetric block-tridiagonal matrix `H` and a right-hand side.
#[derive(Debug, Clone)]
pub struct BlockSystem {
    /// Number of blocks `N`.
    pub n: usize,
    /// Block size `d`.
    pub d: usize,
    /// `Dᵢ`, `N d²` entries, column-major per block.
    pub diag: Vec<f64>,
    /// `Eᵢ = H_{i−1,i}` (`E₀` unused), `N d²` entries.
    pub upper: Vec<f64>,
    /// Right-hand side (the gradient `Jᵀ r̃` after assembly), `N d` entries.
    pub rhs: Vec<f64>,
}

impl BlockSystem {
    /// A zero system of `n` blocks of size `d`.
    pub fn zeros(n: usize, d: usize) -> Self {
        BlockSystem {
            n,
            d,
            diag: vec![0.0; n * d * d],
            upper: vec![0.0; n * d * d],
            rhs: vec![0.0; n * d],
        }
    }

    /// Reset every entry to zero.
    pub fn clear(&mut self) {
        self.diag.fill(0.0);
        self.upper.fill(0.0);
        self.rhs.fill(0.0);
    }

    /// `Dᵢ` as a column-major slice.
    pub fn diag_block(&self, i: usize) -> &[f64] {
        let dd = self.d * self.d;
        &self.diag[i * dd..(i + 1) * dd]
    }

    /// `Dᵢ`, mutable.
    pub fn diag_block_mut(&mut self, i: usize) -> &mut [f64] {
        let dd = self.d * self.d;
        &mut self.diag[i * dd..(i + 1) * dd]
    }

    /// `Eᵢ = H_{i−1,i}`, mutable.
    pub fn upper_block_mut(&mut self, i: usize) -> &mut [f64] {
        let dd = self.d * self.d;
        &mut self.upper[i * dd..(i + 1) * dd]
    }

    /// The dense `N d × N d` matrix (for tests and small problems).
    pub fn to_dense(&self) -> nalgebra::DMatrix<f64> {
        let (n, d) = (self.n, self.d);
        let mut m = nalgebra::DMatrix::zeros(n * d, n * d);
        for i in 0..n {
            for c in 0..d {
                for r in 0..d {
                    m[(i * d + r, i * d + c)] = self.diag[i * d * d + c * d + r];
                    if i > 0 {
                        let e = self.upper[i * d * d + c * d + r];
                        m[((i - 1) * d + r, i * d + c)] = e;
                        m[(i * d + c, (i - 1) * d + r)] = e;
                    }
                }
            }
        }
        m
    }

    /// Factor `H + λ·diag(clamp(Hⱼⱼ, 1e-6, 1e32))` (λ = 0: `H` itself).
    /// Fails with the first block index whose pivot is not positive.
    pub fn factor(&self, lambda: f64) -> Result<BlockCholesky, usize> {
        let (n, d) = (self.n, self.d);
        let dd = d * d;
        let mut l = self.diag.clone();
        let mut u = self.upper.clone();
        for i in 0..n {
            if lambda > 0.0 {
                let blk = &mut l[i * dd..(i + 1) * dd];
                for j in 0..d {
                    let h = self.diag[i * dd + j * d + j];
                    blk[j * d + j] += lambda * h.clamp(1e-6, 1e32);
                }
            }
            if i > 0 {
                let (prev, cur) = l.split_at_mut(i * dd);
                let lp = &prev[(i - 1) * dd..];
                let ui = &mut u[i * dd..(i + 1) * dd];
                // Uᵢ = L_{i−1}⁻¹ Eᵢ, column by column
                for col in ui.chunks_exact_mut(d) {
                    forward(lp, d, col);
                }
                // Dᵢ − Uᵢᵀ Uᵢ (lower triangle suffices)
                let di = &mut cur[..dd];
                for c in 0..d {
                    let uc = &ui[c * d..(c + 1) * d];
                    for r in c..d {
                        let ur = &ui[r * d..(r + 1) * d];
                        di[c * d + r] -= dot(ur, uc);
                    }
                }
            }
            if !cholesky_in_place(&mut l[i * dd..(i + 1) * dd], d) {
                return Err(i);
            }
        }
        Ok(BlockCholesky { n, d, l, u })
    }
}

/// The factor `H = L Lᵀ` of a [`BlockSystem`] (module docs).
#[derive(Debug, Clone)]
pub struct BlockCholesky {
    /// Number of blocks.
    pub n: usize,
    /// Block size.
    pub d: usize,
    /// `Lᵢ`, lower triangular (upper part zero), column-major.
    pub l: Vec<f64>,
    /// `Uᵢ = L_{i−1}⁻¹ Eᵢ` (`U₀` unused).
    pub u: Vec<f64>,
}

impl BlockCholesky {
    /// `Lᵢ`.
    pub fn l_block(&self, i: usize) -> &[f64] {
        let dd = self.d * self.d;
        &self.l[i * dd..(i + 1) * dd]
    }

    /// `Uᵢ`.
    pub fn u_block(&self, i: usize) -> &[f64] {
        let dd = self.d * self.d;
        &self.u[i * dd..(i + 1) * dd]
    }

    /// Solve `H x = b` in place (`b` has `N d` entries).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let d = self.d;
        for i in 0..self.n {
            if i > 0 {
                let (prev, cur) = b.split_at_mut(i * d);
                let y = &prev[(i - 1) * d..];
                let ui = self.u_block(i);
                for (c, bc) in cur[..d].iter_mut().enumerate() {
                    *bc -= dot(&ui[c * d..(c + 1) * d], y);
                }
            }
            forward(self.l_block(i), d, &mut b[i * d..(i + 1) * d]);
        }
        for i in (0..self.n).rev() {
            if i + 1 < self.n {
                let (cur, next) = b.split_at_mut((i + 1) * d);
                let x = &next[..d];
                let un = self.u_block(i + 1);
                let yi = &mut cur[i * d..];
                for (c, xc) in x.iter().enumerate() {
                    let col = &un[c * d..(c + 1) * d];
                    for (yr, ur) in yi.iter_mut().zip(col) {
                        *yr -= ur * xc;
                    }
                }
            }
            backward(self.l_block(i), d, &mut b[i * d..(i + 1) * d]);
        }
    }

    /// `log det H = 2 Σ log diag(L)`.
    pub fn log_det(&self) -> f64 {
        let d = self.d;
        (0..self.n)
            .map(|i| {
                let l = self.l_block(i);
                (0..d).map(|j| l[j * d + j].ln()).sum::<f64>()
            })
            .sum::<f64>()
            * 2.0
    }
}

/// `Σ aᵢ bᵢ`.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// In-place lower Cholesky of a column-major `d × d` block (reads the lower
/// triangle, zeroes the upper). False when a pivot is not positive.
pub fn cholesky_in_place(a: &mut [f64], d: usize) -> bool {
    for j in 0..d {
        let mut s = a[j * d + j];
        for k in 0..j {
            s -= a[k * d + j] * a[k * d + j];
        }
        if !(s > 0.0 && s.is_finite()) {
            return false;
        }
        let ljj = s.sqrt();
        a[j * d + j] = ljj;
        for i in j + 1..d {
            let mut s = a[j * d + i];
            for k in 0..j {
                s -= a[k * d + i] * a[k * d + j];
            }
            a[j * d + i] = s / ljj;
        }
        for i in 0..j {
            a[j * d + i] = 0.0;
        }
    }
    true
}

/// `x ← L⁻¹ x` for a column-major lower-triangular `L`.
pub fn forward(l: &[f64], d: usize, x: &mut [f64]) {
    for j in 0..d {
        let xj = x[j] / l[j * d + j];
        x[j] = xj;
        let col = &l[j * d..(j + 1) * d];
        for i in j + 1..d {
            x[i] -= col[i] * xj;
        }
    }
}

/// `x ← L⁻ᵀ x` for a column-major lower-triangular `L`.
pub fn backward(l: &[f64], d: usize, x: &mut [f64]) {
    for j in (0..d).rev() {
        let col = &l[j * d..(j + 1) * d];
        let mut s = x[j];
        for i in j + 1..d {
            s -= col[i] * x[i];
        }
        x[j] = s / col[j];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random SPD block-tridiagonal system `JᵀJ + I` from a random banded `J`.
    fn random_system(n: usize, d: usize, seed: u64) -> BlockSystem {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut s = BlockSystem::zeros(n, d);
        for i in 0..n {
            // a factor on samples (i−1, i) with a d × 2d Jacobian, plus a unary one
            let width = if i > 0 { 2 * d } else { d };
            let j = DMatrix::from_fn(d, width, |_, _| rng.random_range(-1.0..1.0));
            let h = j.transpose() * &j;
            let base = if i > 0 { (i - 1) * d } else { 0 };
            for c in 0..width {
                for r in 0..width {
                    let (gi, gj) = (base + r, base + c);
                    let (bi, bj) = (gi / d, gj / d);
                    if bi == bj {
                        s.diag[bi * d * d + (gj % d) * d + gi % d] += h[(r, c)];
                    } else if bi + 1 == bj {
                        s.upper[bj * d * d + (gj % d) * d + gi % d] += h[(r, c)];
                    }
                }
            }
            for k in 0..d {
                s.diag[i * d * d + k * d + k] += 1.0;
            }
            for k in 0..d {
                s.rhs[i * d + k] = rng.random_range(-1.0..1.0);
            }
        }
        s
    }

    #[test]
    fn solve_equals_dense_solve() {
        for (n, d) in [(1, 3), (2, 4), (7, 12), (5, 18)] {
            let s = random_system(n, d, 7 + n as u64);
            let dense = s.to_dense();
            let want = dense
                .clone()
                .cholesky()
                .unwrap()
                .solve(&DVector::from_column_slice(&s.rhs));
            let mut x = s.rhs.clone();
            let f = s.factor(0.0).unwrap();
            f.solve_in_place(&mut x);
            let err = (DVector::from_column_slice(&x) - &want).amax();
            assert!(err < 1e-10 * want.amax().max(1.0), "n {n} d {d}: {err}");
            let ld = dense
                .cholesky()
                .unwrap()
                .l()
                .diagonal()
                .map(|v| v.ln())
                .sum()
                * 2.0;
            assert!((f.log_det() - ld).abs() < 1e-9);
        }
    }

    #[test]
    fn damping_adds_scaled_diagonal() {
        let s = random_system(4, 5, 3);
        let lambda = 0.3;
        let mut dense = s.to_dense();
        for j in 0..dense.nrows() {
            dense[(j, j)] *= 1.0 + lambda;
        }
        let want = dense
            .cholesky()
            .unwrap()
            .solve(&DVector::from_column_slice(&s.rhs));
        let mut x = s.rhs.clone();
        s.factor(lambda).unwrap().solve_in_place(&mut x);
        assert!((DVector::from_column_slice(&x) - want).amax() < 1e-10);
    }

    #[test]
    fn indefinite_block_is_reported() {
        let mut s = random_system(3, 2, 1);
        // make block 2 indefinite
        s.diag[2 * 4] = -100.0;
        assert_eq!(s.factor(0.0).unwrap_err(), 2);
    }
}
