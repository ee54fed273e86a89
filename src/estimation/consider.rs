//! Consider covariance of the batch smoother: what the errors the graph
//! takes as known do to its optimum.
//!
//! The factor graph's noise is white, but three error sources of the robot
//! are not: the calibration of each section (constant), the random walk of
//! the tendon lengths (slack, creep) and the slowly drifting AHRS biases.
//! White factors cannot represent them: counted once per sample they would
//! average away an error that every sample shares, and the covariance would
//! shrink while the error does not. So the graph keeps only the white
//! noise, and every correlated source becomes a *consider parameter* `p`
//! with prior σ (Schmidt's consider analysis; Tapley, Schutz & Born,
//! *Statistical Orbit Determination*, 2004, §6.9):
//!
//! `∂x*/∂p = −H⁻¹ Jᵀ ∂r̃/∂p` (the optimum's first-order sensitivity,
//! `H = JᵀJ` the whitened information at the optimum), and
//! `Σ_consider = Σ_k σ_k² (∂x*/∂p_k)(∂x*/∂p_k)ᵀ`, added to the marginal
//! covariance `H⁻¹`.
//!
//! Parameters (`K` segments: the anchor phases of the gait, sample `i` in
//! segment `j(i)` at fraction `f(i)` of it, `T_j` its duration):
//!
//! * calibration, per section `[δr, δs, δL]`: the coupling measurement
//!   `FK_c(u)` moves by `J_c δc` (body frame,
//!   [`super::model::relative_jacobians`]), so `∂r/∂c = −J_c`;
//! * tendon walk, per tendon and segment, the increment `ΔW_j` with
//!   `σ = walk·√T_j`; the offset at sample `i` is
//!   `Σ_{m<j(i)} ΔW_m + f(i) ΔW_{j(i)}` (the walk's conditional mean given
//!   the segment ends), `∂r/∂u = −J_u`;
//! * AHRS bias, per IMU and world axis: the turn-on bias `b₀` (σ = `bias`)
//!   and the increments `Δb_j` (σ = `drift·√T_j`), combined like the walk;
//!   `R̃ = Exp(δb) R̃` gives `∂r/∂b = −R̃ᵀ` for `r = Log(R̃ᵀ R)`.
//!
//! The walks' within-segment deviation from the linear interpolation (a
//! Brownian bridge, mean variance `walk² T_j / 6`) is left to the white
//! noise ([`super::runner::smoothers::config`]).

use nalgebra::{DMatrix, Matrix6, Vector3, Vector6};

use super::model::{TangentJac, relative_jacobians};
use super::smoother::{
    BetweenRole, ConsiderModel, Factor, FactorGraph, FactorKind, Key, SmootherError, Values,
    block::BlockSystem,
};
use super::track::Inputs;
use crate::config::model::RobotModel;
use crate::geometry::pipe::Pipe;
use crate::locomotion::gait::End;
use crate::sensors::imu::AhrsSpec;

/// The consider parameters' prior σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sources {
    /// Calibration σ per section `[δr, δs, δL]`.
    pub calibration: Option<[f64; 3]>,
    /// Tendon-length random walk (m/√s).
    pub walk: f64,
    /// AHRS bias and drift (when the graph has orientation factors).
    pub ahrs: Option<AhrsSpec>,
}

/// The gait's anchor phases: per sample its segment and fraction, and each
/// segment's duration (s).
#[derive(Debug, Clone, PartialEq)]
pub struct Segments {
    /// Segment of each sample.
    pub index: Vec<usize>,
    /// Fraction of its segment each sample is at (0 at the segment's first
    /// sample, 1 at the first sample of the next).
    pub fraction: Vec<f64>,
    /// Duration of each segment (s).
    pub duration: Vec<f64>,
}

impl Segments {
    /// Segments of a run: a new one at every change of the anchored disk.
    pub fn of(inputs: &Inputs) -> Self {
        let n = inputs.steps.len();
        let mut starts = vec![0usize];
        for k in 1..n {
            if inputs.steps[k].anchored != inputs.steps[k - 1].anchored {
                starts.push(k);
            }
        }
        let mut index = vec![0; n];
        let mut fraction = vec![0.0; n];
        let mut duration = Vec::with_capacity(starts.len());
        for (j, &s) in starts.iter().enumerate() {
            let e = starts.get(j + 1).copied().unwrap_or(n);
            let len = (e - s).max(1);
            duration.push(len as f64 * inputs.dt);
            for k in s..e {
                index[k] = j;
                fraction[k] = (k - s) as f64 / len as f64;
            }
        }
        Segments {
            index,
            fraction,
            duration,
        }
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.duration.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Weight of segment `m`'s increment in the offset at sample `i`.
    fn weight(&self, i: usize, m: usize) -> f64 {
        let j = self.index[i];
        if m < j {
            1.0
        } else if m == j {
            self.fraction[i]
        } else {
            0.0
        }
    }
}

/// The parameter list: (σ, what it is).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Param {
    Calib {
        section: usize,
        comp: usize,
    },
    Walk {
        segment: usize,
        tendon: usize,
    },
    BiasStart {
        disk: usize,
        axis: usize,
    },
    BiasStep {
        disk: usize,
        segment: usize,
        axis: usize,
    },
}

fn params(model: &RobotModel, seg: &Segments, src: &Sources) -> Vec<(f64, Param)> {
    let n = model.sections.len();
    let mut out = Vec::new();
    if let Some(c) = src.calibration {
        for section in 0..n {
            for (comp, s) in c.iter().enumerate() {
                if *s > 0.0 {
                    out.push((*s, Param::Calib { section, comp }));
                }
            }
        }
    }
    if src.walk > 0.0 {
        for (segment, t) in seg.duration.iter().enumerate() {
            for tendon in 0..3 * n {
                out.push((src.walk * t.sqrt(), Param::Walk { segment, tendon }));
            }
        }
    }
    if let Some(a) = src.ahrs {
        for disk in 0..2 {
            for axis in 0..3 {
                if a.bias[axis] > 0.0 {
                    out.push((a.bias[axis], Param::BiasStart { disk, axis }));
                }
                if a.drift[axis] > 0.0 {
                    for (segment, t) in seg.duration.iter().enumerate() {
                        out.push((
                            a.drift[axis] * t.sqrt(),
                            Param::BiasStep {
                                disk,
                                segment,
                                axis,
                            },
                        ));
                    }
                }
            }
        }
    }
    out
}

/// Per sample, the bottom and the top disk's 6 × 6 covariance.
pub type PerDisk = (Vec<Matrix6<f64>>, Vec<Matrix6<f64>>);

/// The consider parameters of a run and their effect on the graph's
/// residuals.
#[derive(Debug, Clone)]
pub struct Consider {
    model: RobotModel,
    inputs: Inputs,
    seg: Segments,
    list: Vec<(f64, Param)>,
}

impl Consider {
    /// The parameters of `src` for a run with these inputs.
    pub fn new(model: &RobotModel, inputs: &Inputs, src: &Sources) -> Self {
        let seg = Segments::of(inputs);
        let list = params(model, &seg, src);
        Consider {
            model: model.clone(),
            inputs: inputs.clone(),
            seg,
            list,
        }
    }

    fn index_of(&self, p: &Param) -> Option<usize> {
        self.list.iter().position(|(_, q)| q == p)
    }
}

impl ConsiderModel for Consider {
    fn len(&self) -> usize {
        self.list.len()
    }

    fn sigma(&self, k: usize) -> f64 {
        self.list[k].0
    }

    fn accumulate(
        &self,
        factors: &[Factor],
        values: &Values,
        pipe: Option<&Pipe>,
        offset: usize,
        g: &mut DMatrix<f64>,
    ) {
        let layout = values.layout;
        let d = layout.dim();
        let ns = self.model.sections.len();
        let seg = &self.seg;
        let mut jt = TangentJac::zeros(3 * ns);
        let mut jc = TangentJac::zeros(3 * ns);
        for f in factors {
            // (param, ∂r/∂p) pairs of this factor
            let mut dr: Vec<(usize, Vector6<f64>)> = Vec::new();
            match &f.kind {
                FactorKind::BetweenPose {
                    role: BetweenRole::Coupling,
                    from,
                    ..
                }
                | FactorKind::WalkCoupling { from, .. } => {
                    let i = offset + from.sample;
                    let Some(step) = self.inputs.steps.get(i) else {
                        continue;
                    };
                    relative_jacobians(
                        &self.model.sections,
                        End::Bottom,
                        &step.commanded,
                        &[],
                        &mut jt,
                        Some(&mut jc),
                    );
                    for (k, (_, p)) in self.list.iter().enumerate() {
                        let v: Vector6<f64> = match *p {
                            Param::Calib { section, comp } => -jc.column(3 * section + comp),
                            Param::Walk { segment, tendon } => {
                                let w = seg.weight(i, segment);
                                if w == 0.0 {
                                    continue;
                                }
                                -jt.column(tendon) * w
                            }
                            _ => continue,
                        };
                        dr.push((k, v));
                    }
                }
                FactorKind::Rotation { key, measured } => {
                    let i = offset + key.sample;
                    if i >= seg.index.len() {
                        continue;
                    }
                    let disk = usize::from(key.disk == End::Top);
                    let rzt = measured.inverse().to_rotation_matrix().into_inner();
                    for axis in 0..3 {
                        let col = -(rzt * Vector3::ith(axis, 1.0));
                        let v = Vector6::new(col.x, col.y, col.z, 0.0, 0.0, 0.0);
                        if let Some(k) = self.index_of(&Param::BiasStart { disk, axis }) {
                            dr.push((k, v));
                        }
                        for segment in 0..=seg.index[i] {
                            let w = seg.weight(i, segment);
                            if w == 0.0 {
                                continue;
                            }
                            if let Some(k) = self.index_of(&Param::BiasStep {
                                disk,
                                segment,
                                axis,
                            }) {
                                dr.push((k, v * w));
                            }
                        }
                    }
                }
                _ => continue,
            }
            if dr.is_empty() {
                continue;
            }
            let Some(lin) = f.linearize(values, pipe) else {
                continue;
            };
            let r = f.residual(values, pipe).unwrap_or_else(Vector6::zeros);
            let sw = f.robust.weight(f.noise.whiten(&r).norm()).sqrt();
            for (k, v) in dr {
                let wv = f.noise.whiten(&v) * sw;
                for (key, blk) in lin.blocks.iter().flatten() {
                    let Some(off) = layout.offset(key) else {
                        continue;
                    };
                    let base = key_sample(key) * d + off;
                    for c in 0..key.dim() {
                        let mut acc = 0.0;
                        for row in 0..lin.dim {
                            acc += blk[(row, c)] * wv[row];
                        }
                        g[(base + c, k)] += acc;
                    }
                }
            }
        }
    }
}

/// Consider covariances (6 × 6, rotation first) of the bottom and top pose
/// at every sample of `graph`'s optimum `values` (`graph` built from the
/// inputs `consider` was made with).
pub fn covariances(
    graph: &FactorGraph,
    values: &Values,
    consider: &Consider,
) -> Result<PerDisk, SmootherError> {
    let n = graph.len();
    let d = values.layout.dim();
    let zero = (vec![Matrix6::zeros(); n], vec![Matrix6::zeros(); n]);
    if consider.len() == 0 || n == 0 {
        return Ok(zero);
    }
    // g[k] = Jᵀ ∂r̃/∂p_k
    let mut g = DMatrix::<f64>::zeros(n * d, consider.len());
    consider.accumulate(graph.factors(), values, graph.pipe(), 0, &mut g);
    let mut sys = BlockSystem::zeros(n, d);
    graph.linearize(values, &mut sys)?;
    let chol = sys
        .factor(0.0)
        .map_err(|sample| SmootherError::NotPositiveDefinite { sample })?;
    let (mut cb, mut ct) = zero;
    let mut col = vec![0.0; n * d];
    for k in 0..consider.len() {
        let sigma = consider.sigma(k);
        col.copy_from_slice(g.column(k).as_slice());
        chol.solve_in_place(&mut col);
        // ∂x*/∂p = −H⁻¹ g: the sign cancels in the outer product
        for i in 0..n {
            let b = Vector6::from_column_slice(&col[i * d..i * d + 6]);
            let t = Vector6::from_column_slice(&col[i * d + 6..i * d + 12]);
            cb[i] += b * b.transpose() * (sigma * sigma);
            ct[i] += t * t.transpose() * (sigma * sigma);
        }
    }
    Ok((cb, ct))
}

fn key_sample(k: &Key) -> usize {
    k.sample()
}
