//! Running a scene with the dynamic contact model: its setup from the
//! scene, the loop ([`crate::locomotion::dynamic`]), and the kinematic run
//! of the same gait that its efficiency is measured against.

use crate::config::scene::Scene;
use crate::contact::dynamic::DynamicOptions;
use crate::geometry::pipe;
use crate::kinematics::{self, Tendons};
use crate::locomotion::dynamic::{self, DynamicSetup};
use crate::locomotion::gait::End;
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
        actuator: super::actuator(scene),
        control: super::control(scene),
    };
    // rapier's solver has panicked on its own bookkeeping (a stale contact
    // reference) when a body slid out of the end of the wall mesh; the loop
    // stops before that, and any panic left becomes an error of this run
    // rather than an abort of the program (or of a whole sweep).
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        dynamic::simulate(&setup, progress)
    }))
    .map_err(|e| {
        let msg = e
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| e.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        RunError::Engine(format!("rapier panicked: {msg}"))
    })??;
    Ok(run)
}

/// The progress of the same gait on an ideal kinematic inchworm: what the
/// dynamic run's efficiency is measured against.
///
/// The reference replays the dynamic run's own commanded tendon lengths and
/// its own switch schedule on a body that never slips and stays on the
/// pipe's axis: with the chord `c = |p_top − p_bottom|` of the PCC shape
/// (the truth model's forward kinematics), the bottom disk advances by
/// `−Δc` over every step in which the top is anchored and stands still
/// while the bottom is anchored, so its progress is `Σ_top anchored −Δc`.
/// (The kinematic contact models cannot serve as the reference here: they
/// have no compliance, so a gait that wedges its end sections in a snug pipe
/// halts them at the first sample of every cycle.)
pub fn kinematic_progress(scene: &Scene, run: &Run) -> Result<f64, RunError> {
    let sections = &scene.truth_model().sections;
    let chord = |t: &[Tendons]| -> Result<f64, RunError> {
        Ok(kinematics::tip(sections, t)?.translation.vector.norm())
    };
    let mut sum = 0.0;
    for w in run.samples.windows(2) {
        if w[1].anchored == End::Top {
            sum -= chord(&w[1].tendons)? - chord(&w[0].tendons)?;
        }
    }
    Ok(sum)
}
