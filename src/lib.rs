//! # kresling
//!
//! A simulator for tendon-driven Kresling-origami continuum robots that
//! climb inside pipes. The data flow is the module order:
//!
//! scene → [`model`] → [`gait`] and [`kinematics`] → [`body`] →
//! [`contact`] (analytic | physics) → [`sim`] → outputs
//!
//! ## Conventions
//! * SI units everywhere: metres, radians, seconds.
//! * Quaternions are written `[w, x, y, z]`.
//! * Roll, pitch and yaw are ZYX: `R = Rz(yaw) · Ry(pitch) · Rx(roll)`.
//! * The PCC convention is documented in [`kinematics::arc`].

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod body;
pub mod contact;
pub mod estimation;
pub mod gait;
pub mod input;
pub mod kinematics;
pub mod lie;
pub mod model;
pub mod output;
pub mod pipe;
pub mod run;
pub mod scene;
pub mod sim;

pub use input::{InputError, Problem};
pub use model::{RobotModel, SectionModel};
