//! A copy of a run's inputs in its output folder (`inputs/scene.toml`,
//! `inputs/robot.toml`, `inputs/imu.toml` when the scene has IMUs, and the
//! wall mesh of a mesh pipe), so that
//! `kresling render DIR` can redraw a run without the original files.

use std::path::Path;

use super::RenderError;
use crate::config::input::read_toml;
use crate::config::scene::Scene;
use crate::output::atomic::write_atomic;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RenderError + '_ {
    move |source| RenderError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Write `dir/inputs/`: the scene file as run (its `robot` and mesh `file`
/// pointing into `inputs/`, and the name, seed, contact model and
/// estimators that were used, command-line overrides included), the robot model file and the
/// mesh file if any.
pub fn write_inputs(dir: &Path, scene: &Scene) -> Result<(), RenderError> {
    let inputs = dir.join("inputs");
    let mut table = read_toml(&scene.path).map_err(RenderError::Input)?;
    table.insert("name".into(), toml::Value::String(scene.name.clone()));
    table.insert("robot".into(), toml::Value::String("robot.toml".into()));
    table.insert(
        "seed".into(),
        toml::Value::Integer(i64::try_from(scene.seed).unwrap_or(i64::MAX)),
    );
    let contact = table
        .entry("contact")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(c) = contact {
        c.insert(
            "model".into(),
            toml::Value::String(scene.contact.model.name().into()),
        );
    }
    if let Some(e) = &scene.estimators {
        let names: Vec<String> = e.run.iter().map(|k| k.name().to_string()).collect();
        Scene::override_estimators(&mut table, &names);
    }
    if let (Some(p), Some(toml::Value::Table(pt))) = (&scene.pipe, table.get_mut("pipe"))
        && let Some(f) = &p.mesh_file
    {
        let name = f
            .file_name()
            .map_or_else(|| "wall.obj".into(), |n| n.to_string_lossy().into_owned());
        let bytes = std::fs::read(f).map_err(|source| RenderError::Read {
            path: f.clone(),
            source,
        })?;
        let dst = inputs.join(&name);
        write_atomic(&dst, &bytes).map_err(io(&dst))?;
        pt.insert("file".into(), toml::Value::String(name));
    }
    let robot = std::fs::read(&scene.robot_path).map_err(|source| RenderError::Read {
        path: scene.robot_path.clone(),
        source,
    })?;
    let rp = inputs.join("robot.toml");
    write_atomic(&rp, &robot).map_err(io(&rp))?;
    if let (Some(imu), Some(toml::Value::Table(it))) = (&scene.imu, table.get_mut("imu")) {
        let bytes = std::fs::read(&imu.model_path).map_err(|source| RenderError::Read {
            path: imu.model_path.clone(),
            source,
        })?;
        let ip = inputs.join("imu.toml");
        write_atomic(&ip, &bytes).map_err(io(&ip))?;
        it.insert("model".into(), toml::Value::String("imu.toml".into()));
    }
    let text = format!(
        "# The scene as run, copied by `kresling run` from {}\n# (robot, IMU and mesh files point into this folder).\n{}",
        scene.path.display(),
        toml::to_string(&table).map_err(|e| RenderError::Draw(format!("scene copy: {e}")))?
    );
    let sp = inputs.join("scene.toml");
    write_atomic(&sp, text.as_bytes()).map_err(io(&sp))
}
