//! The 3D images: robot shape, tip orientation, climb in free space, climb
//! in the pipe, the swept tube, and the body-in-pipe frame the GIF uses.

use nalgebra::{Point3, Vector3};
use plotters::prelude::RGBColor;
use plotters::style::Color as _;
use plotters::style::text_anchor::{HPos, VPos};

use super::camera::Camera;
use super::data::{RunData, TrajRow};
use super::draw3d::{Drawing, Rgb, Tri};
use super::font::{self, Key, fmt_len, legend, rgb, text, with_canvas};
use super::geom::{self, BodyShape};
use super::raster::Raster;
use super::{Pic, RenderError};
use crate::config::scene::ScenePipe;
use crate::geometry::pipe;
use crate::locomotion::gait::End;

/// Background.
pub const BG: Rgb = [1.0, 1.0, 1.0];
/// Height of the title band (px).
pub const TITLE_BAND: u32 = 60;
/// Path of the bottom disk.
pub const C_BOTTOM: Rgb = [0.16, 0.36, 0.78];
/// Path of the top disk.
pub const C_TOP: Rgb = [0.82, 0.18, 0.16];
/// Bottom anchored (the top moves).
pub const C_BOTTOM_ANCHORED: Rgb = [0.22, 0.47, 0.86];
/// Top anchored (the bottom moves).
pub const C_TOP_ANCHORED: Rgb = [0.96, 0.56, 0.14];
/// The anchored disk.
pub const C_ANCHOR: Rgb = [0.98, 0.50, 0.05];
/// A free disk.
pub const C_DISK: Rgb = [0.25, 0.28, 0.34];
/// The body.
pub const C_BODY: Rgb = [0.62, 0.74, 0.86];
/// The pipe wall.
pub const C_PIPE: Rgb = [0.55, 0.62, 0.72];
/// Section colours (arcs).
pub const C_SECTIONS: [Rgb; 6] = [
    [0.85, 0.20, 0.20],
    [0.15, 0.55, 0.25],
    [0.20, 0.35, 0.85],
    [0.60, 0.25, 0.70],
    [0.85, 0.55, 0.05],
    [0.10, 0.60, 0.65],
];
/// Tip axes x, y, z.
pub const C_AXES: [Rgb; 3] = [[0.85, 0.15, 0.15], [0.10, 0.60, 0.20], [0.15, 0.30, 0.90]];
/// Estimator colours.
pub const C_EST: [Rgb; 6] = [
    [0.90, 0.45, 0.05],
    [0.10, 0.60, 0.30],
    [0.60, 0.20, 0.70],
    [0.05, 0.60, 0.75],
    [0.75, 0.65, 0.05],
    [0.85, 0.25, 0.45],
];

fn pt(p: &nalgebra::Isometry3<f64>) -> Point3<f64> {
    Point3::from(p.translation.vector)
}

fn extent(pts: &[Point3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in pts {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    if lo.x.is_finite() {
        (hi - lo).norm()
    } else {
        0.1
    }
}

/// The body at a sample: a tube of the body radius along the backbone and
/// the disks (the anchored one highlighted when `highlight`).
pub fn add_body(
    d: &mut Drawing,
    b: &BodyShape,
    anchored: End,
    alpha: f32,
    highlight: bool,
    sides: usize,
) {
    let nseg = b.backbone.len().saturating_sub(1);
    let colors: Vec<Rgb> = (0..nseg).map(|_| C_BODY).collect();
    // slightly thinner than the disks so the disks read as rims
    let radii: Vec<f64> = b.radii.iter().map(|r| r * 0.86).collect();
    d.tube(&b.backbone, &radii, &colors, alpha, sides, false);
    let last = b.disks.len().saturating_sub(1);
    for disk in &b.disks {
        let is_anchor = match anchored {
            End::Bottom => disk.index == 0,
            End::Top => disk.index == last,
        };
        let c = if highlight && is_anchor {
            C_ANCHOR
        } else {
            C_DISK
        };
        d.disk(
            &disk.centre,
            &disk.normal,
            disk.radius,
            disk.radius * 0.14,
            c,
            40,
        );
    }
}

/// The pipe wall around `around` (axial range plus `margin` m) as a
/// transparent surface, its end rings and ring marks every `marks` m.
pub fn add_pipe(
    d: &mut Drawing,
    p: &ScenePipe,
    around: &[Point3<f64>],
    margin: f64,
    alpha: f32,
    marks: Option<f64>,
) -> Result<(), RenderError> {
    let facets = 56;
    if let Some(g) = &p.geometry {
        let cl = &g.centreline;
        let (mut s0, mut s1) = (f64::INFINITY, f64::NEG_INFINITY);
        for q in around {
            let a = g.axial_coordinate(q);
            s0 = s0.min(a);
            s1 = s1.max(a);
        }
        if !s0.is_finite() {
            (s0, s1) = (0.0, cl.length());
        }
        let s0 = (s0 - margin).max(0.0);
        let s1 = (s1 + margin).min(cl.length()).max(s0 + 1e-6);
        let ds = (g.radius * 0.8).min((s1 - s0) / 2.0).max(1e-4);
        let n = ((s1 - s0) / ds).ceil() as usize;
        let r = g.radius;
        let ring = |s: f64| -> Vec<(Point3<f64>, Vector3<f64>)> {
            let (c, f) = cl.frame_at(s);
            (0..facets)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / facets as f64;
                    let dir = f.normal * a.cos() + f.binormal * a.sin();
                    (c + dir * r, dir)
                })
                .collect()
        };
        let mut prev = ring(s0);
        let end_c = [0.30, 0.34, 0.42];
        let close = |v: &Vec<(Point3<f64>, Vector3<f64>)>| {
            let mut pts: Vec<Point3<f64>> = v.iter().map(|x| x.0).collect();
            pts.push(v[0].0);
            pts
        };
        d.polyline(&close(&prev), end_c, 1.6, None);
        for i in 1..=n {
            let s = s0 + (s1 - s0) * i as f64 / n as f64;
            let cur = ring(s);
            for k in (0..facets).filter(|_| alpha > 0.0) {
                let k1 = (k + 1) % facets;
                d.quad([prev[k], prev[k1], cur[k1], cur[k]], C_PIPE, alpha, 0.25);
            }
            prev = cur;
        }
        d.polyline(&close(&prev), end_c, 1.6, None);
        if let Some(m) = marks.filter(|m| *m > 0.0) {
            let mut s = (s0 / m).ceil() * m;
            let mut count = 0;
            while s < s1 - 1e-9 && count < 400 {
                let v = ring(s);
                d.polyline(&close(&v), [0.55, 0.58, 0.64], 1.0, None);
                s += m;
                count += 1;
            }
        }
    } else if let Some(f) = &p.mesh_file {
        let mesh = pipe::load_obj(f)?;
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for q in around {
            lo = lo.inf(&q.coords);
            hi = hi.sup(&q.coords);
        }
        let pad = Vector3::repeat(margin + p.radius * 1.5);
        let (lo, hi) = (lo - pad, hi + pad);
        for i in 0..mesh.indices.len() {
            let tri = mesh.triangle(i);
            let c = (tri[0].coords + tri[1].coords + tri[2].coords) / 3.0;
            if (0..3).all(|k| c[k] >= lo[k] && c[k] <= hi[k]) {
                let n = mesh
                    .triangle_normal(i)
                    .try_normalize(1e-15)
                    .unwrap_or_else(Vector3::z);
                d.tris.push(Tri {
                    p: tri,
                    n: [n; 3],
                    color: C_PIPE,
                    alpha,
                    shine: 0.2,
                });
            }
        }
    }
    Ok(())
}

/// Rasterise, downsample and hand the RGB buffer to `overlay` for text.
pub fn finish(
    r: &Raster,
    ss: usize,
    overlay: impl FnOnce(&font::Area<'_>) -> Result<(), RenderError>,
) -> Result<Pic, RenderError> {
    let (w, h, mut rgb) = r.to_rgb(ss);
    with_canvas(&mut rgb, w as u32, h as u32, overlay)?;
    Ok(Pic {
        w: w as u32,
        h: h as u32,
        rgb,
    })
}

fn draw_labels(area: &font::Area<'_>, d: &Drawing, cam: &Camera) -> Result<(), RenderError> {
    for (x, y, l) in d.placed_labels(cam) {
        text(
            area,
            &l.text,
            x.round() as i32,
            y.round() as i32,
            13.0,
            rgb(l.color),
            HPos::Left,
            VPos::Center,
        )?;
    }
    Ok(())
}

fn footer(area: &font::Area<'_>, cam: &Camera, w: u32, h: u32) -> Result<(), RenderError> {
    font::scale_bar(area, 24, h as i32 - 22, cam.px_per_m(&cam.target))?;
    font::gizmo(area, w as i32 - 50, h as i32 - 50, &cam.right, &cam.up)?;
    text(
        area,
        "world axes",
        w as i32 - 50,
        h as i32 - 8,
        11.0,
        RGBColor(90, 90, 90),
        HPos::Center,
        VPos::Bottom,
    )
}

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
    // the body, faint, so that disks and arcs show inside it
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
        let anchored = match row.anchored {
            End::Bottom => disk.index == 0,
            End::Top => disk.index == last,
        };
        let c = if anchored {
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
    let body_pts: Vec<Point3<f64>> = body
        .disks
        .iter()
        .flat_map(|k| {
            let (u, v) = super::draw3d::perp(&k.normal);
            [
                k.centre + u * k.radius,
                k.centre - u * k.radius,
                k.centre + v * k.radius,
                k.centre - v * k.radius,
            ]
        })
        .chain(body.backbone.iter().copied())
        .collect();
    let ext = extent(&body_pts).max(1e-3);
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for p in &body_pts {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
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
        let (start, end) = (a.points[0], *a.points.last().unwrap_or(&a.points[0]));
        let rtxt = match a.centre {
            Some(cen) => {
                let r = 1.0 / a.kappa;
                let grey = [0.35, 0.35, 0.40];
                if inside(&cen) {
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
                format!(
                    "section {} arc: θ = {:.3} rad, R = 1/κ = {}",
                    k + 1,
                    a.theta,
                    fmt_len(r)
                )
            }
            None => format!("section {} arc: straight (κ = 0)", k + 1),
        };
        entries.push((Key::Line, rgb(c), rtxt));
    }
    // tip axes
    let tip = body.tip;
    let o = pt(&tip);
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
    entries.push((Key::Line, RGBColor(38, 38, 38), "rigid link".into()));
    entries.push((
        Key::Dashed,
        RGBColor(90, 90, 100),
        "curvature radius (to the arc's centre)".into(),
    ));
    entries.push((
        Key::Arrow,
        rgb(C_AXES[2]),
        "tip orientation axes x, y, z".into(),
    ));
    entries.push((
        Key::Box,
        rgb(C_ANCHOR),
        format!("anchored disk ({})", row.anchored.name()),
    ));
    entries.push((Key::Box, rgb(C_DISK), "end disks / section disks".into()));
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

fn arrow_step(data: &RunData) -> usize {
    data.scene
        .render
        .arrow_step
        .unwrap_or_else(|| (data.traj.len() / 30).max(1))
}

/// Image 2: Tip orientation along the run: the top-disk centre path with the
/// tip-axis (z) arrows of the model and of every estimator in `estimates.csv`.
pub fn orientation(data: &RunData) -> Result<Pic, RenderError> {
    let step = arrow_step(data);
    let tops: Vec<Point3<f64>> = data.traj.iter().map(|r| pt(&r.top)).collect();
    let first = &data.traj[0];
    let body_len = (pt(&first.top) - pt(&first.bottom)).norm().max(1e-3);
    let alen = body_len * 0.3;
    let mut d = Drawing::default();
    let model_c = [0.12, 0.20, 0.45];
    d.polyline(&tops, [0.45, 0.45, 0.50], 2.0, None);
    for r in data.traj.iter().step_by(step) {
        let o = pt(&r.top);
        d.arrow(o, o + r.top.rotation * Vector3::z() * alen, model_c, 2.2);
    }
    let mut entries = vec![
        (
            Key::Line,
            RGBColor(115, 115, 128),
            "top-disk centre path (model)".into(),
        ),
        (
            Key::Arrow,
            rgb(model_c),
            format!("model tip axis, every {step} samples"),
        ),
    ];
    let mut sub = "no estimates.csv in this run: model only (IMU, EKF, smoother arrows appear when it is written)".to_string();
    if let Some(est) = &data.estimates {
        let names = estimator_names(est);
        for (k, n) in names.iter().enumerate() {
            let c = C_EST[k % C_EST.len()];
            let rows: Vec<_> = est.iter().filter(|e| &e.estimator == n).collect();
            let path: Vec<Point3<f64>> = rows.iter().map(|e| pt(&e.pose)).collect();
            d.polyline(&path, c, 1.4, Some(5.0));
            for e in rows.iter().filter(|e| e.sample % step == 0) {
                let o = pt(&e.pose);
                d.arrow(o, o + e.pose.rotation * Vector3::z() * alen, c, 1.8);
            }
            entries.push((Key::Arrow, rgb(c), format!("{n} estimate (path dashed)")));
        }
        sub = format!(
            "arrows every {step} samples; estimators from estimates.csv: {}",
            names.join(", ")
        );
    }
    let start = pt(&first.top);
    d.mark(start, [0.2, 0.75, 0.3], 5.0);
    entries.push((Key::Dot, RGBColor(51, 191, 77), "start".into()));
    side_by_side(
        data,
        &d,
        &d.points(),
        &format!("Tip orientation along the run: {}", data.scene.name),
        &sub,
        &entries,
    )
}

/// Estimator names in order of first appearance.
pub fn estimator_names(est: &[super::data::EstimateRow]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for e in est {
        if !names.contains(&e.estimator) {
            names.push(e.estimator.clone());
        }
    }
    names
}

fn climb_drawing(
    data: &RunData,
    final_alpha: Option<f32>,
) -> (Drawing, Vec<(Key, RGBColor, String)>) {
    let mut d = Drawing::default();
    let bottoms: Vec<Point3<f64>> = data.traj.iter().map(|r| pt(&r.bottom)).collect();
    let tops: Vec<Point3<f64>> = data.traj.iter().map(|r| pt(&r.top)).collect();
    d.polyline(&bottoms, C_BOTTOM, 2.2, None);
    d.polyline(&tops, C_TOP, 2.2, None);
    let last = data.traj.last().unwrap_or(&data.traj[0]);
    if let Some(alpha) = final_alpha
        && let Ok(b) = geom::body_of(data, last)
    {
        add_body(&mut d, &b, last.anchored, alpha, true, 20);
    }
    let bases = data.cycle_bases();
    for b in &bases {
        d.mark(*b, [1.0, 0.85, 0.15], 4.5);
    }
    d.mark(bottoms[0], [0.2, 0.75, 0.3], 5.0);
    d.mark(tops[0], [0.2, 0.75, 0.3], 5.0);
    let fin = match last.anchored {
        End::Bottom => *tops.last().unwrap_or(&tops[0]),
        End::Top => *bottoms.last().unwrap_or(&bottoms[0]),
    };
    d.mark_on_top(fin, [0.75, 0.1, 0.75], 6.5);
    let h_fin = data.height(&fin);
    let entries = vec![
        (Key::Line, rgb(C_BOTTOM), "bottom disk path".into()),
        (Key::Line, rgb(C_TOP), "top disk path".into()),
        (
            Key::Dot,
            RGBColor(255, 217, 38),
            format!("cycle base points ({})", bases.len()),
        ),
        (Key::Dot, RGBColor(51, 191, 77), "start (both disks)".into()),
        (
            Key::Dot,
            RGBColor(191, 26, 191),
            format!("final point (height {:.3} m)", h_fin),
        ),
        (Key::Box, rgb(C_BODY), "body at the last sample".into()),
        (Key::Box, rgb(C_ANCHOR), "anchored disk".into()),
    ];
    (d, entries)
}

fn two_views(
    data: &RunData,
    d: &Drawing,
    d2: &Drawing,
    fit_pts: &[Point3<f64>],
    title: &str,
    sub: &str,
    entries: &[(Key, RGBColor, String)],
) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let (w, h, ss) = (spec.width, spec.height, spec.png_supersample());
    let top = TITLE_BAND as f64;
    let vh = (h - TITLE_BAND) as f64;
    let lw = w as f64 * 0.55;
    let mut cam = Camera::from_spec(spec);
    cam.fit(fit_pts, 0.0, top, lw, vh, 40.0);
    let (_, axis) = data.scene.height_frame();
    let hint = if axis.cross(&Vector3::x()).norm() > 0.3 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let mut cam2 = Camera::along(&axis, &hint);
    let rw = w as f64 - lw;
    cam2.fit(fit_pts, lw, top + 24.0, rw, vh * 0.62, 30.0);
    let mut r = Raster::new(w as usize * ss, h as usize * ss, BG);
    d.render_into(&mut r, &cam, ss);
    d2.render_into(&mut r, &cam2, ss);
    finish(&r, ss, |area| {
        font::title(area, title, sub)?;
        let gx = lw as i32 + 8;
        area.draw(&plotters::prelude::PathElement::new(
            vec![(gx - 8, TITLE_BAND as i32 + 6), (gx - 8, h as i32 - 6)],
            RGBColor(210, 210, 215).stroke_width(1),
        ))
        .map_err(font::de)?;
        text(
            area,
            "view along the height axis (top view)",
            gx + (rw as i32) / 2 - 8,
            TITLE_BAND as i32 + 8,
            14.0,
            RGBColor(60, 60, 70),
            HPos::Center,
            VPos::Top,
        )?;
        font::scale_bar(
            area,
            gx + 16,
            (top + 24.0 + vh * 0.62) as i32 + 14,
            cam2.px_per_m(&cam2.target),
        )?;
        legend(
            area,
            w as i32 - 12,
            (top + vh * 0.62) as i32 + 48,
            true,
            entries,
        )?;
        font::scale_bar(area, 24, h as i32 - 22, cam.px_per_m(&cam.target))?;
        font::gizmo(area, lw as i32 - 50, h as i32 - 50, &cam.right, &cam.up)
    })
}

/// Image 3: The climb in free space: both disks' paths, the cycle base points
/// and the final point (the pipe, if any, left out).
pub fn climb_free(data: &RunData) -> Result<Pic, RenderError> {
    let (d, entries) = climb_drawing(data, Some(0.35));
    let (d2, _) = climb_drawing(data, None);
    let sub = format!(
        "{} samples, {} cycles; climbed {:.3} m",
        data.traj.len(),
        data.switches().len(),
        climb(data)
    );
    two_views(
        data,
        &d,
        &d2,
        &d.points(),
        &format!("Climb trajectory: {}", data.scene.name),
        &sub,
        &entries,
    )
}

fn climb(data: &RunData) -> f64 {
    let f = data.height(&pt(&data.traj[0].bottom));
    let l = data.height(&pt(&data.traj[data.traj.len() - 1].bottom));
    l - f
}

/// Image 4: The climb inside the semi-transparent pipe, to scale.
pub fn climb_pipe(data: &RunData) -> Result<Pic, RenderError> {
    let Some(p) = &data.scene.pipe else {
        return Err(RenderError::Draw("no pipe".into()));
    };
    let (mut d, mut entries) = climb_drawing(data, Some(1.0));
    let (mut d2, _) = climb_drawing(data, None);
    let fit = d.points();
    let margin = p.radius * 1.5;
    add_pipe(&mut d, p, &fit, margin, 0.22, Some(0.05))?;
    add_pipe(&mut d2, p, &fit, margin, 0.0, None)?;
    let mut fit2 = fit.clone();
    // keep the whole pipe width in view
    for q in &fit {
        if let Some(g) = &p.geometry {
            let c = g.closest(q);
            let (u, v) = super::draw3d::perp(&c.tangent);
            for dd in [u, -u, v, -v] {
                fit2.push(c.point + dd * p.radius);
            }
        }
    }
    entries.push((
        Key::Box,
        rgb(C_PIPE),
        format!(
            "pipe wall, inner radius {} (rings every 50 mm)",
            fmt_len(p.radius)
        ),
    ));
    let sub = format!(
        "{} pipe; {} samples, {} cycles; climbed {:.3} m",
        p.kind,
        data.traj.len(),
        data.switches().len(),
        climb(data)
    );
    two_views(
        data,
        &d,
        &d2,
        &fit2,
        &format!("Climb in the pipe: {}", data.scene.name),
        &sub,
        &entries,
    )
}

/// Image 6: The swept tube of the body radius along both disks' paths, coloured
/// by the anchored end, inside the pipe.
pub fn tube(data: &RunData) -> Result<Pic, RenderError> {
    let m = data.scene.truth_model();
    let rb = m.sections[0].body_radius;
    let rt = m.sections[m.sections.len() - 1].body_radius;
    let mut d = Drawing::default();
    let steps: Vec<f64> = data
        .traj
        .windows(2)
        .flat_map(|w| {
            [
                (pt(&w[1].bottom) - pt(&w[0].bottom)).norm(),
                (pt(&w[1].top) - pt(&w[0].top)).norm(),
            ]
        })
        .filter(|s| *s > 1e-9)
        .collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let jump = (median * 8.0).max(1e-4);
    for (which, radius) in [(End::Bottom, rb), (End::Top, rt)] {
        let p = |r: &TrajRow| match which {
            End::Bottom => pt(&r.bottom),
            End::Top => pt(&r.top),
        };
        // runs of samples in which this disk moves, split at jumps
        let mut run: Vec<Point3<f64>> = Vec::new();
        let mut col: Vec<Rgb> = Vec::new();
        let flush = |d: &mut Drawing, run: &mut Vec<Point3<f64>>, col: &mut Vec<Rgb>| {
            if run.len() >= 2 {
                let radii = vec![radius; run.len()];
                d.tube(run, &radii, col, 1.0, 18, true);
            }
            run.clear();
            col.clear();
        };
        for w2 in data.traj.windows(2) {
            let (a, b) = (p(&w2[0]), p(&w2[1]));
            let len = (b - a).norm();
            let moving = w2[1].anchored != which && len > 1e-9 && len < jump;
            if !moving {
                flush(&mut d, &mut run, &mut col);
                continue;
            }
            let c = match w2[1].anchored {
                End::Bottom => C_BOTTOM_ANCHORED,
                End::Top => C_TOP_ANCHORED,
            };
            if run.is_empty() {
                run.push(a);
            }
            run.push(b);
            col.push(c);
        }
        flush(&mut d, &mut run, &mut col);
    }
    let mut fit = d.points();
    if fit.is_empty() {
        fit.push(pt(&data.traj[0].bottom));
        fit.push(pt(&data.traj[0].top));
    }
    let mut entries = vec![
        (
            Key::Box,
            rgb(C_BOTTOM_ANCHORED),
            "bottom anchored (the top disk sweeps)".into(),
        ),
        (
            Key::Box,
            rgb(C_TOP_ANCHORED),
            "top anchored (the bottom disk sweeps)".into(),
        ),
    ];
    if let Some(p) = &data.scene.pipe {
        add_pipe(&mut d, p, &fit, p.radius, 0.2, Some(0.05))?;
        if let Some(g) = &p.geometry {
            let extra: Vec<Point3<f64>> = fit
                .iter()
                .step_by(7)
                .flat_map(|q| {
                    let c = g.closest(q);
                    let (u, v) = super::draw3d::perp(&c.tangent);
                    [
                        c.point + u * p.radius,
                        c.point - u * p.radius,
                        c.point + v * p.radius,
                        c.point - v * p.radius,
                    ]
                })
                .collect();
            fit.extend(extra);
        }
        entries.push((
            Key::Box,
            rgb(C_PIPE),
            format!("pipe wall, inner radius {}", fmt_len(p.radius)),
        ));
    }
    side_by_side(
        data,
        &d,
        &fit,
        &format!("Swept end-disk tube: {}", data.scene.name),
        &format!(
            "solid tubes of the body radius ({}) along the paths of the moving end disk, coloured by the anchored end",
            fmt_len(rb.max(rt))
        ),
        &entries,
    )
}

/// Two views of one drawing, from the scene's viewpoint and turned 90°
/// about z, at one scale, with the legend on the right.
fn side_by_side(
    data: &RunData,
    d: &Drawing,
    fit: &[Point3<f64>],
    title: &str,
    sub: &str,
    entries: &[(Key, RGBColor, String)],
) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let (w, h, ss) = (spec.width, spec.height, spec.png_supersample());
    let vw = w as f64 * 0.34;
    let top = TITLE_BAND as f64 + 20.0;
    let vh = h as f64 - top;
    let mut cam = Camera::from_spec(spec);
    cam.fit(fit, 0.0, top, vw, vh, 30.0);
    let mut cam2 = Camera::new(
        spec.azimuth + std::f64::consts::FRAC_PI_2,
        spec.elevation,
        spec.projection,
        spec.fov,
    );
    cam2.fit(fit, vw, top, vw, vh, 30.0);
    if spec.projection == crate::config::render::Projection::Orthographic {
        let sc = cam.scale.min(cam2.scale);
        cam.scale = sc;
        cam2.scale = sc;
    }
    let mut r = Raster::new(w as usize * ss, h as usize * ss, BG);
    d.render_into(&mut r, &cam, ss);
    d.render_into(&mut r, &cam2, ss);
    finish(&r, ss, |area| {
        font::title(area, title, sub)?;
        let c = RGBColor(60, 60, 70);
        text(
            area,
            "view 1 (scene viewpoint)",
            (vw * 0.5) as i32,
            TITLE_BAND as i32 + 4,
            13.0,
            c,
            HPos::Center,
            VPos::Top,
        )?;
        text(
            area,
            "view 2 (turned 90° about z)",
            (vw * 1.5) as i32,
            TITLE_BAND as i32 + 4,
            13.0,
            c,
            HPos::Center,
            VPos::Top,
        )?;
        legend(area, w as i32 - 16, TITLE_BAND as i32 + 30, true, entries)?;
        font::scale_bar(area, 24, h as i32 - 22, cam.px_per_m(&cam.target))?;
        font::gizmo(
            area,
            (vw * 0.5) as i32 + 70,
            h as i32 - 50,
            &cam.right,
            &cam.up,
        )?;
        font::gizmo(
            area,
            (vw * 1.5) as i32 + 70,
            h as i32 - 50,
            &cam2.right,
            &cam2.up,
        )
    })
}
