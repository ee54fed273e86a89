//! The error state: where each block lives ([`Layout`]) and how a
//! correction enters the nominal state ([`Eskf::inject`]).
//!
//! Error state (dimension 12 + 6 + 6 + 3N + 3N, the optional blocks
//! present when enabled and fed): `[δA; δX; δb; δβ; δw; δθ]` with
//! `A_true = A ⊕ δA`, `X_true = X ⊕ δX` ([`lie::retract`], rotation
//! first); the biases, the walk and the calibration add.

use nalgebra::{DVector, Vector3, Vector6};

use super::Eskf;
use crate::geometry::lie;

/// Where each block of the error state lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// State dimension.
    pub n: usize,
    /// AHRS biases (bottom 3, top 3).
    pub ahrs: Option<usize>,
    /// Gyro biases (bottom 3, top 3).
    pub gyro: Option<usize>,
    /// Tendon walk (3N).
    pub walk: Option<usize>,
    /// Calibration (3N).
    pub calib: Option<usize>,
}

impl Layout {
    /// Build a layout for `sections` sections.
    pub fn new(sections: usize, ahrs: bool, gyro: bool, walk: bool, calib: bool) -> Self {
        let mut n = 12;
        let mut take = |on: bool, w: usize| {
            on.then(|| {
                n += w;
                n - w
            })
        };
        let ahrs = take(ahrs, 6);
        let gyro = take(gyro, 6);
        let walk = take(walk, 3 * sections);
        let calib = take(calib, 3 * sections);
        Self {
            n,
            ahrs,
            gyro,
            walk,
            calib,
        }
    }
}

impl Eskf<'_> {
    /// Add a correction to the nominal state.
    pub fn inject(&mut self, dx: &DVector<f64>) {
        self.inject_slice(dx.as_slice());
    }

    pub(super) fn inject_slice(&mut self, dx: &[f64]) {
        let v6 = |o: usize| Vector6::from_fn(|i, _| dx[o + i]);
        // a zero correction is skipped (exactly the identity: an update that
        // does not reach X, such as the anchored disk's AHRS after a
        // prediction without a gyro)
        let (da, dxx) = (v6(0), v6(6));
        if da != Vector6::zeros() {
            self.anchor = lie::retract(&self.anchor, &da);
        }
        if dxx != Vector6::zeros() {
            self.x = lie::retract(&self.x, &dxx);
        }
        if let Some(b) = self.layout.ahrs {
            for d in 0..2 {
                self.ahrs_bias[d] += Vector3::from_fn(|i, _| dx[b + 3 * d + i]);
            }
        }
        if let Some(b) = self.layout.gyro {
            for d in 0..2 {
                self.gyro_bias[d] += Vector3::from_fn(|i, _| dx[b + 3 * d + i]);
            }
        }
        if let Some(w) = self.layout.walk {
            for (k, t) in self.walk.iter_mut().enumerate() {
                for i in 0..3 {
                    t[i] += dx[w + 3 * k + i];
                }
            }
        }
        if let Some(c) = self.layout.calib {
            for (k, t) in self.calib.iter_mut().enumerate() {
                for i in 0..3 {
                    t[i] += dx[c + 3 * k + i];
                }
            }
        }
    }
}
