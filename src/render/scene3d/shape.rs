//! Image 1: the robot's shape at one sample: the faint body with its end
//! and section disks, every arc with its (dashed) curvature radius, the
//! rigid links and the tip axes.

use nalgebra::{Isometry3, Point3, Vector3};
use plotters::prelude::RGBColor;

use super::{
    BG, C_ANCHOR, C_AXES, C_BODY, C_DISK, C_SECTIONS, Entry, TITLE_BAND, around, bounds,
    draw_labels, extent, finish, footer, pt,
};
use crate::config::render::RenderSpec;
use crate::locomotion::gait::End;
use crate::render::camera::Camera;
use crate::render::data::RunData;
use crate::render::draw3d::Drawing;
use crate::render::font::{self, Key, fmt_len, legend, rgb};
use crate::render::geom::{self, ArcShape, BodyShape};
use crate::render::{Pic, RenderError};

/// The sample shown in the robot-shape image.
pub fn shape_sample(data: &RunData) -> usize {
    if let Some(s) = data.scene.render.shape_sample {
        return s.min(data.traj.len().saturating_sub(1));
    }
    let mut best = (0usize, -1.0);
    for (i, r) in data.traj.iter().enumerate() {
        let b = geom::total_bend(data.scene.truth_model(), r);
        if b > best.1 + 1e-12 {
            best = (i, b);
        }
    }
    best.0
}

/// Image 1: The robot's shape at one sample.
pub fn shape(data: &RunData) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let (w, h, ss) = (spec.width, spec.height, spec.png_supersample());
    let idx = shape_sample(data);
    let row = &data.traj[idx];
    let body = geom::body_of(data, row)?;
    let mut d = Drawing::default();
    add_faint_body(&mut d, &body, row.anchored);
    let body_pts = body_points(&body);
    let ext = extent(&body_pts).max(1e-3);
    let mut entries = add_arcs(&mut d, &body, &body_pts, ext);
    add_tip_axes(&mut d, &body.tip, ext);
    entries.extend(key_entries(row.anchored));
    let cam = camera(spec, &d, &body_pts);
    let r = d.render(&cam, w as usize, h as usize, ss, BG);
    finish(&r, ss, |area| {
        font::title(
            area,
            &format!(
                "Robot shape at sample {} (t = {:.2} s)",
                row.sample, row.time
            ),
            &format!(
                "{}: {} section(s), {} end anchored; solid disks, arcs, dashed curvature radii, tip axes",
                data.scene.name,
                data.scene.model.sections.len(),
                row.anchored.name()
            ),
        )?;
        draw_labels(area, &d, &cam)?;
        legend(area, w as i32 - 16, TITLE_BAND as i32 + 10, true, &entries)?;
        footer(area, &cam, w, h)
    })
}

/// The body, faint, so that disks and arcs show inside it, and its disks:
/// the anchored one highlighted, the end disks dark, section disks grey.
fn add_faint_body(d: &mut Drawing, body: &BodyShape, anchored: End) {
    let nseg = body.backbone.len().saturating_sub(1);
    d.tube(
        &body.backbone,
        &body.radii.iter().map(|r| r * 0.86).collect::<Vec<_>>(),
        &vec![C_BODY; nseg],
        0.18,
        28,
        false,
    );
    let last = body.disks.len() - 1;
    for disk in &body.disks {
        let is_anchor = match anchored {
            End::Bottom => disk.index == 0,
            End::Top => disk.index == last,
        };
        let c = if is_anchor {
            C_ANCHOR
        } else if disk.index == 0 || disk.index == last {
            C_DISK
        } else {
            [0.45, 0.50, 0.58]
        };
        d.disk(
            &disk.centre,
            &disk.normal,
            disk.radius,
            disk.radius * 0.12,
            c,
            48,
        );
    }
}

/// Four rim points of every disk, then the backbone: what the view fits.
fn body_points(body: &BodyShape) -> Vec<Point3<f64>> {
    body.disks
        .iter()
        .flat_map(|k| around(k.centre, &k.normal, k.radius))
        .chain(body.backbone.iter().copied())
        .collect()
}

/// Every section's arc, its rigid link and its curvature radius; returns
/// their legend entries. Centres within the body's box (grown by 60 % of
/// `ext`) are drawn; the radii to farther ones stop short.
fn add_arcs(d: &mut Drawing, body: &BodyShape, body_pts: &[Point3<f64>], ext: f64) -> Vec<Entry> {
    let (lo, hi) = bounds(body_pts);
    let pad = Vector3::repeat(ext * 0.6);
    let (blo, bhi) = (lo - pad, hi + pad);
    let inside = |p: &Point3<f64>| (0..3).all(|k| p[k] >= blo[k] && p[k] <= bhi[k]);
    let mut entries = Vec::new();
    for (k, a) in body.arcs.iter().enumerate() {
        let c = C_SECTIONS[k % C_SECTIONS.len()];
        d.polyline(&a.points, c, 3.5, None);
        if let Some(last_pt) = a.points.last() {
            d.polyline(&[*last_pt, a.link_end], [0.15, 0.15, 0.15], 2.0, None);
        }
        let rtxt = match a.centre {
            Some(cen) => {
                add_radius(d, k, a, cen, inside(&cen), ext);
                format!(
                    "section {} arc: θ = {:.3} rad, R = 1/κ = {}",
                    k + 1,
                    a.theta,
                    fmt_len(1.0 / a.kappa)
                )
            }
            None => format!("section {} arc: straight (κ = 0)", k + 1),
        };
        entries.push((Key::Line, rgb(c), rtxt));
    }
    entries
}

/// Arc `k`'s dashed radii from both ends to its centre `cen` and the
/// centre itself when `inside`; otherwise radii of 45 % of `ext` toward
/// it, labelled with the radius.
fn add_radius(d: &mut Drawing, k: usize, a: &ArcShape, cen: Point3<f64>, inside: bool, ext: f64) {
    let c = C_SECTIONS[k % C_SECTIONS.len()];
    let (start, end) = (a.points[0], *a.points.last().unwrap_or(&a.points[0]));
    let r = 1.0 / a.kappa;
    let grey = [0.35, 0.35, 0.40];
    if inside {
        d.polyline(&[start, cen], grey, 1.6, Some(6.0));
        d.polyline(&[end, cen], grey, 1.6, Some(6.0));
        d.mark(cen, c, 4.0);
        d.label(cen, format!("centre {}", k + 1), c, (8.0, 0.0));
    } else {
        let lim = ext * 0.45;
        for p in [start, end] {
            let dir = (cen - p).normalize();
            d.polyline(&[p, p + dir * lim], grey, 1.6, Some(6.0));
        }
        let dir = (cen - end).normalize();
        d.label(
            end + dir * lim,
            format!("to centre {} (R = {})", k + 1, fmt_len(r)),
            c,
            (6.0, -11.0),
        );
    }
}

/// The tip's x, y, z axes, 28 % of `ext` long, labelled.
fn add_tip_axes(d: &mut Drawing, tip: &Isometry3<f64>, ext: f64) {
    let o = pt(tip);
    let alen = ext * 0.28;
    for (i, name) in ["x", "y", "z"].iter().enumerate() {
        let mut e = Vector3::zeros();
        e[i] = 1.0;
        let dir = tip.rotation * e;
        d.arrow(o, o + dir * alen, C_AXES[i], 2.5);
        d.label(
            o + dir * alen * 1.08,
            format!("tip {name}"),
            C_AXES[i],
            (4.0, 0.0),
        );
    }
}

/// The legend entries after the arcs': links, radii, axes, disks.
fn key_entries(anchored: End) -> [Entry; 5] {
    [
        (Key::Line, RGBColor(38, 38, 38), "rigid link".into()),
        (
            Key::Dashed,
            RGBColor(90, 90, 100),
            "curvature radius (to the arc's centre)".into(),
        ),
        (
            Key::Arrow,
            rgb(C_AXES[2]),
            "tip orientation axes x, y, z".into(),
        ),
        (
            Key::Box,
            rgb(C_ANCHOR),
            format!("anchored disk ({})", anchored.name()),
        ),
        (Key::Box, rgb(C_DISK), "end disks / section disks".into()),
    ]
}

/// The scene's camera fitted to the drawing and the body in the left 62 %
/// below the title band (the legend takes the right).
fn camera(spec: &RenderSpec, d: &Drawing, body_pts: &[Point3<f64>]) -> Camera {
    let (w, h) = (spec.width, spec.height);
    let mut cam = Camera::from_spec(spec);
    let mut fit = d.points();
    fit.extend(body_pts.iter().copied());
    cam.fit(
        &fit,
        0.0,
        TITLE_BAND as f64,
        w as f64 * 0.62,
        (h - TITLE_BAND) as f64,
        40.0,
    );
    cam
}
