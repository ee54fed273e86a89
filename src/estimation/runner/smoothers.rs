//! The factor-graph smoothers as estimators of a run: the batch
//! [`smoother`](crate::estimation::smoother) over every sample (`smoother`) and the
//! online fixed-lag smoother (`fixed_lag`, an estimate at every sample from
//! the samples up to it).
//!
//! The graph sees what the other estimators see ([`Inputs`]): the commanded
//! lengths, the anchored disk, the known initial pose and the IMU readings,
//! turned into disk orientations (`R_disk = R̃_imu · R_mountᵀ`) and disk body
//! rates (`ω_disk = R_mount · ω̃_imu`). Its noise comes from the scene
//! ([`config`]).

use nalgebra::Matrix6;

use crate::config::model::RobotModel;
use crate::estimation::config::{EstimatorsSpec, SmootherSpec};
use crate::estimation::smoother::{
    AhrsBias, FactorGraph, FixedLag, GraphSample, LmOptions, SmootherConfig, SmootherError,
    WallContact, build_graph,
};
use crate::estimation::track::{Estimate, Inputs, Track};
use crate::geometry::pipe::Pipe;
use crate::locomotion::gait::End;
use crate::sensors::imu::{ImuData, ImuSpec};

/// The [`SmootherConfig`] of a scene.
///
/// * actuator σ: `√(σ_n² + σ_w² T/2)`, the white noise plus the mean
///   variance of the tendon-length random walk over the run (duration `T`);
/// * AHRS bias variables (unless the gyro is used or the scene turns them
///   off): prior σ = the model's `ahrs.bias`, walk = `ahrs.drift`;
/// * IMU factor σ: [`SmootherSpec::imu_sigma`], or from the IMU model: its
///   white noise `ahrs.noise` with bias variables, else
///   `√(noise² + bias² + drift² T/3)` (the AHRS error's variance averaged
///   over the run), the largest axis on every axis;
/// * the gyro figures from the IMU model's gyroscope (bias walk per √s:
///   `bias_instability/√100 s`, as [`crate::sensors::imu`] simulates it);
/// * calibration: [`SmootherSpec::calibration`], else the ESKF's prior: as
///   variables with [`SmootherSpec::calibration_states`] (1 to 3
///   sections), else a consider parameter, else folded into the couplings.
pub fn config(
    spec: &EstimatorsSpec,
    imu: Option<&ImuSpec>,
    duration: f64,
    segment: f64,
    sections: usize,
) -> SmootherConfig {
    let s: &SmootherSpec = &spec.smoother;
    let mut cfg = SmootherConfig::default();
    let t = duration.max(0.0);
    // with consider parameters the walks' segment-to-segment part is
    // theirs; the white part keeps the within-segment bridge (T̄/6)
    let walk_vars = s.walk_states
        && spec.actuator_walk > 0.0
        && (1..=crate::estimation::smoother::variables::MAX_WALK_SECTIONS).contains(&sections);
    if walk_vars {
        cfg.walk = Some(spec.actuator_walk);
        cfg.walk_sections = sections;
    }
    let (walk_t, drift_t) = match (walk_vars, s.consider) {
        // the walk is a variable: the coupling keeps the white noise only
        (true, true) => (0.0, segment / 6.0),
        (true, false) => (0.0, t / 3.0),
        (false, true) => (segment / 6.0, segment / 6.0),
        (false, false) => (t / 2.0, t / 3.0),
    };
    cfg.actuator_sigma = (spec.actuator_noise.powi(2) + spec.actuator_walk.powi(2) * walk_t)
        .sqrt()
        .max(1e-9);
    cfg.coupling_floor = [
        s.coupling_floor[0],
        s.coupling_floor[0],
        s.coupling_floor[0],
        s.coupling_floor[1],
        s.coupling_floor[1],
        s.coupling_floor[1],
    ];
    let calibration = s
        .calibration
        .or(spec.eskf.calibration)
        .filter(|c| c.iter().any(|x| *x > 0.0));
    let calib_vars = s.calibration_states
        && (1..=crate::estimation::smoother::variables::MAX_WALK_SECTIONS).contains(&sections);
    match calibration {
        Some(c) if calib_vars => {
            // a σ of 0 (a parameter known exactly) as a tight prior
            cfg.calibration_variables = Some(c.map(|x| x.max(1e-9)));
            cfg.calib_sections = sections;
        }
        Some(c) if !s.consider => cfg.calibration = Some(c),
        _ => {}
    }
    cfg.imu_robust = s.kernel;
    cfg.prior_sigmas = [
        s.prior_sigma[0],
        s.prior_sigma[0],
        s.prior_sigma[0],
        s.prior_sigma[1],
        s.prior_sigma[1],
        s.prior_sigma[1],
    ];
    cfg.use_gyro = s.use_gyro && imu.is_some_and(|m| m.kind.raw());
    cfg.ahrs_bias = imu
        .filter(|m| s.ahrs_bias && !cfg.use_gyro && m.kind.orientation())
        .map(|m| AhrsBias {
            prior: m.model.ahrs.bias.map(|x| x.max(1e-9)),
            walk: m.model.ahrs.drift.map(|x| x.max(1e-12)),
        });
    cfg.imu_sigmas = match (s.imu_sigma, imu) {
        (Some(v), _) => v,
        (None, Some(m)) if cfg.ahrs_bias.is_some() => m.model.ahrs.noise.map(|x| x.max(1e-6)),
        (None, Some(m)) => {
            let a = &m.model.ahrs;
            let bias = if s.consider { 0.0 } else { 1.0 };
            let worst = (0..3)
                .map(|k| {
                    (a.noise[k].powi(2) + bias * a.bias[k].powi(2) + a.drift[k].powi(2) * drift_t)
                        .sqrt()
                })
                .fold(0.0, f64::max)
                .max(1e-6);
            [worst; 3]
        }
        (None, None) => cfg.imu_sigmas,
    };
    if let Some(m) = imu {
        let g = &m.model.gyro;
        cfg.gyro_noise_density = g.noise_density.max(1e-9);
        cfg.bias_prior_sigma = g.bias_initial.max(1e-9);
        cfg.bias_walk = (g.bias_instability / 10.0).max(1e-12);
    }
    cfg.window = s.window;
    cfg.lm = LmOptions {
        max_iterations: s.max_iterations,
        relative_tolerance: s.tolerance,
        gradient_tolerance: s.gradient_tolerance,
        ..cfg.lm
    };
    cfg.lag_lm = LmOptions {
        max_iterations: s.lag_iterations,
        ..cfg.lag_lm
    };
    cfg.relinearize = s.relinearize;
    cfg
}

/// The graph's per-sample inputs: commanded lengths, anchored disk, disk
/// orientations (when the IMU gives them), disk rates (raw IMU, when the
/// config uses the gyro), and the wall flag on the anchored disk when
/// `wall`; and the number of orientation readings missing (lost, NaN or
/// never arrived), which get no factor.
pub fn samples(
    inputs: &Inputs,
    imu: Option<(&ImuSpec, &ImuData)>,
    use_gyro: bool,
    wall: Option<&RobotModel>,
) -> (Vec<GraphSample>, usize) {
    let mut skipped = 0;
    let mut list = Vec::with_capacity(inputs.steps.len());
    for (k, step) in inputs.steps.iter().enumerate() {
        let mut g = GraphSample::new(step.anchored, step.commanded.clone());
        if let Some((spec, data)) = imu {
            let orientation = spec.kind.orientation();
            let rates = use_gyro && spec.kind.raw();
            let mut read = |d: usize| {
                let r = data.disk(d).get(k);
                let q = r.and_then(|r| r.orientation());
                if orientation && q.is_none() {
                    skipped += 1;
                }
                let mount = spec.mount(d);
                (
                    q.filter(|_| orientation)
                        .map(|q| crate::estimation::baseline::disk_orientation(&q, mount)),
                    r.and_then(|r| r.gyro())
                        .filter(|_| rates)
                        .map(|w| mount.rotation * w),
                )
            };
            (g.imu_bottom, g.gyro_bottom) = read(0);
            (g.imu_top, g.gyro_top) = read(1);
        }
        if let (Some(model), Some(link)) = (wall, step.halt_link)
            && let Some(c) = halt_contact(model, step.anchored, &step.commanded, link)
        {
            g.contacts.push(c);
        }
        list.push(g);
    }
    (list, skipped)
}

/// The wall contact of the body `link` ([`crate::locomotion::body`]
/// order) that halted a cycle: its centre (a capsule's midpoint, a
/// disk's centre) by the nominal model at the commanded lengths, in the
/// frame of the disk that anchors there (`anchored`, the end that just
/// reached the wall), and its radius. `None` for an unknown link or lengths
/// the model cannot take.
pub fn halt_contact(
    model: &RobotModel,
    anchored: End,
    commanded: &[[f64; 3]],
    link: usize,
) -> Option<WallContact> {
    let chain =
        crate::kinematics::forward(&model.sections, commanded, &nalgebra::Isometry3::identity())
            .ok()?;
    let tip = chain.tip();
    let n = model.sections.len();
    let (point, radius) = if link == 0 {
        (
            nalgebra::Vector3::zeros(),
            model.sections.first()?.body_radius,
        )
    } else {
        let mut index = 1;
        let mut found = None;
        for (k, s) in model.sections.iter().enumerate() {
            let links = s.links;
            if link < index + links {
                let j = (link - index) as f64;
                let a = chain.arc_pose(k, j / links as f64).translation.vector;
                let b = chain
                    .arc_pose(k, (j + 1.0) / links as f64)
                    .translation
                    .vector;
                found = Some(((a + b) / 2.0, s.body_radius));
                break;
            }
            index += links;
            if s.link_length > 0.0 {
                if link == index {
                    let p = chain.link_pose(k, 0.5, s.link_length).translation.vector;
                    found = Some((p, s.body_radius));
                    break;
                }
                index += 1;
            }
        }
        match found {
            Some(f) => f,
            None if link == index => (
                tip.translation.vector,
                model.sections.get(n - 1)?.body_radius,
            ),
            None => return None,
        }
    };
    let offset = match anchored {
        End::Bottom => point,
        End::Top => (tip.inverse() * nalgebra::Point3::from(point)).coords,
    };
    Some(WallContact {
        disk: anchored,
        offset,
        radius,
    })
}

/// Everything needed to build a run's graph.
#[derive(Debug, Clone, Copy)]
pub struct Problem<'a> {
    /// The nominal model.
    pub model: &'a RobotModel,
    /// The estimator inputs.
    pub inputs: &'a Inputs,
    /// The IMUs and their readings.
    pub imu: Option<(&'a ImuSpec, &'a ImuData)>,
    /// The pipe (for wall factors).
    pub pipe: Option<&'a Pipe>,
    /// The scene's estimator options.
    pub spec: &'a EstimatorsSpec,
}

impl Problem<'_> {
    fn duration(&self) -> f64 {
        self.inputs.dt * self.inputs.steps.len().saturating_sub(1) as f64
    }

    /// The smoother configuration.
    pub fn config(&self) -> SmootherConfig {
        let seg = crate::estimation::consider::Segments::of(self.inputs);
        let mean = seg.duration.iter().sum::<f64>() / seg.len().max(1) as f64;
        config(
            self.spec,
            self.imu.map(|(s, _)| s),
            self.duration(),
            mean,
            self.model.sections.len(),
        )
    }

    /// The consider sources of the scene (none unless
    /// [`SmootherSpec::consider`]).
    pub fn sources(&self) -> Option<crate::estimation::consider::Sources> {
        self.sources_for(&self.config())
    }

    fn sources_for(&self, cfg: &SmootherConfig) -> Option<crate::estimation::consider::Sources> {
        let s = &self.spec.smoother;
        s.consider.then(|| crate::estimation::consider::Sources {
            // calibration variables carry the calibration themselves
            calibration: if cfg.calibration_variables.is_some() {
                None
            } else {
                s.calibration.or(self.spec.eskf.calibration)
            },
            // walk variables carry the walk themselves
            walk: if cfg.walk.is_some() {
                0.0
            } else {
                self.spec.actuator_walk
            },
            // estimated AHRS biases are variables, not consider parameters
            ahrs: self
                .imu
                .filter(|(m, _)| m.kind.orientation() && cfg.ahrs_bias.is_none())
                .map(|(m, _)| m.model.ahrs),
        })
    }

    fn samples(&self, cfg: &SmootherConfig) -> (Vec<GraphSample>, usize) {
        samples(
            self.inputs,
            self.imu,
            cfg.use_gyro,
            (self.spec.smoother.wall && self.pipe.is_some()).then_some(self.model),
        )
    }

    /// The batch graph (what `--export-graph` writes).
    pub fn graph(&self) -> Result<FactorGraph, SmootherError> {
        Ok(self.build(&self.config())?.0)
    }

    /// The batch graph of `cfg` and the number of missing readings.
    fn build(&self, cfg: &SmootherConfig) -> Result<(FactorGraph, usize), SmootherError> {
        let (samples, skipped) = self.samples(cfg);
        let graph = build_graph(
            self.model,
            &samples,
            self.inputs.dt,
            &self.inputs.initial,
            cfg,
            self.pipe,
        )?;
        Ok((graph, skipped))
    }
}

/// The batch smoother's track: optimised poses with their marginal
/// covariances.
pub fn batch(p: &Problem<'_>) -> Result<Track, SmootherError> {
    let cfg = p.config();
    let (graph, skipped) = p.build(&cfg)?;
    let sol = graph.optimize(&cfg.lm)?;
    let cov = sol.marginals()?;
    let n = sol.bottom.len();
    let (cb, ct) = match p.sources_for(&cfg) {
        Some(src) => crate::estimation::consider::covariances(
            &graph,
            &sol.values,
            &crate::estimation::consider::Consider::new(p.model, p.inputs, &src),
        )?,
        None => (vec![Matrix6::zeros(); n], vec![Matrix6::zeros(); n]),
    };
    let mut track = Track::new("smoother", n);
    track.skipped = skipped;
    for i in 0..n {
        track.bottom.push(Estimate {
            pose: sol.bottom[i],
            cov: cov.bottom(i).map(|c| c + cb[i]),
        });
        track.top.push(Estimate {
            pose: sol.top[i],
            cov: cov.top(i).map(|c| c + ct[i]),
        });
    }
    Ok(track)
}

/// The fixed-lag smoother's track: at every sample, the estimate of that
/// sample from the window ending there.
pub fn fixed_lag(p: &Problem<'_>) -> Result<Track, SmootherError> {
    let cfg = p.config();
    let (samples, skipped) = p.samples(&cfg);
    let pipe = p.pipe.filter(|_| p.spec.smoother.wall);
    let mut lag = FixedLag::new(p.model, p.inputs.dt, &p.inputs.initial, &cfg, pipe)?;
    if let Some(src) = p.sources_for(&cfg) {
        lag = lag.with_consider(std::sync::Arc::new(
            crate::estimation::consider::Consider::new(p.model, p.inputs, &src),
        ));
    }
    let mut track = Track::new("fixed_lag", samples.len());
    for s in &samples {
        let e = lag.push(s)?;
        track.bottom.push(Estimate {
            pose: e.bottom,
            cov: Some(e.cov_bottom),
        });
        track.top.push(Estimate {
            pose: e.top,
            cov: Some(e.cov_top),
        });
    }
    track.skipped = skipped;
    Ok(track)
}
