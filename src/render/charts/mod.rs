//! The 2D plots, drawn with plotters' bitmap backend: height vs sample,
//! estimation errors and RMSE, clearance per link group, the contact
//! timeline, the wall forces and slip of a dynamic run and the
//! analytic-vs-physics comparison.
//!
//! This module holds what every chart shares (the canvas, axis ranges, the
//! chart frame, mesh and series labels); each kind of chart lives in a
//! child.

mod compare;
mod estimation;
mod forces;
mod height;
mod wall;

use nalgebra::{Isometry3, Point3};
use plotters::chart::MeshStyle;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::data::RunData;
use super::font::{Area, de, style, with_canvas};
use super::{Pic, RenderError};
use crate::locomotion::gait::End;

pub use compare::compare;
pub use estimation::{estimation, rmse, rmse_chart};
pub use forces::{C_FALL, C_THRESHOLD, ForceSeries, fall_sample, force_series, forces};
pub use height::{anchored_spans, height};
pub use wall::{clearance, contact_intervals, contacts, groups};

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

/// The look every chart's mesh shares: axis descriptions, tick labels and
/// grid lines.
fn mesh_look<'s, 'a, 'm, DB: DrawingBackend>(
    m: &'s mut MeshStyle<'a, 'm, RangedCoordf64, RangedCoordf64, DB>,
) -> &'s mut MeshStyle<'a, 'm, RangedCoordf64, RangedCoordf64, DB> {
    m.axis_desc_style(style(16.0, RGBColor(30, 30, 30)))
        .label_style(style(13.0, RGBColor(40, 40, 40)))
        .light_line_style(RGBColor(246, 246, 248))
        .bold_line_style(RGBColor(215, 215, 220))
}

/// A whole-number tick label.
fn whole(v: &f64) -> String {
    format!("{v:.0}")
}

fn mesh<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, x: &str, y: &str) -> Result<(), RenderError> {
    let mut m = chart.configure_mesh();
    mesh_look(&mut m)
        .x_label_formatter(&whole)
        .x_desc(x)
        .y_desc(y)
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

fn x_range(data: &RunData) -> (f64, f64) {
    let n = data.traj.last().map_or(1, |r| r.sample).max(1) as f64;
    (0.0, n)
}

fn sample_desc(data: &RunData) -> String {
    format!("sample (Δt = {} s)", data.scene.gait.sample_period)
}

/// A short line legend key at `(x, y)`.
fn line_key(st: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], st)
}

/// The height of a pose's origin (m).
fn height_at(data: &RunData, pose: &Isometry3<f64>) -> f64 {
    data.height(&Point3::from(pose.translation.vector))
}

/// Height of one end disk at every sample: (sample, height in m).
fn disk_heights(data: &RunData, end: End) -> Vec<(f64, f64)> {
    data.traj
        .iter()
        .map(|r| {
            let q = match end {
                End::Bottom => &r.bottom,
                End::Top => &r.top,
            };
            (r.sample as f64, height_at(data, q))
        })
        .collect()
}
