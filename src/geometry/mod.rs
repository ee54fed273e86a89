//! Geometry shared by the stages: the pipe ([`pipe`]: centrelines, exact
//! distances, wall meshes, OBJ files) and the SO(3)/SE(3) helpers of the
//! estimators ([`lie`]).

pub mod lie;
pub mod pipe;
