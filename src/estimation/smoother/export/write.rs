//! Writing the graph as JSON ([`to_json`]): the variables with their
//! initial values, every factor with its type, keys, measurement, noise and
//! kernel, the marginal prior and, given a solution, the optimised values.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::convert::{noise_json, pipe_json, pose_json, robust_json, v3, value_json};
use super::schema::{
    Conventions, FORMAT, FactorJson, GraphJson, GtsamPriorJson, GyroJson, KeyValueJson,
    MarginalJson, NoiseJson, OptimizedJson, QuatJson, RobustJson, VERSION, ValueJson, VariableJson,
    WalkCouplingJson, WallJson,
};
use crate::estimation::smoother::error::SmootherError;
use crate::estimation::smoother::factors::{Factor, FactorKind};
use crate::estimation::smoother::graph::{FactorGraph, Solution};
use crate::estimation::smoother::variables::{Key, PoseKey, Values};

fn keys_of(f: &Factor) -> Vec<String> {
    f.keys().iter().map(Key::to_string).collect()
}

/// `{"quaternion": [w, x, y, z]}`.
fn quat_json(measured: &UnitQuaternion<f64>) -> QuatJson {
    let q = measured.quaternion();
    QuatJson {
        quaternion: [q.w, q.i, q.j, q.k],
    }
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
            rotation_prior_json(f, key, measured, initial, (keys, noise, robust))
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
        FactorKind::CalibratedCoupling {
            sections, tendons, ..
        } => FactorJson::CalibratedCouplingFactor {
            keys,
            measurement: WalkCouplingJson {
                tendons: tendons.clone(),
                sections: sections.as_ref().clone(),
            },
            noise,
            robust,
        },
        FactorKind::PriorWalk { .. } | FactorKind::PriorCalib { .. } => {
            FactorJson::PriorFactorVector3 {
                keys,
                measurement: [0.0; 3],
                noise,
                robust,
            }
        }
        FactorKind::WalkStep { .. }
        | FactorKind::BiasWalk { .. }
        | FactorKind::CalibStep { .. } => FactorJson::BetweenFactorVector3 {
            keys,
            measurement: [0.0; 3],
            noise,
            robust,
        },
        FactorKind::AhrsRotation { measured, .. } => FactorJson::AhrsRotationFactor {
            keys,
            measurement: quat_json(measured),
            noise,
            robust,
        },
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
        FactorKind::Wall {
            distance, offset, ..
        } => FactorJson::WallDistanceFactor {
            keys,
            measurement: WallJson {
                distance: *distance,
                offset: v3(offset),
            },
            noise,
            robust,
        },
    }
}

/// A `PoseRotationPrior` with its `"gtsam"` stand-in: a pose prior with the
/// measured rotation, the variable's initial position and translation
/// sigmas of 10⁶ m (module docs).
fn rotation_prior_json(
    f: &Factor,
    key: &PoseKey,
    measured: &UnitQuaternion<f64>,
    initial: &Values,
    (keys, noise, robust): (Vec<String>, NoiseJson, Option<RobustJson>),
) -> FactorJson {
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
        measurement: quat_json(measured),
        noise,
        robust,
        gtsam,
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
/// (the [`super`] module docs).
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
    let converged = solution.is_some_and(|s| s.termination.converged());
    let result = solution.map(|s| OptimizedJson {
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
        calib_sections: layout.calib,
        pipe: graph.pipe().map(pipe_json),
        variables,
        factors: graph
            .factors()
            .iter()
            .map(|f| factor_json(f, initial))
            .collect(),
        marginal_prior,
        unconverged: result.as_ref().filter(|_| !converged).cloned(),
        optimized: result.filter(|_| converged),
    };
    serde_json::to_string_pretty(&doc).map_err(|e| SmootherError::Json(e.to_string()))
}
