//! The two layouts of the trajectory images: a 3D view beside a view
//! along the height axis ([`two_views`]), and one drawing from two
//! viewpoints 90° apart at one scale ([`side_by_side`]); each with its
//! title, legend, scale bars and axis gizmos.

use nalgebra::{Point3, Vector3};
use plotters::prelude::RGBColor;
use plotters::style::Color as _;
use plotters::style::text_anchor::{HPos, VPos};

use super::{BG, Entry, TITLE_BAND, finish};
use crate::render::camera::Camera;
use crate::render::data::RunData;
use crate::render::draw3d::Drawing;
use crate::render::font::{self, legend, text};
use crate::render::raster::Raster;
use crate::render::{Pic, RenderError};

/// Two drawings of the same scene: `d` from the scene's viewpoint on the
/// left 55 %, `d2` viewed along the height axis (top view) on the right,
/// above the legend; both cameras fitted to `fit_pts`.
pub(super) fn two_views(
    data: &RunData,
    d: &Drawing,
    d2: &Drawing,
    fit_pts: &[Point3<f64>],
    title: &str,
    sub: &str,
    entries: &[Entry],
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

/// Two views of one drawing, from the scene's viewpoint and turned 90°
/// about z, at one scale, with the legend on the right.
pub(super) fn side_by_side(
    data: &RunData,
    d: &Drawing,
    fit: &[Point3<f64>],
    title: &str,
    sub: &str,
    entries: &[Entry],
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
