//! Contact between the robot's body and the pipe wall, behind one trait so
//! that the two models are interchangeable:
//!
//! * [`analytic::AnalyticContact`]: the paper's radius rule done exactly,
//!   `clearance = pipe radius − (distance from the centreline + body radius)`;
//! * [`physics::PhysicsContact`]: rapier3d link bodies against a static
//!   triangle-mesh wall.
//!
//! The third model, [`dynamic`] (in `physics/`, the module that talks to
//! rapier), is not a [`ContactModel`]: rapier moves the
//! body itself (mass, compliance, gravity, friction), so it keeps state and
//! runs its own loop (`locomotion::dynamic`).

pub mod analytic;
pub mod physics;

pub use physics::dynamic;

pub use physics::{Capsule, LinkContact};

/// A failure of a contact model while running.
#[derive(Debug, thiserror::Error)]
pub enum ContactError {
    /// The physics engine rejected a configuration.
    #[error("physics contact: {0}")]
    Physics(#[from] physics::PhysicsError),
}

/// Which contact model a scene uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Exact distance from the pipe centreline.
    Analytic,
    /// rapier3d contacts against a meshed wall.
    Physics,
    /// rapier3d as a dynamics engine: the body free, with mass, compliance,
    /// gravity and friction ([`dynamic`]).
    Dynamic,
}

impl ModelKind {
    /// Name as written in scene files and outputs.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Analytic => "analytic",
            ModelKind::Physics => "physics",
            ModelKind::Dynamic => "dynamic",
        }
    }
}

/// A contact model: evaluates one body configuration at a time.
///
/// `evaluate` must depend only on the configuration passed (no lag, no
/// memory of earlier calls), because the gait bisects on it.
pub trait ContactModel {
    /// Which model this is.
    fn kind(&self) -> ModelKind;
    /// Contacts of every body (same order as `bodies`) into `out`.
    fn evaluate(
        &mut self,
        bodies: &[Capsule],
        out: &mut Vec<LinkContact>,
    ) -> Result<(), ContactError>;
}

/// Free space: no wall, every clearance infinite.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoContact;

impl ContactModel for NoContact {
    fn kind(&self) -> ModelKind {
        ModelKind::Analytic
    }
    fn evaluate(
        &mut self,
        bodies: &[Capsule],
        out: &mut Vec<LinkContact>,
    ) -> Result<(), ContactError> {
        out.clear();
        out.extend(bodies.iter().map(|_| LinkContact {
            clearance: f64::INFINITY,
            in_contact: false,
            penetration: 0.0,
        }));
        Ok(())
    }
}

impl ContactModel for physics::PhysicsContact {
    fn kind(&self) -> ModelKind {
        ModelKind::Physics
    }

    fn evaluate(
        &mut self,
        bodies: &[Capsule],
        out: &mut Vec<LinkContact>,
    ) -> Result<(), ContactError> {
        physics::PhysicsContact::evaluate(self, bodies, out).map_err(Into::into)
    }
}
