//! Image 8c, `kresling compare`: the analytic and physics heights
//! overlaid with their switch markers, and their position difference.

use plotters::prelude::*;

use super::{
    Chart, build, clipped, dashed, disk_heights, height_at, labels, line_key, mesh, pic, range,
};
use crate::locomotion::gait::End;
use crate::render::data::RunData;
use crate::render::font::{self, Area, de, rgb};
use crate::render::scene3d::{C_BOTTOM, C_TOP, TITLE_BAND};
use crate::render::{Pic, RenderError};

/// A height series: points, colour, name, dashed.
type Set = (Vec<(f64, f64)>, [f32; 3], &'static str, bool);

/// Image 8c: `compare`: analytic and physics heights overlaid with switch
/// markers, and their position difference.
pub fn compare(a: &RunData, p: &RunData, w: u32, h: u32) -> Result<Pic, RenderError> {
    let sets: [Set; 4] = [
        (
            disk_heights(a, End::Bottom),
            C_BOTTOM,
            "bottom, analytic",
            false,
        ),
        (disk_heights(a, End::Top), C_TOP, "top, analytic", false),
        (
            disk_heights(p, End::Bottom),
            [0.05, 0.65, 0.85],
            "bottom, physics",
            true,
        ),
        (
            disk_heights(p, End::Top),
            [0.90, 0.50, 0.10],
            "top, physics",
            true,
        ),
    ];
    let y = range(
        sets.iter().flat_map(|s| s.0.iter().map(|q| q.1)),
        0.05,
        1e-3,
    );
    let xmax = a.traj.len().max(p.traj.len()).saturating_sub(1).max(1) as f64;
    let (ma, mp) = (switch_marks(a), switch_marks(p));
    pic(w, h, |root| {
        font::title(
            root,
            &format!("Analytic vs physics contact: {}", a.scene.name),
            &format!(
                "{} vs {} switches; markers: where the free disk anchored",
                ma.len(),
                mp.len()
            ),
        )?;
        let area = root.margin(TITLE_BAND, 0, 0, 0);
        let (up, down) = area.split_vertically((h - TITLE_BAND) * 64 / 100);
        let mut chart = build(&up, (0.0, xmax), y, "")?;
        mesh(&mut chart, "sample", "height (m)")?;
        draw_heights(&mut chart, &sets)?;
        draw_switch_marks(&mut chart, &ma, &mp)?;
        labels(&mut chart, SeriesLabelPosition::UpperLeft)?;
        difference_panel(&down, a, p, xmax)
    })
}

/// Where the free disk anchored at each switch: (sample, its height).
fn switch_marks(d: &RunData) -> Vec<(f64, f64)> {
    d.switches()
        .iter()
        .filter_map(|s| d.row(*s))
        .map(|r| {
            let q = match r.anchored {
                End::Bottom => r.top,
                End::Top => r.bottom,
            };
            (r.sample as f64, height_at(d, &q))
        })
        .collect()
}

/// The height series, the physics ones dashed.
fn draw_heights<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, sets: &[Set]) -> Result<(), RenderError> {
    for (pts, c, name, is_dashed) in sets {
        let st = rgb(*c).stroke_width(2);
        let s = if *is_dashed {
            chart
                .draw_series(dashed(chart, pts.iter().copied(), 8.0, 5.0, st))
                .map_err(de)?
        } else {
            chart
                .draw_series(clipped(chart, pts.iter().copied(), st))
                .map_err(de)?
        };
        let is_dashed = *is_dashed;
        s.label(*name).legend(move |(x, y)| {
            if is_dashed {
                PathElement::new(vec![(x, y), (x + 8, y)], st)
            } else {
                PathElement::new(vec![(x, y), (x + 22, y)], st)
            }
        });
    }
    Ok(())
}

/// Circles at the analytic switches, triangles at the physics ones.
fn draw_switch_marks<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    ma: &[(f64, f64)],
    mp: &[(f64, f64)],
) -> Result<(), RenderError> {
    chart
        .draw_series(ma.iter().map(|q| Circle::new(*q, 5, BLACK.stroke_width(2))))
        .map_err(de)?
        .label("switch, analytic")
        .legend(|(x, y)| Circle::new((x + 11, y), 5, BLACK.stroke_width(2)));
    chart
        .draw_series(
            mp.iter()
                .map(|q| TriangleMarker::new(*q, 6, RGBColor(200, 30, 120).filled())),
        )
        .map_err(de)?
        .label("switch, physics")
        .legend(|(x, y)| TriangleMarker::new((x + 11, y), 6, RGBColor(200, 30, 120).filled()));
    Ok(())
}

/// The lower panel: the larger of the two end disks' position differences
/// per sample (mm), over the samples both runs have.
fn difference_panel(
    area: &Area<'_>,
    a: &RunData,
    p: &RunData,
    xmax: f64,
) -> Result<(), RenderError> {
    let n = a.traj.len().min(p.traj.len());
    let diff: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let (ra, rp) = (&a.traj[i], &p.traj[i]);
            let db = (ra.bottom.translation.vector - rp.bottom.translation.vector).norm();
            let dt = (ra.top.translation.vector - rp.top.translation.vector).norm();
            (i as f64, db.max(dt) * 1000.0)
        })
        .collect();
    let dmax = diff.iter().map(|d| d.1).fold(0.0, f64::max);
    let dy = (0.0, (dmax * 1.1).max(0.01));
    let mut c2 = build(area, (0.0, xmax), dy, "")?;
    mesh(&mut c2, "sample", "difference (mm)")?;
    let st = RGBColor(60, 60, 70).stroke_width(2);
    c2.draw_series(clipped(&c2, diff.iter().copied(), st))
        .map_err(de)?
        .label("largest end-disk position difference, analytic − physics")
        .legend(line_key(st));
    labels(&mut c2, SeriesLabelPosition::UpperLeft)
}
