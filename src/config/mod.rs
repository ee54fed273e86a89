//! The inputs of a run, read and validated: TOML reading that reports every
//! problem at once ([`input`]), robot model files ([`model`]), scene files
//! ([`scene`]) and their `[render]` section ([`render`]), and the limits
//! every user-given size is checked against ([`limits`]).
//!
//! Everything here is constant for a run (MuJoCo's *model*, as opposed to
//! its *data*): the later stages read it and never change it.

pub mod input;
pub mod limits;
pub mod model;
pub mod render;
pub mod scene;
