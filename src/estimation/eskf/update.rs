//! The generic measurement update (Schmidt–Kalman) and its kernels.
//!
//! Covariance updates are `P ← P − U S⁻¹ Uᵀ = P − W Wᵀ` (`U = P Hᵀ`, `H`
//! kept as column blocks, `W = U L⁻ᵀ`), so `P` stays exactly symmetric.
//! With `calibration_consider` (default) the calibration states are
//! *consider* states (Schmidt–Kalman): their rows of `K` are zero, so
//! they are never updated but their uncertainty and correlations are
//! carried (the Joseph form with that gain leaves their block of `P` as it
//! was).
//!
//! # Performance
//!
//! An update allocates nothing (buffers in [`Scratch`]). Every measurement
//! is a rotation (3-dimensional), so `H` is a list of 3 × 3 column blocks
//! and `S`, its Cholesky factor `L` and `L⁻¹` are fixed-size. `U = P Hᵀ` is
//! one pass over each of `P`'s columns that `H` touches (an identity block
//! adds its columns), and `P −= W Wᵀ` runs only over the runs of rows
//! where `W` is nonzero (`W Wᵀ` is zero elsewhere: after a prediction
//! without a gyro, `X` is uncorrelated with the anchored disk's states, so
//! that disk's AHRS update touches 12 of the 18 rows and columns), two
//! columns per pass so that `W`'s rows are loaded once per pair.

use std::ops::Range;

use nalgebra::Matrix3;

use super::{Eskf, Measurement, Scratch};

impl Eskf<'_> {
    /// A generic update: innovation, `H` as column blocks, noise.
    ///
    /// `U = P Hᵀ`, `S = H U + R`, `K = U S⁻¹` with the consider rows set to
    /// zero (Schmidt); the Joseph form with that gain reduces to
    /// `P ← P − U S⁻¹ Uᵀ = P − W Wᵀ` (`W = U L⁻ᵀ`, `S = L Lᵀ`) everywhere
    /// but the consider block, which keeps its value. The products run
    /// over `H`'s blocks and the columns of `P` (slices, 3 × 3 fixed-size
    /// algebra for `S`), with no allocation.
    pub fn update(&mut self, m: &Measurement) -> bool {
        let n = self.layout.n;
        let Scratch { w, dx, live, .. } = &mut self.scratch;
        w.clear();
        w.resize(3 * n, 0.0);
        // U[:, j] = Σ_c P[:, c] H[j, c] (P symmetric, column-major), one
        // pass per column of P (an identity block adds its columns)
        let p = self.p.as_slice();
        let (u0, rest) = w.split_at_mut(n);
        let (u1, u2) = rest.split_at_mut(n);
        for (c, b) in &m.h {
            let identity = *b == Matrix3::identity();
            for l in 0..3 {
                let pc = &p[(c + l) * n..(c + l + 1) * n];
                if identity {
                    Self::add(
                        match l {
                            0 => &mut *u0,
                            1 => &mut *u1,
                            _ => &mut *u2,
                        },
                        pc,
                    );
                } else {
                    Self::axpy3(u0, u1, u2, [b[(0, l)], b[(1, l)], b[(2, l)]], pc);
                }
            }
        }
        // S = H U + R
        let mut s = m.r;
        for (c, b) in &m.h {
            let uc = Matrix3::from_fn(|i, j| w[j * n + c + i]);
            if *b == Matrix3::identity() {
                s += uc;
            } else {
                s += b * uc;
            }
        }
        let s = (s + s.transpose()) * 0.5;
        let Some(chol) = s.cholesky() else {
            return false;
        };
        // S = L Lᵀ, W = U L⁻ᵀ: U S⁻¹ Uᵀ = W Wᵀ and K ν = W L⁻¹ ν
        let Some(li) = chol.l().try_inverse() else {
            return false;
        };
        let z = li * m.nu;
        let (w0, rest) = w.split_at_mut(n);
        let (w0, (w1, w2)) = (w0, rest.split_at_mut(n));
        let (w1, w2) = (&mut w1[..n], &mut w2[..n]);
        dx.clear();
        dx.resize(n, 0.0);
        let dx = &mut dx[..n];
        for i in 0..n {
            // L⁻¹ is lower triangular
            let (a, b, c) = (w0[i], w1[i], w2[i]);
            w0[i] = a * li[(0, 0)];
            w1[i] = a * li[(1, 0)] + b * li[(1, 1)];
            w2[i] = a * li[(2, 0)] + b * li[(2, 1)] + c * li[(2, 2)];
            dx[i] = w0[i] * z[0] + w1[i] * z[1] + w2[i] * z[2];
        }
        // P −= W Wᵀ (the consider block, Schmidt, keeps its value)
        let consider = match (self.layout.calib, self.consider) {
            (Some(c), true) => c..c + 3 * self.calib.len(),
            _ => n..n,
        };
        Self::live_rows(w0, w1, w2, &consider, live);
        Self::downdate(self.p.as_mut_slice(), n, [w0, w1, w2], live);
        for x in &mut dx[consider.start.min(n)..consider.end.min(n)] {
            *x = 0.0;
        }
        let dx = std::mem::take(&mut self.scratch.dx);
        self.inject_slice(&dx);
        self.scratch.dx = dx;
        true
    }

    /// Build a measurement in the reused buffer (`build` returns false when
    /// there is none) and update with it.
    pub(super) fn update_with(
        &mut self,
        build: impl FnOnce(&mut Self, &mut Measurement) -> bool,
    ) -> bool {
        let mut m = std::mem::replace(&mut self.scratch.meas, Measurement::empty());
        let ok = build(self, &mut m) && self.update(&m);
        self.scratch.meas = m;
        ok
    }
}

/// The update's kernels.
impl Eskf<'_> {
    // Associated functions of `Eskf`, not free functions, for the code
    // they compile to: rustc puts a method in the codegen unit of its self
    // type's module (`eskf`, with every method of the filter) but a free
    // function in its own module's, where the kernels would sit apart from
    // their callers and lose their inlining into them (1–3% more
    // instructions per ESKF step, measured with examples/ekf_probe.rs).

    /// The runs of rows `i` where `W`'s row is nonzero (`W Wᵀ` is zero on
    /// every other row and column; after a prediction without a gyro, the
    /// rows of `X` are uncorrelated with the anchored disk's AHRS states, for
    /// example), split at the bounds of `consider` and marked when inside it.
    pub(super) fn live_rows(
        w0: &[f64],
        w1: &[f64],
        w2: &[f64],
        consider: &Range<usize>,
        live: &mut Vec<(Range<usize>, bool)>,
    ) {
        live.clear();
        // a run of rows, split at the bounds of `consider`
        let mut push = |r: Range<usize>| {
            let cuts = [consider.start, consider.end];
            let mut s = r.start;
            for c in cuts {
                if s < c && c < r.end {
                    live.push((s..c, consider.contains(&s)));
                    s = c;
                }
            }
            live.push((s..r.end, consider.contains(&s)));
        };
        let mut start = None;
        for (i, ((a, b), c)) in w0.iter().zip(w1).zip(w2).enumerate() {
            let on = (*a != 0.0) | (*b != 0.0) | (*c != 0.0);
            match (on, start) {
                (true, None) => start = Some(i),
                (false, Some(s)) => {
                    push(s..i);
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            push(s..w0.len());
        }
    }

    /// `P −= W Wᵀ` over the live rows and columns ([`Self::live_rows`]), but not on
    /// the consider × consider block. Entries `(i, j)` and `(j, i)` are the
    /// same three products summed in the same order, so `P` stays exactly
    /// symmetric.
    fn downdate(ps: &mut [f64], n: usize, w: [&[f64]; 3], live: &[(Range<usize>, bool)]) {
        for (cols, cc) in live {
            for (rows, rc) in live {
                if !(*cc && *rc) {
                    Self::downdate_block(ps, n, w, cols.clone(), rows.clone());
                }
            }
        }
    }

    /// `P[rows, cols] −= W[rows] W[cols]ᵀ`, two columns per pass
    /// ([`Self::sub3x2`]: `W`'s rows loaded once per pair).
    fn downdate_block(
        ps: &mut [f64],
        n: usize,
        w: [&[f64]; 3],
        cols: Range<usize>,
        rows: Range<usize>,
    ) {
        let r = rows.clone();
        let (w0, w1, w2) = (&w[0][r.clone()], &w[1][r.clone()], &w[2][r]);
        let a = |j: usize| [w[0][j], w[1][j], w[2][j]];
        let block = &mut ps[cols.start * n..cols.end * n];
        let mut pairs = block.chunks_exact_mut(2 * n);
        let mut j = cols.start;
        for pair in &mut pairs {
            let (y, z) = pair.split_at_mut(n);
            Self::sub3x2(
                &mut y[rows.clone()],
                &mut z[rows.clone()],
                w0,
                w1,
                w2,
                a(j),
                a(j + 1),
            );
            j += 2;
        }
        let rest = pairs.into_remainder();
        if !rest.is_empty() {
            Self::sub3(&mut rest[rows], w0, w1, w2, a(j));
        }
    }

    /// `u_j += f_j x` for the three columns `u_j` of `U`, in one pass over `x`.
    // not inlined: its slices keep their no-alias guarantee (no runtime
    // overlap checks before the vector loop)
    #[inline(never)]
    fn axpy3(u0: &mut [f64], u1: &mut [f64], u2: &mut [f64], f: [f64; 3], x: &[f64]) {
        let it = u0.iter_mut().zip(u1.iter_mut()).zip(u2.iter_mut());
        for (((a, b), c), x) in it.zip(x) {
            *a += f[0] * x;
            *b += f[1] * x;
            *c += f[2] * x;
        }
    }

    /// `y −= W a`, `z −= W b` for the columns `w_r` of `W` (`W` read once).
    /// Each entry is `y_i − (w0_i a₀ + w1_i a₁ + w2_i a₂)`, as in [`Self::sub3`].
    // not inlined: its slices keep their no-alias guarantee (no runtime
    // overlap checks before the vector loop)
    #[inline(never)]
    fn sub3x2(
        y: &mut [f64],
        z: &mut [f64],
        w0: &[f64],
        w1: &[f64],
        w2: &[f64],
        a: [f64; 3],
        b: [f64; 3],
    ) {
        let it = y.iter_mut().zip(z.iter_mut()).zip(w0).zip(w1).zip(w2);
        for ((((y, z), c0), c1), c2) in it {
            *y -= c0 * a[0] + c1 * a[1] + c2 * a[2];
            *z -= c0 * b[0] + c1 * b[1] + c2 * b[2];
        }
    }

    /// `y −= b0 a₀ + b1 a₁ + b2 a₂` on the first `y.len()` entries.
    // not inlined: its slices keep their no-alias guarantee (no runtime
    // overlap checks before the vector loop)
    #[inline(never)]
    fn sub3(y: &mut [f64], b0: &[f64], b1: &[f64], b2: &[f64], a: [f64; 3]) {
        for (((y, c0), c1), c2) in y.iter_mut().zip(b0).zip(b1).zip(b2) {
            *y -= c0 * a[0] + c1 * a[1] + c2 * a[2];
        }
    }

    /// `y += x`.
    // not inlined: its slices keep their no-alias guarantee
    #[inline(never)]
    fn add(y: &mut [f64], x: &[f64]) {
        y.iter_mut().zip(x).for_each(|(y, x)| *y += x);
    }
}
