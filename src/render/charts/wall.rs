//! Images 8a and 8b, the charts of the wall: clearance per link group vs
//! sample, and the contact timeline (which bodies touch the wall when,
//! with halts and mode switches).

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::{
    Chart, build, clipped, dashed, labels, line_key, mesh, mesh_look, pic, range, sample_desc,
    whole, x_range,
};
use crate::render::data::RunData;
use crate::render::font::{self, Area, de, rgb, text};
use crate::render::scene3d::TITLE_BAND;
use crate::render::{Pic, RenderError};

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
            "physics contact: exact within the prediction distance ({} mm), a lower bound beyond it",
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
            .draw_series(dashed(&chart, [(x.0, 0.0), (x.1, 0.0)], 6.0, 4.0, zero))
            .map_err(de)?
            .label("wall contact (clearance 0)")
            .legend(line_key(zero));
        for (g, pts) in series.iter().enumerate() {
            let st = rgb(GROUP_COLORS[g % GROUP_COLORS.len()]).stroke_width(2);
            chart
                .draw_series(clipped(&chart, pts.iter().copied(), st))
                .map_err(de)?
                .label(names[g].clone())
                .legend(line_key(st));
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
    let rows = timeline_rows(ids, &ivals);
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
        mesh_look(&mut chart.configure_mesh())
            .x_label_formatter(&whole)
            .x_desc(sample_desc(data))
            .y_desc("body")
            .y_labels(0)
            .disable_y_mesh()
            .draw()
            .map_err(de)?;
        draw_switches(&mut chart, &switches, y)?;
        draw_bars(&mut chart, root, &rows, ids, &ivals, x.0)?;
        draw_halts(&mut chart, &halts, &rows)?;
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

/// The timeline's rows, bottom up: the bodies that touched the wall in
/// body order, then any others the intervals name.
fn timeline_rows(ids: &[String], ivals: &[(String, f64, f64)]) -> Vec<String> {
    let mut rows: Vec<String> = ids
        .iter()
        .filter(|id| ivals.iter().any(|i| &i.0 == *id))
        .cloned()
        .collect();
    for i in ivals {
        if !rows.contains(&i.0) {
            rows.push(i.0.clone());
        }
    }
    rows
}

/// A dashed vertical line at every mode switch (the first one labelled).
fn draw_switches<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    switches: &[usize],
    y: (f64, f64),
) -> Result<(), RenderError> {
    let sw = RGBColor(120, 120, 130).stroke_width(1);
    for (i, s) in switches.iter().enumerate() {
        let series = chart
            .draw_series(dashed(
                chart,
                [(*s as f64, y.0), (*s as f64, y.1)],
                5.0,
                4.0,
                sw,
            ))
            .map_err(de)?;
        if i == 0 {
            series.label("mode switch").legend(line_key(sw));
        }
    }
    Ok(())
}

/// Per row: a bar for every contact interval in the colour of the body's
/// link group (each group labelled once), and the body's id left of the
/// axis at `x0`.
fn draw_bars<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    root: &Area<'_>,
    rows: &[String],
    ids: &[String],
    ivals: &[(String, f64, f64)],
    x0: f64,
) -> Result<(), RenderError> {
    let (names, of) = groups(ids);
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
            s.label(name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 22, y + 6)], c.filled()));
        }
        let (px, py) = chart.backend_coord(&(x0, yy));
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
    Ok(())
}

/// A triangle at every halt, on its body's row.
fn draw_halts<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    halts: &[(f64, String)],
    rows: &[String],
) -> Result<(), RenderError> {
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
    Ok(())
}
