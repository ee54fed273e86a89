//! Images 3 and 4: the climb in free space and inside the
//! semi-transparent pipe: both disks' paths, the cycle base points, the
//! start and final points and the body at the last sample, in 3D and
//! viewed along the height axis.

use nalgebra::Point3;
use plotters::prelude::RGBColor;

use super::layout::two_views;
use super::{C_ANCHOR, C_BODY, C_BOTTOM, C_PIPE, C_TOP, Entry, add_body, add_pipe, around, pt};
use crate::locomotion::gait::End;
use crate::render::data::RunData;
use crate::render::draw3d::Drawing;
use crate::render::font::{Key, fmt_len, rgb};
use crate::render::geom;
use crate::render::{Pic, RenderError};

/// The climb's paths and points, and the body at the last sample when
/// `final_alpha` is given (at that opacity); with the legend entries.
fn climb_drawing(data: &RunData, final_alpha: Option<f32>) -> (Drawing, Vec<Entry>) {
    let mut d = Drawing::default();
    let bottoms: Vec<Point3<f64>> = data.traj.iter().map(|r| pt(&r.bottom)).collect();
    let tops: Vec<Point3<f64>> = data.traj.iter().map(|r| pt(&r.top)).collect();
    d.polyline(&bottoms, C_BOTTOM, 2.2, None);
    d.polyline(&tops, C_TOP, 2.2, None);
    let last = data.traj.last().unwrap_or(&data.traj[0]);
    if let Some(alpha) = final_alpha
        && let Ok(b) = geom::body_of(data, last)
    {
        add_body(&mut d, &b, last.anchored, alpha, true, 20);
    }
    let bases = data.cycle_bases();
    for b in &bases {
        d.mark(*b, [1.0, 0.85, 0.15], 4.5);
    }
    d.mark(bottoms[0], [0.2, 0.75, 0.3], 5.0);
    d.mark(tops[0], [0.2, 0.75, 0.3], 5.0);
    let fin = match last.anchored {
        End::Bottom => *tops.last().unwrap_or(&tops[0]),
        End::Top => *bottoms.last().unwrap_or(&bottoms[0]),
    };
    d.mark_on_top(fin, [0.75, 0.1, 0.75], 6.5);
    let h_fin = data.height(&fin);
    let entries = vec![
        (Key::Line, rgb(C_BOTTOM), "bottom disk path".into()),
        (Key::Line, rgb(C_TOP), "top disk path".into()),
        (
            Key::Dot,
            RGBColor(255, 217, 38),
            format!("cycle base points ({})", bases.len()),
        ),
        (Key::Dot, RGBColor(51, 191, 77), "start (both disks)".into()),
        (
            Key::Dot,
            RGBColor(191, 26, 191),
            format!("final point (height {:.3} m)", h_fin),
        ),
        (Key::Box, rgb(C_BODY), "body at the last sample".into()),
        (Key::Box, rgb(C_ANCHOR), "anchored disk".into()),
    ];
    (d, entries)
}

/// Image 3: The climb in free space: both disks' paths, the cycle base points
/// and the final point (the pipe, if any, left out).
pub fn climb_free(data: &RunData) -> Result<Pic, RenderError> {
    let (d, entries) = climb_drawing(data, Some(0.35));
    let (d2, _) = climb_drawing(data, None);
    two_views(
        data,
        &d,
        &d2,
        &d.points(),
        &format!("Climb trajectory: {}", data.scene.name),
        &run_line(data),
        &entries,
    )
}

/// The subtitle's account of the run: samples, cycles and the height the
/// bottom disk gained from the first to the last sample.
fn run_line(data: &RunData) -> String {
    let f = data.height(&pt(&data.traj[0].bottom));
    let l = data.height(&pt(&data.traj[data.traj.len() - 1].bottom));
    format!(
        "{} samples, {} cycles; climbed {:.3} m",
        data.traj.len(),
        data.switches().len(),
        l - f
    )
}

/// Image 4: The climb inside the semi-transparent pipe, to scale.
pub fn climb_pipe(data: &RunData) -> Result<Pic, RenderError> {
    let Some(p) = &data.scene.pipe else {
        return Err(RenderError::Draw("no pipe".into()));
    };
    let (mut d, mut entries) = climb_drawing(data, Some(1.0));
    let (mut d2, _) = climb_drawing(data, None);
    let fit = d.points();
    let margin = p.radius * 1.5;
    add_pipe(&mut d, p, &fit, margin, 0.22, Some(0.05))?;
    add_pipe(&mut d2, p, &fit, margin, 0.0, None)?;
    let mut fit2 = fit.clone();
    // keep the whole pipe width in view
    if let Some(g) = &p.geometry {
        for q in &fit {
            let c = g.closest(q);
            fit2.extend(around(c.point, &c.tangent, p.radius));
        }
    }
    entries.push((
        Key::Box,
        rgb(C_PIPE),
        format!(
            "pipe wall, inner radius {} (rings every 50 mm)",
            fmt_len(p.radius)
        ),
    ));
    let sub = format!("{} pipe; {}", p.kind, run_line(data));
    two_views(
        data,
        &d,
        &d2,
        &fit2,
        &format!("Climb in the pipe: {}", data.scene.name),
        &sub,
        &entries,
    )
}
