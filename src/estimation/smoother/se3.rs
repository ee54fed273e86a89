//! SE(3) exponential, logarithm, adjoint and right Jacobian in GTSAM's
//! `Pose3` convention, used by the pose residuals of [`super::factors`].
//!
//! Tangent vectors are **rotation first**, `ξ = [φ; ρ]` (as everywhere in
//! `kresling`, see [`crate::geometry::lie`]). With `J_l(φ) = J_r(−φ)` the left Jacobian
//! of SO(3):
//!
//! * `Exp(ξ) = (Exp φ, J_l(φ) ρ)`; `Log(R, p) = [φ; J_l(φ)⁻¹ p]`, `φ = Log R`
//!   (GTSAM `Pose3::Expmap` / `Pose3::Logmap`; Barfoot, *State Estimation for
//!   Robotics*, 2017, eq. 7.85 and 7.95 with the blocks reordered);
//! * `Ad_T = [[R, 0], [[p]× R, R]]` (GTSAM `Pose3::AdjointMap`), so that
//!   `T Exp(ξ) T⁻¹ = Exp(Ad_T ξ)`;
//! * right Jacobian `Log(Exp(ξ)⁻¹ Exp(ξ + δ)) ≈ J_r(ξ) δ`,
//!   `J_r(ξ) = [[J_r(φ), 0], [Q_r, J_r(φ)]]` with `Q_r(φ, ρ) = Q(−φ, −ρ)` and
//!   Barfoot's eq. 7.86 (with `P = [φ]×`, `R = [ρ]×`, `θ = |φ|`), the same
//!   as GTSAM's `Pose3::ComputeQforExpmapDerivative`:
//!
//! ```text
//! Q(φ, ρ) = ½ R + c₁ (P R + R P + P R P) + c₂ (P² R + R P² − 3 P R P) + c₃ (P R P² + P² R P)
//! c₁ = (θ − sin θ)/θ³,  c₂ = (θ² + 2 cos θ − 2)/(2θ⁴),  c₃ = (2θ − 3 sin θ + θ cos θ)/(2θ⁵)
//! ```
//!
//! The coefficients are evaluated by their Taylor series below θ = 1 rad, so
//! the Jacobian is smooth through ξ → 0 (the usual case: residuals are small).

use nalgebra::{Isometry3, Matrix3, Matrix6, Translation3, Vector3, Vector6};

use crate::geometry::lie::{exp_so3, hat, jr_inv_so3, jr_so3, log_so3};

/// Rotation part `φ` of a tangent vector.
#[inline]
pub fn rot(xi: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(xi[0], xi[1], xi[2])
}

/// Translation part `ρ` of a tangent vector.
#[inline]
pub fn trans(xi: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(xi[3], xi[4], xi[5])
}

/// `[φ; ρ]`.
#[inline]
pub fn join(phi: &Vector3<f64>, rho: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(phi.x, phi.y, phi.z, rho.x, rho.y, rho.z)
}

/// `Exp(ξ) = (Exp φ, J_l(φ) ρ)`.
pub fn exp(xi: &Vector6<f64>) -> Isometry3<f64> {
    let phi = rot(xi);
    let t = jr_so3(&(-phi)) * trans(xi);
    Isometry3::from_parts(Translation3::from(t), exp_so3(&phi))
}

/// `Log(R, p) = [φ; J_l(φ)⁻¹ p]` with `φ = Log R`, `|φ| ≤ π`.
pub fn log(t: &Isometry3<f64>) -> Vector6<f64> {
    let phi = log_so3(&t.rotation);
    let rho = jr_inv_so3(&(-phi)) * t.translation.vector;
    join(&phi, &rho)
}

/// `Ad_T = [[R, 0], [[p]× R, R]]` (rotation first).
pub fn adjoint(t: &Isometry3<f64>) -> Matrix6<f64> {
    let r = t.rotation.to_rotation_matrix().into_inner();
    let mut a = Matrix6::zeros();
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    a.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    a.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(hat(&t.translation.vector) * r));
    a
}

/// `Σ (−t)ⁿ cₙ` by Horner's rule.
fn horner(t: f64, co: &[f64]) -> f64 {
    co.iter().rev().fold(0.0, |acc, c| c - t * acc)
}

/// `1/(2n+k)!` for `n = 0..12`, times `(n + 1)` when `weighted`.
const fn coeffs(k: u32, weighted: bool) -> [f64; 12] {
    let mut out = [0.0; 12];
    let mut f = 1.0;
    let mut i = 1;
    while i <= k {
        f *= i as f64;
        i += 1;
    }
    let mut n = 0;
    while n < 12 {
        out[n] = if weighted {
            (n as f64 + 1.0) / f
        } else {
            1.0 / f
        };
        let m = 2 * n as u32 + k;
        f *= ((m + 1) * (m + 2)) as f64;
        n += 1;
    }
    out
}

const C1: [f64; 12] = coeffs(3, false);
const C2: [f64; 12] = coeffs(4, false);
const C3: [f64; 12] = coeffs(5, true);

/// `(c₁, c₂, c₃)` of [`q_left`] at `t = θ²`.
fn q_coeffs(t: f64) -> (f64, f64, f64) {
    if t < 1.0 {
        (horner(t, &C1), horner(t, &C2), horner(t, &C3))
    } else {
        let th = t.sqrt();
        let (s, c) = th.sin_cos();
        (
            (th - s) / (th * t),
            (t + 2.0 * c - 2.0) / (2.0 * t * t),
            (2.0 * th - 3.0 * s + th * c) / (2.0 * t * t * th),
        )
    }
}

/// Barfoot's `Q(φ, ρ)` (module docs), the off-diagonal block of the left
/// Jacobian of SE(3).
pub fn q_left(phi: &Vector3<f64>, rho: &Vector3<f64>) -> Matrix3<f64> {
    let (c1, c2, c3) = q_coeffs(phi.norm_squared());
    let p = hat(phi);
    let r = hat(rho);
    let pr = p * r;
    let rp = r * p;
    let prp = pr * p;
    let pp = p * p;
    0.5 * r + c1 * (pr + rp + prp) + c2 * (pp * r + rp * p - 3.0 * prp) + c3 * (prp * p + pp * rp)
}

/// Inverse right Jacobian of SE(3):
/// `J_r⁻¹(ξ) = [[J_r⁻¹(φ), 0], [−J_r⁻¹(φ) Q_r J_r⁻¹(φ), J_r⁻¹(φ)]]`,
/// so that `Log(Exp(ξ) Exp(δ)) ≈ ξ + J_r⁻¹(ξ) δ`.
pub fn jr_inv(xi: &Vector6<f64>) -> Matrix6<f64> {
    let phi = rot(xi);
    let ji = jr_inv_so3(&phi);
    let q = q_left(&(-phi), &(-trans(xi)));
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&ji);
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&ji);
    j.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-ji * q * ji));
    j
}

#[cfg(test)]
mod tests;
