//! `kresling check FILE`: a robot model, an IMU model or a scene.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use kresling::RobotModel;
use kresling::config::input::read_toml;
use kresling::config::scene::Scene;
use kresling::sensors::imu::ImuModel;

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Robot model, IMU model or scene file (TOML) to validate.
    file: PathBuf,
}

pub fn run(a: CheckArgs) -> anyhow::Result<ExitCode> {
    let table = read_toml(&a.file)?;
    if !table.contains_key("sections")
        && (table.contains_key("robot") || table.contains_key("gait"))
    {
        let s = Scene::from_table(&a.file, &table)?;
        println!(
            "{}: ok: scene {:?}, robot {:?} ({} section{}), {} cycle(s), pipe {}, contact {} ({})",
            a.file.display(),
            s.name,
            s.model.name,
            s.model.sections.len(),
            if s.model.sections.len() == 1 { "" } else { "s" },
            s.gait.cycles.len(),
            s.pipe.as_ref().map_or("none", |p| p.kind),
            // as `run` reports it: no pipe, no contact model
            if s.pipe.is_none() {
                "none"
            } else {
                s.contact.model.name()
            },
            s.contact.rule.bodies.name()
        );
        return Ok(ExitCode::SUCCESS);
    }
    if !table.contains_key("sections")
        && (table.contains_key("gyro") || table.contains_key("ahrs") || table.contains_key("accel"))
    {
        let m = ImuModel::from_table(&a.file, &table)?;
        println!(
            "{}: ok: IMU model {:?} ({}), gyro noise {:.3e} rad/s/√Hz, AHRS heading drift {:.3e} rad/√s",
            a.file.display(),
            m.name,
            m.source,
            m.gyro.noise_density,
            m.ahrs.drift[2]
        );
        return Ok(ExitCode::SUCCESS);
    }
    let model = RobotModel::from_table(&a.file, &table)?;
    println!(
        "{}: ok: robot model {:?}, {} section(s), rest length {:.4} m, max body radius {:.4} m",
        a.file.display(),
        model.name,
        model.sections.len(),
        model.rest_length(),
        model.max_body_radius()
    );
    for (k, s) in model.sections.iter().enumerate() {
        if s.body_radius <= s.tendon_radius {
            println!(
                "  note: section {}: body_radius {} m ≤ tendon_radius {} m (the tendons lie outside the body; physically inconsistent, as in the paper's model)",
                k + 1,
                s.body_radius,
                s.tendon_radius
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
