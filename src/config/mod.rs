//! The inputs of a run, read and validated: TOML reading that reports every
//! problem at once ([`input`]), robot model files ([`model`]), scene files
//! ([`scene`]) and their `[render]` section ([`render`]).
//!
//! Everything here is constant for a run (MuJoCo's *model*, as opposed to
//! its *data*): the later stages read it and never change it.

pub mod input;
pub mod model;
pub mod render;
pub mod scene;
