//! The actuator error of the truth: per-sample white noise plus a random walk on every tendon
//! length, drawn reproducibly from the scene seed.

use crate::config::model::RobotModel;
use crate::kinematics::Tendons;

/// Actuator error of the truth: per-sample white noise plus a random walk
/// on every tendon length, `u_true = clamp(u_cmd + n_k + w_k)` with
/// `n_k ~ N(0, σ²)` and `w_k = w_{k−1} + N(0, σ_w² Δt)`, clamped to the
/// section's tendon range. Drawn from a ChaCha8 stream seeded by the scene
/// seed, one draw per recorded sample (bisection steps reuse the draw of the
/// sample they refine), so results are reproducible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// White-noise σ per sample (m).
    pub noise: f64,
    /// Random-walk σ per √s (m/√s).
    pub walk: f64,
    /// Seed.
    pub seed: u64,
}

pub(crate) struct ActuatorState {
    spec: Actuator,
    rng: rand_chacha::ChaCha8Rng,
    walk: Vec<Tendons>,
    previous: Vec<Tendons>,
    current: Vec<Tendons>,
    /// Blend between `previous` (0) and `current` (1): bisection steps
    /// between two samples interpolate the error, so the truth moves
    /// continuously and the refined halt touches exactly.
    pub(super) blend: f64,
}

impl ActuatorState {
    pub(crate) fn new(spec: Actuator, sections: usize) -> Self {
        use rand::SeedableRng;
        // stream 1 of the scene seed is the actuator's
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(spec.seed);
        rng.set_stream(1);
        Self {
            spec,
            rng,
            walk: vec![[0.0; 3]; sections],
            previous: vec![[0.0; 3]; sections],
            current: vec![[0.0; 3]; sections],
            blend: 1.0,
        }
    }

    /// Draw the error of the next recorded sample.
    pub(crate) fn advance(&mut self, dt: f64) {
        use rand_distr::{Distribution, StandardNormal};
        let sw = self.spec.walk * dt.sqrt();
        // the error the robot actually had at the last recorded sample
        // (blended if that sample was a refined halt)
        let f = self.blend;
        for (p, c) in self.previous.iter_mut().zip(self.current.iter_mut()) {
            for i in 0..3 {
                p[i] += f * (c[i] - p[i]);
            }
            c.copy_from_slice(p);
        }
        self.blend = 1.0;
        for (w, c) in self.walk.iter_mut().zip(self.current.iter_mut()) {
            for i in 0..3 {
                let a: f64 = StandardNormal.sample(&mut self.rng);
                let b: f64 = StandardNormal.sample(&mut self.rng);
                w[i] += sw * a;
                c[i] = w[i] + self.spec.noise * b;
            }
        }
    }

    /// Apply the current error to commanded lengths.
    pub(crate) fn apply(&self, model: &RobotModel, cmd: &[Tendons], out: &mut Vec<Tendons>) {
        out.clear();
        let f = self.blend;
        out.extend(
            cmd.iter()
                .zip(self.current.iter().zip(&self.previous))
                .zip(&model.sections)
                .map(|((u, (c, p)), s)| {
                    let [lo, hi] = s.tendon_range;
                    let e = |i: usize| p[i] + f * (c[i] - p[i]);
                    [
                        (u[0] + e(0)).clamp(lo, hi),
                        (u[1] + e(1)).clamp(lo, hi),
                        (u[2] + e(2)).clamp(lo, hi),
                    ]
                }),
        );
    }
}
