//! Block-tridiagonal normal equations and their O(N) Cholesky factor.
//!
//! With the variables ordered by sample (block size `d`: 12 + 6 with bias
//! variables + 3 per walking and per calibrated section; fixed-size kernels
//! for 12 to 36), the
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
//! `2 N d²`, exact (no fill outside the band). The factor keeps the
//! inverses `Lᵢ⁻¹` rather than `Lᵢ`: every later use (`Uᵢ`, both sweeps,
//! the marginals) is then a dense product, which vectorises, instead of a
//! triangular solve. Blocks are stored column-major in flat buffers.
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

/// `match` a block size `d` onto the fixed-size kernels: every size a
/// [`super::variables::Layout`] can have (12, + 6 with bias variables, + 3
/// per walking and per calibrated section, at most 3 of each), with the const `$D` bound to
/// `d` in `$fixed`; any other size runs `$slow`.
macro_rules! by_block_size {
    ($d:expr, $D:ident => $fixed:expr, _ => $slow:expr) => {
        match $d {
            12 => {
                const $D: usize = 12;
                $fixed
            }
            15 => {
                const $D: usize = 15;
                $fixed
            }
            18 => {
                const $D: usize = 18;
                $fixed
            }
            21 => {
                const $D: usize = 21;
                $fixed
            }
            24 => {
                const $D: usize = 24;
                $fixed
            }
            27 => {
                const $D: usize = 27;
                $fixed
            }
            30 => {
                const $D: usize = 30;
                $fixed
            }
            33 => {
                const $D: usize = 33;
                $fixed
            }
            36 => {
                const $D: usize = 36;
                $fixed
            }
            _ => $slow,
        }
    };
}
pub(crate) use by_block_size;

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
        let mut out = BlockCholesky::empty();
        self.factor_into(lambda, &mut out)?;
        Ok(out)
    }

    /// [`BlockSystem::factor`] into `out`, reusing its buffers.
    pub fn factor_into(&self, lambda: f64, out: &mut BlockCholesky) -> Result<(), usize> {
        let len = self.n * self.d * self.d;
        out.n = self.n;
        out.d = self.d;
        out.linv.resize(len, 0.0);
        out.u.resize(len, 0.0);
        by_block_size!(self.d, D => self.factor_fixed::<D>(lambda, out),
            _ => self.factor_slices(lambda, out))
    }

    /// The block recursion with fixed-size kernels (the layouts' sizes).
    fn factor_fixed<const D: usize>(
        &self,
        lambda: f64,
        out: &mut BlockCholesky,
    ) -> Result<(), usize> {
        let dd = D * D;
        for i in 0..self.n {
            let mut s = *fixed::block::<D>(&self.diag[i * dd..(i + 1) * dd]);
            if lambda > 0.0 {
                for (j, col) in s.iter_mut().enumerate() {
                    col[j] += lambda * col[j].clamp(1e-6, 1e32);
                }
            }
            let (done, rest) = out.linv.split_at_mut(i * dd);
            let prev = (i > 0).then(|| (&done[(i - 1) * dd..], &self.upper[i * dd..(i + 1) * dd]));
            let u = &mut out.u[i * dd..(i + 1) * dd];
            if !step_fixed::<D>(&mut s, prev, u, &mut rest[..dd]) {
                return Err(i);
            }
        }
        Ok(())
    }

    /// The block recursion on column-major slices (any block size).
    fn factor_slices(&self, lambda: f64, out: &mut BlockCholesky) -> Result<(), usize> {
        let (n, d) = (self.n, self.d);
        let dd = d * d;
        let mut s = vec![0.0; dd];
        for i in 0..n {
            s.copy_from_slice(&self.diag[i * dd..(i + 1) * dd]);
            if lambda > 0.0 {
                for j in 0..d {
                    s[j * d + j] += lambda * s[j * d + j].clamp(1e-6, 1e32);
                }
            }
            let (done, rest) = out.linv.split_at_mut(i * dd);
            let prev = (i > 0).then(|| (&done[(i - 1) * dd..], &self.upper[i * dd..(i + 1) * dd]));
            let u = &mut out.u[i * dd..(i + 1) * dd];
            if !step_slices(d, &mut s, prev, u, &mut rest[..dd]) {
                return Err(i);
            }
        }
        Ok(())
    }
}

/// One step of the factor recursion (module docs): from `s = Dᵢ` and, for
/// `i > 0`, `prev = (L_{i−1}⁻¹, Eᵢ)`, write `Uᵢ = L_{i−1}⁻¹ Eᵢ` into `u`
/// and `Lᵢ⁻¹` of `Sᵢ = Dᵢ − UᵢᵀUᵢ` into `linv` (`s` is overwritten). False
/// when a pivot of `Sᵢ` is not positive. The fixed-lag smoother
/// ([`super::fixed_lag`]) refactors only its window's changed tail with it.
pub(crate) fn factor_block(
    d: usize,
    s: &mut [f64],
    prev: Option<(&[f64], &[f64])>,
    u: &mut [f64],
    linv: &mut [f64],
) -> bool {
    by_block_size!(d, D => {
        let mut b = *fixed::block::<D>(s);
        step_fixed::<D>(&mut b, prev, u, linv)
    }, _ => step_slices(d, s, prev, u, linv))
}

fn step_fixed<const D: usize>(
    s: &mut [[f64; D]; D],
    prev: Option<(&[f64], &[f64])>,
    u_out: &mut [f64],
    linv_out: &mut [f64],
) -> bool {
    if let Some((lp, e)) = prev {
        // Uᵢ = L_{i−1}⁻¹ Eᵢ; Sᵢ = Dᵢ − Uᵢᵀ Uᵢ
        let lp = fixed::block::<D>(lp);
        let e = fixed::block::<D>(e);
        let u = fixed::block_mut::<D>(u_out);
        // Eᵢ is mostly zero columns (only the anchored disk's pose,
        // and biases, link consecutive samples): skip them
        let mut live = [false; D];
        for (l, col) in live.iter_mut().zip(e.iter()) {
            *l = col.iter().any(|v| *v != 0.0);
        }
        for ((uc, ec), l) in u.iter_mut().zip(e.iter()).zip(live.iter()) {
            *uc = if *l { fixed::mul_vec(lp, ec) } else { [0.0; D] };
        }
        fixed::sub_ata_lower_masked(s, u, &live);
    }
    if !fixed::cholesky(s) {
        return false;
    }
    fixed::invert_lower(s, fixed::block_mut::<D>(linv_out));
    true
}

fn step_slices(
    d: usize,
    s: &mut [f64],
    prev: Option<(&[f64], &[f64])>,
    ui: &mut [f64],
    li: &mut [f64],
) -> bool {
    if let Some((lp, e)) = prev {
        // Uᵢ = L_{i−1}⁻¹ Eᵢ, column by column
        for c in 0..d {
            for r in 0..d {
                ui[c * d + r] = (0..=r).map(|k| lp[k * d + r] * e[c * d + k]).sum();
            }
        }
        for c in 0..d {
            for r in c..d {
                s[c * d + r] -= dot(&ui[r * d..(r + 1) * d], &ui[c * d..(c + 1) * d]);
            }
        }
    }
    if !cholesky_in_place(s, d) {
        return false;
    }
    li.fill(0.0);
    for j in 0..d {
        li[j * d + j] = 1.0;
        forward(s, d, &mut li[j * d..(j + 1) * d]);
    }
    true
}

/// Forward sweep of one block: `v ← Lᵢ⁻¹ (v − Uᵢᵀ y_{i−1})`, with
/// `prev = (Uᵢ, y_{i−1})` for `i > 0` (module docs).
pub(crate) fn forward_block(d: usize, linv: &[f64], prev: Option<(&[f64], &[f64])>, v: &mut [f64]) {
    by_block_size!(d, D => {
        let v = <&mut [f64; D]>::try_from(&mut v[..D]).expect("block of D entries");
        if let Some((u, y)) = prev {
            let u = fixed::block::<D>(u);
            let y = <&[f64; D]>::try_from(&y[..D]).expect("block of D entries");
            for (vc, uc) in v.iter_mut().zip(u.iter()) {
                *vc -= fixed::dot(uc, y);
            }
        }
        *v = fixed::mul_vec(fixed::block::<D>(linv), v);
    }, _ => {
        if let Some((u, y)) = prev {
            for (c, vc) in v.iter_mut().enumerate().take(d) {
                *vc -= dot(&u[c * d..(c + 1) * d], &y[..d]);
            }
        }
        let x: Vec<f64> = (0..d).map(|r| (0..d).map(|k| linv[k * d + r] * v[k]).sum()).collect();
        v[..d].copy_from_slice(&x);
    })
}

/// Backward sweep of one block: `v ← Lᵢ⁻ᵀ (v − U_{i+1} x_{i+1})`, with
/// `next = (U_{i+1}, x_{i+1})` unless `i` is the last block (module docs).
pub(crate) fn backward_block(
    d: usize,
    linv: &[f64],
    next: Option<(&[f64], &[f64])>,
    v: &mut [f64],
) {
    by_block_size!(d, D => {
        let v = <&mut [f64; D]>::try_from(&mut v[..D]).expect("block of D entries");
        if let Some((u, x)) = next {
            let u = fixed::block::<D>(u);
            for (uc, xc) in u.iter().zip(x.iter()) {
                fixed::axpy(v, -xc, uc);
            }
        }
        let li = fixed::block::<D>(linv);
        let mut out = [0.0; D];
        for (o, lc) in out.iter_mut().zip(li.iter()) {
            *o = fixed::dot(lc, v);
        }
        *v = out;
    }, _ => {
        if let Some((u, x)) = next {
            for (c, xc) in x.iter().enumerate().take(d) {
                for (vr, ur) in v.iter_mut().zip(&u[c * d..(c + 1) * d]) {
                    *vr -= ur * xc;
                }
            }
        }
        let x: Vec<f64> = (0..d).map(|r| dot(&linv[r * d..(r + 1) * d], &v[..d])).collect();
        v[..d].copy_from_slice(&x);
    })
}

/// The factor `H = L Lᵀ` of a [`BlockSystem`] (module docs), holding the
/// inverse diagonal blocks `Lᵢ⁻¹`.
#[derive(Debug, Clone)]
pub struct BlockCholesky {
    /// Number of blocks.
    pub n: usize,
    /// Block size.
    pub d: usize,
    /// `Lᵢ⁻¹`, lower triangular (upper part zero), column-major.
    pub linv: Vec<f64>,
    /// `Uᵢ = L_{i−1}⁻¹ Eᵢ` (`U₀` unused).
    pub u: Vec<f64>,
}

impl BlockCholesky {
    /// An empty factor (for [`BlockSystem::factor_into`]).
    pub fn empty() -> Self {
        BlockCholesky {
            n: 0,
            d: 0,
            linv: Vec::new(),
            u: Vec::new(),
        }
    }

    /// `Lᵢ⁻¹`.
    pub fn linv_block(&self, i: usize) -> &[f64] {
        let dd = self.d * self.d;
        &self.linv[i * dd..(i + 1) * dd]
    }

    /// `Uᵢ`.
    pub fn u_block(&self, i: usize) -> &[f64] {
        let dd = self.d * self.d;
        &self.u[i * dd..(i + 1) * dd]
    }

    /// Solve `H x = b` in place (`b` has `N d` entries).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        by_block_size!(self.d, D => self.solve_fixed::<D>(b), _ => self.solve_slices(b))
    }

    fn solve_fixed<const D: usize>(&self, b: &mut [f64]) {
        let dd = D * D;
        let n = self.n;
        let (vecs, _) = b.as_chunks_mut::<D>();
        let mut prev = [0.0; D];
        for (i, v) in vecs.iter_mut().enumerate().take(n) {
            if i > 0 {
                let ui = fixed::block::<D>(&self.u[i * dd..(i + 1) * dd]);
                for (vc, uc) in v.iter_mut().zip(ui.iter()) {
                    *vc -= fixed::dot(uc, &prev);
                }
            }
            let li = fixed::block::<D>(&self.linv[i * dd..(i + 1) * dd]);
            prev = fixed::mul_vec(li, v);
            *v = prev;
        }
        let mut next = [0.0; D];
        for i in (0..n).rev() {
            let v = &mut vecs[i];
            if i + 1 < n {
                let un = fixed::block::<D>(&self.u[(i + 1) * dd..(i + 2) * dd]);
                for (uc, xc) in un.iter().zip(next.iter()) {
                    fixed::axpy(v, -xc, uc);
                }
            }
            let li = fixed::block::<D>(&self.linv[i * dd..(i + 1) * dd]);
            for (c, lc) in li.iter().enumerate() {
                next[c] = fixed::dot(lc, v);
            }
            *v = next;
        }
    }

    fn solve_slices(&self, b: &mut [f64]) {
        let d = self.d;
        let mut tmp = vec![0.0; d];
        let mul = |l: &[f64], x: &mut [f64], tmp: &mut [f64], transpose: bool| {
            for (r, t) in tmp.iter_mut().enumerate() {
                *t = if transpose {
                    dot(&l[r * d..(r + 1) * d], x)
                } else {
                    (0..d).map(|k| l[k * d + r] * x[k]).sum()
                };
            }
            x.copy_from_slice(tmp);
        };
        for i in 0..self.n {
            if i > 0 {
                let (prev, cur) = b.split_at_mut(i * d);
                let y = &prev[(i - 1) * d..];
                let ui = self.u_block(i);
                for (c, bc) in cur[..d].iter_mut().enumerate() {
                    *bc -= dot(&ui[c * d..(c + 1) * d], y);
                }
            }
            mul(
                self.linv_block(i),
                &mut b[i * d..(i + 1) * d],
                &mut tmp,
                false,
            );
        }
        for i in (0..self.n).rev() {
            if i + 1 < self.n {
                let (cur, next) = b.split_at_mut((i + 1) * d);
                let x = &next[..d];
                let un = self.u_block(i + 1);
                let yi = &mut cur[i * d..];
                for (c, xc) in x.iter().enumerate() {
                    for (yr, ur) in yi.iter_mut().zip(&un[c * d..(c + 1) * d]) {
                        *yr -= ur * xc;
                    }
                }
            }
            mul(
                self.linv_block(i),
                &mut b[i * d..(i + 1) * d],
                &mut tmp,
                true,
            );
        }
    }

    /// `log det H = −2 Σ log diag(L⁻¹)`.
    pub fn log_det(&self) -> f64 {
        let d = self.d;
        -2.0 * (0..self.n)
            .map(|i| {
                let l = self.linv_block(i);
                (0..d).map(|j| l[j * d + j].ln()).sum::<f64>()
            })
            .sum::<f64>()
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

/// Solve `S x = b` in place for a symmetric positive definite column-major
/// `d × d` block `s` (overwritten by its Cholesky factor); false when a
/// pivot is not positive.
pub fn solve_spd(s: &mut [f64], d: usize, x: &mut [f64]) -> bool {
    by_block_size!(d, D => {
        let l = fixed::block_mut::<D>(s);
        if !fixed::cholesky(l) {
            return false;
        }
        let x = <&mut [f64; D]>::try_from(&mut x[..D]).expect("block of D entries");
        // L y = b by columns, then Lᵀ x = y by rows (columns of L)
        for j in 0..D {
            let xj = x[j] / l[j][j];
            x[j] = xj;
            for i in j + 1..D {
                x[i] -= l[j][i] * xj;
            }
        }
        for j in (0..D).rev() {
            let mut v = x[j];
            for i in j + 1..D {
                v -= l[j][i] * x[i];
            }
            x[j] = v / l[j][j];
        }
        true
    }, _ => {
        if !cholesky_in_place(s, d) {
            return false;
        }
        forward(s, d, x);
        backward(s, d, x);
        true
    })
}

/// `H ← H − UᵀU` (all of `H`, kept symmetric) and `g ← g − Uᵀ y` for
/// column-major `d × d` blocks: the Schur complement of an eliminated
/// block (the fixed-lag marginalisation, [`super::fixed_lag`]).
pub(crate) fn schur_update(d: usize, h: &mut [f64], g: &mut [f64], u: &[f64], y: &[f64]) {
    by_block_size!(d, D => {
        let u = fixed::block::<D>(u);
        let h = fixed::block_mut::<D>(h);
        let y = <&[f64; D]>::try_from(&y[..D]).expect("block of D entries");
        // columns of U that are zero (E's) add nothing
        let mut live = [false; D];
        for (l, col) in live.iter_mut().zip(u.iter()) {
            *l = col.iter().any(|v| *v != 0.0);
        }
        for c in 0..D {
            for r in c..D {
                let mut v = 0.5 * (h[c][r] + h[r][c]);
                if live[r] && live[c] {
                    v -= fixed::dot(&u[r], &u[c]);
                }
                h[c][r] = v;
                h[r][c] = v;
            }
            if live[c] {
                g[c] -= fixed::dot(&u[c], y);
            }
        }
    }, _ => {
        for c in 0..d {
            for r in c..d {
                let v = 0.5 * (h[c * d + r] + h[r * d + c])
                    - dot(&u[r * d..(r + 1) * d], &u[c * d..(c + 1) * d]);
                h[c * d + r] = v;
                h[r * d + c] = v;
            }
            g[c] -= dot(&u[c * d..(c + 1) * d], &y[..d]);
        }
    })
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

/// Kernels on `D × D` column-major blocks held as `[[f64; D]; D]`
/// (`a[column][row]`): constant sizes let the compiler unroll and
/// vectorise the contiguous column operations.
pub(crate) mod fixed {
    /// A `D × D` block viewed as its columns (`s.len()` must be ≥ `D²`).
    pub fn block<const D: usize>(s: &[f64]) -> &[[f64; D]; D] {
        let (cols, _) = s.as_chunks::<D>();
        <&[[f64; D]; D]>::try_from(&cols[..D]).expect("block of D² entries")
    }

    /// Mutable [`block`].
    pub fn block_mut<const D: usize>(s: &mut [f64]) -> &mut [[f64; D]; D] {
        let (cols, _) = s.as_chunks_mut::<D>();
        <&mut [[f64; D]; D]>::try_from(&mut cols[..D]).expect("block of D² entries")
    }

    /// `Σ aᵢ bᵢ`, with four partial sums (a single running sum is a
    /// serial dependency chain the compiler may not reorder).
    #[inline(always)]
    pub fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
        let mut s = [0.0; 4];
        for i in 0..D {
            s[i % 4] += a[i] * b[i];
        }
        (s[0] + s[1]) + (s[2] + s[3])
    }

    /// `y ← y + α x`.
    #[inline(always)]
    pub fn axpy<const D: usize>(y: &mut [f64; D], alpha: f64, x: &[f64; D]) {
        for i in 0..D {
            y[i] += alpha * x[i];
        }
    }

    /// `A x`.
    #[inline(always)]
    pub fn mul_vec<const D: usize>(a: &[[f64; D]; D], x: &[f64; D]) -> [f64; D] {
        let mut y = [0.0; D];
        for (ac, xc) in a.iter().zip(x.iter()) {
            axpy(&mut y, *xc, ac);
        }
        y
    }

    /// In-place lower Cholesky (reads the lower triangle, zeroes the upper);
    /// false when a pivot is not positive.
    pub fn cholesky<const D: usize>(a: &mut [[f64; D]; D]) -> bool {
        for j in 0..D {
            let (left, right) = a.split_at_mut(j);
            let cj = &mut right[0];
            for ck in left.iter() {
                let ljk = ck[j];
                for i in j..D {
                    cj[i] -= ck[i] * ljk;
                }
            }
            let p = cj[j];
            if !(p > 0.0 && p.is_finite()) {
                return false;
            }
            let l = p.sqrt();
            let inv = 1.0 / l;
            cj[j] = l;
            for v in cj[j + 1..].iter_mut() {
                *v *= inv;
            }
            for v in cj[..j].iter_mut() {
                *v = 0.0;
            }
        }
        true
    }

    /// `out = L⁻¹` for a lower-triangular `L`: column `j` solves
    /// `L x = eⱼ` by column-oriented forward substitution (axpy updates).
    pub fn invert_lower<const D: usize>(l: &[[f64; D]; D], out: &mut [[f64; D]; D]) {
        let mut inv_diag = [0.0; D];
        for (j, v) in inv_diag.iter_mut().enumerate() {
            *v = 1.0 / l[j][j];
        }
        for (j, x) in out.iter_mut().enumerate() {
            *x = [0.0; D];
            x[j] = 1.0;
            for m in j..D {
                let xm = x[m] * inv_diag[m];
                x[m] = xm;
                let col = &l[m];
                for k in m + 1..D {
                    x[k] -= col[k] * xm;
                }
            }
        }
    }

    /// Lower triangle of `S ← S − UᵀU` for `U` whose columns outside
    /// `live` are zero.
    pub fn sub_ata_lower_masked<const D: usize>(
        s: &mut [[f64; D]; D],
        u: &[[f64; D]; D],
        live: &[bool; D],
    ) {
        for c in 0..D {
            if !live[c] {
                continue;
            }
            for r in c..D {
                if live[r] {
                    s[c][r] -= dot(&u[r], &u[c]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
