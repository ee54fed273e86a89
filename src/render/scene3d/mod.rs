//! The 3D images: robot shape, tip orientation, climb in free space, climb
//! in the pipe, the swept tube, the wall forces of a dynamic run, and the
//! body-in-pipe frame the GIF uses.
//!
//! This module holds the palette and what every view shares (bounds,
//! rasterising with the text overlay, labels, the footer); the pieces
//! (body, pipe wall), the layouts and each image live in the children.

mod climb;
mod forces;
mod layout;
mod orientation;
mod parts;
mod shape;
mod tube;

use nalgebra::{Isometry3, Point3, Vector3};
use plotters::prelude::RGBColor;
use plotters::style::text_anchor::{HPos, VPos};

use super::camera::Camera;
use super::draw3d::{Drawing, Rgb, perp};
use super::font::{self, rgb, text, with_canvas};
use super::raster::Raster;
use super::{Pic, RenderError};

pub use climb::{climb_free, climb_pipe};
pub use forces::{C_FORCE, forces3d, peak_force_sample};
pub use orientation::{estimator_names, orientation};
pub use parts::{add_body, add_pipe};
pub use shape::{shape, shape_sample};
pub use tube::tube;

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

/// A legend entry: key, colour, text.
type Entry = (font::Key, RGBColor, String);

fn pt(p: &Isometry3<f64>) -> Point3<f64> {
    Point3::from(p.translation.vector)
}

/// The corner-wise smallest and largest coordinates of `pts` (infinite
/// when there are none).
fn bounds(pts: &[Point3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in pts {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    (lo, hi)
}

/// The diagonal of the bounding box of `pts` (0.1 m when there are none).
fn extent(pts: &[Point3<f64>]) -> f64 {
    let (lo, hi) = bounds(pts);
    if lo.x.is_finite() {
        (hi - lo).norm()
    } else {
        0.1
    }
}

/// Four points at `r` around `c` in the plane normal to `axis`: `+u`,
/// `−u`, `+v`, `−v` of [`perp`].
fn around(c: Point3<f64>, axis: &Vector3<f64>, r: f64) -> [Point3<f64>; 4] {
    let (u, v) = perp(axis);
    [c + u * r, c - u * r, c + v * r, c - v * r]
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
