//! JSON export and import of the exact factor graph.
//!
//! [`to_json`] writes every variable with its initial value, every factor
//! with its type, keys, measurement, noise and robust kernel, and (given a
//! [`super::Solution`]) the optimised values; [`from_json`] rebuilds the same
//! [`super::FactorGraph`]. Units SI, quaternions `[w, x, y, z]`, **tangent order
//! rotation first** `[rx, ry, rz, tx, ty, tz]` (GTSAM `Pose3`'s order) for
//! every sigma and covariance.
//!
//! # Schema (version 1)
//!
//! ```text
//! {
//!   "format": "kresling-factor-graph", "version": 1,
//!   "conventions": {...},               informative strings (tangent order, chart, ...)
//!   "dt": f64, "samples": N,
//!   "gyro_bias": bool,         true: every sample has bias variables g, h (one per disk):
//!                              gyro biases (rad/s, body axes) when the graph has
//!                              GyroRotationFactors, AHRS orientation biases (rad, world
//!                              axes) when it has AhrsRotationFactors (never both)
//!   "walk_sections": n,        tendon-walk variables per sample (0: none; else one
//!                              Vector3 per section, keys u, v, w)
//!   "calib_sections": n,       calibration variables per sample (0: none; else one
//!                              Vector3 [dr, ds, dL] per section, keys c, d, e)
//!   "pipe": null | {"radius": f64, "start": [x,y,z], "tangent": [..], "normal": [..],
//!                   "segments": [{"type": "straight", "length": f64}
//!                              | {"type": "bend", "radius": f64, "angle": f64, "plane_angle": f64}]},
//!   "variables": [{"key": "b0", "symbol": u64, "type": "Pose3" | "Vector3",
//!                  "initial": POSE | [x,y,z]}],
//!   "factors":   [FACTOR],
//!   "marginal_prior": null | MARGINAL,   fixed-lag windows only
//!   "optimized": null | {"iterations": n, "initial_cost": f64, "final_cost": f64,
//!                        "termination": str, "values": [{"key": "b0", "value": POSE | [x,y,z]}]},
//!                        only when the solver converged (any termination but
//!                        MaxIterations)
//!   "unconverged": null | the same object when it stopped at its iteration cap: the
//!                        last iterate, not an optimum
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
//! are the walk's zero start and random walk), `c<i>`, `d<i>`, `e<i>` = the
//! calibrations `C_0(i)`, `C_1(i)`, `C_2(i)` (`"calib_sections"` of them;
//! `PriorFactorVector3` on `c0`.. is the calibration's prior, measured 0 =
//! the nominal model, `BetweenFactorVector3` ties consecutive copies with
//! 10⁻⁴ of the prior σ, so the calibration is a constant); `"symbol"` is the
//! integer `gtsam.symbol(c, i)`. Every factor is
//! `{"type": .., "keys": [..], "measurement": .., "noise": NOISE, "robust": ROBUST}`:
//!
//! | `type` | keys | measurement | residual | rebuild in GTSAM |
//! |---|---|---|---|---|
//! | `PriorFactorPose3` | `[x]` | POSE | `Logmap(Z⁻¹X)` | `PriorFactorPose3` |
//! | `BetweenFactorPose3` (+ `"role"`: `pcc_coupling`/`anchor`) | `[xi, xj]` | POSE | `Logmap(Z⁻¹ Xi⁻¹ Xj)` | `BetweenFactorPose3` |
//! | `PoseRotationPrior` | `[x]` | `{"quaternion"}` | `Rot3::Logmap(R_Z⁻¹ R)` (3) | `PoseRotationPrior3D` (GTSAM 4.3), or the `"gtsam"` field's `PriorFactorPose3` (below) |
//! | `WalkCouplingFactor` | `[b_i, t_i, u_i, v_i, w_i]` (a walk per section) | `{"tendons": [[l1,l2,l3]..], "sections": [SECTION..]}` (the model file's section fields) | `Logmap(FK(u + w)⁻¹ B⁻¹ T)` (6) | `CustomFactor` (PCC forward kinematics) |
//! | `CalibratedCouplingFactor` | `[b_i, t_i, (u_i, v_i, w_i,) c_i, d_i, e_i]` (a walk per section when `"walk_sections"` > 0, then a calibration per section) | as `WalkCouplingFactor` | `Logmap(FK_c(u + w)⁻¹ B⁻¹ T)` (6): the FK of the sections with `tendon_radius·(1 + δr)`, `length_scale·(1 + δs)`, `link_length + δL` | `CustomFactor` |
//! | `AhrsRotationFactor` | `[x, g]` | `{"quaternion"}` | `Rot3::Logmap(Exp(b) R R_Zᵀ)` (3, world axes; `g` the AHRS bias) | `CustomFactor` |
//! | `GyroRotationFactor` | `[x_{i−1}, x_i, g_{i−1}]` | `{"omega": [..], "dt"}` | `Rot3::Logmap(Exp((ω−b)dt)⁻¹ R_{i−1}ᵀ R_i)` (3) | `CustomFactor` |
//! | `PriorFactorVector3` | `[g]` | `[x,y,z]` | `b − Z` | `PriorFactorVector` (3-d) |
//! | `BetweenFactorVector3` | `[g_{i−1}, g_i]` | `[0,0,0]` | `b_i − b_{i−1} − Z` | `BetweenFactorVector` (3-d) |
//! | `WallDistanceFactor` | `[x]` | `{"distance", "offset"}` | `‖q − c(q)‖ − distance` (1), `q = p + R·offset` the contact point (`offset` in the disk's frame; 0: the disk centre), `c` the closest centreline point of `"pipe"` | `CustomFactor` |
//!
//! **Roles.** A `BetweenFactorPose3` is either `"anchor"` (the anchored disk's
//! pose held from sample `i−1` to `i`: identity measurement, tight sigmas)
//! or `"pcc_coupling"` (bottom → top through `FK(u_i)`, without walk
//! variables); the one `PriorFactorPose3` is the known initial pose `B(0)`.
//!
//! **Residuals and noise.** Every factor's residual `r` is the table's,
//! evaluated at the values; its noise model gives `r`'s covariance `Σ`
//! (`"sigmas"`: diagonal, in the residual's order; `"covariance"`: full),
//! and the whitened residual is `e = L⁻¹ r` with `Σ = L Lᵀ`, as GTSAM's
//! `noiseModel.whiten`. Custom factors (`WalkCouplingFactor`,
//! `CalibratedCouplingFactor`,
//! `AhrsRotationFactor`, `GyroRotationFactor`, `WallDistanceFactor`) follow
//! the same convention: a `CustomFactor` returns the unwhitened `r` and its
//! Jacobians in each key's tangent (rotation first for poses), and GTSAM
//! whitens both with the factor's noise model.
//!
//! `tests/export_residuals.rs` checks this table: it rebuilds exported
//! graphs' costs from these residuals alone and matches the reported ones.
//!
//! **Cost.** The graph's cost is `Σ_f ρ(‖e_f‖)` with `ρ(e) = ½e²` for a
//! Gaussian factor (GTSAM's `graph.error(values)`), and with a kernel
//! `ρ` the Huber or Cauchy loss of [`super::robust`] on `‖e‖`; a marginal
//! prior adds `½δᵀHδ + gᵀδ`. `"initial_cost"` and `"final_cost"` of
//! `"optimized"` are this cost at the initial and optimised values.
//!
//! The robust kernel wraps the noise: `noiseModel.Robust.Create(
//! mEstimator.Huber.Create(k), base)` (or `Cauchy`); GTSAM's Huber and
//! Cauchy losses are those of [`super::robust`].
//!
//! **Rotation-only factors.** GTSAM's `PoseRotationPrior<Pose3>` has
//! exactly this error; GTSAM 4.3's Python wrapper has it as
//! `gtsam.PoseRotationPrior3D(key, Rot3, noise)` (3-dimensional noise), the
//! direct rebuild. For older GTSAM versions each exported
//! `PoseRotationPrior` also carries `"gtsam": {"type": "PriorFactorPose3",
//! "measurement": POSE, "sigmas": [σr.., 1e6, 1e6, 1e6]}`: a pose prior
//! with the measured rotation, the variable's initial position and
//! translation sigmas of 10⁶ m. Its rotation rows are exactly `Log(R_Z⁻¹R)`
//! with Jacobian `[J_r⁻¹, 0]` (the top blocks of
//! `Pose3::LogmapDerivative`), and its translation rows add at most
//! `(Δp/10⁶)²` ≈ 10⁻¹⁴ to the cost, so the optimum and marginals agree
//! with this crate's to that precision.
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
//! **Marginal prior** (fixed-lag windows, [`super::FixedLag::window_graph`]):
//! `{"type": "MarginalPrior", "keys": [..], "linearization_point": [..],
//! "information": [[..] x d], "gradient": [..]}`. `"keys"` are sample 0's
//! keys in block order (`b0`, `t0`, then `g0`, `h0` with bias variables,
//! then `u0`, `v0`, `w0` with walk variables); `"linearization_point"` has
//! one value per key, in the same order: a POSE for `b0` and `t0`, an
//! `[x, y, z]` for each bias or walk. The cost is `½δᵀHδ + gᵀδ`, `H` the
//! `d × d` `"information"` (rows in block order), `g` the `"gradient"`, and
//! `δ = x ⊖ x̄` the product local coordinates at the linearisation point
//! `x̄` (per pose `[Log(R̄ᵀR); R̄ᵀ(p − p̄)]`, rotation first; per vector
//! `v − v̄`). GTSAM: `LinearContainerFactor(HessianFactor(keys,
//! H, −g, 0), linearization_point)` (whose chart equals this one to first
//! order).
//!
//! Python sketch of a rebuild:
//!
//! ```text
//! pose = lambda m: gtsam.Pose3(gtsam.Rot3.Quaternion(*m["quaternion"]), np.array(m["position"]))
//! def robustify(base, r):
//!     if r is None: return base
//!     k = (gtsam.noiseModel.mEstimator.Huber if r["type"] == "huber" else gtsam.noiseModel.mEstimator.Cauchy)
//!     return gtsam.noiseModel.Robust.Create(k.Create(r["k"]), base)
//! def noise(f):
//!     n = f["noise"]
//!     base = (gtsam.noiseModel.Diagonal.Sigmas(np.array(n["sigmas"])) if n["type"] == "diagonal"
//!             else gtsam.noiseModel.Gaussian.Covariance(np.array(n["covariance"])))
//!     return robustify(base, f["robust"])
//! sym = {v["key"]: v["symbol"] for v in d["variables"]}
//! for f in d["factors"]:
//!     k = [sym[s] for s in f["keys"]]
//!     if f["type"] == "PriorFactorPose3":   g.add(gtsam.PriorFactorPose3(k[0], pose(f["measurement"]), noise(f)))
//!     if f["type"] == "BetweenFactorPose3": g.add(gtsam.BetweenFactorPose3(k[0], k[1], pose(f["measurement"]), noise(f)))
//!     if f["type"] == "PoseRotationPrior":   # GTSAM 4.3: PoseRotationPrior3D
//!         g.add(gtsam.PoseRotationPrior3D(k[0], gtsam.Rot3.Quaternion(*f["measurement"]["quaternion"]), noise(f)))
//!     ...
//! ```
//!
//! Layout of this module: the serde types of the schema in `schema`; the
//! conversions of poses, noise, kernels, values and the pipe in `convert`;
//! [`to_json`] in `write`; [`from_json`] in `read`, with the factors read
//! back in `read_factor`.

mod convert;
mod read;
mod read_factor;
mod schema;
mod write;

pub use read::{Imported, from_json};
pub use schema::{FORMAT, VERSION};
pub use write::to_json;
