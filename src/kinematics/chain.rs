//! Multi-section chains: exact SE(3) composition and the tip Jacobian.
//!
//! Section k's transform is `T_k = Arc_k · Trans(0, 0, L_k)`: the arc, then
//! the rigid link of length `L_k` along the arc's end tangent (the end
//! frame's z axis). Section k's base frame is `T_base · T_1 ⋯ T_{k−1}`. This
//! is the exact product the paper's `p_k = p_{k−1} + R_k[0,0,L] + d_k` leaves
//! out (it composes no rotations; see `docs/seed-errata.md`).

use nalgebra::{Dyn, Isometry3, Matrix3, OMatrix, Point3, Translation3, U6, Vector3};

use super::arc::{Arc, Tendons};
use super::series::ArcCoeffs;
use crate::config::model::SectionModel;

/// A 6 × 3N tip Jacobian.
pub type Jacobian = OMatrix<f64, U6, Dyn>;

/// Errors of the chain functions (wrong input shape; the values themselves
/// are never rejected here, range checks belong to the model).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// The number of tendon triples differs from the number of sections.
    #[error("expected tendon lengths for {expected} section(s), got {got}")]
    SectionCount {
        /// Sections in the model.
        expected: usize,
        /// Tendon triples given.
        got: usize,
    },
}

/// World poses of one section.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionPose {
    /// The section's arc.
    pub arc: Arc,
    /// Pose of the section's base disk.
    pub base: Isometry3<f64>,
    /// Pose at the end of the arc (start of the rigid link).
    pub arc_end: Isometry3<f64>,
    /// Pose of the section's end disk (after the rigid link).
    pub end: Isometry3<f64>,
}

/// World poses of every disk of a chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainPose {
    /// Pose of the chain's base (bottom) disk.
    pub base: Isometry3<f64>,
    /// One entry per section, base to tip.
    pub sections: Vec<SectionPose>,
}

impl ChainPose {
    /// Pose of the tip (the last section's end disk).
    pub fn tip(&self) -> Isometry3<f64> {
        self.sections.last().map_or(self.base, |s| s.end)
    }

    /// World pose at arc fraction `f ∈ [0, 1]` of section `k`'s arc.
    pub fn arc_pose(&self, k: usize, f: f64) -> Isometry3<f64> {
        let s = &self.sections[k];
        s.base * s.arc.pose_at(f)
    }

    /// World pose at fraction `g ∈ [0, 1]` of section `k`'s rigid link.
    pub fn link_pose(&self, k: usize, g: f64, link_length: f64) -> Isometry3<f64> {
        let s = &self.sections[k];
        s.arc_end * Translation3::new(0.0, 0.0, g * link_length)
    }

    /// `k ≥ 2` backbone points per section, world frame: the arc sampled at
    /// fractions `i/(k−1)`. Consecutive sections' samples are joined by the
    /// straight rigid link. (Collects [`Self::backbone_points`].)
    pub fn backbone(&self, k: usize) -> Vec<Point3<f64>> {
        self.backbone_points(k).collect()
    }

    /// The points of [`Self::backbone`], one at a time (nothing is
    /// allocated, whatever `k`).
    pub fn backbone_points(&self, k: usize) -> impl Iterator<Item = Point3<f64>> + '_ {
        let k = k.max(2);
        self.sections.iter().flat_map(move |s| {
            (0..k).map(move |i| {
                let f = i as f64 / (k - 1) as f64;
                s.base * s.arc.fraction(f).end_point()
            })
        })
    }
}

/// The rigid link's transform `Trans(0, 0, L)`.
#[inline]
fn link(l: f64) -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, l)
}

fn check(sections: &[SectionModel], tendons: &[Tendons]) -> Result<(), KinematicsError> {
    if sections.len() != tendons.len() {
        return Err(KinematicsError::SectionCount {
            expected: sections.len(),
            got: tendons.len(),
        });
    }
    Ok(())
}

/// The arc of a section for tendon lengths `l`: [`Arc::from_tendons`] with
/// the section's tendon radius, and the arc length scaled by its
/// `length_scale` (1 for an inextensible backbone).
#[inline]
pub fn section_arc(section: &SectionModel, l: &Tendons) -> Arc {
    let mut arc = Arc::from_tendons(l, section.tendon_radius);
    arc.s *= section.length_scale;
    arc
}

/// Local transform `T_k = Arc_k · Trans(0,0,L_k)` of one section.
#[inline]
pub fn section_transform(section: &SectionModel, l: &Tendons) -> Isometry3<f64> {
    section_arc(section, l).end_pose() * link(section.link_length)
}

/// Forward kinematics of the whole chain from `base`: every disk's pose.
pub fn forward(
    sections: &[SectionModel],
    tendons: &[Tendons],
    base: &Isometry3<f64>,
) -> Result<ChainPose, KinematicsError> {
    check(sections, tendons)?;
    let mut out = Vec::with_capacity(sections.len());
    let mut frame = *base;
    for (sec, l) in sections.iter().zip(tendons) {
        let arc = section_arc(sec, l);
        let arc_end = frame * arc.end_pose();
        let end = arc_end * link(sec.link_length);
        out.push(SectionPose {
            arc,
            base: frame,
            arc_end,
            end,
        });
        frame = end;
    }
    Ok(ChainPose {
        base: *base,
        sections: out,
    })
}

/// Tip pose relative to the chain's base, `T_1 ⋯ T_N` (no allocation).
pub fn tip(
    sections: &[SectionModel],
    tendons: &[Tendons],
) -> Result<Isometry3<f64>, KinematicsError> {
    check(sections, tendons)?;
    Ok(sections
        .iter()
        .zip(tendons)
        .fold(Isometry3::identity(), |acc, (s, l)| {
            acc * section_transform(s, l)
        }))
}

/// Derivatives of one arc's end frame with respect to its three tendon
/// lengths, in the section's base frame: columns of `∂p/∂l` and of the
/// angular velocity `w` with `Ṙ Rᵀ = [w]×`.
///
/// * `∂s/∂lⱼ = k/3` (k the section's length scale); `∂ωx/∂l = (−2, 1, 1)/(3r)`; `∂ωy/∂l = (0, 1, −1)/(√3 r)`
/// * `w = J_l(v) ∂v/∂l` with the left Jacobian of SO(3)
///   `J_l(v) = I + B[v]× + C[v]×²` and `v = (−ωy, ωx, 0)`
/// * with `p = s (B ωx, B ωy, A)`, `dA/dt = (C − B)/2`, `dB/dt = D/2`,
///   `dt = 2 ω·dω`.
pub fn arc_derivatives(arc: &Arc, r: f64, length_scale: f64) -> (Matrix3<f64>, Matrix3<f64>) {
    const SQRT3: f64 = 1.732_050_807_568_877_2;
    let t = arc.wx * arc.wx + arc.wy * arc.wy;
    let k = ArcCoeffs::new(t);
    let v = arc.rotation_vector();
    // J_l x = x + b (v × x) + c v × (v × x), with v × (v × x) = v (v·x) − t x.
    let dwx = [-2.0 / (3.0 * r), 1.0 / (3.0 * r), 1.0 / (3.0 * r)];
    let dwy = [0.0, 1.0 / (SQRT3 * r), -1.0 / (SQRT3 * r)];
    let p0 = Vector3::new(k.b * arc.wx, k.b * arc.wy, k.a) * (length_scale / 3.0);
    let mut dp = Matrix3::zeros();
    let mut dw = Matrix3::zeros();
    for j in 0..3 {
        let dt = 2.0 * (arc.wx * dwx[j] + arc.wy * dwy[j]);
        let dpos = p0
            + arc.s
                * Vector3::new(
                    0.5 * k.d * dt * arc.wx + k.b * dwx[j],
                    0.5 * k.d * dt * arc.wy + k.b * dwy[j],
                    0.5 * (k.c - k.b) * dt,
                );
        dp.set_column(j, &dpos);
        let x = Vector3::new(-dwy[j], dwx[j], 0.0);
        dw.set_column(
            j,
            &(x * (1.0 - k.c * t) + v.cross(&x) * k.b + v * (k.c * v.dot(&x))),
        );
    }
    (dp, dw)
}

/// Tip pose and its geometric Jacobian with respect to all tendon lengths.
///
/// `J` is 6 × 3N, columns section-major (section 1's l₁, l₂, l₃, then
/// section 2's, …). It maps tendon-length rates `l̇` to the tip's velocity
/// **expressed in the frame of `base`'s parent** (the world, or the chain's
/// base frame when `base` is the identity): rows 0–2 are the linear velocity
/// of the tip point `ṗ`, rows 3–5 the angular velocity `ω` with
/// `Ṙ Rᵀ = [ω]×`. Column for tendon j of section k:
/// `ω = R_k w_j`, `ṗ = R_k ∂p_j + ω × (p_tip − p_arc_end,k)`, with `R_k` the
/// world rotation of section k's base.
pub fn tip_jacobian(
    sections: &[SectionModel],
    tendons: &[Tendons],
    base: &Isometry3<f64>,
) -> Result<(Isometry3<f64>, Jacobian), KinematicsError> {
    check(sections, tendons)?;
    let n = sections.len();
    let mut jac = Jacobian::zeros(3 * n);
    // forward pass: store per section (base rotation, arc-end position, local derivatives)
    // per section: base rotation, arc-end position, ∂p/∂l, angular columns
    type Frame = (Matrix3<f64>, Vector3<f64>, Matrix3<f64>, Matrix3<f64>);
    let mut frames: Vec<Frame> = Vec::with_capacity(n);
    let mut frame = *base;
    for (sec, l) in sections.iter().zip(tendons) {
        let arc = section_arc(sec, l);
        let arc_end = frame * arc.end_pose();
        let (dp, dw) = arc_derivatives(&arc, sec.tendon_radius, sec.length_scale);
        let rb = frame.rotation.to_rotation_matrix().into_inner();
        frames.push((rb, arc_end.translation.vector, dp, dw));
        frame = arc_end * link(sec.link_length);
    }
    let p_tip = frame.translation.vector;
    for (k, (rb, pe, dp, dw)) in frames.iter().enumerate() {
        let lever = p_tip - pe;
        let wj = rb * dw;
        let pj = rb * dp;
        for j in 0..3 {
            let w = wj.column(j).into_owned();
            let v = pj.column(j) + w.cross(&lever);
            let c = 3 * k + j;
            jac.fixed_view_mut::<3, 1>(0, c).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, c).copy_from(&w);
        }
    }
    Ok((frame, jac))
}
