//! One constant-curvature section: tendon lengths ↔ arc parameters ↔ pose.
//!
//! Convention (fixed for the whole crate, see the README):
//! tendon i sits at angle σᵢ = 0°, −120°, +120° (i = 1, 2, 3) about the
//! section's z axis, at the tendon radius r. For lengths l₁, l₂, l₃:
//!
//! * arc length `s = (l₁ + l₂ + l₃)/3`
//! * bend angle `θ = 2√g / (3r)`, `g = l₁² + l₂² + l₃² − l₁l₂ − l₁l₃ − l₂l₃`
//! * bending-plane angle `φ = atan2(3(l₂ − l₃), √3(l₂ + l₃ − 2l₁))`
//! * curvature `κ = θ / s`
//! * inverse `lᵢ = s − rθ cos(σᵢ − φ)`
//! * rotation `Rz(φ) Ry(θ) Rz(−φ)`, end position
//!   `((1 − cos θ)/κ · cos φ, (1 − cos θ)/κ · sin φ, sin θ/κ)`.
//!
//! The paper's eqs. 1–2 swap the names θ and φ and flip a sign
//! (`docs/seed-errata.md`); this is the consistent form.
//!
//! Internally the arc is held as `(s, ωx, ωy)` with the *bending vector*
//! `ω = θ (cos φ, sin φ)`, which is **linear** in the tendon lengths:
//! `ωx = (l₂ + l₃ − 2l₁)/(3r)`, `ωy = (l₂ − l₃)/(√3 r)` (so `|ω|² = 4g/(9r²)`).
//! The rotation is `exp([v]×)` with the rotation vector `v = (−ωy, ωx, 0)`
//! (the axis `Rz(φ)·ŷ`), and the end position is `s·(B ωx, B ωy, A)` with
//! the entire functions `A = sin θ/θ`, `B = (1 − cos θ)/θ²` of
//! [`series`](super::series). Nothing divides by θ or κ, so the straight
//! section (equal lengths) is an ordinary point of a smooth map.

use nalgebra::{Isometry3, Matrix3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::series::half_angle;

/// Tendon lengths `[l₁, l₂, l₃]` of one section, in metres.
pub type Tendons = [f64; 3];

/// Tendon angles σᵢ about the section's z axis: 0°, −120°, +120°.
pub const TENDON_ANGLES: [f64; 3] = [
    0.0,
    -2.0 * std::f64::consts::FRAC_PI_3,
    2.0 * std::f64::consts::FRAC_PI_3,
];

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// A constant-curvature arc of one section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arc {
    /// Arc length s (m).
    pub s: f64,
    /// θ cos φ (rad).
    pub wx: f64,
    /// θ sin φ (rad).
    pub wy: f64,
}

impl Arc {
    /// Arc of a section with tendon radius `r` (m) from its tendon lengths (m).
    #[inline]
    pub fn from_tendons(l: &Tendons, r: f64) -> Self {
        Self {
            s: (l[0] + l[1] + l[2]) / 3.0,
            wx: (l[1] + l[2] - 2.0 * l[0]) / (3.0 * r),
            wy: (l[1] - l[2]) / (SQRT3 * r),
        }
    }

    /// Arc from length `s`, bend angle `θ` and bending-plane angle `φ`.
    pub fn from_params(s: f64, theta: f64, phi: f64) -> Self {
        let (sp, cp) = phi.sin_cos();
        Self {
            s,
            wx: theta * cp,
            wy: theta * sp,
        }
    }

    /// Inverse kinematics of the arc: `lᵢ = s − rθ cos(σᵢ − φ)
    /// = s − r(ωx cos σᵢ + ωy sin σᵢ)`.
    #[inline]
    pub fn tendons(&self, r: f64) -> Tendons {
        let h = 0.5 * SQRT3 * r * self.wy;
        [
            self.s - r * self.wx,
            self.s + 0.5 * r * self.wx + h,
            self.s + 0.5 * r * self.wx - h,
        ]
    }

    /// The arc whose end point is `p` (in the section base frame), the exact
    /// inverse of the position map for `p` with `p.z > 0` or off the axis:
    /// `φ = atan2(py, px)`, `θ = 2 atan2(ρ, pz)`, `s = |p| (θ/2) / sin(θ/2)`,
    /// with `ρ = √(px² + py²)`. Returns `None` for the origin.
    pub fn from_end_position(p: &Vector3<f64>) -> Option<Self> {
        let rho = p.x.hypot(p.y);
        let n = p.norm();
        if n.is_nan() || n <= 0.0 || !n.is_finite() {
            return None;
        }
        let half = rho.atan2(p.z); // θ/2
        // (θ/2)/sin(θ/2) = 1/sinc(θ/2)
        let s = n / super::series::sinc(half * half);
        // ω = θ (px, py)/ρ = 2·half·(px,py)/ρ; use half/ρ = atan2(ρ,pz)/ρ which is smooth:
        let scale = if rho > 0.0 {
            2.0 * half / rho
        } else {
            2.0 / p.z
        };
        Some(Self {
            s,
            wx: scale * p.x,
            wy: scale * p.y,
        })
    }

    /// Bend angle θ ≥ 0 (rad).
    #[inline]
    pub fn theta(&self) -> f64 {
        self.wx.hypot(self.wy)
    }

    /// Bending-plane angle φ ∈ (−π, π] (rad); 0 for a straight arc.
    #[inline]
    pub fn phi(&self) -> f64 {
        if self.wx == 0.0 && self.wy == 0.0 {
            0.0
        } else {
            self.wy.atan2(self.wx)
        }
    }

    /// Curvature κ = θ / s (1/m); 0 for a straight arc.
    pub fn kappa(&self) -> f64 {
        let th = self.theta();
        if th == 0.0 { 0.0 } else { th / self.s }
    }

    /// Rotation vector `v = (−ωy, ωx, 0)` of the arc's end frame.
    #[inline]
    pub fn rotation_vector(&self) -> Vector3<f64> {
        Vector3::new(-self.wy, self.wx, 0.0)
    }

    /// The part `f ∈ [0, 1]` of this arc from its base (same curvature,
    /// length `f·s`).
    #[inline]
    pub fn fraction(&self, f: f64) -> Self {
        Self {
            s: self.s * f,
            wx: self.wx * f,
            wy: self.wy * f,
        }
    }

    /// Rotation matrix `exp([v]×) = I + A[v]× + B[v]×²` and end position
    /// `s (B ωx, B ωy, A)`, from coefficients `A`, `B` at `t = θ²`.
    #[inline]
    pub(crate) fn rotation_position(&self, a: f64, b: f64) -> (Matrix3<f64>, Vector3<f64>) {
        let (x, y) = (self.wx, self.wy);
        // [v]× with v = (−y, x, 0):  [[0, 0, x], [0, 0, y], [−x, −y, 0]]
        // [v]×² = [[−x², −xy, 0], [−xy, −y², 0], [0, 0, −(x²+y²)]]
        let t = x * x + y * y;
        let rot = Matrix3::new(
            1.0 - b * x * x,
            -b * x * y,
            a * x,
            -b * x * y,
            1.0 - b * y * y,
            a * y,
            -a * x,
            -a * y,
            1.0 - b * t,
        );
        let pos = Vector3::new(self.s * b * x, self.s * b * y, self.s * a);
        (rot, pos)
    }

    /// Rotation matrix and end position of the arc in its base frame.
    #[inline]
    pub fn end_frame(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let (sc, ch) = half_angle(self.wx * self.wx + self.wy * self.wy);
        self.rotation_position(sc * ch, 0.5 * sc * sc)
    }

    /// Pose of the arc's end in its base frame: the unit quaternion
    /// `[cos(θ/2), sinc(θ/2)/2 · v]` and the position `s (B ωx, B ωy, A)`,
    /// all from one half-angle `sin_cos`.
    #[inline]
    pub fn end_pose(&self) -> Isometry3<f64> {
        let (sc, ch) = half_angle(self.wx * self.wx + self.wy * self.wy);
        let (a, b) = (sc * ch, 0.5 * sc * sc);
        let hq = 0.5 * sc;
        let q =
            UnitQuaternion::new_unchecked(Quaternion::new(ch, -hq * self.wy, hq * self.wx, 0.0));
        Isometry3::from_parts(
            Translation3::new(self.s * b * self.wx, self.s * b * self.wy, self.s * a),
            q,
        )
    }

    /// End point of the arc in its base frame.
    pub fn end_point(&self) -> Point3<f64> {
        Point3::from(self.end_frame().1)
    }

    /// Pose at arc fraction `f ∈ [0, 1]` along the backbone.
    pub fn pose_at(&self, f: f64) -> Isometry3<f64> {
        self.fraction(f).end_pose()
    }
}

/// Isometry from a rotation matrix (assumed orthonormal) and a translation.
#[inline]
pub fn iso_from(rot: &Matrix3<f64>, pos: &Vector3<f64>) -> Isometry3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(*rot));
    Isometry3::from_parts(Translation3::from(*pos), q)
}
