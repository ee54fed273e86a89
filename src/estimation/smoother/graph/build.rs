//! Building the graph from samples (the per-sample factors, the coupling
//! covariance and the dead-reckoned initial values of the [`super`] module
//! docs): [`build_graph`] for a batch, and the steps the fixed-lag
//! smoother shares ([`prior_factors`], [`append_sample`], [`predict`]).

use nalgebra::{DMatrix, Isometry3};

use super::factor_graph::FactorGraph;
use super::validate::{bad, iso_finite};
use crate::config::model::RobotModel;
use crate::estimation::smoother::config::SmootherConfig;
use crate::estimation::smoother::error::SmootherError;
use crate::estimation::smoother::factors::{BetweenRole, Factor, FactorKind};
use crate::estimation::smoother::noise::Gaussian;
use crate::estimation::smoother::robust::Robust;
use crate::estimation::smoother::sample::GraphSample;
use crate::estimation::smoother::variables::{
    CalibKey, Layout, PoseKey, SampleState, Values, WalkKey, b, g, t,
};
use crate::geometry::pipe::Pipe;
use crate::kinematics;
use crate::locomotion::gait::End;

/// The PCC coupling measurement `FK(u)` and its covariance (module docs).
pub fn coupling(
    model: &RobotModel,
    tendons: &[[f64; 3]],
    cfg: &SmootherConfig,
) -> Result<(Isometry3<f64>, Gaussian), SmootherError> {
    let (fk, j) = kinematics::tip_jacobian(&model.sections, tendons, &Isometry3::identity())
        .map_err(|e| bad("tendons", tendons.len(), &e.to_string()))?;
    let rt = fk.rotation.inverse().to_rotation_matrix().into_inner();
    let cols = j.ncols();
    let mut ju = DMatrix::<f64>::zeros(6, cols);
    for c in 0..cols {
        let v = nalgebra::Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
        let w = nalgebra::Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
        let (wb, vb) = (rt * w, rt * v);
        for r in 0..3 {
            ju[(r, c)] = wb[r];
            ju[(3 + r, c)] = vb[r];
        }
    }
    let s2 = cfg.actuator_sigma * cfg.actuator_sigma;
    let mut cov = &ju * ju.transpose() * s2;
    for (k, f) in cfg.coupling_floor.iter().enumerate() {
        cov[(k, k)] += f * f;
    }
    if let Some(c) = cfg.calibration {
        let n = model.sections.len();
        let mut jt = crate::estimation::model::TangentJac::zeros(3 * n);
        let mut jc = crate::estimation::model::TangentJac::zeros(3 * n);
        crate::estimation::model::relative_jacobians(
            &model.sections,
            End::Bottom,
            tendons,
            &[],
            &mut jt,
            Some(&mut jc),
        );
        for col in 0..3 * n {
            let v = jc.column(col);
            cov += v * v.transpose() * (c[col % 3] * c[col % 3]);
        }
    }
    Ok((fk, Gaussian::from_covariance(&cov)?))
}

/// IMU-aided dead-reckoning step (the initial values): the anchored disk
/// keeps its pose and the free one follows `FK(u)`. When the anchored end
/// changes (`previous` is the end anchored at the previous sample), the
/// new anchor takes its IMU orientation (if finite) at its dead-reckoned
/// position, at this sample and, so that the anchor factor holds, in
/// `prev`; orientation drift then does not accumulate across cycles and the
/// first linearisation is close to the optimum.
pub fn predict(
    prev: &mut SampleState,
    previous: End,
    s: &GraphSample,
    fk: &Isometry3<f64>,
) -> SampleState {
    let imu = match s.anchored {
        End::Bottom => s.imu_bottom,
        End::Top => s.imu_top,
    };
    if s.anchored != previous
        && let Some(q) = imu.filter(finite_quat)
    {
        match s.anchored {
            End::Bottom => prev.bottom.rotation = q,
            End::Top => prev.top.rotation = q,
        }
    }
    let mut out = *prev;
    match s.anchored {
        End::Bottom => out.top = out.bottom * fk,
        End::Top => out.bottom = out.top * fk.inverse(),
    }
    out
}

fn finite_quat(q: &nalgebra::UnitQuaternion<f64>) -> bool {
    q.coords.iter().all(|v| v.is_finite())
}

/// Everything [`append_sample`] needs besides the sample.
pub(crate) struct SampleContext<'a> {
    pub model: &'a RobotModel,
    pub cfg: &'a SmootherConfig,
    pub dt: f64,
    pub pipe: Option<&'a Pipe>,
    pub layout: Layout,
}

/// Check a sample's shape and values.
pub(crate) fn check_sample(
    model: &RobotModel,
    i: usize,
    s: &GraphSample,
) -> Result<(), SmootherError> {
    if model.sections.is_empty() {
        return Err(bad(
            "model",
            &model.name,
            "a robot needs at least one section",
        ));
    }
    if s.tendons.len() != model.sections.len() {
        return Err(SmootherError::SectionCount {
            sample: i,
            expected: model.sections.len(),
            got: s.tendons.len(),
        });
    }
    if !s.tendons.iter().flatten().all(|v| v.is_finite()) {
        return Err(bad(
            format!("sample {i} tendons"),
            &s.tendons,
            "lengths must be finite",
        ));
    }
    Ok(())
}

/// Append the factors of sample `i` (local index; `i = 0` has no
/// predecessor and gets no anchor or gyro factors). Returns `FK(u_i)` and
/// the number of skipped (non-finite) sensor readings.
pub(crate) fn append_sample(
    ctx: &SampleContext<'_>,
    i: usize,
    s: &GraphSample,
    out: &mut Vec<Factor>,
) -> Result<(Isometry3<f64>, usize), SmootherError> {
    check_sample(ctx.model, i, s)?;
    let fk = push_coupling(ctx, i, s, out)?;
    push_walk_steps(ctx, i, out)?;
    if i > 0 {
        push_anchor(ctx.cfg, i, s.anchored, out)?;
    }
    let mut skipped = push_imu(ctx.cfg, i, s, out)?;
    if ctx.layout.bias && i > 0 {
        skipped += push_gyro(ctx, i, s, out)?;
    }
    if let Some(pipe) = ctx.pipe {
        push_wall(ctx, pipe, i, s, out)?;
    }
    Ok((fk, skipped))
}

/// The PCC coupling `B(i) → T(i)` (with walk variables, the walk
/// coupling); returns `FK(u_i)`.
fn push_coupling(
    ctx: &SampleContext<'_>,
    i: usize,
    s: &GraphSample,
    out: &mut Vec<Factor>,
) -> Result<Isometry3<f64>, SmootherError> {
    let (fk, noise) = coupling(ctx.model, &s.tendons, ctx.cfg)?;
    let kind = if ctx.layout.calib > 0 {
        FactorKind::CalibratedCoupling {
            from: b(i),
            to: t(i),
            sections: std::sync::Arc::new(ctx.model.sections.clone()),
            tendons: s.tendons.clone(),
            walk: ctx.layout.walk > 0,
        }
    } else if ctx.layout.walk > 0 {
        FactorKind::WalkCoupling {
            from: b(i),
            to: t(i),
            sections: std::sync::Arc::new(ctx.model.sections.clone()),
            tendons: s.tendons.clone(),
        }
    } else {
        FactorKind::BetweenPose {
            role: BetweenRole::Coupling,
            from: b(i),
            to: t(i),
            measured: fk,
        }
    };
    out.push(Factor {
        kind,
        noise,
        robust: ctx.cfg.coupling_robust,
    });
    Ok(fk)
}

/// With walk variables and `i ≥ 1`, the walk steps `W_k(i−1) → W_k(i)`;
/// with calibration variables, the calibration steps `C_k(i−1) → C_k(i)`.
fn push_walk_steps(
    ctx: &SampleContext<'_>,
    i: usize,
    out: &mut Vec<Factor>,
) -> Result<(), SmootherError> {
    if let (Some(walk), true) = (ctx.cfg.walk, i > 0) {
        let step = Gaussian::isotropic(3, walk * ctx.dt.sqrt())?;
        for section in 0..ctx.layout.walk {
            out.push(Factor {
                kind: FactorKind::WalkStep {
                    from: WalkKey {
                        section,
                        sample: i - 1,
                    },
                    to: WalkKey { section, sample: i },
                },
                noise: step.clone(),
                robust: Robust::None,
            });
        }
    }
    if let (Some(c), true) = (ctx.cfg.calibration_variables, i > 0) {
        let step = Gaussian::from_sigmas(&c.map(|x| x * CALIB_STEP))?;
        for section in 0..ctx.layout.calib {
            out.push(Factor {
                kind: FactorKind::CalibStep {
                    from: CalibKey {
                        section,
                        sample: i - 1,
                    },
                    to: CalibKey { section, sample: i },
                },
                noise: step.clone(),
                robust: Robust::None,
            });
        }
    }
    Ok(())
}

/// σ of a calibration step `C_k(i) − C_k(i−1)` relative to the
/// calibration's prior σ: the calibration is a constant of the run, and the
/// per-sample copies that keep the normal equations block-tridiagonal are
/// tied by steps this tight (over 10⁴ samples they may drift by 1 % of the
/// prior σ). Much tighter steps would cost precision: their information,
/// `10⁸/σ²`, already exceeds what the data say about the calibration by
/// about 10⁵, which the Cholesky factor carries at ~10⁻¹¹ relative error.
pub const CALIB_STEP: f64 = 1e-4;

/// The anchor `A(i−1) → A(i)` of the disk `a` anchored at sample `i ≥ 1`.
fn push_anchor(
    cfg: &SmootherConfig,
    i: usize,
    a: End,
    out: &mut Vec<Factor>,
) -> Result<(), SmootherError> {
    out.push(Factor {
        kind: FactorKind::BetweenPose {
            role: BetweenRole::Anchor,
            from: PoseKey::new(a, i - 1),
            to: PoseKey::new(a, i),
            measured: Isometry3::identity(),
        },
        noise: Gaussian::from_sigmas(&cfg.anchor_sigmas)?,
        robust: Robust::None,
    });
    Ok(())
}

/// The IMU (or, with AHRS biases, AHRS) orientation factors of the disks
/// with a reading; returns the number of skipped non-finite readings.
fn push_imu(
    cfg: &SmootherConfig,
    i: usize,
    s: &GraphSample,
    out: &mut Vec<Factor>,
) -> Result<usize, SmootherError> {
    let mut skipped = 0;
    for (disk, q) in [(End::Bottom, &s.imu_bottom), (End::Top, &s.imu_top)] {
        if let Some(q) = q {
            if finite_quat(q) {
                let key = PoseKey::new(disk, i);
                out.push(Factor {
                    kind: match cfg.ahrs_bias {
                        Some(_) => FactorKind::AhrsRotation {
                            key,
                            bias: g(disk, i),
                            measured: *q,
                        },
                        None => FactorKind::Rotation { key, measured: *q },
                    },
                    noise: Gaussian::from_sigmas(&cfg.imu_sigmas)?,
                    robust: cfg.imu_robust,
                });
            } else {
                skipped += 1;
            }
        }
    }
    Ok(skipped)
}

/// With bias variables and `i ≥ 1`, per disk: the gyro factor (when its
/// rate is given) and the bias random walk `G(i−1) → G(i)`; returns the
/// number of skipped non-finite rates.
fn push_gyro(
    ctx: &SampleContext<'_>,
    i: usize,
    s: &GraphSample,
    out: &mut Vec<Factor>,
) -> Result<usize, SmootherError> {
    let cfg = ctx.cfg;
    let mut skipped = 0;
    let gyro_sigma = cfg.gyro_noise_density * ctx.dt.sqrt();
    let walk = match cfg.ahrs_bias {
        Some(a) => Gaussian::from_sigmas(&a.walk.map(|w| w * ctx.dt.sqrt()))?,
        None => Gaussian::isotropic(3, cfg.bias_walk * ctx.dt.sqrt())?,
    };
    for (disk, w) in [(End::Bottom, &s.gyro_bottom), (End::Top, &s.gyro_top)] {
        if let Some(w) = w {
            if w.iter().all(|v| v.is_finite()) {
                out.push(Factor {
                    kind: FactorKind::Gyro {
                        from: PoseKey::new(disk, i - 1),
                        to: PoseKey::new(disk, i),
                        bias: g(disk, i - 1),
                        omega: *w,
                        dt: ctx.dt,
                    },
                    noise: Gaussian::isotropic(3, gyro_sigma)?,
                    robust: cfg.gyro_robust,
                });
            } else {
                skipped += 1;
            }
        }
        out.push(Factor {
            kind: FactorKind::BiasWalk {
                from: g(disk, i - 1),
                to: g(disk, i),
            },
            noise: walk.clone(),
            robust: Robust::None,
        });
    }
    Ok(skipped)
}

/// Wall contact of each disk flagged as on the wall: its centre's distance
/// from the centreline is `R_pipe − r_body` (the first section's body
/// radius for the bottom disk, the last one's for the top disk); and of
/// each touching body point, `R_pipe − radius`.
fn push_wall(
    ctx: &SampleContext<'_>,
    pipe: &Pipe,
    i: usize,
    s: &GraphSample,
    out: &mut Vec<Factor>,
) -> Result<(), SmootherError> {
    let n = ctx.model.sections.len();
    for (disk, on, sec) in [
        (End::Bottom, s.wall_bottom, 0),
        (End::Top, s.wall_top, n - 1),
    ] {
        if on {
            out.push(Factor {
                kind: FactorKind::Wall {
                    key: PoseKey::new(disk, i),
                    offset: nalgebra::Vector3::zeros(),
                    distance: pipe.radius - ctx.model.sections[sec].body_radius,
                },
                noise: Gaussian::isotropic(1, ctx.cfg.wall_sigma)?,
                robust: Robust::None,
            });
        }
    }
    for c in &s.contacts {
        if !(c.offset.iter().all(|v| v.is_finite()) && c.radius.is_finite() && c.radius >= 0.0) {
            return Err(bad(
                format!("sample {i} wall contact"),
                format!("{c:?}"),
                "offset and radius must be finite, radius ≥ 0",
            ));
        }
        out.push(Factor {
            kind: FactorKind::Wall {
                key: PoseKey::new(c.disk, i),
                offset: c.offset,
                distance: pipe.radius - c.radius,
            },
            noise: Gaussian::isotropic(1, ctx.cfg.wall_sigma)?,
            robust: Robust::None,
        });
    }
    Ok(())
}

/// The prior factors of the first sample: `B(0)` pose prior and, with
/// walks, calibrations or biases, their zero-mean priors.
pub(crate) fn prior_factors(
    prior: &Isometry3<f64>,
    cfg: &SmootherConfig,
    layout: Layout,
    out: &mut Vec<Factor>,
) -> Result<(), SmootherError> {
    if !iso_finite(prior) {
        return Err(bad("prior", prior, "must be finite"));
    }
    out.push(Factor {
        kind: FactorKind::PriorPose {
            key: b(0),
            measured: *prior,
        },
        noise: Gaussian::from_sigmas(&cfg.prior_sigmas)?,
        robust: Robust::None,
    });
    for section in 0..layout.walk {
        // the walk starts at zero: the commanded lengths are exact at first
        out.push(Factor {
            kind: FactorKind::PriorWalk {
                key: WalkKey { section, sample: 0 },
            },
            noise: Gaussian::isotropic(3, 1e-9)?,
            robust: Robust::None,
        });
    }
    if let Some(c) = cfg.calibration_variables {
        // the calibration's prior: the nominal model, within its tolerance
        for section in 0..layout.calib {
            out.push(Factor {
                kind: FactorKind::PriorCalib {
                    key: CalibKey { section, sample: 0 },
                },
                noise: Gaussian::from_sigmas(&c)?,
                robust: Robust::None,
            });
        }
    }
    if layout.bias {
        for disk in [End::Bottom, End::Top] {
            out.push(Factor {
                kind: FactorKind::PriorBias {
                    key: g(disk, 0),
                    measured: nalgebra::Vector3::zeros(),
                },
                noise: match cfg.ahrs_bias {
                    Some(a) => Gaussian::from_sigmas(&a.prior)?,
                    None => Gaussian::isotropic(3, cfg.bias_prior_sigma)?,
                },
                robust: Robust::None,
            });
        }
    }
    Ok(())
}

/// The walk and calibration variables cover every section of the model.
pub(crate) fn check_sections(
    cfg: &SmootherConfig,
    model: &RobotModel,
) -> Result<(), SmootherError> {
    let n = model.sections.len();
    if cfg.walk.is_some() && cfg.walk_sections != n {
        return Err(bad(
            "walk_sections",
            cfg.walk_sections,
            "must equal the model's number of sections",
        ));
    }
    if cfg.calibration_variables.is_some() && cfg.calib_sections != n {
        return Err(bad(
            "calib_sections",
            cfg.calib_sections,
            "must equal the model's number of sections",
        ));
    }
    Ok(())
}

/// Build the smoother's factor graph (module docs) for `samples` taken
/// every `dt` seconds, with the prior `prior` on the first bottom pose.
/// Wall factors need `pipe`; without one, the wall flags are ignored.
/// Non-finite IMU readings are skipped.
pub fn build_graph(
    model: &RobotModel,
    samples: &[GraphSample],
    dt: f64,
    prior: &Isometry3<f64>,
    cfg: &SmootherConfig,
    pipe: Option<&Pipe>,
) -> Result<FactorGraph, SmootherError> {
    cfg.validate()?;
    if samples.is_empty() {
        return Err(SmootherError::Empty);
    }
    check_sections(cfg, model)?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(bad("dt", dt, "must be finite and > 0"));
    }
    let layout = cfg.layout();
    let ctx = SampleContext {
        model,
        cfg,
        dt,
        pipe,
        layout,
    };
    let mut factors = Vec::with_capacity(samples.len() * 6);
    prior_factors(prior, cfg, layout, &mut factors)?;
    let mut states: Vec<SampleState> = Vec::with_capacity(samples.len());
    for (i, s) in samples.iter().enumerate() {
        let (fk, _) = append_sample(&ctx, i, s, &mut factors)?;
        let state = match states.last_mut() {
            None => SampleState::new(*prior, prior * fk),
            Some(prev) => predict(prev, samples[i - 1].anchored, s, &fk),
        };
        states.push(state);
    }
    FactorGraph::new(
        Values {
            layout,
            samples: states,
        },
        factors,
        None,
        pipe.cloned(),
        dt,
    )
}
