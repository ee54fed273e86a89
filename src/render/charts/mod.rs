//! The 2D plots, drawn with plotters' bitmap backend: height vs sample,
//! estimation errors and RMSE, clearance per link group, the contact
//! timeline, the wall forces and slip of a dynamic run and the
//! analytic-vs-physics comparison.
//!
//! This module holds what every chart shares (the canvas, axis ranges, the
//! chart frame, mesh and series labels); each kind of chart lives in a
//! child.

mod compare;
mod control;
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
pub use control::control;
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

/// A polyline as separate segments clipped to the chart's plotting area
/// inset by half the stroke width, so that no stroke leaves the frame.
///
/// plotters clips neither paths nor their thick joins, and it miters the
/// joins of a thick path: at a sharp spike the miter overshoots the data
/// by many pixels. Drawing segments (no joins) clipped in data
/// coordinates (Liang–Barsky against the inset rectangle) keeps every
/// pixel inside the frame.
fn clipped(
    chart: &Chart<'_, '_>,
    pts: impl IntoIterator<Item = (f64, f64)>,
    st: ShapeStyle,
) -> Vec<PathElement<(f64, f64)>> {
    let (rect, _) = inset(chart, &st);
    let pts: Vec<(f64, f64)> = pts.into_iter().collect();
    pts.windows(2)
        .filter_map(|w| clip_segment(w[0], w[1], rect))
        .map(|(a, b)| PathElement::new(vec![a, b], st))
        .collect()
}

/// The inset data rectangle of [`clipped`] (`x0, x1, y0, y1`) and the
/// data units per pixel along x and y.
fn inset(chart: &Chart<'_, '_>, st: &ShapeStyle) -> ((f64, f64, f64, f64), (f64, f64)) {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let (px, py) = chart.plotting_area().get_pixel_range();
    let ux = (xr.end - xr.start) / (px.end - px.start).max(1) as f64;
    let uy = (yr.end - yr.start) / (py.end - py.start).max(1) as f64;
    let half = 0.5 * st.stroke_width.max(1) as f64 + 0.5;
    (
        (
            xr.start + ux * half,
            xr.end - ux * half,
            yr.start + uy * half,
            yr.end - uy * half,
        ),
        (ux, uy),
    )
}

/// A dashed polyline (dashes of `dash` px, gaps of `gap` px, measured
/// along the line on screen) as separate segments clipped like
/// [`clipped`]: plotters' `DashedLineSeries` clips neither.
fn dashed(
    chart: &Chart<'_, '_>,
    pts: impl IntoIterator<Item = (f64, f64)>,
    dash: f64,
    gap: f64,
    st: ShapeStyle,
) -> Vec<PathElement<(f64, f64)>> {
    dash_segments(chart, pts, dash, gap, &st)
        .into_iter()
        .map(|(a, b)| PathElement::new(vec![a, b], st))
        .collect()
}

/// The dashes of [`dashed`], as clipped segments in data coordinates.
fn dash_segments(
    chart: &Chart<'_, '_>,
    pts: impl IntoIterator<Item = (f64, f64)>,
    dash: f64,
    gap: f64,
    st: &ShapeStyle,
) -> Vec<((f64, f64), (f64, f64))> {
    let (rect, (ux, uy)) = inset(chart, st);
    let pts: Vec<(f64, f64)> = pts.into_iter().collect();
    let period = (dash + gap).max(1.0);
    let mut phase = 0.0; // px along the pattern
    let mut out = Vec::new();
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
            continue;
        }
        let len = (((b.0 - a.0) / ux).powi(2) + ((b.1 - a.1) / uy).powi(2)).sqrt();
        if len <= 0.0 {
            continue;
        }
        let at = |t: f64| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        let mut s = 0.0; // px along this segment
        while s < len {
            let in_dash = phase < dash;
            let step = if in_dash {
                dash - phase
            } else {
                period - phase
            };
            let e = (s + step).min(len);
            if in_dash && let Some(seg) = clip_segment(at(s / len), at(e / len), rect) {
                out.push(seg);
            }
            phase = (phase + (e - s)) % period;
            s = e;
        }
    }
    out
}

/// A band's outline `pts` with its y values clamped to the chart's y range,
/// and the base (0, or the range's nearer end): filled with no border
/// (`AreaSeries::new(pts, base, fill).border_style(TRANSPARENT)`), it
/// cannot leave the frame; draw the border with [`clipped`].
fn band_clamped(chart: &Chart<'_, '_>, pts: &[(f64, f64)]) -> (Vec<(f64, f64)>, f64) {
    let yr = chart.y_range();
    let base = 0.0f64.clamp(yr.start, yr.end);
    let pts = pts
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .map(|&(x, y)| (x, y.clamp(yr.start, yr.end)))
        .collect();
    (pts, base)
}

/// Liang–Barsky: the part of the segment a→b inside the rectangle
/// `(x0, x1, y0, y1)`, if any.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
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

#[cfg(test)]
mod clip_tests {
    use super::*;

    /// Reddish pixels of `p` outside the pixel rectangle `(xs, ys)`.
    fn outside(p: &Pic, xs: &std::ops::Range<i32>, ys: &std::ops::Range<i32>) -> usize {
        let mut n = 0;
        for y in 0..p.h as i32 {
            for x in 0..p.w as i32 {
                let i = ((y as u32 * p.w + x as u32) * 3) as usize;
                let (r, g, b) = (p.rgb[i], p.rgb[i + 1], p.rgb[i + 2]);
                let red = r > 150 && g < 110 && b < 110;
                if red && !(xs.contains(&x) && ys.contains(&y)) {
                    n += 1;
                }
            }
        }
        n
    }

    /// A spiky series between the y range's limits, drawn 2 px wide: with
    /// plotters' own `LineSeries` its mitred joins leave the plot frame;
    /// [`clipped`] keeps every pixel inside it (issue 16, "Drawing").
    #[test]
    fn strokes_stay_inside_the_plot_frame() {
        let red = RGBColor(230, 0, 0);
        let pts: Vec<(f64, f64)> = (0..120)
            .map(|i| (i as f64, if i % 2 == 0 { 0.0 } else { 1.0 }))
            .collect();
        let draw = |clip: bool| {
            let mut rect = None;
            let p = pic(480, 320, |area| {
                let mut chart = build(area, (0.0, 119.0), (0.0, 1.0), "")?;
                rect = Some(chart.plotting_area().get_pixel_range());
                let st = red.stroke_width(2);
                if clip {
                    chart.draw_series(clipped(&chart, pts.iter().copied(), st))
                } else {
                    chart.draw_series(LineSeries::new(pts.iter().copied(), st))
                }
                .map_err(de)?;
                Ok(())
            })
            .unwrap();
            let (xs, ys) = rect.unwrap();
            outside(&p, &xs, &ys)
        };
        let unclipped = draw(false);
        assert!(
            unclipped > 0,
            "plotters' LineSeries stayed inside: the test shows nothing"
        );
        assert_eq!(
            draw(true),
            0,
            "clipped strokes left the frame ({unclipped} px without clipping)"
        );
    }

    /// Dashed lines and filled bands whose data run past the y range (a
    /// threshold above the data, a 3σ band wider than the axis): plotters'
    /// `DashedLineSeries` and `AreaSeries` draw outside the plot frame;
    /// [`dashed`] and [`band_clamped`] (with a [`clipped`] border) do not.
    #[test]
    fn dashed_lines_and_bands_stay_inside_the_plot_frame() {
        let red = RGBColor(230, 0, 0);
        let pts: Vec<(f64, f64)> = (0..60)
            .map(|i| (i as f64, if i % 2 == 0 { -0.3 } else { 1.4 }))
            .collect();
        let draw = |clip: bool, band: bool| {
            let mut rect = None;
            let p = pic(480, 320, |area| {
                let mut chart = build(area, (0.0, 59.0), (0.0, 1.0), "")?;
                rect = Some(chart.plotting_area().get_pixel_range());
                let st = red.stroke_width(2);
                match (band, clip) {
                    (false, false) => chart
                        .draw_series(DashedLineSeries::new(pts.iter().copied(), 8, 5, st))
                        .map(|_| ()),
                    (false, true) => chart
                        .draw_series(dashed(&chart, pts.iter().copied(), 8.0, 5.0, st))
                        .map(|_| ()),
                    (true, false) => chart
                        .draw_series(AreaSeries::new(pts.iter().copied(), 0.0, red.mix(0.9)))
                        .map(|_| ()),
                    (true, true) => {
                        let (fill, base) = band_clamped(&chart, &pts);
                        chart
                            .draw_series(
                                AreaSeries::new(fill, base, red.mix(0.9)).border_style(TRANSPARENT),
                            )
                            .map_err(de)?;
                        chart
                            .draw_series(clipped(&chart, pts.iter().copied(), st))
                            .map(|_| ())
                    }
                }
                .map_err(de)?;
                Ok(())
            })
            .unwrap();
            let (xs, ys) = rect.unwrap();
            outside(&p, &xs, &ys)
        };
        for band in [false, true] {
            let unclipped = draw(false, band);
            assert!(
                unclipped > 0,
                "band {band}: plotters stayed inside: the test shows nothing"
            );
            assert_eq!(
                draw(true, band),
                0,
                "band {band}: clipped pixels left the frame ({unclipped} px without clipping)"
            );
        }
    }

    #[test]
    fn dashes_follow_the_pattern_on_screen() {
        // 8 px dashes with 5 px gaps cover 8/13 of a long line
        let p = pic(480, 320, |area| {
            let chart = build(area, (0.0, 100.0), (0.0, 1.0), "")?;
            let st = RGBColor(0, 0, 0).stroke_width(1);
            let segs = dash_segments(&chart, [(0.0, 0.5), (100.0, 0.5)], 8.0, 5.0, &st);
            let (rect, _) = inset(&chart, &st);
            let total: f64 = segs.iter().map(|(a, b)| (b.0 - a.0).abs()).sum();
            let share = total / (rect.1 - rect.0);
            assert!((share - 8.0 / 13.0).abs() < 0.03, "dash share {share}");
            Ok(())
        });
        p.unwrap();
    }

    #[test]
    fn liang_barsky_clips_to_the_rectangle() {
        let r = (0.0, 1.0, 0.0, 1.0);
        assert_eq!(
            clip_segment((-1.0, 0.5), (2.0, 0.5), r),
            Some(((0.0, 0.5), (1.0, 0.5)))
        );
        assert_eq!(
            clip_segment((0.2, 0.2), (0.8, 0.8), r),
            Some(((0.2, 0.2), (0.8, 0.8)))
        );
        assert_eq!(clip_segment((2.0, 2.0), (3.0, 3.0), r), None);
        assert_eq!(clip_segment((0.5, -1.0), (0.5, -0.5), r), None);
        assert_eq!(clip_segment((f64::NAN, 0.0), (0.5, 0.5), r), None);
    }
}
