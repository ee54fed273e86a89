//! Image 5: height of both end disks vs sample, with the spans in which
//! each end is anchored shaded.

use plotters::prelude::*;

use super::{
    Chart, build, clipped, disk_heights, labels, line_key, mesh, pic, range, sample_desc, x_range,
};
use crate::locomotion::gait::End;
use crate::render::data::RunData;
use crate::render::font::{self, de, rgb};
use crate::render::scene3d::{C_BOTTOM, C_BOTTOM_ANCHORED, C_TOP, C_TOP_ANCHORED, TITLE_BAND};
use crate::render::{Pic, RenderError};

/// Runs of consecutive samples with the same anchored end: (end, first, last).
pub fn anchored_spans(data: &RunData) -> Vec<(End, f64, f64)> {
    let mut out: Vec<(End, f64, f64)> = Vec::new();
    for r in &data.traj {
        let s = r.sample as f64;
        match out.last_mut() {
            Some((e, _, b)) if *e == r.anchored => *b = s,
            _ => {
                let start = out.last().map_or(s, |x| x.2);
                out.push((r.anchored, start, s));
            }
        }
    }
    out
}

/// The spans in which each end is anchored, shaded over the y range `y`;
/// with a legend entry each when `labelled`.
pub(super) fn shade_spans<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    data: &RunData,
    y: (f64, f64),
    labelled: bool,
) -> Result<(), RenderError> {
    let spans = anchored_spans(data);
    for (end, c, name) in [
        (End::Bottom, C_BOTTOM_ANCHORED, "bottom anchored"),
        (End::Top, C_TOP_ANCHORED, "top anchored"),
    ] {
        let col = rgb(c).mix(0.16);
        let rects: Vec<_> = spans
            .iter()
            .filter(|s| s.0 == end)
            .map(|s| Rectangle::new([(s.1, y.0), (s.2, y.1)], col.filled()))
            .collect();
        if rects.is_empty() {
            continue;
        }
        let series = chart.draw_series(rects).map_err(de)?;
        if !labelled {
            continue;
        }
        series
            .label(format!("{name} (shaded)"))
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 22, y + 6)], rgb(c).mix(0.35).filled())
            });
    }
    Ok(())
}

/// Image 5: Height of both end disks vs sample, the anchored end shaded.
pub fn height(data: &RunData) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let hb = disk_heights(data, End::Bottom);
    let ht = disk_heights(data, End::Top);
    let y = range(hb.iter().chain(&ht).map(|p| p.1), 0.05, 1e-3);
    let x = x_range(data);
    let axis = if data.scene.pipe.is_some() {
        "along the pipe axis"
    } else {
        "world z"
    };
    pic(spec.width, spec.height, |root| {
        font::title(
            root,
            &format!("Height vs sample: {}", data.scene.name),
            &format!("end-disk heights {axis}; background: which end is anchored"),
        )?;
        let area = root.margin(TITLE_BAND, 0, 0, 0);
        let mut chart = build(&area, x, y, "")?;
        mesh(&mut chart, &sample_desc(data), "height (m)")?;
        shade_spans(&mut chart, data, y, true)?;
        for (pts, c, name) in [(&hb, C_BOTTOM, "bottom disk"), (&ht, C_TOP, "top disk")] {
            let st = rgb(c).stroke_width(2);
            chart
                .draw_series(clipped(&chart, pts.iter().copied(), st))
                .map_err(de)?
                .label(name)
                .legend(line_key(st));
        }
        labels(&mut chart, SeriesLabelPosition::UpperLeft)
    })
}
