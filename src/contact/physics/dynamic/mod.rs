//! The dynamic contact model (`contact.model = "dynamic"`): rapier as a
//! dynamics engine. The robot is a free pseudo-rigid-body chain of dynamic
//! bodies with mass and inertia ([`chain`]), jointed by springs whose rest
//! positions are the PCC shape of the commanded tendon lengths; gravity,
//! the wall's contact forces and Coulomb friction decide where it goes
//! ([`world`]). Nothing is anchored by decree.
//!
//! Unlike the kinematic models behind [`crate::contact::ContactModel`] (a pure
//! function of the configuration), this one has state (poses and
//! velocities), so it has its own loop: `locomotion::dynamic`.

pub mod chain;
pub mod world;

pub use chain::{JointTarget, LinkKind, PrbChain};
pub use world::{BodyForce, DynamicError, DynamicOptions, DynamicWorld};
