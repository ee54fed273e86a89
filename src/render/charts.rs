//! The 2D plots, drawn with plotters' bitmap backend: height vs sample,
//! estimation errors and RMSE, clearance per link group, the contact
//! timeline and the analytic-vs-physics comparison.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::data::{EstimateRow, RunData};
use super::font::{self, Area, de, rgb, style, text, with_canvas};
use super::scene3d::{
    C_BOTTOM, C_BOTTOM_ANCHORED, C_EST, C_TOP, C_TOP_ANCHORED, TITLE_BAND, estimator_names,
};
use super::{Pic, RenderError};
use crate::locomotion::gait::End;

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn pic(
    w: u32,
    h: u32,
    f: impl FnOnce(&Area<'_>) -> Result<(), RenderError>,
) -> Result<Pic, RenderError> {
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    with_canvas(&mut rgb, w, h, f)?;
    Ok(Pic { w, h, rgb })
}

fn range(vals: impl Iterator<Item = f64>, pad_frac: f64, min_span: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = (hi - lo).max(min_span);
    let mid = 0.5 * (hi + lo);
    (mid - span * (0.5 + pad_frac), mid + span * (0.5 + pad_frac))
}

fn build<'a, 'b>(
    area: &'a Area<'b>,
    x: (f64, f64),
    y: (f64, f64),
    caption: &str,
) -> Result<Chart<'a, 'b>, RenderError> {
    let mut b = ChartBuilder::on(area);
    b.margin(12)
        .margin_right(24)
        .x_label_area_size(46)
        .y_label_area_size(76);
    if !caption.is_empty() {
        b.caption(caption, style(16.0, RGBColor(40, 40, 50)));
    }
    b.build_cartesian_2d(x.0..x.1, y.0..y.1).map_err(de)
}

fn mesh<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, x: &str, y: &str) -> Result<(), RenderError> {
    let xf = |v: &f64| format!("{v:.0}");
    chart
        .configure_mesh()
        .x_label_formatter(&xf)
        .x_desc(x)
        .y_desc(y)
        .axis_desc_style(style(16.0, RGBColor(30, 30, 30)))
        .label_style(style(13.0, RGBColor(40, 40, 40)))
        .light_line_style(RGBColor(246, 246, 248))
        .bold_line_style(RGBColor(215, 215, 220))
        .draw()
        .map_err(de)
}

fn labels<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    pos: SeriesLabelPosition,
) -> Result<(), RenderError> {
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.88))
        .border_style(RGBColor(150, 150, 160))
        .label_font(style(14.0, RGBColor(25, 25, 30)))
        .draw()
        .map_err(de)
}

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

fn shade_spans<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    data: &RunData,
    y: (f64, f64),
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
        chart
            .draw_series(rects)
            .map_err(de)?
            .label(format!("{name} (shaded)"))
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 22, y + 6)], rgb(c).mix(0.35).filled())
            });
    }
    Ok(())
}

fn x_range(data: &RunData) -> (f64, f64) {
    let n = data.traj.last().map_or(1, |r| r.sample).max(1) as f64;
    (0.0, n)
}

fn sample_desc(data: &RunData) -> String {
    format!("sample (Δt = {} s)", data.scene.gait.sample_period)
}

/// Image 5: Height of both end disks vs sample, the anchored end shaded.
pub fn height(data: &RunData) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let hb: Vec<(f64, f64)> = data
        .traj
        .iter()
        .map(|r| {
            (
                r.sample as f64,
                data.height(&nalgebra::Point3::from(r.bottom.translation.vector)),
            )
        })
        .collect();
    let ht: Vec<(f64, f64)> = data
        .traj
        .iter()
        .map(|r| {
            (
                r.sample as f64,
                data.height(&nalgebra::Point3::from(r.top.translation.vector)),
            )
        })
        .collect();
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
        shade_spans(&mut chart, data, y)?;
        for (pts, c, name) in [(&hb, C_BOTTOM, "bottom disk"), (&ht, C_TOP, "top disk")] {
            let st = rgb(c).stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), st))
                .map_err(de)?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], st));
        }
        labels(&mut chart, SeriesLabelPosition::UpperLeft)
    })
}

fn group_of(id: &str) -> String {
    match id {
        "bottom" => "bottom disk".into(),
        "top" => "top disk".into(),
        s => {
            let k: String = s
                .chars()
                .skip(1)
                .take_while(|c| c.is_ascii_digit())
                .collect();
            format!("section {k}")
        }
    }
}

/// Link groups in body order and each body's group index.
pub fn groups(ids: &[String]) -> (Vec<String>, Vec<usize>) {
    let mut names: Vec<String> = Vec::new();
    let mut of = Vec::with_capacity(ids.len());
    for id in ids {
        let g = group_of(id);
        let i = match names.iter().position(|n| *n == g) {
            Some(i) => i,
            None => {
                names.push(g);
                names.len() - 1
            }
        };
        of.push(i);
    }
    // keep the top disk last
    (names, of)
}

const GROUP_COLORS: [[f32; 3]; 7] = [
    [0.16, 0.36, 0.78],
    [0.85, 0.20, 0.20],
    [0.15, 0.55, 0.25],
    [0.60, 0.25, 0.70],
    [0.85, 0.55, 0.05],
    [0.10, 0.60, 0.65],
    [0.40, 0.40, 0.40],
];

/// Image 8a: Clearance vs sample, the smallest of each link group (mm).
pub fn clearance(data: &RunData) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let cl = &data.clearance;
    let (names, of) = groups(&cl.ids);
    let mut series: Vec<Vec<(f64, f64)>> = vec![Vec::new(); names.len()];
    for (s, row) in cl.samples.iter().zip(&cl.rows) {
        let mut m = vec![f64::INFINITY; names.len()];
        for (b, c) in row.iter().enumerate() {
            if let Some(g) = of.get(b)
                && c.is_finite()
            {
                m[*g] = m[*g].min(*c);
            }
        }
        for (g, v) in m.iter().enumerate() {
            if v.is_finite() {
                series[g].push((*s as f64, v * 1000.0));
            }
        }
    }
    let y = range(series.iter().flatten().map(|p| p.1).chain([0.0]), 0.06, 0.5);
    let x = x_range(data);
    let model = data
        .summary
        .get("contact_model")
        .and_then(|v| v.as_str())
        .unwrap_or("?")
        .to_string();
    let note = if model == "physics" {
        format!(
            "physics contact: distances beyond the prediction distance ({} mm) are reported at it",
            data.scene.contact.prediction_distance * 1000.0
        )
    } else {
        format!("{model} contact: exact distance to the wall")
    };
    pic(spec.width, spec.height, |root| {
        font::title(
            root,
            &format!("Clearance to the wall per link group: {}", data.scene.name),
            &note,
        )?;
        let area = root.margin(TITLE_BAND, 0, 0, 0);
        let mut chart = build(&area, x, y, "")?;
        mesh(
            &mut chart,
            &sample_desc(data),
            "smallest clearance in the group (mm)",
        )?;
        let zero = BLACK.stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x.0, 0.0), (x.1, 0.0)],
                6,
                4,
                zero,
            ))
            .map_err(de)?
            .label("wall contact (clearance 0)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], zero));
        for (g, pts) in series.iter().enumerate() {
            let st = rgb(GROUP_COLORS[g % GROUP_COLORS.len()]).stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), st))
                .map_err(de)?
                .label(names[g].clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], st));
        }
        labels(&mut chart, SeriesLabelPosition::UpperRight)
    })
}

/// Contact intervals per body from `events.csv`: (body, start, end) samples.
pub fn contact_intervals(data: &RunData) -> Vec<(String, f64, f64)> {
    let end = data.traj.last().map_or(0, |r| r.sample) as f64;
    let mut open: Vec<(String, f64)> = Vec::new();
    let mut out = Vec::new();
    for e in &data.events {
        match e.kind.as_str() {
            "contact_start" => open.push((e.link.clone(), e.sample as f64)),
            "contact_end" => {
                if let Some(i) = open.iter().position(|o| o.0 == e.link) {
                    let (l, s) = open.remove(i);
                    out.push((l, s, e.sample as f64));
                }
            }
            _ => {}
        }
    }
    for (l, s) in open {
        out.push((l, s, end));
    }
    out
}

/// Image 8b: Contact timeline: which bodies touch the wall when, with halts and
/// switches.
pub fn contacts(data: &RunData) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let ivals = contact_intervals(data);
    let ids = &data.clearance.ids;
    let mut rows: Vec<String> = ids
        .iter()
        .filter(|id| ivals.iter().any(|i| &i.0 == *id))
        .cloned()
        .collect();
    for i in &ivals {
        if !rows.contains(&i.0) {
            rows.push(i.0.clone());
        }
    }
    let (names, of) = groups(ids);
    let n = rows.len().max(1) as f64;
    let x = x_range(data);
    // an empty band on top for the legend
    let y = (-0.5, n - 0.5 + (n * 0.25).max(1.2));
    let halts: Vec<(f64, String)> = data
        .events
        .iter()
        .filter(|e| e.kind == "halt")
        .map(|e| (e.sample as f64, e.link.clone()))
        .collect();
    let switches = data.switches();
    pic(spec.width, spec.height, |root| {
        font::title(
            root,
            &format!("Contact timeline: {}", data.scene.name),
            &format!(
                "{} bodies touched the wall; bars = in contact, triangles = halts, dashed = mode switches",
                rows.len()
            ),
        )?;
        let area = root.margin(TITLE_BAND, 0, 0, 0);
        let mut chart = build(&area, x, y, "")?;
        let xf = |v: &f64| format!("{v:.0}");
        chart
            .configure_mesh()
            .x_label_formatter(&xf)
            .x_desc(sample_desc(data))
            .y_desc("body")
            .y_labels(0)
            .disable_y_mesh()
            .axis_desc_style(style(16.0, RGBColor(30, 30, 30)))
            .label_style(style(13.0, RGBColor(40, 40, 40)))
            .light_line_style(RGBColor(246, 246, 248))
            .bold_line_style(RGBColor(215, 215, 220))
            .draw()
            .map_err(de)?;
        let sw = RGBColor(120, 120, 130).stroke_width(1);
        for (i, s) in switches.iter().enumerate() {
            let series = chart
                .draw_series(DashedLineSeries::new(
                    vec![(*s as f64, y.0), (*s as f64, y.1)],
                    5,
                    4,
                    sw,
                ))
                .map_err(de)?;
            if i == 0 {
                series
                    .label("mode switch")
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], sw));
            }
        }
        let mut labelled = vec![false; names.len()];
        for (ri, id) in rows.iter().enumerate() {
            let g = ids
                .iter()
                .position(|x| x == id)
                .and_then(|b| of.get(b).copied())
                .unwrap_or(0);
            let c = rgb(GROUP_COLORS[g % GROUP_COLORS.len()]);
            let yy = ri as f64;
            let bars: Vec<_> = ivals
                .iter()
                .filter(|i| &i.0 == id)
                .map(|i| {
                    Rectangle::new(
                        [(i.1, yy - 0.32), (i.2.max(i.1 + 0.6), yy + 0.32)],
                        c.filled(),
                    )
                })
                .collect();
            let s = chart.draw_series(bars).map_err(de)?;
            if !labelled[g] {
                labelled[g] = true;
                let name = names.get(g).cloned().unwrap_or_default();
                s.label(name).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 22, y + 6)], c.filled())
                });
            }
            let (px, py) = chart.backend_coord(&(x.0, yy));
            text(
                root,
                id,
                px - 8,
                py,
                12.0,
                RGBColor(30, 30, 30),
                HPos::Right,
                VPos::Center,
            )?;
        }
        let hs: Vec<_> = halts
            .iter()
            .filter_map(|(s, l)| {
                rows.iter()
                    .position(|r| r == l)
                    .map(|ri| TriangleMarker::new((*s, ri as f64), 7, BLACK.filled()))
            })
            .collect();
        if !hs.is_empty() {
            chart
                .draw_series(hs)
                .map_err(de)?
                .label("halt (new contact stops the cycle)")
                .legend(|(x, y)| TriangleMarker::new((x + 11, y), 6, BLACK.filled()));
        }
        if rows.is_empty() {
            let (px, py) = chart.backend_coord(&((x.0 + x.1) * 0.5, 0.0));
            text(
                root,
                "no wall contact in this run",
                px,
                py,
                18.0,
                RGBColor(90, 90, 90),
                HPos::Center,
                VPos::Center,
            )?;
        }
        labels(&mut chart, SeriesLabelPosition::UpperLeft)
    })
}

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
                    chart
                        .draw_series(
                            AreaSeries::new(pts, 0.0, c.mix(0.14))
                                .border_style(c.mix(0.5).stroke_width(1)),
                        )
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
                    .draw_series(LineSeries::new(line, st))
                    .map_err(de)?
                    .label(if has_band {
                        format!("{} (band: 3σ)", names[k])
                    } else {
                        names[k].clone()
                    })
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], st));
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
            chart
                .configure_mesh()
                .x_desc("estimator")
                .y_desc(ydesc)
                .x_labels(0)
                .disable_x_mesh()
                .axis_desc_style(style(16.0, RGBColor(30, 30, 30)))
                .label_style(style(13.0, RGBColor(40, 40, 40)))
                .light_line_style(RGBColor(246, 246, 248))
                .bold_line_style(RGBColor(215, 215, 220))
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
                    &format!("{val:.2} {unit}"),
                    px,
                    py - 4,
                    13.0,
                    RGBColor(25, 25, 25),
                    HPos::Center,
                    VPos::Bottom,
                )?;
                let (bx, by) = chart.backend_coord(&(xx, 0.0));
                text(
                    root,
                    &v.0,
                    bx,
                    by + 6,
                    14.0,
                    RGBColor(25, 25, 25),
                    HPos::Center,
                    VPos::Top,
                )?;
            }
        }
        Ok(())
    })
}

/// Image 8c: `compare`: analytic and physics heights overlaid with switch
/// markers, and their position difference.
pub fn compare(a: &RunData, p: &RunData, w: u32, h: u32) -> Result<Pic, RenderError> {
    let hts = |d: &RunData, top: bool| -> Vec<(f64, f64)> {
        d.traj
            .iter()
            .map(|r| {
                let q = if top { r.top } else { r.bottom };
                (
                    r.sample as f64,
                    d.height(&nalgebra::Point3::from(q.translation.vector)),
                )
            })
            .collect()
    };
    let sets = [
        (hts(a, false), C_BOTTOM, "bottom, analytic", false),
        (hts(a, true), C_TOP, "top, analytic", false),
        (hts(p, false), [0.05, 0.65, 0.85], "bottom, physics", true),
        (hts(p, true), [0.90, 0.50, 0.10], "top, physics", true),
    ];
    let y = range(
        sets.iter().flat_map(|s| s.0.iter().map(|q| q.1)),
        0.05,
        1e-3,
    );
    let xmax = a.traj.len().max(p.traj.len()).saturating_sub(1).max(1) as f64;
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
    let marks = |d: &RunData| -> Vec<(f64, f64)> {
        d.switches()
            .iter()
            .filter_map(|s| d.row(*s))
            .map(|r| {
                let q = match r.anchored {
                    End::Bottom => r.top,
                    End::Top => r.bottom,
                };
                (
                    r.sample as f64,
                    d.height(&nalgebra::Point3::from(q.translation.vector)),
                )
            })
            .collect()
    };
    let (ma, mp) = (marks(a), marks(p));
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
        for (pts, c, name, dashed) in &sets {
            let st = rgb(*c).stroke_width(2);
            let s = if *dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts.iter().copied(), 8, 5, st))
                    .map_err(de)?
            } else {
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), st))
                    .map_err(de)?
            };
            let dashed = *dashed;
            s.label(*name).legend(move |(x, y)| {
                if dashed {
                    PathElement::new(vec![(x, y), (x + 8, y)], st)
                } else {
                    PathElement::new(vec![(x, y), (x + 22, y)], st)
                }
            });
        }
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
        labels(&mut chart, SeriesLabelPosition::UpperLeft)?;
        let mut c2 = build(&down, (0.0, xmax), dy, "")?;
        mesh(&mut c2, "sample", "difference (mm)")?;
        let st = RGBColor(60, 60, 70).stroke_width(2);
        c2.draw_series(LineSeries::new(diff.iter().copied(), st))
            .map_err(de)?
            .label("largest end-disk position difference, analytic − physics")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], st));
        labels(&mut c2, SeriesLabelPosition::UpperLeft)
    })
}
