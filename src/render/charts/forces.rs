//! Image 8c, the chart of `forces.csv` (dynamic runs): the wall's normal
//! force on each end, the friction force on each end and each end's slip
//! speed vs sample, with the anchoring threshold, the anchored end shaded
//! and the fall marked.

use std::collections::BTreeMap;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::height::shade_spans;
use super::{Chart, build, clipped, dashed, mesh_look, pic, sample_desc, whole, x_range};
use crate::render::data::{ForceRow, RunData, body_ends};
use crate::render::draw3d::Rgb;
use crate::render::font::{self, Key, de, rgb, text};
use crate::render::scene3d::{C_BOTTOM, C_BOTTOM_ANCHORED, C_TOP, C_TOP_ANCHORED, TITLE_BAND};
use crate::render::{Pic, RenderError};

/// A legend entry: key, colour, text.
type Entry = (Key, RGBColor, String);

/// The anchoring threshold (`anchor_force`).
pub const C_THRESHOLD: Rgb = [0.52, 0.12, 0.62];
/// The release threshold (`release_force`).
const C_RELEASE: Rgb = [0.50, 0.50, 0.56];
/// The bodies between the two ends.
const C_MIDDLE: Rgb = [0.15, 0.55, 0.25];
/// The fall marker.
pub const C_FALL: Rgb = [0.10, 0.10, 0.12];

/// The groups of bodies, in drawing order: colour and legend name.
const GROUPS: [(Rgb, &str); 3] = [
    (C_BOTTOM, "bottom end"),
    (C_TOP, "top end"),
    (C_MIDDLE, "middle bodies"),
];

/// Per sample, for the bottom end, the top end and the bodies between
/// (indices 0, 1, 2): the summed normal and friction force (N) and the
/// largest slip speed among the group's touching bodies (m/s; `None` when
/// none touches).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ForceSeries {
    /// Samples, ascending.
    pub samples: Vec<usize>,
    /// Summed normal force (N), `normal[g][i]` for sample `samples[i]`.
    pub normal: [Vec<f64>; 3],
    /// Summed friction force (N).
    pub friction: [Vec<f64>; 3],
    /// Largest slip speed of a touching body (m/s).
    pub slip: [Vec<Option<f64>>; 3],
}

/// The groups a body belongs to (both ends for the chord links of a
/// one-section robot).
fn groups_of(id: &str, sections: usize) -> Vec<usize> {
    match body_ends(id, sections) {
        (false, false) => vec![2],
        (b, t) => [(b, 0), (t, 1)]
            .into_iter()
            .filter(|x| x.0)
            .map(|x| x.1)
            .collect(),
    }
}

/// Sum `forces.csv` per sample over the ends of a robot of `sections`
/// sections (see [`body_ends`]).
pub fn force_series(rows: &[ForceRow], sections: usize) -> ForceSeries {
    let mut at: BTreeMap<usize, usize> = BTreeMap::new();
    for r in rows {
        at.insert(r.sample, 0);
    }
    let mut out = ForceSeries::default();
    for (i, (s, slot)) in at.iter_mut().enumerate() {
        *slot = i;
        out.samples.push(*s);
    }
    let n = out.samples.len();
    for g in 0..3 {
        out.normal[g] = vec![0.0; n];
        out.friction[g] = vec![0.0; n];
        out.slip[g] = vec![None; n];
    }
    for r in rows {
        let i = at[&r.sample];
        for g in groups_of(&r.body, sections) {
            out.normal[g][i] += r.normal;
            out.friction[g][i] += r.friction;
            if r.contact {
                let s = out.slip[g][i].get_or_insert(0.0);
                *s = s.max(r.slip_speed);
            }
        }
    }
    out
}

/// `c` over white at opacity `a`, for the legend keys of shaded spans.
fn tint(c: Rgb, a: f32) -> Rgb {
    c.map(|x| x * a + (1.0 - a))
}

/// The sample at which the run fell, from `summary.json`.
pub fn fall_sample(data: &RunData) -> Option<usize> {
    let s = &data.summary;
    if s.get("fell").and_then(|v| v.as_bool()) != Some(true) {
        return None;
    }
    s.get("fall_sample")
        .and_then(|v| v.as_u64())
        .map(|v| v as usize)
}

/// The y range of a panel: 0 up to 10 % above the largest of `vals`.
fn y_up(vals: impl Iterator<Item = f64>, min_top: f64) -> (f64, f64) {
    let top = vals.filter(|v| v.is_finite()).fold(0.0, f64::max);
    (0.0, top.max(min_top) * 1.1)
}

/// A tick label of a panel whose axis ends at `top`: whole numbers from
/// 20 up, else two decimals at most.
fn tick(v: f64, top: f64) -> String {
    if top >= 20.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A horizontal dashed line at `y` across the x range `x`.
fn hline<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    x: (f64, f64),
    y: f64,
    c: Rgb,
) -> Result<(), RenderError> {
    chart
        .draw_series(dashed(
            chart,
            [(x.0, y), (x.1, y)],
            8.0,
            5.0,
            rgb(c).stroke_width(2),
        ))
        .map_err(de)?;
    Ok(())
}

/// The fall marker: a vertical dashed line at sample `s` over the y
/// range `y`, with a triangle and "fall" at its top.
fn fall_marker<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    root: &font::Area<'_>,
    s: f64,
    y: (f64, f64),
) -> Result<(), RenderError> {
    let c = rgb(C_FALL);
    chart
        .draw_series(dashed(
            chart,
            [(s, y.0), (s, y.1)],
            5.0,
            3.0,
            c.stroke_width(2),
        ))
        .map_err(de)?;
    let (px, py) = chart.backend_coord(&(s, y.1));
    root.draw(&Polygon::new(
        vec![(px, py + 9), (px - 6, py), (px + 6, py)],
        c.filled(),
    ))
    .map_err(de)?;
    text(
        root,
        "fall",
        px - 9,
        py + 2,
        13.0,
        c,
        HPos::Right,
        VPos::Top,
    )
}

/// One panel's lines: a value per sample for each group in `groups`, split
/// where a value is missing (a lone value drawn as a dot).
fn draw_lines<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    samples: &[usize],
    series: &[&[Option<f64>]],
    groups: &[usize],
) -> Result<(), RenderError> {
    for (vals, g) in series.iter().zip(groups) {
        let st = rgb(GROUPS[*g].0).stroke_width(2);
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (s, v) in samples.iter().zip(vals.iter()) {
            match v {
                Some(v) => runs.last_mut().map_or((), |r| r.push((*s as f64, *v))),
                None if runs.last().is_some_and(|r| !r.is_empty()) => runs.push(Vec::new()),
                None => {}
            }
        }
        for r in runs.iter().filter(|r| !r.is_empty()) {
            if r.len() == 1 {
                chart
                    .draw_series([Circle::new(r[0], 2, st.filled())])
                    .map_err(de)?;
            } else {
                chart
                    .draw_series(clipped(chart, r.iter().copied(), st))
                    .map_err(de)?;
            }
        }
    }
    Ok(())
}

/// The legend of the chart: the groups, the thresholds, the shading and
/// the fall.
fn entries(data: &RunData, fall: Option<usize>) -> Vec<Entry> {
    let dy = &data.scene.contact.dynamic;
    let mut e: Vec<Entry> = GROUPS
        .iter()
        .map(|(c, n)| (Key::Line, rgb(*c), (*n).to_string()))
        .collect();
    e.push((
        Key::Dashed,
        rgb(C_THRESHOLD),
        format!("anchor_force ({} N)", dy.anchor_force),
    ));
    e.push((
        Key::Dashed,
        rgb(C_RELEASE),
        format!("release_force ({} N)", dy.release_force),
    ));
    e.push((
        Key::Box,
        rgb(tint(C_BOTTOM_ANCHORED, 0.35)),
        "bottom anchored (shaded)".into(),
    ));
    e.push((
        Key::Box,
        rgb(tint(C_TOP_ANCHORED, 0.35)),
        "top anchored (shaded)".into(),
    ));
    if let Some(s) = fall {
        e.push((Key::Dashed, rgb(C_FALL), format!("fall (sample {s})")));
    }
    e
}

/// Width of the legend column on the right (px).
const LEGEND_W: u32 = 250;

/// One panel of the chart: caption, y description, one series per group
/// drawn (a value per sample, `None` where there is none) and the y range.
struct Panel {
    caption: &'static str,
    y_desc: &'static str,
    series: Vec<Vec<Option<f64>>>,
    y: (f64, f64),
}

impl Panel {
    fn new(caption: &'static str, y_desc: &'static str, series: Vec<Vec<Option<f64>>>) -> Self {
        let vals = series.iter().flatten().flatten().copied();
        Self {
            caption,
            y_desc,
            y: y_up(vals, 0.1),
            series,
        }
    }
}

/// The three panels: (a) normal force (N) of every group, its range
/// reaching the anchoring threshold; (b) friction force (N) of every
/// group; (c) slip speed (mm/s) of the two ends.
fn panels(fs: &ForceSeries, anchor_force: f64) -> [Panel; 3] {
    let some = |v: &Vec<f64>| v.iter().map(|x| Some(*x)).collect::<Vec<_>>();
    let mut a = Panel::new(
        "(a) wall normal force",
        "normal force (N)",
        fs.normal.iter().map(some).collect(),
    );
    a.y.1 = a.y.1.max(anchor_force * 1.1);
    let b = Panel::new(
        "(b) friction force",
        "friction force (N)",
        fs.friction.iter().map(some).collect(),
    );
    let mm = |v: &Vec<Option<f64>>| v.iter().map(|s| s.map(|s| s * 1000.0)).collect();
    let c = Panel::new(
        "(c) slip speed (largest among the end's touching bodies)",
        "slip speed (mm/s)",
        fs.slip[..2].iter().map(mm).collect(),
    );
    [a, b, c]
}

/// Draw panel `pi` of `panels` into `area`: mesh, shading, the thresholds
/// in (a), the lines, the fall marker in (c).
fn draw_panel(
    data: &RunData,
    root: &font::Area<'_>,
    area: &font::Area<'_>,
    (pi, p): (usize, &Panel),
    fs: &ForceSeries,
    fall: Option<usize>,
) -> Result<(), RenderError> {
    let dy = &data.scene.contact.dynamic;
    let x = x_range(data);
    let mut chart = build(area, x, p.y, p.caption)?;
    let xd = if pi == 2 {
        sample_desc(data)
    } else {
        String::new()
    };
    let yf = |v: &f64| tick(*v, p.y.1);
    mesh_look(&mut chart.configure_mesh())
        .x_label_formatter(&whole)
        .y_label_formatter(&yf)
        .x_desc(xd)
        .y_desc(p.y_desc)
        .draw()
        .map_err(de)?;
    shade_spans(&mut chart, data, p.y, false)?;
    if pi == 0 {
        hline(&mut chart, x, dy.release_force, C_RELEASE)?;
        hline(&mut chart, x, dy.anchor_force, C_THRESHOLD)?;
    }
    let refs: Vec<&[Option<f64>]> = p.series.iter().map(|v| v.as_slice()).collect();
    draw_lines(&mut chart, &fs.samples, &refs, &[0, 1, 2][..refs.len()])?;
    if let Some(s) = fall.filter(|_| pi == 2) {
        fall_marker(&mut chart, root, s as f64, p.y)?;
    }
    Ok(())
}

/// Image 8c: The wall's normal force and the friction force on each end
/// and each end's slip speed vs sample, the anchoring threshold dashed,
/// the anchored end shaded, the fall marked.
pub fn forces(data: &RunData) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let rows = data.forces.as_deref().unwrap_or(&[]);
    let last = data.scene.model.sections.len();
    let fs = force_series(rows, last);
    let fall = fall_sample(data);
    let panels = panels(&fs, data.scene.contact.dynamic.anchor_force);
    pic(spec.width, spec.height, |root| {
        font::title(
            root,
            &format!("Wall forces and slip: {}", data.scene.name),
            &format!(
                "sums over each end's bodies: bottom end = base + section 1's chord links, top end = section {last}'s chord links + rigid link"
            ),
        )?;
        let area = root.margin(TITLE_BAND, 0, 0, 0);
        let (w, _) = area.dim_in_pixel();
        let (left, _) = area.split_horizontally(w.saturating_sub(LEGEND_W));
        for (pi, (panel, p)) in left.split_evenly((3, 1)).iter().zip(&panels).enumerate() {
            draw_panel(data, root, panel, (pi, p), &fs, fall)?;
        }
        font::legend(
            root,
            (w - LEGEND_W + 8) as i32,
            TITLE_BAND as i32 + 40,
            false,
            &entries(data, fall),
        )
    })
}

#[cfg(test)]
mod tests;
