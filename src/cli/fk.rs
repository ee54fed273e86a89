//! `kresling fk --model FILE --tendons L1,L2,L3 [...]`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use kresling::RobotModel;
use kresling::kinematics::{self, ChainPose, Jacobian, Tendons};
use nalgebra::Isometry3;
use serde_json::{Value, json};

use kresling::config::limits::{MAX_BACKBONE_POINTS, thousands};

use super::BadInput;

#[derive(Debug, Args)]
pub struct FkArgs {
    /// Robot model file (TOML).
    #[arg(long)]
    model: PathBuf,
    /// Tendon lengths of one section in metres, "L1,L2,L3"; give one
    /// --tendons per section, bottom section first.
    #[arg(
        long = "tendons",
        value_name = "L1,L2,L3",
        required = true,
        allow_hyphen_values = true
    )]
    tendons: Vec<String>,
    /// Also output K backbone points per section (world frame), K ≥ 2
    /// (at most 100,000 points in all).
    #[arg(long, value_name = "K", allow_negative_numbers = true, value_parser = super::whole_usize)]
    samples: Option<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Also output the 6 × 3N tip Jacobian (rows vx, vy, vz, wx, wy, wz in
    /// the base frame; columns section-major).
    #[arg(long)]
    jacobian: bool,
    /// Accept tendon lengths outside the model's tendon_range.
    #[arg(long)]
    allow_out_of_range: bool,
}

/// Parse one "--tendons" group.
fn parse_group(i: usize, s: &str) -> Result<Tendons, BadInput> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(BadInput(format!(
            "--tendons group {} ({s:?}) has {} value(s); expected three comma-separated tendon lengths in metres, e.g. 0.06,0.08,0.10",
            i + 1,
            parts.len()
        )));
    }
    let mut out = [0.0; 3];
    for (slot, p) in out.iter_mut().zip(&parts) {
        *slot = p.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
            BadInput(format!(
                "--tendons group {} ({s:?}): {p:?} is not a finite number; expected three comma-separated tendon lengths in metres",
                i + 1
            ))
        })?;
    }
    Ok(out)
}

fn pose_json(p: &Isometry3<f64>) -> Value {
    let q = p.rotation.quaternion();
    json!({
        "position": [p.translation.x, p.translation.y, p.translation.z],
        "quaternion": [q.w, q.i, q.j, q.k],
    })
}

pub fn run(a: FkArgs) -> anyhow::Result<ExitCode> {
    let model = RobotModel::load(&a.model)?;
    let tendons = checked_tendons(&a, &model)?;
    let chain = kinematics::forward(&model.sections, &tendons, &Isometry3::identity())
        .context("forward kinematics")?;
    if a.json {
        print_json(&a, &model, &tendons, &chain)?;
    } else {
        print_table(&a, &model, &tendons, &chain)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The `--tendons` groups, one per section, after the flag checks: every
/// group's numbers, the group count, `--samples` (at least 2, and within
/// [`MAX_BACKBONE_POINTS`] in all) and (without `--allow-out-of-range`) the
/// model's tendon ranges. Every problem is reported at once.
fn checked_tendons(a: &FkArgs, model: &RobotModel) -> anyhow::Result<Vec<Tendons>> {
    let mut probs: Vec<String> = Vec::new();
    let mut tendons: Vec<Tendons> = Vec::new();
    for (i, s) in a.tendons.iter().enumerate() {
        match parse_group(i, s) {
            Ok(t) => tendons.push(t),
            Err(BadInput(m)) => probs.push(m),
        }
    }
    let sections = model.sections.len();
    if a.tendons.len() != sections {
        probs.push(format!(
            "model {} has {sections} section(s), so it needs {sections} --tendons group(s) (one per section, bottom first); got {}",
            a.model.display(),
            a.tendons.len()
        ));
    }
    if let Some(k) = a.samples {
        if k < 2 {
            probs.push(format!(
                "--samples {k}: need at least 2 backbone points per section"
            ));
        } else if k as u128 * sections as u128 > MAX_BACKBONE_POINTS as u128 {
            probs.push(format!(
                "--samples {k}: {k} points per section × {sections} section(s) = {} backbone points, over the limit of {} (at most {} per section for this model)",
                thousands(k as u128 * sections as u128),
                thousands(MAX_BACKBONE_POINTS as u128),
                thousands((MAX_BACKBONE_POINTS / sections.max(1)) as u128)
            ));
        }
    }
    if probs.is_empty() && !a.allow_out_of_range {
        let range = model.range_problems(&tendons);
        if !range.is_empty() {
            probs.push(format!(
                "{} (model {}); pass --allow-out-of-range to compute anyway",
                range.join("; "),
                a.model.display()
            ));
        }
    }
    match probs.len() {
        0 => Ok(tendons),
        1 => Err(BadInput(probs.remove(0)).into()),
        n => Err(BadInput(format!(
            "{n} problems with the flags:\n  {}",
            probs.join("\n  ")
        ))
        .into()),
    }
}

/// The tip Jacobian at the base frame (6 × 3N).
fn jacobian(model: &RobotModel, tendons: &[Tendons]) -> anyhow::Result<Jacobian> {
    let (_, j) = kinematics::tip_jacobian(&model.sections, tendons, &Isometry3::identity())?;
    Ok(j)
}

/// `--json`: the sections, the tip, and the backbone and Jacobian when asked.
fn print_json(
    a: &FkArgs,
    model: &RobotModel,
    tendons: &[Tendons],
    chain: &ChainPose,
) -> anyhow::Result<()> {
    let tip = chain.tip();
    let (roll, pitch, yaw) = tip.rotation.euler_angles();
    let sections: Vec<Value> = chain
        .sections
        .iter()
        .zip(tendons)
        .map(|(s, l)| {
            json!({
                "tendons": l,
                "theta": s.arc.theta(),
                "phi": s.arc.phi(),
                "arc_length": s.arc.s,
                "kappa": s.arc.kappa(),
                "arc_end": pose_json(&s.arc_end),
                "end": pose_json(&s.end),
            })
        })
        .collect();
    let mut tip_json = pose_json(&tip);
    tip_json["rpy"] = json!([roll, pitch, yaw]);
    let mut out = json!({
        "model": model.name,
        "units": "SI (m, rad); quaternion [w, x, y, z]; rpy ZYX",
        "sections": sections,
        "tip": tip_json,
    });
    if let Some(k) = a.samples {
        let pts: Vec<[f64; 3]> = chain.backbone_points(k).map(|p| [p.x, p.y, p.z]).collect();
        out["backbone"] = json!(pts);
    }
    if a.jacobian {
        let j = jacobian(model, tendons)?;
        let rows: Vec<Vec<f64>> = (0..6).map(|r| j.row(r).iter().copied().collect()).collect();
        out["jacobian"] = json!(rows);
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// The table: one row per section, the tip pose, and the backbone and
/// Jacobian when asked.
fn print_table(
    a: &FkArgs,
    model: &RobotModel,
    tendons: &[Tendons],
    chain: &ChainPose,
) -> anyhow::Result<()> {
    println!("model {} ({} section(s))", model.name, model.sections.len());
    println!(
        "{:>3}  {:>28}  {:>10} {:>10} {:>10} {:>10}  {:>32}",
        "sec",
        "tendons l1,l2,l3 [m]",
        "theta[rad]",
        "phi[rad]",
        "s[m]",
        "kappa[1/m]",
        "end position x,y,z [m]"
    );
    for (k, (s, l)) in chain.sections.iter().zip(tendons).enumerate() {
        let p = s.end.translation.vector;
        println!(
            "{:>3}  {:>28}  {:>10.6} {:>10.6} {:>10.6} {:>10.4}  {:>10.7} {:>10.7} {:>10.7}",
            k + 1,
            format!("{:.5},{:.5},{:.5}", l[0], l[1], l[2]),
            s.arc.theta(),
            s.arc.phi(),
            s.arc.s,
            s.arc.kappa(),
            p.x,
            p.y,
            p.z
        );
    }
    print_tip(&chain.tip());
    if let Some(k) = a.samples {
        println!("backbone [m] ({k} points per section, world frame):");
        for p in chain.backbone_points(k) {
            println!("  {:.7} {:.7} {:.7}", p.x, p.y, p.z);
        }
    }
    if a.jacobian {
        let j = jacobian(model, tendons)?;
        println!("tip Jacobian (rows vx vy vz [m/m], wx wy wz [rad/m]; base frame):");
        for r in 0..6 {
            let row: Vec<String> = j.row(r).iter().map(|x| format!("{x:>10.5}")).collect();
            println!("  {}", row.join(" "));
        }
    }
    Ok(())
}

/// The table's tip lines: position, quaternion and roll/pitch/yaw.
fn print_tip(tip: &Isometry3<f64>) {
    let (roll, pitch, yaw) = tip.rotation.euler_angles();
    let p = tip.translation.vector;
    let q = tip.rotation.quaternion();
    println!(
        "tip position [m]        x {:.7}  y {:.7}  z {:.7}",
        p.x, p.y, p.z
    );
    println!(
        "tip quaternion [w,x,y,z] {:.7} {:.7} {:.7} {:.7}",
        q.w, q.i, q.j, q.k
    );
    println!(
        "tip roll/pitch/yaw ZYX   {:.6} {:.6} {:.6} rad  ({:.3}° {:.3}° {:.3}°)",
        roll,
        pitch,
        yaw,
        roll.to_degrees(),
        pitch.to_degrees(),
        yaw.to_degrees()
    );
}
