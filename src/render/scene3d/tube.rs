//! Image 6: the swept tube of the body radius along both disks' paths,
//! coloured by the anchored end, inside the pipe.

use nalgebra::Point3;

use super::layout::side_by_side;
use super::{C_BOTTOM_ANCHORED, C_PIPE, C_TOP_ANCHORED, Entry, add_pipe, around, pt};
use crate::config::scene::ScenePipe;
use crate::locomotion::gait::End;
use crate::render::data::{RunData, TrajRow};
use crate::render::draw3d::{Drawing, Rgb};
use crate::render::font::{Key, fmt_len, rgb};
use crate::render::{Pic, RenderError};

/// Image 6: The swept tube of the body radius along both disks' paths, coloured
/// by the anchored end, inside the pipe.
pub fn tube(data: &RunData) -> Result<Pic, RenderError> {
    let m = data.scene.truth_model();
    let rb = m.sections[0].body_radius;
    let rt = m.sections[m.sections.len() - 1].body_radius;
    let mut d = Drawing::default();
    let jump = jump_length(data);
    for (which, radius) in [(End::Bottom, rb), (End::Top, rt)] {
        add_swept(&mut d, data, which, radius, jump);
    }
    let mut fit = d.points();
    if fit.is_empty() {
        fit.push(pt(&data.traj[0].bottom));
        fit.push(pt(&data.traj[0].top));
    }
    let mut entries = vec![
        (
            Key::Box,
            rgb(C_BOTTOM_ANCHORED),
            "bottom anchored (the top disk sweeps)".into(),
        ),
        (
            Key::Box,
            rgb(C_TOP_ANCHORED),
            "top anchored (the bottom disk sweeps)".into(),
        ),
    ];
    if let Some(p) = &data.scene.pipe {
        add_tube_pipe(&mut d, &mut fit, &mut entries, p)?;
    }
    side_by_side(
        data,
        &d,
        &fit,
        &format!("Swept end-disk tube: {}", data.scene.name),
        &format!(
            "solid tubes of the body radius ({}) along the paths of the moving end disk, coloured by the anchored end",
            fmt_len(rb.max(rt))
        ),
        &entries,
    )
}

/// A disk's step longer than this between two samples is a jump (a
/// reset), not a sweep: 8 × the median step of both disks (m).
fn jump_length(data: &RunData) -> f64 {
    let steps: Vec<f64> = data
        .traj
        .windows(2)
        .flat_map(|w| {
            [
                (pt(&w[1].bottom) - pt(&w[0].bottom)).norm(),
                (pt(&w[1].top) - pt(&w[0].top)).norm(),
            ]
        })
        .filter(|s| *s > 1e-9)
        .collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    (median * 8.0).max(1e-4)
}

/// The tube of `radius` along the path of disk `which` over the runs of
/// samples in which it moves, split at jumps, each segment coloured by
/// the anchored end.
fn add_swept(d: &mut Drawing, data: &RunData, which: End, radius: f64, jump: f64) {
    let p = |r: &TrajRow| match which {
        End::Bottom => pt(&r.bottom),
        End::Top => pt(&r.top),
    };
    // runs of samples in which this disk moves, split at jumps
    let mut run: Vec<Point3<f64>> = Vec::new();
    let mut col: Vec<Rgb> = Vec::new();
    let flush = |d: &mut Drawing, run: &mut Vec<Point3<f64>>, col: &mut Vec<Rgb>| {
        if run.len() >= 2 {
            let radii = vec![radius; run.len()];
            d.tube(run, &radii, col, 1.0, 18, true);
        }
        run.clear();
        col.clear();
    };
    for w2 in data.traj.windows(2) {
        let (a, b) = (p(&w2[0]), p(&w2[1]));
        let len = (b - a).norm();
        let moving = w2[1].anchored != which && len > 1e-9 && len < jump;
        if !moving {
            flush(d, &mut run, &mut col);
            continue;
        }
        let c = match w2[1].anchored {
            End::Bottom => C_BOTTOM_ANCHORED,
            End::Top => C_TOP_ANCHORED,
        };
        if run.is_empty() {
            run.push(a);
        }
        run.push(b);
        col.push(c);
    }
    flush(d, &mut run, &mut col);
}

/// The pipe wall around the tube, the wall's width added to `fit` (at
/// every 7th point) and its legend entry.
fn add_tube_pipe(
    d: &mut Drawing,
    fit: &mut Vec<Point3<f64>>,
    entries: &mut Vec<Entry>,
    p: &ScenePipe,
) -> Result<(), RenderError> {
    add_pipe(d, p, fit, p.radius, 0.2, Some(0.05))?;
    if let Some(g) = &p.geometry {
        let extra: Vec<Point3<f64>> = fit
            .iter()
            .step_by(7)
            .flat_map(|q| {
                let c = g.closest(q);
                around(c.point, &c.tangent, p.radius)
            })
            .collect();
        fit.extend(extra);
    }
    entries.push((
        Key::Box,
        rgb(C_PIPE),
        format!("pipe wall, inner radius {}", fmt_len(p.radius)),
    ));
    Ok(())
}
