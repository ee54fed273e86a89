//! The scene file's `[render]` section: viewpoint, image sizes, GIF frame
//! step. Every field is optional; an absent section gives the defaults.
//!
//! ```toml
//! [render]
//! azimuth = -1.2            # rad: camera direction about the world z axis, from +x toward +y
//! elevation = 0.3           # rad above the world x-y plane, in [-π/2, π/2]
//! projection = "orthographic"   # orthographic | perspective
//! fov = 0.5                 # rad, vertical field of view (perspective only)
//! width = 960               # PNG size (px)
//! height = 720
//! gif_width = 400           # GIF size (px)
//! gif_height = 560
//! gif_step = 10             # one GIF frame every k samples
//! gif_delay = 0.08          # s per GIF frame
//! supersample = 2           # anti-aliasing of the PNGs: k × k samples per pixel (1–4)
//! gif_supersample = 1       # the same for the GIF frames (1–4; 1 keeps the GIF fast)
//! shape_sample = 52         # sample drawn in shape.png (default: the most bent one)
//! arrow_step = 25           # samples between orientation arrows (default: about 30 arrows)
//! ```

use crate::config::input::{Table, num};

/// How 3D views are projected. Both keep one scale for every axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Projection {
    /// Parallel projection: lengths on screen do not depend on depth.
    Orthographic,
    /// A pinhole camera.
    Perspective,
}

/// Render options of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSpec {
    /// Camera direction about the world z axis (rad), from +x toward +y.
    pub azimuth: f64,
    /// Camera elevation above the world x-y plane (rad).
    pub elevation: f64,
    /// Projection of the 3D views.
    pub projection: Projection,
    /// Vertical field of view (rad), perspective only.
    pub fov: f64,
    /// PNG width (px).
    pub width: u32,
    /// PNG height (px).
    pub height: u32,
    /// GIF width (px).
    pub gif_width: u32,
    /// GIF height (px).
    pub gif_height: u32,
    /// One GIF frame every `gif_step` samples.
    pub gif_step: usize,
    /// Time per GIF frame (s).
    pub gif_delay: f64,
    /// Supersampling factor of the 3D rasteriser for PNGs (1–4).
    pub supersample: u32,
    /// Supersampling factor for GIF frames (1–4).
    pub gif_supersample: u32,
    /// Sample drawn in the robot-shape image (`None`: the most bent one).
    pub shape_sample: Option<usize>,
    /// Samples between orientation arrows (`None`: about 30 arrows).
    pub arrow_step: Option<usize>,
}

impl Default for RenderSpec {
    fn default() -> Self {
        Self {
            azimuth: -1.2,
            elevation: 0.3,
            projection: Projection::Orthographic,
            fov: 0.5,
            width: 960,
            height: 720,
            gif_width: 400,
            gif_height: 560,
            gif_step: 10,
            gif_delay: 0.08,
            supersample: 2,
            gif_supersample: 1,
            shape_sample: None,
            arrow_step: None,
        }
    }
}

impl RenderSpec {
    /// The PNG supersampling factor actually used: the requested one, lowered
    /// so that the supersampled buffer stays under 36 million samples.
    pub fn png_supersample(&self) -> usize {
        cap(self.supersample, self.width, self.height)
    }

    /// The same for GIF frames.
    pub fn gif_supersample_used(&self) -> usize {
        cap(self.gif_supersample, self.gif_width, self.gif_height)
    }
}

fn cap(ss: u32, w: u32, h: u32) -> usize {
    let px = (w as f64 * h as f64).max(1.0);
    let max = (36.0e6 / px).sqrt().floor().max(1.0) as usize;
    (ss as usize).clamp(1, max)
}

fn int_in(t: &Table<'_>, key: &'static str, lo: usize, hi: usize) -> Option<usize> {
    let v = t.opt_usize(key)?;
    if v < lo || v > hi {
        t.problem(key, v.to_string(), format!("must be in [{lo}, {hi}]"));
        return None;
    }
    Some(v)
}

fn f64_in(t: &Table<'_>, key: &'static str, lo: f64, hi: f64, unit: &str) -> Option<f64> {
    let v = t.opt_f64(key)?;
    if v < lo || v > hi {
        t.problem(
            key,
            num(v),
            format!("must be in [{}, {}] {unit}", num(lo), num(hi)),
        );
        return None;
    }
    Some(v)
}

/// Read a `[render]` table (the caller calls `finish` on it, so every
/// unknown field is reported).
pub fn read(t: &Table<'_>) -> RenderSpec {
    use std::f64::consts::FRAC_PI_2;
    let d = RenderSpec::default();
    let projection = match t.opt_choice("projection", &["orthographic", "perspective"]) {
        Some("perspective") => Projection::Perspective,
        _ => Projection::Orthographic,
    };
    let px = |k, lo, hi, dflt: u32| int_in(t, k, lo, hi).map_or(dflt, |v| v as u32);
    RenderSpec {
        azimuth: t.opt_f64("azimuth").unwrap_or(d.azimuth),
        elevation: f64_in(t, "elevation", -FRAC_PI_2, FRAC_PI_2, "rad").unwrap_or(d.elevation),
        projection,
        fov: f64_in(t, "fov", 0.05, 2.5, "rad").unwrap_or(d.fov),
        width: px("width", 320, 4096, d.width),
        height: px("height", 240, 4096, d.height),
        gif_width: px("gif_width", 120, 2048, d.gif_width),
        gif_height: px("gif_height", 120, 2048, d.gif_height),
        gif_step: int_in(t, "gif_step", 1, 1_000_000).unwrap_or(d.gif_step),
        gif_delay: f64_in(t, "gif_delay", 0.02, 10.0, "s").unwrap_or(d.gif_delay),
        supersample: px("supersample", 1, 4, d.supersample),
        gif_supersample: px("gif_supersample", 1, 4, d.gif_supersample),
        shape_sample: t.opt_usize("shape_sample"),
        arrow_step: int_in(t, "arrow_step", 1, 1_000_000),
    }
}
