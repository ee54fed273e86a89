//! Variables of the smoother and their keys.
//!
//! At every sample `i` (time `i·dt`) the graph holds
//!
//! | key | GTSAM symbol | type | what |
//! |---|---|---|---|
//! | `B(i)` | `b<i>` | `Pose3` | world pose of the bottom disk |
//! | `T(i)` | `t<i>` | `Pose3` | world pose of the top disk |
//! | `G_b(i)` | `g<i>` | `Vector3` | bias of the bottom IMU: its gyro bias (rad/s, body axes) with gyro factors, or its AHRS orientation bias (rad, world axes) with AHRS-bias factors; only with one of them |
//! | `G_t(i)` | `h<i>` | `Vector3` | the same for the top IMU |
//! | `W_k(i)` | `u<i>`, `v<i>`, `w<i>` (sections 0, 1, 2) | `Vector3` | tendon-length walk of section `k` (m), only with walk variables |
//! | `C_k(i)` | `c<i>`, `d<i>`, `e<i>` (sections 0, 1, 2) | `Vector3` | calibration `[δr, δs, δL]` of section `k` (relative tendon-radius error, relative arc-length error, link offset in m; [`crate::estimation::model`]), only with calibration variables: one per sample, chained by tight steps, so a constant of the run |
//!
//! The GTSAM symbol is `Symbol(c, i)`, whose integer key is
//! `(c as u64) << 56 | i` (what `gtsam.symbol('b', i)` returns).
//!
//! The variables are ordered **by sample**: sample `i`'s block is
//! `[B(i) (6), T(i) (6), G_b(i) (3), G_t(i) (3), W_0(i) (3), …, C_0(i) (3), …]`,
//! 12 + 6 (biases) + 3 per walking section + 3 per calibrated section
//! dimensions ([`Layout`]). Every factor touches one sample or two consecutive ones,
//! so the normal equations are block-tridiagonal in this order.
//!
//! Pose perturbations are `ξ = [φ; ρ]` (rotation first) in the product
//! retraction of [`crate::geometry::lie::retract`]: `T ⊕ ξ = (R Exp φ, p + R ρ)`;
//! biases are perturbed additively.

use std::fmt;

use nalgebra::{Isometry3, Vector3, Vector6};

use crate::geometry::lie;
use crate::locomotion::gait::End;

/// Key of a pose variable: `B(i)` or `T(i)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PoseKey {
    /// Which disk.
    pub disk: End,
    /// Sample index.
    pub sample: usize,
}

/// Key of a gyro-bias variable: `G_b(i)` or `G_t(i)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BiasKey {
    /// Which disk's IMU.
    pub disk: End,
    /// Sample index.
    pub sample: usize,
}

/// Most sections with walk variables.
pub const MAX_WALK_SECTIONS: usize = 3;

/// Key of a tendon-walk variable `W_k(i)`: the offsets of section `k`'s
/// three tendon lengths (true − commanded, m) at sample `i`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WalkKey {
    /// Section (0 = bottom).
    pub section: usize,
    /// Sample index.
    pub sample: usize,
}

/// Key of a calibration variable `C_k(i)`: section `k`'s `[δr, δs, δL]`
/// at sample `i` (a copy per sample keeps the normal equations
/// block-tridiagonal; the copies are tied by tight steps).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CalibKey {
    /// Section (0 = bottom).
    pub section: usize,
    /// Sample index.
    pub sample: usize,
}

/// Any variable's key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// A pose.
    Pose(PoseKey),
    /// A gyro (or AHRS) bias.
    Bias(BiasKey),
    /// A section's tendon walk.
    Walk(WalkKey),
    /// A section's calibration.
    Calib(CalibKey),
}

/// `B(i)`.
pub fn b(i: usize) -> PoseKey {
    PoseKey {
        disk: End::Bottom,
        sample: i,
    }
}

/// `T(i)`.
pub fn t(i: usize) -> PoseKey {
    PoseKey {
        disk: End::Top,
        sample: i,
    }
}

/// `G_b(i)` or `G_t(i)`.
pub fn g(disk: End, i: usize) -> BiasKey {
    BiasKey { disk, sample: i }
}

impl PoseKey {
    /// The pose key of `disk` at sample `i`.
    pub fn new(disk: End, i: usize) -> Self {
        PoseKey { disk, sample: i }
    }
}

impl Key {
    /// Sample index.
    pub fn sample(&self) -> usize {
        match self {
            Key::Pose(k) => k.sample,
            Key::Bias(k) => k.sample,
            Key::Walk(k) => k.sample,
            Key::Calib(k) => k.sample,
        }
    }

    /// GTSAM symbol character: `b`, `t`, `g`, `h`.
    pub fn symbol_char(&self) -> char {
        match self {
            Key::Pose(PoseKey {
                disk: End::Bottom, ..
            }) => 'b',
            Key::Pose(PoseKey { disk: End::Top, .. }) => 't',
            Key::Bias(BiasKey {
                disk: End::Bottom, ..
            }) => 'g',
            Key::Bias(BiasKey { disk: End::Top, .. }) => 'h',
            Key::Walk(k) => WALK_CHARS[k.section.min(MAX_WALK_SECTIONS - 1)],
            Key::Calib(k) => CALIB_CHARS[k.section.min(MAX_WALK_SECTIONS - 1)],
        }
    }

    /// GTSAM integer key `(c << 56) | i`.
    pub fn symbol(&self) -> u64 {
        ((self.symbol_char() as u64) << 56) | self.sample() as u64
    }

    /// Parse `b12`, `t0`, `g3`, `h3` (the [`fmt::Display`] form).
    pub fn parse(s: &str) -> Option<Key> {
        let mut chars = s.chars();
        let c = chars.next()?;
        let rest = chars.as_str();
        if rest.is_empty() || !rest.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let i: usize = rest.parse().ok()?;
        Some(match c {
            'b' => Key::Pose(b(i)),
            't' => Key::Pose(t(i)),
            'g' => Key::Bias(g(End::Bottom, i)),
            'h' => Key::Bias(g(End::Top, i)),
            c if WALK_CHARS.contains(&c) => Key::Walk(WalkKey {
                section: WALK_CHARS.iter().position(|x| *x == c).unwrap_or(0),
                sample: i,
            }),
            c if CALIB_CHARS.contains(&c) => Key::Calib(CalibKey {
                section: CALIB_CHARS.iter().position(|x| *x == c).unwrap_or(0),
                sample: i,
            }),
            _ => return None,
        })
    }

    /// Tangent dimension: 6 for poses, 3 for biases.
    pub fn dim(&self) -> usize {
        match self {
            Key::Pose(_) => 6,
            Key::Bias(_) | Key::Walk(_) | Key::Calib(_) => 3,
        }
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", self.symbol_char(), self.sample())
    }
}

impl From<PoseKey> for Key {
    fn from(k: PoseKey) -> Self {
        Key::Pose(k)
    }
}

impl From<BiasKey> for Key {
    fn from(k: BiasKey) -> Self {
        Key::Bias(k)
    }
}

const WALK_CHARS: [char; MAX_WALK_SECTIONS] = ['u', 'v', 'w'];
const CALIB_CHARS: [char; MAX_WALK_SECTIONS] = ['c', 'd', 'e'];

/// Which variables every sample holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Gyro-bias variables `G_b(i)`, `G_t(i)` at every sample.
    pub bias: bool,
    /// Sections with tendon-walk variables `W_k(i)` (0: none).
    pub walk: usize,
    /// Sections with calibration variables `C_k(i)` (0: none).
    pub calib: usize,
}

impl Layout {
    /// Poses only.
    pub const POSES: Layout = Layout {
        bias: false,
        walk: 0,
        calib: 0,
    };

    /// Dimension of one sample's block: 12, + 6 with biases, + 3 per
    /// walking section, + 3 per calibrated section.
    pub fn dim(&self) -> usize {
        self.calib_offset() + 3 * self.calib
    }

    /// Offset of `W_0(i)` in a sample's block.
    fn walk_offset(&self) -> usize {
        12 + if self.bias { 6 } else { 0 }
    }

    /// Offset of `C_0(i)` in a sample's block.
    fn calib_offset(&self) -> usize {
        self.walk_offset() + 3 * self.walk
    }

    /// Offset of a variable inside its sample's block, or `None` when the
    /// layout does not hold it.
    pub fn offset(&self, key: &Key) -> Option<usize> {
        match key {
            Key::Pose(PoseKey {
                disk: End::Bottom, ..
            }) => Some(0),
            Key::Pose(PoseKey { disk: End::Top, .. }) => Some(6),
            Key::Bias(k) if self.bias => Some(if k.disk == End::Bottom { 12 } else { 15 }),
            Key::Bias(_) => None,
            Key::Walk(k) if k.section < self.walk => Some(self.walk_offset() + 3 * k.section),
            Key::Walk(_) => None,
            Key::Calib(k) if k.section < self.calib => Some(self.calib_offset() + 3 * k.section),
            Key::Calib(_) => None,
        }
    }

    /// The keys of sample `i`, in block order.
    pub fn keys(&self, i: usize) -> Vec<Key> {
        let mut out = vec![Key::Pose(b(i)), Key::Pose(t(i))];
        if self.bias {
            out.push(Key::Bias(g(End::Bottom, i)));
            out.push(Key::Bias(g(End::Top, i)));
        }
        for section in 0..self.walk {
            out.push(Key::Walk(WalkKey { section, sample: i }));
        }
        for section in 0..self.calib {
            out.push(Key::Calib(CalibKey { section, sample: i }));
        }
        out
    }
}

/// Values of one sample's variables (biases are zero and ignored when the
/// layout has none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleState {
    /// `B(i)`.
    pub bottom: Isometry3<f64>,
    /// `T(i)`.
    pub top: Isometry3<f64>,
    /// `G_b(i)` (rad/s).
    pub bias_bottom: Vector3<f64>,
    /// `G_t(i)` (rad/s).
    pub bias_top: Vector3<f64>,
    /// `W_k(i)` (m), sections beyond the layout's zero and ignored.
    pub walk: [Vector3<f64>; MAX_WALK_SECTIONS],
    /// `C_k(i)` (`[δr, δs, δL]`), sections beyond the layout's zero and
    /// ignored.
    pub calib: [Vector3<f64>; MAX_WALK_SECTIONS],
}

impl SampleState {
    /// Both poses, zero biases.
    pub fn new(bottom: Isometry3<f64>, top: Isometry3<f64>) -> Self {
        SampleState {
            bottom,
            top,
            bias_bottom: Vector3::zeros(),
            bias_top: Vector3::zeros(),
            walk: [Vector3::zeros(); MAX_WALK_SECTIONS],
            calib: [Vector3::zeros(); MAX_WALK_SECTIONS],
        }
    }

    /// The pose of `disk`.
    pub fn pose(&self, disk: End) -> &Isometry3<f64> {
        match disk {
            End::Bottom => &self.bottom,
            End::Top => &self.top,
        }
    }

    /// The bias of `disk`'s IMU.
    pub fn bias(&self, disk: End) -> &Vector3<f64> {
        match disk {
            End::Bottom => &self.bias_bottom,
            End::Top => &self.bias_top,
        }
    }

    /// `x ⊕ δ` for a block vector `δ` in [`Layout`] order.
    pub fn retract(&self, layout: Layout, delta: &[f64]) -> SampleState {
        let six = |o: usize| Vector6::from_column_slice(&delta[o..o + 6]);
        let mut out = SampleState {
            bottom: lie::retract(&self.bottom, &six(0)),
            top: lie::retract(&self.top, &six(6)),
            ..*self
        };
        if layout.bias {
            out.bias_bottom += Vector3::from_column_slice(&delta[12..15]);
            out.bias_top += Vector3::from_column_slice(&delta[15..18]);
        }
        let o = layout.walk_offset();
        for k in 0..layout.walk {
            out.walk[k] += Vector3::from_column_slice(&delta[o + 3 * k..o + 3 * k + 3]);
        }
        let o = layout.calib_offset();
        for k in 0..layout.calib {
            out.calib[k] += Vector3::from_column_slice(&delta[o + 3 * k..o + 3 * k + 3]);
        }
        out
    }

    /// `x ⊖ x̄` (the inverse of [`SampleState::retract`]) in [`Layout`] order.
    pub fn local(&self, layout: Layout, base: &SampleState) -> Vec<f64> {
        let mut out = Vec::with_capacity(layout.dim());
        out.extend_from_slice(lie::local(&base.bottom, &self.bottom).as_slice());
        out.extend_from_slice(lie::local(&base.top, &self.top).as_slice());
        if layout.bias {
            out.extend_from_slice((self.bias_bottom - base.bias_bottom).as_slice());
            out.extend_from_slice((self.bias_top - base.bias_top).as_slice());
        }
        for k in 0..layout.walk {
            out.extend_from_slice((self.walk[k] - base.walk[k]).as_slice());
        }
        for k in 0..layout.calib {
            out.extend_from_slice((self.calib[k] - base.calib[k]).as_slice());
        }
        out
    }
}

/// Values of every variable, one [`SampleState`] per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    /// Which variables each sample holds.
    pub layout: Layout,
    /// Per sample, in order.
    pub samples: Vec<SampleState>,
}

impl Values {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Total tangent dimension `N · d`.
    pub fn dim(&self) -> usize {
        self.samples.len() * self.layout.dim()
    }

    /// The pose of `k` (`None` for a sample out of range).
    pub fn pose(&self, k: &PoseKey) -> Option<&Isometry3<f64>> {
        self.samples.get(k.sample).map(|s| s.pose(k.disk))
    }

    /// The bias of `k` (`None` for a sample out of range).
    pub fn bias(&self, k: &BiasKey) -> Option<&Vector3<f64>> {
        self.samples.get(k.sample).map(|s| s.bias(k.disk))
    }

    /// The walk of `k` (`None` for a sample out of range or a section
    /// beyond the most).
    pub fn walk(&self, k: &WalkKey) -> Option<&Vector3<f64>> {
        self.samples
            .get(k.sample)
            .and_then(|s| s.walk.get(k.section))
    }

    /// The calibration of `k` (`None` for a sample out of range or a
    /// section beyond the most).
    pub fn calib(&self, k: &CalibKey) -> Option<&Vector3<f64>> {
        self.samples
            .get(k.sample)
            .and_then(|s| s.calib.get(k.section))
    }

    /// `x ⊕ δ` for a full tangent vector (`N · d` entries, sample-major).
    /// Returns `None` when `delta` has the wrong length.
    pub fn retract(&self, delta: &[f64]) -> Option<Values> {
        let d = self.layout.dim();
        if delta.len() != self.dim() {
            return None;
        }
        Some(Values {
            layout: self.layout,
            samples: self
                .samples
                .iter()
                .zip(delta.chunks_exact(d))
                .map(|(s, dx)| s.retract(self.layout, dx))
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests;
