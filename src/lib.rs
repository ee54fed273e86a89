//! # kresling
//!
//! A simulator for tendon-driven Kresling-origami continuum robots that
//! climb inside pipes. The folders are the stages of the data flow:
//!
//! [`config`] (scene, model, `[render]`) → [`kinematics`] (PCC arcs, SE(3)
//! chain) → [`locomotion`] (gait, body, the kinematic and dynamic loops) →
//! [`contact`] (analytic | physics | dynamic) → [`sensors`] (IMUs) → [`estimation`]
//! (filters, smoothers, scores) → [`output`] (summary, CSV files) →
//! [`render`] (PNG, GIF, report). [`geometry`] holds the pipe and the
//! Lie-group helpers the stages share; [`run`] runs one scene through the
//! stages; [`sweep`] runs many seeded, varied simulations of a scene.
//!
//! ## Conventions
//! * SI units everywhere: metres, radians, seconds.
//! * Quaternions are written `[w, x, y, z]`.
//! * Roll, pitch and yaw are ZYX: `R = Rz(yaw) · Ry(pitch) · Rx(roll)`.
//! * The PCC convention is documented in [`kinematics::arc`].

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod config;
pub mod contact;
pub mod control;
pub mod estimation;
pub mod geometry;
pub mod kinematics;
pub mod locomotion;
pub mod output;
pub mod render;
pub mod run;
pub mod sensors;
pub mod sweep;

pub use config::input::{InputError, Problem};
pub use config::model::{RobotModel, SectionModel};
