//! JSON export and import of the exact factor graph.
//!
//! [`to_json`] writes every variable with its initial value, every factor
//! with its type, keys, measurement, noise and robust kernel, and (given a
//! [`Solution`]) the optimised values; [`from_json`] rebuilds the same
//! [`FactorGraph`]. Units SI, quaternions `[w, x, y, z]`, **tangent order
//! rotation first** `[rx, ry, rz, tx, ty, tz]` (GTSAM `Pose3`'s order) for
//! every sigma and covariance.
//!
//! # Schema (version 1)
//!
//! ```text
//! {
//!   "format": "kresling-factor-graph", "version": 1,
//!   "conventions": {...},               informative strings (tangent order, chart, ...)
//!   "dt": f64, "samples": N, "gyro_bias": bool,   true: bias variables g, h (gyro or AHRS biases)
//!   "pipe": null | {"radius": f64, "start": [x,y,z], "tangent": [..], "normal": [..],
//!                   "segments": [{"type": "straight", "length": f64}
//!                              | {"type": "bend", "radius": f64, "angle": f64, "plane_angle": f64}]},
//!   "variables": [{"key": "b0", "symbol": u64, "type": "Pose3" | "Vector3",
//!                  "initial": POSE | [x,y,z]}],
//!   "factors":   [FACTOR],
//!   "marginal_prior": null | MARGINAL,   fixed-lag windows only
//!   "optimized": null | {"iterations": n, "initial_cost": f64, "final_cost": f64,
//!                        "termination": str, "values": [{"key": "b0", "value": POSE | [x,y,z]}]}
//! }
//! POSE   = {"position": [x,y,z], "quaternion": [w,x,y,z]}
//! NOISE  = {"type": "diagonal", "sigmas": [..]}
//!        | {"type": "gaussian", "covariance": [[..] x m] (row-major), "sigmas": √diag}
//! ROBUST = null | {"type": "huber", "k": f64} | {"type": "cauchy", "k": f64}
//! ```
//!
//! Keys are GTSAM symbols (see [`super::variables`]): `b<i>` = `B(i)`,
//! `t<i>` = `T(i)`, `g<i>` = `G_b(i)`, `h<i>` = `G_t(i)`, `u<i>`, `v<i>`,
//! `w<i>` = the tendon walks `W_0(i)`, `W_1(i)`, `W_2(i)` (`"walk_sections"`
//! of them per sample; `PriorFactorVector3` / `BetweenFactorVector3` on them
//! are the walk's zero start and random walk); `"symbol"` is the
//! integer `gtsam.symbol(c, i)`. Every factor is
//! `{"type": .., "keys": [..], "measurement": .., "noise": NOISE, "robust": ROBUST}`:
//!
//! | `type` | keys | measurement | residual | rebuild in GTSAM |
//! |---|---|---|---|---|
//! | `PriorFactorPose3` | `[x]` | POSE | `Logmap(Z⁻¹X)` | `PriorFactorPose3` |
//! | `BetweenFactorPose3` (+ `"role"`: `pcc_coupling`/`anchor`) | `[xi, xj]` | POSE | `Logmap(Z⁻¹ Xi⁻¹ Xj)` | `BetweenFactorPose3` |
//! | `PoseRotationPrior` | `[x]` | `{"quaternion"}` | `Rot3::Logmap(R_Z⁻¹ R)` (3) | the `"gtsam"` field: a `PriorFactorPose3` (below) |
//! | `WalkCouplingFactor` | `[b_i, t_i, u_i, v_i, w_i]` (a walk per section) | `{"tendons": [[l1,l2,l3]..], "sections": [SECTION..]}` (the model file's section fields) | `Logmap(FK(u + w)⁻¹ B⁻¹ T)` (6) | `CustomFactor` (PCC forward kinematics) |
//! | `AhrsRotationFactor` | `[x, g]` | `{"quaternion"}` | `Rot3::Logmap(Exp(b) R R_Zᵀ)` (3, world axes; `g` the AHRS bias) | `CustomFactor` |
//! | `GyroRotationFactor` | `[x_{i−1}, x_i, g_{i−1}]` | `{"omega": [..], "dt"}` | `Rot3::Logmap(Exp((ω−b)dt)⁻¹ R_{i−1}ᵀ R_i)` (3) | `CustomFactor` |
//! | `PriorFactorVector3` | `[g]` | `[x,y,z]` | `b − Z` | `PriorFactorVector` (3-d) |
//! | `BetweenFactorVector3` | `[g_{i−1}, g_i]` | `[0,0,0]` | `b_i − b_{i−1} − Z` | `BetweenFactorVector` (3-d) |
//! | `WallDistanceFactor` | `[x]` | `{"distance"}` | `‖p − c(p)‖ − distance` (1), `c` the closest centreline point of `"pipe"` | `CustomFactor` |
//!
//! The robust kernel wraps the noise: `noiseModel.Robust.Create(
//! mEstimator.Huber.Create(k), base)` (or `Cauchy`); GTSAM's Huber and
//! Cauchy losses are those of [`super::robust`].
//!
//! **Rotation-only factors.** GTSAM's C++ `PoseRotationPrior<Pose3>` has
//! exactly this error but approximates its Jacobian by `[I 0]`, and it is
//! not in the Python wrapper. Each exported `PoseRotationPrior` therefore
//! also carries `"gtsam": {"type": "PriorFactorPose3", "measurement": POSE,
//! "sigmas": [σr.., 1e6, 1e6, 1e6]}`: a pose prior with the measured
//! rotation, the variable's initial position and translation sigmas of
//! 10⁶ m. Its rotation rows are exactly `Log(R_Z⁻¹R)` with Jacobian
//! `[J_r⁻¹, 0]` (the top blocks of `Pose3::LogmapDerivative`), and its
//! translation rows add at most `(Δp/10⁶)²` ≈ 10⁻¹⁴ to the cost, so the
//! optimum and marginals agree with this crate's to that precision.
//!
//! **Same optimum.** Every residual above is GTSAM's own (`Pose3::Logmap`
//! of the error, rotation first; see [`super::factors`]) when GTSAM is built
//! with `GTSAM_POSE3_EXPMAP=ON` and `GTSAM_ROT3_EXPMAP=ON` (the Expmap
//! charts; check `gtsam/config.h`), so the cost function is identical. This crate steps with the product retraction
//! `(R Exp φ, p + R ρ)`, GTSAM with `X · Exp(ξ)`; both have the same
//! differential at `ξ = 0`, so the two solvers have the same stationary
//! points, the same Gauss–Newton information at the optimum and hence the
//! same marginal covariances.
//!
//! **Marginal prior** (fixed-lag windows): `{"type": "MarginalPrior",
//! "keys": [sample 0's keys, block order], "linearization_point": [POSE, POSE,
//! ([x,y,z], [x,y,z])], "information": [[..] x d], "gradient": [..]}`, cost
//! `½δᵀHδ + gᵀδ` with `δ` the product local coordinates at the
//! linearisation point. GTSAM: `LinearContainerFactor(HessianFactor(keys,
//! H, −g, 0), linearization_point)` (whose chart equals this one to first
//! order).
//!
//! Python sketch of a rebuild:
//!
//! ```text
//! pose = lambda m: gtsam.Pose3(gtsam.Rot3.Quaternion(*m["quaternion"]), np.array(m["position"]))
//! def noise(f):
//!     n = f["noise"]
//!     base = (gtsam.noiseModel.Diagonal.Sigmas(np.array(n["sigmas"])) if n["type"] == "diagonal"
//!             else gtsam.noiseModel.Gaussian.Covariance(np.array(n["covariance"])))
//!     r = f["robust"]
//!     if r is None: return base
//!     k = (gtsam.noiseModel.mEstimator.Huber if r["type"] == "huber" else gtsam.noiseModel.mEstimator.Cauchy)
//!     return gtsam.noiseModel.Robust.Create(k.Create(r["k"]), base)
//! sym = {v["key"]: v["symbol"] for v in d["variables"]}
//! for f in d["factors"]:
//!     k = [sym[s] for s in f["keys"]]
//!     if f["type"] == "PriorFactorPose3":   g.add(gtsam.PriorFactorPose3(k[0], pose(f["measurement"]), noise(f)))
//!     if f["type"] == "BetweenFactorPose3": g.add(gtsam.BetweenFactorPose3(k[0], k[1], pose(f["measurement"]), noise(f)))
//!     if f["type"] == "PoseRotationPrior":
//!         e = f["gtsam"]; base = gtsam.noiseModel.Diagonal.Sigmas(np.array(e["sigmas"]))
//!         g.add(gtsam.PriorFactorPose3(k[0], pose(e["measurement"]), robustify(base, f["robust"])))
//!     ...
//! ```

use nalgebra::{
    DMatrix, DVector, Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3,
};
use serde::{Deserialize, Serialize};

use super::factors::{BetweenRole, Factor, FactorKind};
use super::graph::{FactorGraph, MarginalPrior};
use super::noise::Gaussian;
use super::robust::Robust;
use super::variables::{BiasKey, Key, Layout, PoseKey, SampleState, Values, WalkKey};
use super::{SmootherError, Solution};
use crate::geometry::pipe::{Centreline, Pipe, Segment};

/// Format name in `"format"`.
pub const FORMAT: &str = "kresling-factor-graph";
/// Schema version.
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, Serialize, Deserialize)]
struct PoseJson {
    position: [f64; 3],
    quaternion: [f64; 4],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum ValueJson {
    Pose(PoseJson),
    Vector([f64; 3]),
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct VariableJson {
    key: String,
    symbol: u64,
    #[serde(rename = "type")]
    ty: String,
    initial: ValueJson,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum NoiseJson {
    Diagonal {
        sigmas: Vec<f64>,
    },
    Gaussian {
        covariance: Vec<Vec<f64>>,
        sigmas: Vec<f64>,
    },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum RobustJson {
    Huber { k: f64 },
    Cauchy { k: f64 },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct QuatJson {
    quaternion: [f64; 4],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct WalkCouplingJson {
    tendons: Vec<[f64; 3]>,
    sections: Vec<crate::config::model::SectionModel>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct GyroJson {
    omega: [f64; 3],
    dt: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct WallJson {
    distance: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct GtsamPriorJson {
    #[serde(rename = "type")]
    ty: String,
    measurement: PoseJson,
    sigmas: [f64; 6],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type")]
enum FactorJson {
    PriorFactorPose3 {
        keys: Vec<String>,
        measurement: PoseJson,
        noise: NoiseJson,
        robust: Option<RobustJson>,
    },
    BetweenFactorPose3 {
        role: String,
        keys: Vec<String>,
        measurement: PoseJson,
        noise: NoiseJson,
        robust: Option<RobustJson>,
    },
    PoseRotationPrior {
        keys: Vec<String>,
        measurement: QuatJson,
        noise: NoiseJson,
        robust: Option<RobustJson>,
        gtsam: GtsamPriorJson,
    },
    WalkCouplingFactor {
        keys: Vec<String>,
        measurement: WalkCouplingJson,
        noise: NoiseJson,
        robust: Option<RobustJson>,
    },
    AhrsRotationFactor {
        keys: Vec<String>,
        measurement: QuatJson,
        noise: NoiseJson,
        robust: Option<RobustJson>,
    },
    GyroRotationFactor {
        keys: Vec<String>,
        measurement: GyroJson,
        noise: NoiseJson,
        robust: Option<RobustJson>,
    },
    PriorFactorVector3 {
        keys: Vec<String>,
        measurement: [f64; 3],
        noise: NoiseJson,
        robust: Option<RobustJson>,
    },
    BetweenFactorVector3 {
        keys: Vec<String>,
        measurement: [f64; 3],
        noise: NoiseJson,
        robust: Option<RobustJson>,
    },
    WallDistanceFactor {
        keys: Vec<String>,
        measurement: WallJson,
        noise: NoiseJson,
        robust: Option<RobustJson>,
    },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type")]
enum MarginalJson {
    MarginalPrior {
        keys: Vec<String>,
        linearization_point: Vec<ValueJson>,
        information: Vec<Vec<f64>>,
        gradient: Vec<f64>,
    },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum SegmentJson {
    Straight {
        length: f64,
    },
    Bend {
        radius: f64,
        angle: f64,
        plane_angle: f64,
    },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct PipeJson {
    radius: f64,
    start: [f64; 3],
    tangent: [f64; 3],
    normal: [f64; 3],
    segments: Vec<SegmentJson>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct KeyValueJson {
    key: String,
    value: ValueJson,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct OptimizedJson {
    iterations: usize,
    initial_cost: f64,
    final_cost: f64,
    termination: String,
    values: Vec<KeyValueJson>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Conventions {
    units: String,
    quaternion: String,
    tangent: String,
    pose_error: String,
    retraction: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct GraphJson {
    format: String,
    version: u32,
    conventions: Conventions,
    dt: f64,
    samples: usize,
    gyro_bias: bool,
    #[serde(default)]
    walk_sections: usize,
    pipe: Option<PipeJson>,
    variables: Vec<VariableJson>,
    factors: Vec<FactorJson>,
    marginal_prior: Option<MarginalJson>,
    optimized: Option<OptimizedJson>,
}

fn pose_json(x: &Isometry3<f64>) -> PoseJson {
    let q = x.rotation.quaternion();
    let p = x.translation.vector;
    PoseJson {
        position: [p.x, p.y, p.z],
        quaternion: [q.w, q.i, q.j, q.k],
    }
}

fn quat(q: [f64; 4], what: &str) -> Result<UnitQuaternion<f64>, SmootherError> {
    let raw = Quaternion::new(q[0], q[1], q[2], q[3]);
    let n = raw.norm();
    if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
        return Err(SmootherError::Json(format!(
            "{what}: quaternion {q:?} must be finite and of unit norm"
        )));
    }
    // keep a quaternion that is unit to working precision bit for bit, so
    // that an export → import round trip is exact
    Ok(if (n - 1.0).abs() <= 4.0 * f64::EPSILON {
        UnitQuaternion::new_unchecked(raw)
    } else {
        UnitQuaternion::from_quaternion(raw)
    })
}

fn pose_from(p: &PoseJson, what: &str) -> Result<Isometry3<f64>, SmootherError> {
    Ok(Isometry3::from_parts(
        Translation3::new(p.position[0], p.position[1], p.position[2]),
        quat(p.quaternion, what)?,
    ))
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn noise_json(n: &Gaussian) -> NoiseJson {
    match n.sigmas() {
        Some(s) => NoiseJson::Diagonal { sigmas: s.to_vec() },
        None => {
            let c = n.covariance();
            NoiseJson::Gaussian {
                covariance: c.row_iter().map(|r| r.iter().copied().collect()).collect(),
                sigmas: n.marginal_sigmas(),
            }
        }
    }
}

fn noise_from(n: &NoiseJson, what: &str) -> Result<Gaussian, SmootherError> {
    let ctx = |e: SmootherError| SmootherError::Json(format!("{what}: {e}"));
    match n {
        NoiseJson::Diagonal { sigmas } => Gaussian::from_sigmas(sigmas).map_err(ctx),
        NoiseJson::Gaussian { covariance, .. } => {
            let m = covariance.len();
            if covariance.iter().any(|r| r.len() != m) {
                return Err(SmootherError::Json(format!(
                    "{what}: covariance must be square"
                )));
            }
            let flat: Vec<f64> = covariance.iter().flatten().copied().collect();
            Gaussian::from_covariance(&DMatrix::from_row_slice(m, m, &flat)).map_err(ctx)
        }
    }
}

fn robust_json(r: &Robust) -> Option<RobustJson> {
    match *r {
        Robust::None => None,
        Robust::Huber(k) => Some(RobustJson::Huber { k }),
        Robust::Cauchy(k) => Some(RobustJson::Cauchy { k }),
    }
}

fn robust_from(r: &Option<RobustJson>) -> Robust {
    match r {
        None => Robust::None,
        Some(RobustJson::Huber { k }) => Robust::Huber(*k),
        Some(RobustJson::Cauchy { k }) => Robust::Cauchy(*k),
    }
}

fn value_json(layout: Layout, s: &SampleState, k: &Key) -> ValueJson {
    let _ = layout;
    match k {
        Key::Pose(p) => ValueJson::Pose(pose_json(s.pose(p.disk))),
        Key::Bias(b) => ValueJson::Vector(v3(s.bias(b.disk))),
        Key::Walk(w) => ValueJson::Vector(v3(&s.walk[w.section])),
    }
}

fn pipe_json(p: &Pipe) -> PipeJson {
    let c = &p.centreline;
    let f = c.start_frame();
    PipeJson {
        radius: p.radius,
        start: [c.start().x, c.start().y, c.start().z],
        tangent: v3(&f.tangent),
        normal: v3(&f.normal),
        segments: c
            .segments()
            .iter()
            .map(|s| match *s {
                Segment::Straight { length } => SegmentJson::Straight { length },
                Segment::Bend {
                    radius,
                    angle,
                    plane_angle,
                } => SegmentJson::Bend {
                    radius,
                    angle,
                    plane_angle,
                },
            })
            .collect(),
    }
}

fn pipe_from(p: &PipeJson) -> Result<Pipe, SmootherError> {
    let segs = p
        .segments
        .iter()
        .map(|s| match *s {
            SegmentJson::Straight { length } => Segment::Straight { length },
            SegmentJson::Bend {
                radius,
                angle,
                plane_angle,
            } => Segment::Bend {
                radius,
                angle,
                plane_angle,
            },
        })
        .collect();
    let c = Centreline::with_normal(
        Point3::from(p.start),
        Vector3::from(p.tangent),
        Vector3::from(p.normal),
        segs,
    )
    .map_err(|e| SmootherError::Json(format!("pipe: {e}")))?;
    Pipe::new(p.radius, c).map_err(|e| SmootherError::Json(format!("pipe: {e}")))
}

fn keys_of(f: &Factor) -> Vec<String> {
    f.keys().iter().map(Key::to_string).collect()
}

fn factor_json(f: &Factor, initial: &Values) -> FactorJson {
    let keys = keys_of(f);
    let noise = noise_json(&f.noise);
    let robust = robust_json(&f.robust);
    match &f.kind {
        FactorKind::PriorPose { measured, .. } => FactorJson::PriorFactorPose3 {
            keys,
            measurement: pose_json(measured),
            noise,
            robust,
        },
        FactorKind::BetweenPose { role, measured, .. } => FactorJson::BetweenFactorPose3 {
            role: role.name().to_string(),
            keys,
            measurement: pose_json(measured),
            noise,
            robust,
        },
        FactorKind::Rotation { key, measured } => {
            let q = measured.quaternion();
            let p = initial
                .pose(key)
                .map_or_else(Vector3::zeros, |x| x.translation.vector);
            let s = f.noise.marginal_sigmas();
            let gtsam = GtsamPriorJson {
                ty: "PriorFactorPose3".into(),
                measurement: pose_json(&Isometry3::from_parts(Translation3::from(p), *measured)),
                sigmas: [s[0], s[1], s[2], 1e6, 1e6, 1e6],
            };
            FactorJson::PoseRotationPrior {
                keys,
                measurement: QuatJson {
                    quaternion: [q.w, q.i, q.j, q.k],
                },
                noise,
                robust,
                gtsam,
            }
        }
        FactorKind::WalkCoupling {
            sections, tendons, ..
        } => FactorJson::WalkCouplingFactor {
            keys,
            measurement: WalkCouplingJson {
                tendons: tendons.clone(),
                sections: sections.as_ref().clone(),
            },
            noise,
            robust,
        },
        FactorKind::PriorWalk { .. } => FactorJson::PriorFactorVector3 {
            keys,
            measurement: [0.0; 3],
            noise,
            robust,
        },
        FactorKind::WalkStep { .. } => FactorJson::BetweenFactorVector3 {
            keys,
            measurement: [0.0; 3],
            noise,
            robust,
        },
        FactorKind::AhrsRotation { measured, .. } => {
            let q = measured.quaternion();
            FactorJson::AhrsRotationFactor {
                keys,
                measurement: QuatJson {
                    quaternion: [q.w, q.i, q.j, q.k],
                },
                noise,
                robust,
            }
        }
        FactorKind::Gyro { omega, dt, .. } => FactorJson::GyroRotationFactor {
            keys,
            measurement: GyroJson {
                omega: v3(omega),
                dt: *dt,
            },
            noise,
            robust,
        },
        FactorKind::PriorBias { measured, .. } => FactorJson::PriorFactorVector3 {
            keys,
            measurement: v3(measured),
            noise,
            robust,
        },
        FactorKind::BiasWalk { .. } => FactorJson::BetweenFactorVector3 {
            keys,
            measurement: [0.0; 3],
            noise,
            robust,
        },
        FactorKind::Wall { distance, .. } => FactorJson::WallDistanceFactor {
            keys,
            measurement: WallJson {
                distance: *distance,
            },
            noise,
            robust,
        },
    }
}

fn values_list(values: &Values) -> Vec<(Key, ValueJson)> {
    let layout = values.layout;
    let mut out = Vec::with_capacity(values.len() * 4);
    for (i, s) in values.samples.iter().enumerate() {
        for k in layout.keys(i) {
            out.push((k, value_json(layout, s, &k)));
        }
    }
    out
}

/// The graph (and optionally a solution's values and statistics) as JSON
/// (module docs).
pub fn to_json(
    graph: &FactorGraph,
    solution: Option<&Solution<'_>>,
) -> Result<String, SmootherError> {
    let layout = graph.layout();
    let initial = graph.initial();
    let variables = values_list(initial)
        .into_iter()
        .map(|(k, v)| VariableJson {
            key: k.to_string(),
            symbol: k.symbol(),
            ty: if k.dim() == 6 { "Pose3" } else { "Vector3" }.into(),
            initial: v,
        })
        .collect();
    let marginal_prior = graph.marginal_prior().map(|m| {
        let keys = layout.keys(0);
        MarginalJson::MarginalPrior {
            keys: keys.iter().map(Key::to_string).collect(),
            linearization_point: keys.iter().map(|k| value_json(layout, &m.lin, k)).collect(),
            information: m
                .h
                .row_iter()
                .map(|r| r.iter().copied().collect())
                .collect(),
            gradient: m.g.iter().copied().collect(),
        }
    });
    let optimized = solution.map(|s| OptimizedJson {
        iterations: s.iterations,
        initial_cost: s.initial_cost,
        final_cost: s.final_cost,
        termination: format!("{:?}", s.termination),
        values: values_list(&s.values)
            .into_iter()
            .map(|(k, v)| KeyValueJson {
                key: k.to_string(),
                value: v,
            })
            .collect(),
    });
    let doc = GraphJson {
        format: FORMAT.into(),
        version: VERSION,
        conventions: Conventions {
            units: "SI (m, rad, s)".into(),
            quaternion: "[w, x, y, z]".into(),
            tangent: "rotation first: [rx, ry, rz, tx, ty, tz] (GTSAM Pose3)".into(),
            pose_error: "Pose3::Logmap(Z^-1 * Xi^-1 * Xj) (GTSAM BetweenFactor)".into(),
            retraction: "(R Exp(phi), p + R rho); same first order as GTSAM's X*Exp(xi)".into(),
        },
        dt: graph.dt(),
        samples: graph.len(),
        gyro_bias: layout.bias,
        walk_sections: layout.walk,
        pipe: graph.pipe().map(pipe_json),
        variables,
        factors: graph
            .factors()
            .iter()
            .map(|f| factor_json(f, initial))
            .collect(),
        marginal_prior,
        optimized,
    };
    serde_json::to_string_pretty(&doc).map_err(|e| SmootherError::Json(e.to_string()))
}

/// A graph read back from JSON.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The rebuilt graph.
    pub graph: FactorGraph,
    /// The optimised values, when the document has them.
    pub optimized: Option<Values>,
}

fn parse_key(s: &str, what: &str) -> Result<Key, SmootherError> {
    Key::parse(s).ok_or_else(|| SmootherError::Json(format!("{what}: bad key {s:?}")))
}

fn pose_key(s: &str, what: &str) -> Result<PoseKey, SmootherError> {
    match parse_key(s, what)? {
        Key::Pose(k) => Ok(k),
        _ => Err(SmootherError::Json(format!(
            "{what}: {s} is not a pose key"
        ))),
    }
}

fn bias_key(s: &str, what: &str) -> Result<BiasKey, SmootherError> {
    match parse_key(s, what)? {
        Key::Bias(k) => Ok(k),
        _ => Err(SmootherError::Json(format!(
            "{what}: {s} is not a bias key"
        ))),
    }
}

fn walk_key(s: &str, what: &str) -> Result<WalkKey, SmootherError> {
    match parse_key(s, what)? {
        Key::Walk(k) => Ok(k),
        _ => Err(SmootherError::Json(format!(
            "{what}: {s} is not a walk key"
        ))),
    }
}

fn arity(keys: &[String], n: usize, what: &str) -> Result<(), SmootherError> {
    if keys.len() == n {
        Ok(())
    } else {
        Err(SmootherError::Json(format!(
            "{what}: expected {n} key(s), got {}",
            keys.len()
        )))
    }
}

fn factor_from(f: &FactorJson, i: usize) -> Result<Factor, SmootherError> {
    let what = format!("factor {i}");
    let w = what.as_str();
    let (kind, noise, robust) = match f {
        FactorJson::PriorFactorPose3 {
            keys,
            measurement,
            noise,
            robust,
        } => {
            arity(keys, 1, w)?;
            (
                FactorKind::PriorPose {
                    key: pose_key(&keys[0], w)?,
                    measured: pose_from(measurement, w)?,
                },
                noise,
                robust,
            )
        }
        FactorJson::BetweenFactorPose3 {
            role,
            keys,
            measurement,
            noise,
            robust,
        } => {
            arity(keys, 2, w)?;
            let role = match role.as_str() {
                "pcc_coupling" => BetweenRole::Coupling,
                "anchor" => BetweenRole::Anchor,
                other => return Err(SmootherError::Json(format!("{w}: unknown role {other:?}"))),
            };
            (
                FactorKind::BetweenPose {
                    role,
                    from: pose_key(&keys[0], w)?,
                    to: pose_key(&keys[1], w)?,
                    measured: pose_from(measurement, w)?,
                },
                noise,
                robust,
            )
        }
        FactorJson::PoseRotationPrior {
            keys,
            measurement,
            noise,
            robust,
            ..
        } => {
            arity(keys, 1, w)?;
            (
                FactorKind::Rotation {
                    key: pose_key(&keys[0], w)?,
                    measured: quat(measurement.quaternion, w)?,
                },
                noise,
                robust,
            )
        }
        FactorJson::AhrsRotationFactor {
            keys,
            measurement,
            noise,
            robust,
        } => {
            arity(keys, 2, w)?;
            (
                FactorKind::AhrsRotation {
                    key: pose_key(&keys[0], w)?,
                    bias: bias_key(&keys[1], w)?,
                    measured: quat(measurement.quaternion, w)?,
                },
                noise,
                robust,
            )
        }
        FactorJson::GyroRotationFactor {
            keys,
            measurement,
            noise,
            robust,
        } => {
            arity(keys, 3, w)?;
            (
                FactorKind::Gyro {
                    from: pose_key(&keys[0], w)?,
                    to: pose_key(&keys[1], w)?,
                    bias: bias_key(&keys[2], w)?,
                    omega: Vector3::from(measurement.omega),
                    dt: measurement.dt,
                },
                noise,
                robust,
            )
        }
        FactorJson::PriorFactorVector3 {
            keys,
            measurement,
            noise,
            robust,
        } => {
            arity(keys, 1, w)?;
            let kind = match parse_key(&keys[0], w)? {
                Key::Walk(key) if measurement.iter().all(|v| *v == 0.0) => {
                    FactorKind::PriorWalk { key }
                }
                Key::Walk(_) => {
                    return Err(SmootherError::Json(format!(
                        "{w}: a walk prior has a zero measurement"
                    )));
                }
                _ => FactorKind::PriorBias {
                    key: bias_key(&keys[0], w)?,
                    measured: Vector3::from(*measurement),
                },
            };
            (kind, noise, robust)
        }
        FactorJson::BetweenFactorVector3 {
            keys,
            measurement,
            noise,
            robust,
        } => {
            arity(keys, 2, w)?;
            if measurement.iter().any(|v| *v != 0.0) {
                return Err(SmootherError::Json(format!(
                    "{w}: a bias random walk has a zero measurement"
                )));
            }
            let kind = match parse_key(&keys[0], w)? {
                Key::Walk(from) => FactorKind::WalkStep {
                    from,
                    to: walk_key(&keys[1], w)?,
                },
                _ => FactorKind::BiasWalk {
                    from: bias_key(&keys[0], w)?,
                    to: bias_key(&keys[1], w)?,
                },
            };
            (kind, noise, robust)
        }
        FactorJson::WalkCouplingFactor {
            keys,
            measurement,
            noise,
            robust,
        } => {
            let n = measurement.sections.len();
            arity(keys, 2 + n, w)?;
            if n == 0 || measurement.tendons.len() != n {
                return Err(SmootherError::Json(format!(
                    "{w}: a walk coupling needs one tendon triple per section"
                )));
            }
            let from = pose_key(&keys[0], w)?;
            for (k, ks) in keys[2..].iter().enumerate() {
                let wk = walk_key(ks, w)?;
                if wk.section != k || wk.sample != from.sample {
                    return Err(SmootherError::Json(format!(
                        "{w}: walk key {ks} must be section {k} at sample {}",
                        from.sample
                    )));
                }
            }
            (
                FactorKind::WalkCoupling {
                    from,
                    to: pose_key(&keys[1], w)?,
                    sections: std::sync::Arc::new(measurement.sections.clone()),
                    tendons: measurement.tendons.clone(),
                },
                noise,
                robust,
            )
        }
        FactorJson::WallDistanceFactor {
            keys,
            measurement,
            noise,
            robust,
        } => {
            arity(keys, 1, w)?;
            (
                FactorKind::Wall {
                    key: pose_key(&keys[0], w)?,
                    distance: measurement.distance,
                },
                noise,
                robust,
            )
        }
    };
    Ok(Factor {
        kind,
        noise: noise_from(noise, w)?,
        robust: robust_from(robust),
    })
}

/// Fill sample states from `(key, value)` pairs; every key of every sample
/// must appear exactly once.
fn values_from<'a>(
    layout: Layout,
    n: usize,
    items: impl Iterator<Item = (&'a str, &'a ValueJson)>,
    what: &str,
) -> Result<Values, SmootherError> {
    let id = Isometry3::identity();
    let mut samples = vec![SampleState::new(id, id); n];
    let per = layout.keys(0).len();
    let mut seen = vec![false; n * per];
    for (ks, v) in items {
        let k = parse_key(ks, what)?;
        let i = k.sample();
        let slot = layout
            .keys(0)
            .iter()
            .position(|k0| k0.symbol_char() == k.symbol_char());
        let slot = match (i < n, slot) {
            (true, Some(s)) => s,
            _ => {
                return Err(SmootherError::Json(format!(
                    "{what}: key {ks} does not fit {n} sample(s) (gyro_bias {})",
                    layout.bias
                )));
            }
        };
        if std::mem::replace(&mut seen[i * per + slot], true) {
            return Err(SmootherError::Json(format!("{what}: key {ks} given twice")));
        }
        match (k, v) {
            (Key::Pose(p), ValueJson::Pose(x)) => {
                let x = pose_from(x, ks)?;
                match p.disk {
                    crate::locomotion::gait::End::Bottom => samples[i].bottom = x,
                    crate::locomotion::gait::End::Top => samples[i].top = x,
                }
            }
            (Key::Bias(b), ValueJson::Vector(x)) => match b.disk {
                crate::locomotion::gait::End::Bottom => samples[i].bias_bottom = Vector3::from(*x),
                crate::locomotion::gait::End::Top => samples[i].bias_top = Vector3::from(*x),
            },
            (Key::Walk(w), ValueJson::Vector(x)) => samples[i].walk[w.section] = Vector3::from(*x),
            _ => {
                return Err(SmootherError::Json(format!(
                    "{what}: key {ks} has a value of the wrong type"
                )));
            }
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        let k = layout.keys(missing / per)[missing % per];
        return Err(SmootherError::Json(format!("{what}: no value for key {k}")));
    }
    Ok(Values { layout, samples })
}

/// Rebuild a graph (and the optimised values, if present) from [`to_json`]'s
/// output. Every rule of [`FactorGraph::new`] is checked.
pub fn from_json(text: &str) -> Result<Imported, SmootherError> {
    let doc: GraphJson =
        serde_json::from_str(text).map_err(|e| SmootherError::Json(e.to_string()))?;
    if doc.format != FORMAT || doc.version != VERSION {
        return Err(SmootherError::Json(format!(
            "expected format {FORMAT:?} version {VERSION}, got {:?} version {}",
            doc.format, doc.version
        )));
    }
    if doc.walk_sections > super::variables::MAX_WALK_SECTIONS {
        return Err(SmootherError::Json(format!(
            "walk_sections = {}: at most {}",
            doc.walk_sections,
            super::variables::MAX_WALK_SECTIONS
        )));
    }
    let layout = Layout {
        bias: doc.gyro_bias,
        walk: doc.walk_sections,
    };
    let n = doc.samples;
    let initial = values_from(
        layout,
        n,
        doc.variables.iter().map(|v| (v.key.as_str(), &v.initial)),
        "variables",
    )?;
    for v in &doc.variables {
        let k = parse_key(&v.key, "variables")?;
        let ty = if k.dim() == 6 { "Pose3" } else { "Vector3" };
        if v.symbol != k.symbol() || v.ty != ty {
            return Err(SmootherError::Json(format!(
                "variable {}: symbol {} / type {} do not match the key",
                v.key, v.symbol, v.ty
            )));
        }
    }
    let factors = doc
        .factors
        .iter()
        .enumerate()
        .map(|(i, f)| factor_from(f, i))
        .collect::<Result<Vec<_>, _>>()?;
    let marginal = match &doc.marginal_prior {
        None => None,
        Some(MarginalJson::MarginalPrior {
            keys,
            linearization_point,
            information,
            gradient,
        }) => {
            let d = layout.dim();
            let want: Vec<String> = layout.keys(0).iter().map(Key::to_string).collect();
            if *keys != want || information.len() != d || information.iter().any(|r| r.len() != d) {
                return Err(SmootherError::Json(format!(
                    "marginal prior: keys must be {want:?} with a {d} x {d} information matrix"
                )));
            }
            let lin = values_from(
                layout,
                1,
                keys.iter()
                    .map(String::as_str)
                    .zip(linearization_point.iter()),
                "marginal prior",
            )?;
            let flat: Vec<f64> = information.iter().flatten().copied().collect();
            Some(MarginalPrior {
                lin: lin.samples[0],
                h: DMatrix::from_row_slice(d, d, &flat),
                g: DVector::from_column_slice(gradient),
            })
        }
    };
    let pipe = doc.pipe.as_ref().map(pipe_from).transpose()?;
    let graph = FactorGraph::new(initial, factors, marginal, pipe, doc.dt)?;
    let optimized = doc
        .optimized
        .as_ref()
        .map(|o| {
            values_from(
                layout,
                n,
                o.values.iter().map(|kv| (kv.key.as_str(), &kv.value)),
                "optimized",
            )
        })
        .transpose()?;
    Ok(Imported { graph, optimized })
}
