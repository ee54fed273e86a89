//! The prediction: the transition of `X` to the commanded lengths and
//! `P ← Φ P Φᵀ + Q`.
//!
//! `X` keeps no memory of the model's white actuator noise. Without a
//! gyro `X ← g(u_k + w; θ)` (so `δX = J δw + J_θ δθ + J n`); with the
//! free IMU's gyro the rotation integrates it, `R ← R Exp(M_R(ω̃ − β) dt)`,
//! and the position is the model's ([`Eskf::transition`]). `A` is fixed
//! (anchored), the biases and the walk are random walks, `θ` is constant.
//! `X` also carries a white model error (`model_sigma`: what the
//! linearized PCC model cannot represent).
//!
//! `Φ` is the identity but for `δX`'s rows, so the prediction transforms
//! only those rows (and, by symmetry, columns) and `P` stays exactly
//! symmetric ([`Eskf::transform_rows`], which the rebase uses too). It runs
//! over `Φ`'s nonzero columns only (none without a gyro, walk or
//! calibration states: `X`'s rows are then reset to `Q`), allocating
//! nothing (the buffers of [`Scratch`]).

use nalgebra::{DMatrix, Isometry3, SMatrix, SVector, Vector3};

use super::{Eskf, Scratch};
use crate::estimation::model::{TangentJac, gram};
use crate::geometry::lie;
use crate::kinematics::Tendons;
use crate::sensors::imu::BIAS_TIME;

impl Eskf<'_> {
    /// Move the nominal `X` to the lengths `u` and return the rows of `Φ`
    /// for `δX` (6 × n; every other row of `Φ` is the identity's) and the
    /// tendon Jacobian of `X`'s model part (6 × 3N, rows `[φ; ρ]` of `δX`).
    ///
    /// `X` keeps no memory of the model's white actuator noise (carrying
    /// it from sample to sample, as `X ← X·g(u_{k−1})⁻¹g(u_k)` would, makes
    /// the filter read the noise's increments `n_k − n_{k−1}` as
    /// independent and grows spurious confidence in the walk):
    ///
    /// * without a gyro, `X ← g(u_k + w; θ)`, `δX = J δw + J_θ δθ + J n`;
    /// * with the free IMU's gyro `ω̃`, the rotation integrates it,
    ///   `R ← R Exp(M_R(ω̃ − β) dt)` (`δφ ← Exp(−ω dt) δφ − J_r(ω dt) M_R dt δβ`),
    ///   and the position is the model's, `p ← p(g(u_k + w; θ))`
    ///   (`δρ = R̂ᵀR_g (J_ρ δw + J_θρ δθ + J_ρ n)`).
    pub fn transition(
        &mut self,
        u: &[Tendons],
        gyro: Option<Vector3<f64>>,
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        self.transition_into(u, gyro);
        let jq = &self.scratch.jq;
        (
            self.scratch.phi.clone(),
            DMatrix::from_iterator(6, jq.ncols(), jq.iter().copied()),
        )
    }

    /// [`Self::transition`] into `scratch.phi` and `scratch.jq`.
    fn transition_into(&mut self, u: &[Tendons], gyro: Option<Vector3<f64>>) {
        let dt = self.asm.dt;
        let with_p = self.layout.calib.is_some();
        let g = self.model(u, with_p);
        let fd = self.free_disk();
        let Scratch { phi, jq, jpq, .. } = &mut self.scratch;
        jq.copy_from(&self.jt);
        if with_p {
            jpq.copy_from(&self.jp);
        }
        phi.as_mut_slice().fill(0.0);
        let gyro = match (self.layout.gyro, gyro, &self.imu) {
            (Some(b), Some(w), Some(s)) => Some((b, w, s.mount(fd).rotation)),
            _ => None,
        };
        self.last_gyro = gyro.is_some();
        match gyro {
            None => self.x = g,
            Some((b, w, m)) => {
                let mr = m.to_rotation_matrix().into_inner();
                let omega = mr * (w - self.gyro_bias[fd]) * dt;
                let e = lie::exp_so3(&omega);
                let rot = self.x.rotation * e;
                let et = e.inverse().to_rotation_matrix().into_inner();
                phi.fixed_view_mut::<3, 3>(0, 6).copy_from(&et);
                let d = -lie::jr_so3(&omega) * mr * dt;
                phi.fixed_view_mut::<3, 3>(0, b + 3 * fd).copy_from(&d);
                // the model's position, seen from the gyro's rotation
                let c = (rot.inverse() * g.rotation)
                    .to_rotation_matrix()
                    .into_inner();
                let fix = |j: &mut TangentJac| {
                    for mut col in j.column_iter_mut() {
                        let pos = c * col.fixed_rows::<3>(3);
                        col.fixed_rows_mut::<3>(3).copy_from(&pos);
                        col.fixed_rows_mut::<3>(0).fill(0.0);
                    }
                };
                fix(jq);
                if with_p {
                    fix(jpq);
                }
                self.x = Isometry3::from_parts(g.translation, rot);
            }
        }
        if let Some(w) = self.layout.walk {
            phi.view_mut((0, w), (6, jq.ncols())).copy_from(jq);
        }
        if let Some(c) = self.layout.calib {
            phi.view_mut((0, c), (6, jpq.ncols())).copy_from(jpq);
        }
    }

    /// Propagate to the commanded lengths `u`; `gyro`: the free IMU's gyro
    /// reading at this sample (used when the gyro blocks exist).
    /// `P ← Φ P Φᵀ + Q`, `Q`: the white actuator noise `J σ_n² Jᵀ` and the
    /// white model error (`model_sigma`) on `X`
    /// (plus the walk `J σ_w² dt Jᵀ` when it is not a state), the walk's
    /// step `ν` jointly on `w` and `X` (`δw += ν`, `δX += J ν`), the gyro's
    /// angle random walk, and the biases' random walks.
    pub fn predict(&mut self, u: &[Tendons], gyro: Option<Vector3<f64>>) {
        let dt = self.asm.dt;
        self.transition_into(u, gyro);
        let used_gyro = self.last_gyro;
        // P ← Φ P Φᵀ, Φ = I but for the rows of X
        let Scratch { phi, rt, jq, .. } = &mut self.scratch;
        Self::transform_rows(&mut self.p, 6, phi, rt);
        let q = if self.layout.walk.is_some() {
            self.asm.noise.powi(2)
        } else {
            self.asm.noise.powi(2) + self.asm.walk.powi(2) * dt
        };
        let jj = gram(jq);
        let mut qx = jj * q;
        qx = (qx + qx.transpose()) * 0.5;
        if let (true, Some(s)) = (used_gyro, &self.imu) {
            let a = s.model.gyro.noise_density.powi(2) * dt;
            for i in 0..3 {
                qx[(i, i)] += a;
            }
        }
        for i in 0..6 {
            qx[(i, i)] += self.model_var[i / 3];
        }
        if let Some(w) = self.layout.walk {
            let a = self.asm.walk.powi(2) * dt;
            let xx = jj * a;
            qx += (xx + xx.transpose()) * 0.5;
            // δw += ν, δX += J ν: the cross term J σ_w² dt, both ways
            for (c, col) in jq.column_iter().enumerate() {
                for (i, x) in col.iter().enumerate() {
                    let v = x * a;
                    self.p[(6 + i, w + c)] += v;
                    self.p[(w + c, 6 + i)] += v;
                }
                self.p[(w + c, w + c)] += a;
            }
        }
        let mut px = self.p.fixed_view_mut::<6, 6>(6, 6);
        px += qx;
        if let (Some(b), Some(s)) = (self.layout.ahrs, &self.imu) {
            for d in 0..2 {
                for i in 0..3 {
                    self.p[(b + 3 * d + i, b + 3 * d + i)] += s.model.ahrs.drift[i].powi(2) * dt;
                }
            }
        }
        if let (Some(b), Some(s)) = (self.layout.gyro, &self.imu) {
            let a = s.model.gyro.bias_instability.powi(2) / BIAS_TIME * dt;
            for i in 0..6 {
                self.p[(b + i, b + i)] += a;
            }
        }
    }
}

/// The prediction's kernel (the rebase's too).
impl Eskf<'_> {
    // Associated functions of `Eskf`, not free functions, for the code
    // they compile to: rustc puts a method in the codegen unit of its self
    // type's module (`eskf`, with every method of the filter) but a free
    // function in its own module's, where the kernel would sit apart from
    // its callers and lose its inlining into them (more instructions per
    // ESKF step, measured with examples/ekf_probe.rs).

    /// `P ← Φ P Φᵀ` for `Φ` the identity but for `K` rows from `o`, given as
    /// `phi` (K × n): `R = Φ_o P` replaces those rows and (by symmetry)
    /// columns, and the `K × K` block becomes `R Φ_oᵀ`, symmetrized. `P` stays
    /// exactly symmetric. `rt` is scratch (`rt[j] = R[:, j]`).
    ///
    /// `Φ_o` is sparse (the model's column blocks; all zero when `X` is the
    /// model's, without a gyro): `R[:, j] = Σ_c Φ_o[:, c] P[j, c]` and
    /// `R Φ_oᵀ = Σ_c R[:, c] Φ_o[:, c]ᵀ` run over its nonzero columns only
    /// (`P[c, j] = P[j, c]`, `P` symmetric), as fixed-size K-vectors.
    pub(super) fn transform_rows<const K: usize>(
        p: &mut DMatrix<f64>,
        o: usize,
        phi: &DMatrix<f64>,
        rt: &mut Vec<SVector<f64, K>>,
    ) {
        let n = p.ncols();
        assert_eq!(phi.nrows(), K, "transform_rows: Φ_o has K rows");
        let nonzero = || {
            phi.as_slice()
                .chunks_exact(K)
                .enumerate()
                .filter(|(_, f)| f.iter().any(|&x| x != 0.0))
                .map(|(c, f)| (c, SVector::<f64, K>::from_column_slice(f)))
        };
        let ps = p.as_mut_slice();
        if nonzero().next().is_none() {
            // Φ_o = 0 (X is the model's): the rows and columns are zero
            ps[o * n..(o + K) * n].fill(0.0);
            for col in ps.chunks_exact_mut(n) {
                col[o..o + K].fill(0.0);
            }
            return;
        }
        rt.clear();
        rt.resize(n, SVector::zeros());
        for (c, f) in nonzero() {
            for (r, x) in rt.iter_mut().zip(&ps[c * n..(c + 1) * n]) {
                *r += f * *x;
            }
        }
        let mut blk = SMatrix::<f64, K, K>::zeros();
        for (c, f) in nonzero() {
            blk += rt[c] * f.transpose();
        }
        // the rows o.. (K contiguous entries of each column), then the columns
        for (col, r) in ps.chunks_exact_mut(n).zip(rt.iter()) {
            col[o..o + K].copy_from_slice(r.as_slice());
        }
        for i in 0..K {
            for (x, r) in ps[(o + i) * n..(o + i + 1) * n].iter_mut().zip(rt.iter()) {
                *x = r[i];
            }
        }
        for j in 0..K {
            for i in 0..K {
                ps[(o + j) * n + o + i] = 0.5 * (blk[(i, j)] + blk[(j, i)]);
            }
        }
    }
}
