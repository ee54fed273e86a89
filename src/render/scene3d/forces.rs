//! Image 8d: the wall forces of a dynamic run in 3D: the body inside the
//! semi-transparent pipe at the sample with the largest total normal
//! force, an arrow along the wall's force on every touching body from its
//! contact point, in 3D and viewed along the height axis.
//!
//! The body is drawn along the chain the dynamic model simulated, not
//! rebuilt from the tendon lengths: `trajectory.csv` of a dynamic run
//! holds the commanded lengths, and the wall keeps the chain from taking
//! the commanded shape. `forces.csv` gives each body's origin when it is
//! off the wall, and its contact point when it touches.

use nalgebra::{Point3, Vector3};

use super::layout::two_views;
use super::{C_ANCHOR, C_BODY, C_DISK, C_PIPE, Entry, add_body, add_pipe, pt};
use crate::config::model::RobotModel;
use crate::render::data::{ForceRow, RunData, TrajRow};
use crate::render::draw3d::{Drawing, Rgb, perp};
use crate::render::font::{Key, fmt_len, nice_length, rgb};
use crate::render::geom::{BodyShape, Disk};
use crate::render::{Pic, RenderError};

/// The force arrows.
pub const C_FORCE: Rgb = [0.80, 0.06, 0.52];

/// The sample with the largest total normal force over all bodies and
/// that total (N); the first of equal ones, `None` without rows. The rows
/// of a sample are consecutive, as `forces.csv` writes them.
pub fn peak_force_sample(rows: &[ForceRow]) -> Option<(usize, f64)> {
    let mut totals: Vec<(usize, f64)> = Vec::new();
    for r in rows {
        match totals.last_mut() {
            Some((s, t)) if *s == r.sample => *t += r.normal,
            _ => totals.push((r.sample, r.normal)),
        }
    }
    let mut best: Option<(usize, f64)> = None;
    for (s, t) in totals {
        let better = best.is_none_or(|(bs, bt)| t > bt || (t == bt && s < bs));
        if better {
            best = Some((s, t));
        }
    }
    best
}

/// The section (1-based) of a body id: 1 for `bottom`, k for `s{k}…`.
fn section_of(id: &str) -> Option<usize> {
    if id == "bottom" {
        return Some(1);
    }
    let digits: String = id
        .strip_prefix('s')?
        .chars()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    digits.parse().ok()
}

/// A point on a body's axis: its origin when it is off the wall, else its
/// contact point moved by the body radius along the wall's force (toward
/// the axis).
fn axis_point(r: &ForceRow, radius: f64) -> Point3<f64> {
    match r.force.try_normalize(1e-12) {
        Some(n) if r.contact => r.point + n * radius,
        _ => r.point,
    }
}

/// The body at sample `row` along the simulated chain: a backbone from
/// the recorded bottom disk through every body of `at` (in file order, see
/// [`axis_point`]) to the recorded top disk, points closer than 1 mm to
/// the last one left out; the end disks at the recorded poses and section
/// k's disk after its rigid link `s{k}L`.
fn chain_body(model: &RobotModel, row: &TrajRow, at: &[&ForceRow]) -> BodyShape {
    let n = model.sections.len();
    let radius = |k: usize| model.sections[k.clamp(1, n) - 1].body_radius;
    let mut backbone = vec![pt(&row.bottom)];
    let mut radii = vec![radius(1)];
    // index into the backbone of the point after each rigid link
    let mut after_link: Vec<(usize, usize)> = Vec::new();
    let mut pending: Option<usize> = None;
    for r in at.iter().filter(|r| r.body != "bottom") {
        let k = section_of(&r.body).unwrap_or(1);
        let q = axis_point(r, radius(k));
        if (q - backbone[backbone.len() - 1]).norm() < 1e-3 {
            continue;
        }
        backbone.push(q);
        radii.push(radius(k));
        if let Some(k) = pending.take() {
            after_link.push((k, backbone.len() - 1));
        }
        if r.body.ends_with('L') && k < n {
            pending = Some(k);
        }
    }
    backbone.push(pt(&row.top));
    radii.push(radius(n));
    let z = Vector3::z();
    let mut disks = vec![Disk {
        centre: backbone[0],
        normal: row.bottom.rotation * z,
        radius: radius(1),
        index: 0,
    }];
    for (k, i) in after_link {
        let dir = (backbone[i] - backbone[i - 1]).try_normalize(1e-12);
        disks.push(Disk {
            centre: backbone[i],
            normal: dir.unwrap_or(z),
            radius: radius(k),
            index: k,
        });
    }
    disks.push(Disk {
        centre: pt(&row.top),
        normal: row.top.rotation * z,
        radius: radius(n),
        index: n,
    });
    BodyShape {
        backbone,
        radii,
        disks,
        arcs: Vec::new(),
        tip: row.top,
    }
}

/// Length of the body's backbone (m).
fn backbone_length(b: &BodyShape) -> f64 {
    b.backbone.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// The arrows' scale: metres per newton such that the largest force of
/// `touching` is a third of `length` m, and a round reference force for
/// the legend (N).
fn arrow_scale(touching: &[&ForceRow], length: f64) -> (f64, f64) {
    let fmax = touching
        .iter()
        .map(|r| r.force.norm())
        .fold(0.0, f64::max)
        .max(1e-9);
    let m_per_n = length / 3.0 / fmax;
    (m_per_n, nice_length(fmax / 2.0))
}

/// The 3D view's drawing: the body, translucent so that the arrows show
/// through it, and the arrows from the contact points.
fn drawing(body: &BodyShape, row: &TrajRow, touching: &[&ForceRow], m_per_n: f64) -> Drawing {
    let mut d = Drawing::default();
    add_body(&mut d, body, row.anchored, 0.5, true, 20);
    add_arrows(&mut d, touching, m_per_n);
    d
}

/// The top view's drawing: the backbone, the disks' rims and the arrows.
fn top_drawing(body: &BodyShape, touching: &[&ForceRow], m_per_n: f64) -> Drawing {
    let mut d = Drawing::default();
    d.polyline(&body.backbone, C_DISK, 2.0, None);
    for k in &body.disks {
        let (u, v) = perp(&k.normal);
        let rim: Vec<Point3<f64>> = (0..=40)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 40.0;
                k.centre + (u * a.cos() + v * a.sin()) * k.radius
            })
            .collect();
        d.polyline(&rim, C_DISK, 1.2, None);
    }
    add_arrows(&mut d, touching, m_per_n);
    d
}

/// An arrow from every touching body's contact point along the wall's
/// force on it, `m_per_n` m per N, and a dot at the contact point.
fn add_arrows(d: &mut Drawing, touching: &[&ForceRow], m_per_n: f64) {
    for r in touching {
        d.arrow(r.point, r.point + r.force * m_per_n, C_FORCE, 2.4);
        d.mark(r.point, C_FORCE, 3.0);
    }
}

/// Image 8d: The body in the pipe at the sample with the largest total
/// normal force, with the wall's force on every touching body.
pub fn forces3d(data: &RunData) -> Result<Pic, RenderError> {
    let Some(p) = &data.scene.pipe else {
        return Err(RenderError::Draw("no pipe".into()));
    };
    let rows = data.forces.as_deref().unwrap_or(&[]);
    let (s, total) = peak_force_sample(rows).unwrap_or((0, 0.0));
    let row = data.row(s).ok_or_else(|| {
        RenderError::Draw(format!("forces.csv: sample {s} not in trajectory.csv"))
    })?;
    let at: Vec<&ForceRow> = rows.iter().filter(|r| r.sample == s).collect();
    let body = chain_body(data.scene.truth_model(), row, &at);
    let touching: Vec<&ForceRow> = at
        .iter()
        .copied()
        .filter(|r| r.contact && r.force.norm() > 0.0)
        .collect();
    let length = backbone_length(&body);
    let (m_per_n, f_ref) = arrow_scale(&touching, length);
    let mut d = drawing(&body, row, &touching, m_per_n);
    let mut d2 = top_drawing(&body, &touching, m_per_n);
    let fit = d.points();
    let margin = p.radius * 1.5;
    add_pipe(&mut d, p, &fit, margin, 0.22, Some(0.05))?;
    add_pipe(&mut d2, p, &fit, margin, 0.0, None)?;
    // the whole wall drawn, its end rings too, in view
    let fit2 = d.points();
    let entries: Vec<Entry> = vec![
        (
            Key::Arrow,
            rgb(C_FORCE),
            if touching.is_empty() {
                "wall force on a body (none touches the wall)".into()
            } else {
                format!(
                    "wall force on a body (arrow: {} N = {})",
                    (f_ref * 1e6).round() / 1e6,
                    fmt_len(f_ref * m_per_n)
                )
            },
        ),
        (Key::Dot, rgb(C_FORCE), "its contact point".into()),
        (
            Key::Box,
            rgb(C_BODY),
            "body along the simulated chain".into(),
        ),
        (Key::Box, rgb(C_ANCHOR), "anchored disk".into()),
        (
            Key::Box,
            rgb(C_PIPE),
            format!(
                "pipe wall, inner radius {} (rings every 50 mm)",
                fmt_len(p.radius)
            ),
        ),
    ];
    let sub = format!(
        "sample {} (t = {:.2} s), the largest total normal force: {total:.2} N on {} touching bodies; {} end anchored",
        row.sample,
        row.time,
        touching.len(),
        row.anchored.name()
    );
    two_views(
        data,
        &d,
        &d2,
        &fit2,
        &format!("Wall forces in the pipe: {}", data.scene.name),
        &sub,
        &entries,
    )
}

#[cfg(test)]
mod tests;
