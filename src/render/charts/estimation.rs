//! Images 7a and 7b, the charts of `estimates.csv`: the pose error vs
//! sample per estimator with 3σ bands, and the RMSE bars.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::{
    band_clamped, build, clipped, labels, line_key, mesh, mesh_look, pic, range, sample_desc,
    x_range,
};
use crate::render::data::{EstimateRow, RunData};
use crate::render::font::{self, de, rgb, text};
use crate::render::scene3d::{C_EST, TITLE_BAND, estimator_names};
use crate::render::{Pic, RenderError};

fn sigma_norm(s: &[f64]) -> f64 {
    s.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The 3σ band of a row: position (mm) or rotation (deg); 0 without a
/// covariance.
fn band(e: &EstimateRow, position: bool) -> f64 {
    e.sigma3.map_or(0.0, |s| {
        if position {
            sigma_norm(&s[..3]) * 1000.0
        } else {
            sigma_norm(&s[3..]).to_degrees()
        }
    })
}

/// Image 7a: Estimation error vs sample for every estimator with 3σ bands.
pub fn estimation(data: &RunData, est: &[EstimateRow]) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let names = estimator_names(est);
    let x = x_range(data);
    let per: Vec<Vec<&EstimateRow>> = names
        .iter()
        .map(|n| est.iter().filter(|e| &e.estimator == n).collect())
        .collect();
    let pos_y = range(
        est.iter()
            .flat_map(|e| [e.err_pos * 1000.0, band(e, true)])
            .chain([0.0]),
        0.04,
        0.1,
    );
    let rot_y = range(
        est.iter()
            .flat_map(|e| [e.err_rot_deg, band(e, false)])
            .chain([0.0]),
        0.04,
        0.1,
    );
    pic(spec.width, spec.height, |root| {
        font::title(
            root,
            &format!("Pose estimation error: {}", data.scene.name),
            "top-disk pose error per estimator; shaded: 3σ bound (norm of the per-axis 3σ)",
        )?;
        let area = root.margin(TITLE_BAND, 0, 0, 0);
        let panels = area.split_evenly((2, 1));
        for (pi, panel) in panels.iter().enumerate() {
            let (yr, ydesc, cap) = if pi == 0 {
                ((0.0, pos_y.1), "position error (mm)", "position")
            } else {
                ((0.0, rot_y.1), "rotation error (deg)", "orientation")
            };
            let mut chart = build(panel, x, yr, cap)?;
            mesh(&mut chart, &sample_desc(data), ydesc)?;
            for (k, rows) in per.iter().enumerate() {
                let c = rgb(C_EST[k % C_EST.len()]);
                let has_band = rows.iter().any(|e| e.sigma3.is_some());
                if has_band {
                    let pts: Vec<(f64, f64)> = rows
                        .iter()
                        .map(|e| (e.sample as f64, band(e, pi == 0)))
                        .collect();
                    let (fill, base) = band_clamped(&chart, &pts);
                    chart
                        .draw_series(
                            AreaSeries::new(fill, base, c.mix(0.14)).border_style(TRANSPARENT),
                        )
                        .map_err(de)?;
                    chart
                        .draw_series(clipped(&chart, pts, c.mix(0.5).stroke_width(1)))
                        .map_err(de)?;
                }
                let line: Vec<(f64, f64)> = rows
                    .iter()
                    .map(|e| {
                        (
                            e.sample as f64,
                            if pi == 0 {
                                e.err_pos * 1000.0
                            } else {
                                e.err_rot_deg
                            },
                        )
                    })
                    .collect();
                let st = c.stroke_width(2);
                chart
                    .draw_series(clipped(&chart, line, st))
                    .map_err(de)?
                    .label(if has_band {
                        format!("{} (band: 3σ)", names[k])
                    } else {
                        names[k].clone()
                    })
                    .legend(line_key(st));
            }
            labels(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    })
}

/// RMSE of position (m) and rotation (deg) per estimator.
pub fn rmse(est: &[EstimateRow]) -> Vec<(String, f64, f64)> {
    estimator_names(est)
        .into_iter()
        .map(|n| {
            let rows: Vec<_> = est.iter().filter(|e| e.estimator == n).collect();
            let k = rows.len().max(1) as f64;
            let p = (rows.iter().map(|e| e.err_pos * e.err_pos).sum::<f64>() / k).sqrt();
            let r = (rows
                .iter()
                .map(|e| e.err_rot_deg * e.err_rot_deg)
                .sum::<f64>()
                / k)
                .sqrt();
            (n, p, r)
        })
        .collect()
}

/// Image 7b: RMSE bar chart per estimator.
pub fn rmse_chart(data: &RunData, est: &[EstimateRow]) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let vals = rmse(est);
    let n = vals.len().max(1) as f64;
    pic(spec.width, spec.height, |root| {
        font::title(
            root,
            &format!("Estimation RMSE per estimator: {}", data.scene.name),
            &format!(
                "over all {} samples of each estimator",
                est.len() / vals.len().max(1)
            ),
        )?;
        let area = root.margin(TITLE_BAND, 0, 0, 0);
        let panels = area.split_evenly((1, 2));
        for (pi, panel) in panels.iter().enumerate() {
            let get = |v: &(String, f64, f64)| if pi == 0 { v.1 * 1000.0 } else { v.2 };
            let top = vals.iter().map(get).fold(0.0, f64::max).max(1e-6) * 1.25;
            let (ydesc, cap, unit) = if pi == 0 {
                ("position RMSE (mm)", "position", "mm")
            } else {
                ("rotation RMSE (deg)", "orientation", "°")
            };
            let mut chart = build(panel, (-0.5, n - 0.5), (0.0, top), cap)?;
            // (no axis title: the staggered names below the bars are the axis)
            mesh_look(&mut chart.configure_mesh())
                .y_desc(ydesc)
                .x_labels(0)
                .disable_x_mesh()
                .draw()
                .map_err(de)?;
            for (k, v) in vals.iter().enumerate() {
                let c = rgb(C_EST[k % C_EST.len()]);
                let xx = k as f64;
                let val = get(v);
                chart
                    .draw_series([Rectangle::new(
                        [(xx - 0.3, 0.0), (xx + 0.3, val)],
                        c.filled(),
                    )])
                    .map_err(de)?;
                let (px, py) = chart.backend_coord(&(xx, val));
                text(
                    root,
                    &if pi == 0 {
                        format!("{val:.2} {unit}")
                    } else {
                        format!("{val:.3}{unit}")
                    },
                    px,
                    py - 4,
                    13.0,
                    RGBColor(25, 25, 25),
                    HPos::Center,
                    VPos::Bottom,
                )?;
                // every other name one line lower: six names overlap in one row
                let (bx, by) = chart.backend_coord(&(xx, 0.0));
                text(
                    root,
                    &v.0,
                    bx,
                    by + 6 + 15 * (k as i32 % 2),
                    13.0,
                    RGBColor(25, 25, 25),
                    HPos::Center,
                    VPos::Top,
                )?;
            }
        }
        Ok(())
    })
}
