//! The JSON schema of the export (version 1, see [`super`]): one serde
//! type per part of the document.

use serde::{Deserialize, Serialize};

/// Format name in `"format"`.
pub const FORMAT: &str = "kresling-factor-graph";
/// Schema version.
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct PoseJson {
    pub(super) position: [f64; 3],
    pub(super) quaternion: [f64; 4],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub(super) enum ValueJson {
    Pose(PoseJson),
    Vector([f64; 3]),
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct VariableJson {
    pub(super) key: String,
    pub(super) symbol: u64,
    #[serde(rename = "type")]
    pub(super) ty: String,
    pub(super) initial: ValueJson,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub(super) enum NoiseJson {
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
pub(super) enum RobustJson {
    Huber { k: f64 },
    Cauchy { k: f64 },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct QuatJson {
    pub(super) quaternion: [f64; 4],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct WalkCouplingJson {
    pub(super) tendons: Vec<[f64; 3]>,
    pub(super) sections: Vec<crate::config::model::SectionModel>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct GyroJson {
    pub(super) omega: [f64; 3],
    pub(super) dt: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct WallJson {
    pub(super) distance: f64,
    /// The contact point in the disk's frame (absent in older files: the
    /// disk centre).
    #[serde(default)]
    pub(super) offset: [f64; 3],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct GtsamPriorJson {
    #[serde(rename = "type")]
    pub(super) ty: String,
    pub(super) measurement: PoseJson,
    pub(super) sigmas: [f64; 6],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type")]
pub(super) enum FactorJson {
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
    CalibratedCouplingFactor {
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
pub(super) enum MarginalJson {
    MarginalPrior {
        keys: Vec<String>,
        linearization_point: Vec<ValueJson>,
        information: Vec<Vec<f64>>,
        gradient: Vec<f64>,
    },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub(super) enum SegmentJson {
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
pub(super) struct PipeJson {
    pub(super) radius: f64,
    pub(super) start: [f64; 3],
    pub(super) tangent: [f64; 3],
    pub(super) normal: [f64; 3],
    pub(super) segments: Vec<SegmentJson>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct KeyValueJson {
    pub(super) key: String,
    pub(super) value: ValueJson,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct OptimizedJson {
    pub(super) iterations: usize,
    pub(super) initial_cost: f64,
    pub(super) final_cost: f64,
    pub(super) termination: String,
    pub(super) values: Vec<KeyValueJson>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct Conventions {
    pub(super) units: String,
    pub(super) quaternion: String,
    pub(super) tangent: String,
    pub(super) pose_error: String,
    pub(super) retraction: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct GraphJson {
    pub(super) format: String,
    pub(super) version: u32,
    pub(super) conventions: Conventions,
    pub(super) dt: f64,
    pub(super) samples: usize,
    pub(super) gyro_bias: bool,
    #[serde(default)]
    pub(super) walk_sections: usize,
    #[serde(default)]
    pub(super) calib_sections: usize,
    pub(super) pipe: Option<PipeJson>,
    pub(super) variables: Vec<VariableJson>,
    pub(super) factors: Vec<FactorJson>,
    pub(super) marginal_prior: Option<MarginalJson>,
    /// The solver's result when it converged.
    pub(super) optimized: Option<OptimizedJson>,
    /// The solver's last iterate when it stopped without converging
    /// (iteration or damping cap): not an optimum.
    #[serde(default)]
    pub(super) unconverged: Option<OptimizedJson>,
}
