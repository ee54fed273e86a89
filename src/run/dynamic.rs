//! Running a scene with the dynamic contact model: its setup from the
//! scene, the loop ([`crate::locomotion::dynamic`]), and the kinematic run
//! of the same gait that its efficiency is measured against.

use crate::config::scene::Scene;
use crate::contact::ModelKind;
use crate::contact::dynamic::DynamicOptions;
use crate::geometry::pipe;
use crate::locomotion::dynamic::{self, DynamicSetup};
use crate::locomotion::sim::Run;

use super::RunError;

/// The wall of a scene's pipe: generated from the centreline or read from
/// the mesh file (`None` in free space).
pub fn wall_mesh(scene: &Scene) -> Result<Option<pipe::TriMesh>, RunError> {
    let Some(p) = &scene.pipe else {
        return Ok(None);
    };
    Ok(Some(match (&p.geometry, &p.mesh_file) {
        (Some(g), _) => g.wall_mesh(scene.contact.facets, scene.contact.axial_step)?,
        (None, Some(f)) => pipe::load_obj(f)?,
        (None, None) => unreachable!("a scene pipe has a geometry or a mesh"),
    }))
}

/// Simulate a scene with the dynamic model.
pub fn simulate(scene: &Scene, progress: impl FnMut(usize, usize)) -> Result<Run, RunError> {
    let mesh = wall_mesh(scene)?;
    let (origin, axis) = scene.height_frame();
    let d = &scene.contact.dynamic;
    let setup = DynamicSetup {
        model: scene.truth_model(),
        gait: &scene.gait,
        initial: scene.initial,
        initial_tendons: scene.initial_tendons.clone(),
        wall: mesh.as_ref(),
        pipe: scene.pipe.as_ref().and_then(|p| p.geometry.as_ref()),
        opts: DynamicOptions {
            dt: d.dt,
            substeps: d.substeps,
            friction: d.friction,
            gravity: scene.world.gravity,
            ..DynamicOptions::default()
        },
        payload: scene.world.payload,
        anchor_force: d.anchor_force,
        fall_distance: d.fall_distance,
        settle: d.settle,
        release_samples: d.release_samples,
        release_force: d.release_force,
        height_origin: origin,
        height_axis: axis,
    };
    Ok(dynamic::simulate(&setup, progress)?)
}

/// Progress of the bottom disk along the pipe's centreline from the first
/// to the last sample (m; along the height axis without a centreline).
pub fn progress(scene: &Scene, run: &Run) -> f64 {
    let (Some(first), Some(last)) = (run.samples.first(), run.samples.last()) else {
        return 0.0;
    };
    let at = |p: &nalgebra::Isometry3<f64>| {
        let q = nalgebra::Point3::from(p.translation.vector);
        match scene.pipe.as_ref().and_then(|p| p.geometry.as_ref()) {
            Some(g) => g.axial_coordinate(&q),
            None => {
                let (o, a) = scene.height_frame();
                (q - o).dot(&a)
            }
        }
    };
    at(&last.bottom) - at(&first.bottom)
}

/// The progress of the same gait with a kinematic model (analytic with a
/// centreline, physics for a mesh pipe): what the dynamic run's efficiency
/// is measured against.
pub fn kinematic_progress(scene: &Scene) -> Result<f64, RunError> {
    let mut sc = scene.clone();
    let kind = match sc.pipe.as_ref().map(|p| p.geometry.is_some()) {
        Some(false) => ModelKind::Physics,
        _ => ModelKind::Analytic,
    };
    sc.contact.model = kind;
    let mut cm = super::contact_model(&sc, kind)?;
    let run = crate::locomotion::sim::simulate(&super::setup(&sc), cm.as_mut(), |_, _| {})?;
    Ok(progress(&sc, &run))
}
