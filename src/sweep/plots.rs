//! Plots of a sweep, drawn from its `sweep.csv` into `DIR/plots/`:
//!
//! * `hist-<metric>.png`: histograms of the final heights, `climbed` and
//!   every RMSE metric (`*rmse*`);
//! * `<metric>-vs-<field>.png`: every numeric metric against every varied
//!   field, each run a dot, with the median and the 5–95 % range per value.
//!
//! PNG through plotters' bitmap backend, with the render module's
//! embedded font ([`crate::render::font`]) and PNG encoder
//! ([`crate::render::Pic`]): no system fonts.

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::SweepError;
use super::plan::Plan;
use super::stats::{Loaded, percentile};
use crate::render::Pic;
use crate::render::font::{self, FAMILY};

const SIZE: (u32, u32) = (900, 560);

fn font(path: &Path) -> Result<(), SweepError> {
    font::ensure().map_err(|e| SweepError::Plot {
        path: path.to_path_buf(),
        why: e.to_string(),
    })
}

/// The unit of a metric or field, guessed from its name (SI).
pub fn unit(name: &str) -> &'static str {
    let last = name.rsplit('.').next().unwrap_or(name);
    if last.ends_with("_deg") {
        "deg"
    } else if last.ends_with("_s") {
        "s"
    } else if [
        "height",
        "climbed",
        "penetration",
        "clearance",
        "rmse_position",
        "radius",
        "offset",
        "length",
        "noise",
    ]
    .iter()
    .any(|w| last.contains(w))
        && !last.contains("scale")
    {
        "m"
    } else {
        ""
    }
}

fn label(name: &str) -> String {
    match unit(name) {
        "" => name.to_string(),
        u => format!("{name} [{u}]"),
    }
}

/// A file-name-safe form of a metric or field name.
pub fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn padded(lo: f64, hi: f64) -> Range<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return 0.0..1.0;
    }
    if hi - lo <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) * 16.0 {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
        return lo - d..hi + d;
    }
    let d = (hi - lo) * 0.05;
    lo - d..hi + d
}

fn draw_err<E: std::error::Error + Send + Sync>(
    path: &Path,
    e: DrawingAreaErrorKind<E>,
) -> SweepError {
    SweepError::Plot {
        path: path.to_path_buf(),
        why: e.to_string(),
    }
}

fn save_png(path: &Path, rgb: Vec<u8>) -> Result<(), SweepError> {
    let pic = Pic {
        w: SIZE.0,
        h: SIZE.1,
        rgb,
    };
    let bytes = pic.png().map_err(|e| SweepError::Plot {
        path: path.to_path_buf(),
        why: e.to_string(),
    })?;
    crate::output::atomic::write_atomic(path, &bytes).map_err(|e| SweepError::io(path, e))
}

fn number_label(x: &f64) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e4).contains(&a) {
        format!("{x:.2e}")
    } else {
        let s = format!("{x:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" { "0".into() } else { s.to_string() }
    }
}

/// A histogram of the finite values.
pub fn histogram(path: &Path, title: &str, name: &str, values: &[f64]) -> Result<(), SweepError> {
    font(path)?;
    let x: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let range = padded(lo, hi);
    let bins = ((x.len() as f64).sqrt().ceil() as usize).clamp(5, 40);
    let (b0, b1) = if hi > lo {
        (lo, hi)
    } else {
        (range.start, range.end)
    };
    let width = (b1 - b0) / bins as f64;
    let mut counts = vec![0u32; bins];
    for v in &x {
        let i = (((v - b0) / width) as usize).min(bins - 1);
        counts[i] += 1;
    }
    let peak = counts.iter().copied().max().unwrap_or(0).max(1);
    let top = peak + (peak / 10).max(1);
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 22))
            .margin(18)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(range, 0u32..top)
            .map_err(|e| draw_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(label(name))
            .y_desc("runs")
            .x_label_formatter(&number_label)
            .light_line_style(RGBColor(238, 238, 238))
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .draw()
            .map_err(|e| draw_err(path, e))?;
        chart
            .draw_series(counts.iter().enumerate().map(|(i, c)| {
                let x0 = b0 + width * i as f64;
                Rectangle::new(
                    [(x0, 0), (x0 + width, *c)],
                    RGBColor(52, 101, 164).mix(0.75).filled(),
                )
            }))
            .map_err(|e| draw_err(path, e))?;
        root.present().map_err(|e| draw_err(path, e))?;
    }
    save_png(path, rgb)
}

/// Each run a dot (x, y), with the median and 5–95 % range per x value.
pub fn scatter(
    path: &Path,
    title: &str,
    xname: &str,
    yname: &str,
    xs: &[f64],
    ys: &[f64],
) -> Result<(), SweepError> {
    font(path)?;
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(ys)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .collect();
    let fold = |f: fn(f64, f64) -> f64, init: f64, k: usize| {
        pts.iter()
            .map(|p| if k == 0 { p.0 } else { p.1 })
            .fold(init, f)
    };
    let xr = padded(
        fold(f64::min, f64::INFINITY, 0),
        fold(f64::max, f64::NEG_INFINITY, 0),
    );
    let yr = padded(
        fold(f64::min, f64::INFINITY, 1),
        fold(f64::max, f64::NEG_INFINITY, 1),
    );
    // per distinct x: median and 5–95 %
    let mut sorted = pts.clone();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut bands: Vec<(f64, f64, f64, f64)> = Vec::new();
    for group in sorted.chunk_by(|a, b| a.0 == b.0) {
        let y: Vec<f64> = group.iter().map(|p| p.1).collect();
        bands.push((
            group[0].0,
            percentile(&y, 0.05),
            percentile(&y, 0.5),
            percentile(&y, 0.95),
        ));
    }
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 22))
            .margin(18)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(xr, yr)
            .map_err(|e| draw_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(label(xname))
            .y_desc(label(yname))
            .x_label_formatter(&number_label)
            .y_label_formatter(&number_label)
            .light_line_style(RGBColor(238, 238, 238))
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .draw()
            .map_err(|e| draw_err(path, e))?;
        let dot = RGBColor(52, 101, 164).mix(0.35).filled();
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 3, dot)))
            .map_err(|e| draw_err(path, e))?;
        let red = RGBColor(204, 0, 0);
        chart
            .draw_series(
                bands
                    .iter()
                    .map(|b| PathElement::new(vec![(b.0, b.1), (b.0, b.3)], red.stroke_width(2))),
            )
            .map_err(|e| draw_err(path, e))?;
        if bands.len() > 1 {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    bands.iter().map(|b| (b.0, b.2)).collect::<Vec<_>>(),
                    red.stroke_width(2),
                )))
                .map_err(|e| draw_err(path, e))?;
        }
        chart
            .draw_series(
                bands
                    .iter()
                    .map(|b| Circle::new((b.0, b.2), 5, red.filled())),
            )
            .map_err(|e| draw_err(path, e))?;
        root.present().map_err(|e| draw_err(path, e))?;
    }
    save_png(path, rgb)
}

/// Whether the finite values take more than one value.
fn varies(values: &[f64]) -> bool {
    let mut it = values.iter().filter(|v| v.is_finite());
    it.next().is_some_and(|first| it.any(|v| v != first))
}

/// Whether a metric gets a histogram.
fn histogrammed(name: &str) -> bool {
    matches!(name, "final_bottom_height" | "final_top_height" | "climbed") || name.contains("rmse")
}

/// Draw every plot of a sweep into `dir/plots/` (old PNGs there are
/// removed first). Returns the files written.
pub fn draw(dir: &Path, plan: &Plan, data: &Loaded) -> Result<Vec<PathBuf>, SweepError> {
    let pdir = dir.join("plots");
    if pdir.is_dir() {
        for e in std::fs::read_dir(&pdir).map_err(|e| SweepError::io(&pdir, e))? {
            let p = e.map_err(|e| SweepError::io(&pdir, e))?.path();
            if p.extension().is_some_and(|x| x == "png") {
                std::fs::remove_file(&p).map_err(|e| SweepError::io(&p, e))?;
            }
        }
    }
    let mut out = Vec::new();
    let n_ok = data.ok.iter().filter(|o| **o).count();
    for c in data.metrics.iter().filter(|c| !c.boolean) {
        // Plot what varies: a metric with one value over every run (the
        // gait's `cycles`, `samples`, …) says nothing against the varied field.
        if !varies(&c.values) {
            continue;
        }
        if histogrammed(&c.name) {
            let p = pdir.join(format!("hist-{}.png", file_stem(&c.name)));
            let title = format!("{}: {} ({} runs)", plan.scene, c.name, n_ok);
            histogram(&p, &title, &c.name, &c.values)?;
            out.push(p);
        }
        for (k, v) in plan.vary.iter().enumerate() {
            if v.values.len() < 2 {
                continue;
            }
            let p = pdir.join(format!(
                "{}-vs-{}.png",
                file_stem(&c.name),
                file_stem(&v.field)
            ));
            let title = format!("{}: {} vs {}", plan.scene, c.name, v.field);
            scatter(&p, &title, &v.field, &c.name, &data.vary[k], &c.values)?;
            out.push(p);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_metrics_get_no_plots() {
        assert!(!varies(&[3.0, 3.0, f64::NAN, 3.0]));
        assert!(!varies(&[f64::NAN]));
        assert!(varies(&[3.0, f64::NAN, 4.0]));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sweep.csv");
        std::fs::write(
            &p,
            "run,seed,pipe.radius,climbed,cycles,status,error\n\
             0,1,0.02,0.1,12,ok,\n\
             1,1,0.03,0.2,12,ok,\n",
        )
        .unwrap();
        let plan = super::super::stats::radius_plan(1);
        let data = super::super::stats::load(&p, &plan).unwrap();
        let files = draw(dir.path(), &plan, &data).unwrap();
        let names: Vec<String> = files
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert!(
            names.iter().any(|n| n.starts_with("climbed-vs-")),
            "{names:?}"
        );
        assert!(!names.iter().any(|n| n.contains("cycles")), "{names:?}");
    }
}
