//! A wall whose faces are the sides of a regular prism (a straight run of
//! [`Pipe::wall_mesh`](crate::geometry::pipe::Pipe::wall_mesh)): its detection, and the faces
//! that can be near a point, found from the point's polar angle about the prism's axis.

use rapier3d_f64::math::{Real, Vector};

/// A wall whose faces are the `N` sides of a regular prism: unit axis `t`, a point `c` on it,
/// an orthonormal basis `(e1, e2)` of the plane ⊥ `t`, and face normals facing the axis,
/// `n_k = −(cos α_k e1 + sin α_k e2)` with `α_k = α_0 + kΔ`, `Δ = 2π/N`, at distance `h` (the
/// apothem; the least over the faces, within rounding) from the axis. At a point `p` with polar
/// coordinates `(ρ, ψ)` of `p − c` in `(e1, e2)` the signed plane distance is
/// `f_k(p) = n_k·p − o_k = h − ρ cos(α_k − ψ)`, so `f_k(p) ≤ m ⇔ cos(α_k − ψ) ≥ (h − m)/ρ`:
/// the faces of an arc about `ψ` of half-width `acos((h − m)/ρ)`.
#[derive(Clone, Debug)]
pub(super) struct Prism {
    centre: Vector,
    e1: Vector,
    e2: Vector,
    alpha0: Real,
    /// Scan index of the face at slot `k` (angle `α_0 + kΔ`).
    slots: Vec<u32>,
    apothem: Real,
}

/// Angle (rad) by which [`Prism`] arcs are widened against rounding (the faces of an arc are
/// still tested one by one): far above the rounding of `atan2`/`acos`, far below `Δ`.
const PRISM_ANGLE_SLACK: Real = 1e-7;

/// Tolerance of [`Prism::detect`]: normals' axis components and angles (rad), apothems (m).
const PRISM_TOLERANCE: Real = 1e-9;

impl Prism {
    /// The faces `(normals, offsets)` as a regular prism, or `None` when they are not one.
    pub(super) fn detect(normals: &[Vector], offsets: &[Real]) -> Option<Self> {
        let n = normals.len();
        if n < 3 {
            return None;
        }
        let axis = normals[0].cross(normals[1]).try_normalize()?;
        if normals.iter().any(|v| {
            v.dot(axis).abs() > PRISM_TOLERANCE || (v.length() - 1.0).abs() > PRISM_TOLERANCE
        }) {
            return None;
        }
        let (e1, e2) = axis.any_orthonormal_pair();
        let angle = |v: &Vector| (-v.dot(e2)).atan2(-v.dot(e1));
        let alpha0 = angle(&normals[0]);
        let delta = std::f64::consts::TAU / n as Real;
        let mut slots = vec![u32::MAX; n];
        for (i, v) in normals.iter().enumerate() {
            let k = ((angle(v) - alpha0) / delta).round();
            let err = (angle(v) - alpha0 - k * delta).abs();
            let k = k.rem_euclid(n as Real) as usize;
            if err > PRISM_TOLERANCE || k >= n || slots[k] != u32::MAX {
                return None;
            }
            slots[k] = i as u32;
        }
        // The axis point c (in the plane ⊥ t): n_k·c − o_k is the same for every face, so
        // (n_i − n_j)·c = o_i − o_j for the faces at slots 0, ⌊N/3⌋ and ⌊2N/3⌋ (normals ≥ 60°
        // apart), two equations in c's (e1, e2) coordinates.
        let [i, j, k] = [0, n / 3, 2 * n / 3].map(|s| slots[s] as usize);
        let (u, w) = (normals[i] - normals[j], normals[i] - normals[k]);
        let (a11, a12, b1) = (u.dot(e1), u.dot(e2), offsets[i] - offsets[j]);
        let (a21, a22, b2) = (w.dot(e1), w.dot(e2), offsets[i] - offsets[k]);
        let det = a11 * a22 - a12 * a21;
        if det.abs() < 1e-3 {
            return None;
        }
        let centre = e1 * ((b1 * a22 - a12 * b2) / det) + e2 * ((a11 * b2 - a21 * b1) / det);
        let (lo, hi) = normals
            .iter()
            .zip(offsets)
            .map(|(v, o)| v.dot(centre) - o)
            .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), h| {
                (lo.min(h), hi.max(h))
            });
        (hi - lo <= PRISM_TOLERANCE && lo > 0.0).then_some(Prism {
            centre,
            e1,
            e2,
            alpha0,
            slots,
            apothem: lo,
        })
    }

    /// Polar coordinates `(ρ, ψ − α_0)` of `p − c` in `(e1, e2)`.
    #[inline]
    pub(super) fn polar(&self, p: Vector) -> (Real, Real) {
        let q = p - self.centre;
        let (x, y) = (q.dot(self.e1), q.dot(self.e2));
        ((x * x + y * y).sqrt(), y.atan2(x) - self.alpha0)
    }

    /// The slot range `[lo, hi]` (unwrapped: taken mod `N`) of the faces whose plane distance
    /// at the point of polar coordinates `(ρ, ψ)` ([`Self::polar`]) can be ≤ `margin` (widened
    /// by [`PRISM_ANGLE_SLACK`]): `None` for none, `Some(None)` for all of them.
    #[inline]
    fn arc(&self, (rho, psi): (Real, Real), margin: Real) -> Option<Option<(i64, i64)>> {
        let n = self.slots.len() as i64;
        let c = (self.apothem - margin) / rho;
        if c.is_nan() {
            return Some(None); // ρ = 0 and h = m: let every face be tested
        }
        if c > 1.0 {
            return None; // every f_k(p) > margin
        }
        let w = if c <= -1.0 {
            std::f64::consts::PI
        } else {
            c.acos()
        } + PRISM_ANGLE_SLACK;
        let delta = std::f64::consts::TAU / n as Real;
        let (lo, hi) = (
            ((psi - w) / delta).ceil() as i64,
            ((psi + w) / delta).floor() as i64,
        );
        if hi - lo + 1 >= n {
            Some(None)
        } else {
            (lo <= hi).then_some(Some((lo, hi)))
        }
    }

    /// The scan index of the face whose slot is nearest the angle `ψ` ([`Self::polar`]): the
    /// least plane distance at the point, up to the rounding of `atan2`.
    #[inline]
    pub(super) fn nearest(&self, psi: Real) -> usize {
        let n = self.slots.len() as i64;
        let k = (psi / (std::f64::consts::TAU / n as Real)).round() as i64;
        self.slots[k.rem_euclid(n) as usize] as usize
    }

    /// Calls `visit` once with the scan index of every face whose plane distance at `a` or `b`
    /// can be ≤ `margin` (a superset of the faces that keep the segment `a→b`: a face culls it
    /// when both ends are beyond `margin`).
    pub(super) fn visit(&self, a: Vector, b: Vector, margin: Real, visit: impl FnMut(usize)) {
        self.visit_polar(self.polar(a), self.polar(b), margin, visit)
    }

    /// [`Self::visit`] from the ends' polar coordinates ([`Self::polar`]).
    pub(super) fn visit_polar(
        &self,
        a: (Real, Real),
        b: (Real, Real),
        margin: Real,
        mut visit: impl FnMut(usize),
    ) {
        let n = self.slots.len() as i64;
        let slot = |k: i64| self.slots[k.rem_euclid(n) as usize] as usize;
        match (self.arc(a, margin), self.arc(b, margin)) {
            (Some(None), _) | (_, Some(None)) => (0..n).for_each(|k| visit(slot(k))),
            (None, None) => {}
            (Some(Some((lo, hi))), None) | (None, Some(Some((lo, hi)))) => {
                (lo..=hi).for_each(|k| visit(slot(k)))
            }
            (Some(Some(x)), Some(Some(y))) => {
                // The union of two arcs of the circle: y's slots not in x (mod N).
                let n_x = x.1 - x.0 + 1;
                (x.0..=x.1).for_each(|k| visit(slot(k)));
                (y.0..=y.1)
                    .filter(|k| (k - x.0).rem_euclid(n) >= n_x)
                    .for_each(|k| visit(slot(k)));
            }
        }
    }
}
