//! Image 8e: what a closed-loop controller knew and chose, per cycle
//! (`control.csv`): the error of its estimate of the anchored disk, and the
//! bend it chose for each section against the open-loop plan.

use plotters::prelude::*;

use super::{build, clipped, labels, line_key, mesh, pic, range};
use crate::render::data::{ControlRow, RunData};
use crate::render::font::{self, de, rgb};
use crate::render::scene3d::{C_SECTIONS, TITLE_BAND};
use crate::render::{Pic, RenderError};

/// Image 8e: the controller's estimate error (mm) and its chosen bend over
/// the planned one, per section, against the cycle.
pub fn control(data: &RunData, rows: &[ControlRow]) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let last = rows.last().map_or(1.0, |r| r.cycle as f64);
    let x = (0.5, last.max(1.0) + 0.5);
    let err: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.cycle as f64, r.error * 1000.0))
        .collect();
    let ey = range(err.iter().map(|p| p.1).chain([0.0]), 0.05, 0.1);
    let sections = rows.first().map_or(0, |r| r.planned_bend.len());
    // chosen / planned bend; a section the plan keeps straight has no ratio
    let ratio: Vec<Vec<(f64, f64)>> = (0..sections)
        .map(|k| {
            rows.iter()
                .filter(|r| r.planned_bend[k] > 1e-6)
                .map(|r| (r.cycle as f64, r.target_bend[k] / r.planned_bend[k]))
                .collect()
        })
        .collect();
    let ry = range(ratio.iter().flatten().map(|p| p.1).chain([1.0]), 0.05, 0.2);
    pic(spec.width, spec.height, |root| {
        font::title(
            root,
            &format!("Closed loop: {}", data.scene.name),
            "per cycle: the controller's estimate of the anchored disk against the simulation; the bend it chose against the plan",
        )?;
        let area = root.margin(TITLE_BAND, 0, 0, 0);
        let panels = area.split_evenly((2, 1));
        let mut chart = build(&panels[0], x, (0.0, ey.1), "estimate of the anchored disk")?;
        mesh(&mut chart, "cycle", "position error (mm)")?;
        let st = rgb(C_SECTIONS[0]).stroke_width(2);
        chart
            .draw_series(clipped(&chart, err.iter().copied(), st))
            .map_err(de)?
            .label("|estimate − simulated| at the cycle's start")
            .legend(line_key(st));
        chart
            .draw_series(
                err.iter()
                    .map(|p| Circle::new(*p, 3, rgb(C_SECTIONS[0]).filled())),
            )
            .map_err(de)?;
        labels(&mut chart, SeriesLabelPosition::UpperLeft)?;
        let mut chart = build(&panels[1], x, ry, "chosen bend / planned bend")?;
        mesh(&mut chart, "cycle", "bend ratio")?;
        let one = [(x.0, 1.0), (x.1, 1.0)];
        chart
            .draw_series(clipped(&chart, one, rgb([0.5, 0.5, 0.5]).stroke_width(1)))
            .map_err(de)?;
        for (k, pts) in ratio.iter().enumerate() {
            let c = C_SECTIONS[k % C_SECTIONS.len()];
            let st = rgb(c).stroke_width(2);
            chart
                .draw_series(clipped(&chart, pts.iter().copied(), st))
                .map_err(de)?
                .label(format!("section {}", k + 1))
                .legend(line_key(st));
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 3, rgb(c).filled())))
                .map_err(de)?;
        }
        labels(&mut chart, SeriesLabelPosition::UpperLeft)
    })
}
