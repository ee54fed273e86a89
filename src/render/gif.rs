//! Image 9: The animated GIF: the robot climbing inside the pipe, one frame every
//! `gif_step` samples, the anchored disk highlighted; the camera follows the
//! body at a fixed scale, and rings on the pipe every 50 mm show the climb.
//!
//! Frames are rasterised in parallel, reduced to one 256-colour palette
//! (median cut over a few frames, then a 32³ lookup table), LZW-compressed
//! in parallel and written with the `gif` crate (the codec the `image`
//! crate uses inside). `image`'s own `GifEncoder` takes RGBA frames and
//! builds a palette per frame (a set of every pixel's colour, or NeuQuant),
//! which alone costs more than the whole render budget for a 100-frame
//! animation; handing the encoder indexed frames keeps it deterministic and
//! fast.

use nalgebra::Point3;
use plotters::prelude::RGBColor;
use plotters::style::text_anchor::{HPos, VPos};
use rayon::prelude::*;

use super::camera::Camera;
use super::data::RunData;
use super::draw3d::Drawing;
use super::font::{self, text, with_canvas};
use super::geom;
use super::scene3d::{BG, C_ANCHOR, add_body, add_pipe};
use super::{Pic, RenderError};

const BAND: u32 = 58;

/// The samples drawn as frames.
pub fn frame_samples(data: &RunData) -> Vec<usize> {
    let n = data.traj.len();
    let k = data.scene.render.gif_step.max(1);
    let mut v: Vec<usize> = (0..n).step_by(k).collect();
    if v.last() != Some(&(n - 1)) {
        v.push(n - 1);
    }
    v
}

/// Render one frame (RGB) of the animation.
pub fn frame(data: &RunData, idx: usize, scale: f64) -> Result<Pic, RenderError> {
    let spec = &data.scene.render;
    let (w, h) = (spec.gif_width, spec.gif_height);
    let ss = spec.gif_supersample_used();
    let row = &data.traj[idx];
    let body = geom::body_of(data, row)?;
    let mut d = Drawing::default();
    add_body(&mut d, &body, row.anchored, 1.0, true, 16);
    let b = Point3::from(row.bottom.translation.vector);
    let t = Point3::from(row.top.translation.vector);
    let mid = Point3::from((b.coords + t.coords) * 0.5);
    let view_h = (h - BAND) as f64 / scale;
    if let Some(p) = &data.scene.pipe {
        add_pipe(&mut d, p, &[mid], view_h * 0.75, 0.22, Some(0.05))?;
    }
    let mut cam = Camera::from_spec(spec);
    cam.projection = crate::config::render::Projection::Orthographic;
    cam.look_at(mid, scale, 0.0, BAND as f64, w as f64, (h - BAND) as f64);
    let r = d.render(&cam, w as usize, h as usize, ss, BG);
    let (fw, fh, mut rgb) = r.to_rgb(ss);
    // the title band stays clear of the pipe
    let band = (BAND as usize * fw * 3).min(rgb.len());
    rgb[..band].fill(255);
    with_canvas(&mut rgb, fw as u32, fh as u32, |area| {
        area.draw(&plotters::prelude::PathElement::new(
            vec![(0, BAND as i32 - 1), (fw as i32, BAND as i32 - 1)],
            plotters::style::ShapeStyle::from(RGBColor(200, 200, 205)).stroke_width(1),
        ))
        .map_err(font::de)?;
        text(
            area,
            &format!(
                "{}: climbing {}",
                data.scene.name,
                if data.scene.pipe.is_some() {
                    "in the pipe"
                } else {
                    "in free space"
                }
            ),
            8,
            6,
            15.0,
            RGBColor(20, 20, 30),
            HPos::Left,
            VPos::Top,
        )?;
        text(
            area,
            &format!(
                "sample {} / {}   t = {:.2} s",
                row.sample,
                data.traj.len() - 1,
                row.time
            ),
            8,
            25,
            13.0,
            RGBColor(50, 50, 60),
            HPos::Left,
            VPos::Top,
        )?;
        // the anchored disk's colour, as a key
        area.draw(&plotters::prelude::Rectangle::new(
            [(8, 42), (20, 53)],
            plotters::style::ShapeStyle::from(font::rgb(C_ANCHOR)).filled(),
        ))
        .map_err(font::de)?;
        text(
            area,
            &format!(
                "{} anchored; bottom at {:.3} m",
                row.anchored.name(),
                data.height(&b)
            ),
            25,
            41,
            13.0,
            RGBColor(50, 50, 60),
            HPos::Left,
            VPos::Top,
        )?;
        font::scale_bar(area, 16, h as i32 - 16, scale)
    })?;
    Ok(Pic {
        w: fw as u32,
        h: fh as u32,
        rgb,
    })
}

/// The fixed scale (px/m) of the animation: the longest body and the pipe
/// fit the frame.
pub fn animation_scale(data: &RunData, samples: &[usize]) -> f64 {
    let spec = &data.scene.render;
    let mut len: f64 = 0.0;
    for &i in samples {
        let r = &data.traj[i];
        len = len.max((r.top.translation.vector - r.bottom.translation.vector).norm());
    }
    let rad = data.scene.truth_model().max_body_radius();
    let width = data
        .scene
        .pipe
        .as_ref()
        .map_or(4.0 * rad, |p| 2.0 * p.radius)
        .max(4.0 * rad);
    let avail_h = (spec.gif_height - BAND) as f64 - 30.0;
    let avail_w = spec.gif_width as f64 - 110.0;
    (avail_h / (len + 4.0 * rad).max(1e-3)).min(avail_w / width.max(1e-3))
}

type Rgb8 = [u8; 3];

fn median_cut(hist: &[(Rgb8, u32)], n: usize) -> Vec<Rgb8> {
    let mut boxes: Vec<Vec<(Rgb8, u32)>> = vec![hist.to_vec()];
    while boxes.len() < n {
        // the box with the widest channel range (weighted by its pixels)
        let mut best: Option<(usize, usize, u64)> = None;
        for (bi, b) in boxes.iter().enumerate() {
            if b.len() < 2 {
                continue;
            }
            let count: u64 = b.iter().map(|x| x.1 as u64).sum();
            for ch in 0..3 {
                let lo = b.iter().map(|x| x.0[ch]).min().unwrap_or(0);
                let hi = b.iter().map(|x| x.0[ch]).max().unwrap_or(0);
                let score = (hi - lo) as u64 * (count as f64).sqrt() as u64 + (hi - lo) as u64;
                if best.is_none_or(|(_, _, s)| score > s) {
                    best = Some((bi, ch, score));
                }
            }
        }
        let Some((bi, ch, _)) = best else { break };
        let mut b = boxes.swap_remove(bi);
        b.sort_by_key(|x| (x.0[ch], x.0));
        let total: u64 = b.iter().map(|x| x.1 as u64).sum();
        let mut acc = 0u64;
        let mut cut = 1;
        for (i, x) in b.iter().enumerate() {
            acc += x.1 as u64;
            if acc * 2 >= total {
                cut = (i + 1).clamp(1, b.len() - 1);
                break;
            }
        }
        let rest = b.split_off(cut);
        boxes.push(b);
        boxes.push(rest);
    }
    let mut pal: Vec<Rgb8> = boxes
        .iter()
        .map(|b| {
            let t: u64 = b.iter().map(|x| x.1 as u64).sum::<u64>().max(1);
            let mut m = [0u64; 3];
            for x in b {
                for (mk, ck) in m.iter_mut().zip(x.0) {
                    *mk += ck as u64 * x.1 as u64;
                }
            }
            [(m[0] / t) as u8, (m[1] / t) as u8, (m[2] / t) as u8]
        })
        .collect();
    pal.sort();
    pal.dedup();
    pal
}

fn bin(c: &[u8]) -> usize {
    ((c[0] as usize >> 3) << 10) | ((c[1] as usize >> 3) << 5) | (c[2] as usize >> 3)
}

/// Encode RGB frames as an infinitely looping GIF.
pub fn encode(frames: &[Pic], delay_s: f64) -> Result<Vec<u8>, RenderError> {
    let Some(f0) = frames.first() else {
        return Err(RenderError::Draw("no frames".into()));
    };
    let (w, h) = (f0.w, f0.h);
    // histogram of up to 8 frames
    let mut counts = vec![0u32; 32 * 32 * 32];
    let pick = frames.len().div_ceil(8).max(1);
    for f in frames.iter().step_by(pick) {
        for px in f.rgb.chunks_exact(3) {
            counts[bin(px)] += 1;
        }
    }
    let hist: Vec<(Rgb8, u32)> = counts
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(i, c)| {
            let r = ((i >> 10) & 31) as u8;
            let g = ((i >> 5) & 31) as u8;
            let b = (i & 31) as u8;
            ([r << 3 | 4, g << 3 | 4, b << 3 | 4], *c)
        })
        .collect();
    let mut pal = median_cut(&hist, 254);
    for fixed in [[255u8, 255, 255], [0, 0, 0]] {
        if !pal.contains(&fixed) {
            pal.push(fixed);
        }
    }
    pal.truncate(256);
    let lut: Vec<u8> = (0..32 * 32 * 32)
        .into_par_iter()
        .map(|i| {
            let c = [
                ((i >> 10) & 31) << 3 | 4,
                ((i >> 5) & 31) << 3 | 4,
                (i & 31) << 3 | 4,
            ];
            let mut best = (u32::MAX, 0usize);
            for (k, p) in pal.iter().enumerate() {
                let d: u32 = (0..3).map(|j| (c[j] - p[j] as i32).pow(2) as u32).sum();
                if d < best.0 {
                    best = (d, k);
                }
            }
            best.1 as u8
        })
        .collect();
    let mut palette: Vec<u8> = pal.iter().flatten().copied().collect();
    palette.resize(768, 0);
    let delay = (delay_s * 100.0).round().clamp(2.0, 65535.0) as u16;
    let encoded: Vec<::gif::Frame<'static>> = frames
        .par_iter()
        .map(|f| {
            let idx: Vec<u8> = f.rgb.chunks_exact(3).map(|px| lut[bin(px)]).collect();
            let mut fr = ::gif::Frame {
                width: w as u16,
                height: h as u16,
                delay,
                buffer: std::borrow::Cow::Owned(idx),
                ..::gif::Frame::default()
            };
            fr.make_lzw_pre_encoded();
            fr
        })
        .collect();
    let mut out = Vec::new();
    {
        let gerr = |e: ::gif::EncodingError| RenderError::Draw(format!("GIF: {e}"));
        let mut enc = ::gif::Encoder::new(&mut out, w as u16, h as u16, &palette).map_err(gerr)?;
        enc.set_repeat(::gif::Repeat::Infinite).map_err(gerr)?;
        for f in &encoded {
            enc.write_lzw_pre_encoded_frame(f).map_err(gerr)?;
        }
        enc.into_inner().map_err(gerr)?;
    }
    Ok(out)
}

/// The whole animation, encoded.
pub fn animation(data: &RunData) -> Result<Vec<u8>, RenderError> {
    let samples = frame_samples(data);
    let scale = animation_scale(data, &samples);
    let frames: Vec<Pic> = samples
        .par_iter()
        .map(|&i| frame(data, i, scale))
        .collect::<Result<_, _>>()?;
    encode(&frames, data.scene.render.gif_delay)
}
