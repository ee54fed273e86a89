//! The contact model a scene asks for, built from its pipe: analytic (the
//! centreline), physics (rapier against the wall mesh) or none (free space).

use crate::config::scene::Scene;
use crate::contact::analytic::AnalyticContact;
use crate::contact::physics::{CentrelineBound, PhysicsContact, PhysicsOptions};
use crate::contact::{ContactModel, ModelKind, NoContact};
use crate::geometry::pipe;
use crate::locomotion::gait::{self, End};

use super::RunError;

/// Build the contact model a scene asks for (`model` overrides the scene).
pub fn contact_model(scene: &Scene, model: ModelKind) -> Result<Box<dyn ContactModel>, RunError> {
    let Some(p) = &scene.pipe else {
        return Ok(Box::new(NoContact));
    };
    match model {
        ModelKind::Analytic => match &p.geometry {
            Some(g) => Ok(Box::new(AnalyticContact::new(g.clone()))),
            None => Err(RunError::Pipe(pipe::PipeError::InvalidGeometry {
                field: "contact.model".into(),
                value: "\"analytic\"".into(),
                rule: "a mesh pipe has no centreline: use the physics model",
            })),
        },
        ModelKind::Physics => Ok(Box::new(physics_contact(scene, true)?)),
        ModelKind::Dynamic => Err(RunError::NotKinematic),
    }
}

/// The rapier contact model of a scene with a pipe: the wall generated from
/// the centreline (or read from the mesh file) and one link body per body.
/// A generated wall gets the exact centreline filter when
/// `centreline_filter` (links proved clear of the wall skip rapier); a mesh
/// file has no centreline.
pub fn physics_contact(scene: &Scene, centreline_filter: bool) -> Result<PhysicsContact, RunError> {
    let Some(p) = &scene.pipe else {
        return Err(RunError::Pipe(pipe::PipeError::InvalidGeometry {
            field: "pipe".into(),
            value: String::new(),
            rule: "the physics model needs a pipe",
        }));
    };
    let mesh = match (&p.geometry, &p.mesh_file) {
        (Some(g), _) => g.wall_mesh(scene.contact.facets, scene.contact.axial_step)?,
        (None, Some(f)) => pipe::load_obj(f)?,
        (None, None) => unreachable!("a scene pipe has a geometry or a mesh"),
    };
    let mut caps = Vec::new();
    gait::shape(
        scene.truth_model(),
        scene.gait.profile,
        End::Bottom,
        &scene.initial,
        &scene.initial_tendons,
        &mut caps,
    );
    let opts = PhysicsOptions {
        prediction_distance: scene.contact.prediction_distance,
        ..PhysicsOptions::default()
    };
    let bound =
        p.geometry.as_ref().filter(|_| centreline_filter).map(|g| {
            CentrelineBound::for_wall_mesh(g, scene.contact.facets, scene.contact.axial_step)
        });
    Ok(PhysicsContact::with_bound(&mesh, &caps, &opts, bound)
        .map_err(crate::contact::ContactError::from)?)
}
