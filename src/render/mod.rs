//! Offscreen renders of a run: PNG images, an animated GIF and
//! `report.html`, drawn from the run's output folder alone (its CSV/JSON
//! files and the copy of its inputs in `inputs/`), with no display and no
//! system fonts.
//!
//! | file (in `DIR/renders/`) | what | when |
//! |---|---|---|
//! | `shape.png` | robot shape in 3D: solid end and section disks, every arc, dashed curvature radii to the arcs' centres, tip axes | always |
//! | `orientation.png` | top-disk centre path with tip-axis arrows: the model, and each estimator of `estimates.csv` | always |
//! | `trajectory.png` | both disks' paths in 3D, cycle base points, final point (3D and top view) | always |
//! | `pipe.png` | the same inside the semi-transparent pipe, to scale | with a pipe |
//! | `height.png` | height vs sample, anchored end shaded | always |
//! | `tube.png` | swept solid tube of the body radius along the moving disk's path, coloured by anchored end | always |
//! | `estimation.png`, `rmse.png` | error vs sample per estimator with 3σ bands; RMSE bars | with `estimates.csv` |
//! | `clearance.png`, `contacts.png` | clearance per link group; contact timeline | with a pipe |
//! | `forces.png` | the wall's normal and friction force on each end (and the bodies between) and each end's slip speed vs sample, `anchor_force` and `release_force` dashed, anchored end shaded, the fall marked | with `forces.csv` (dynamic runs) |
//! | `forces3d.png` | the body along the simulated chain in the pipe at the sample of the largest total normal force, an arrow along the wall's force on every touching body from its contact point | with `forces.csv` and a pipe |
//! | `climb.gif` | the robot climbing, one frame every `gif_step` samples, anchored disk highlighted | always |
//! | `DIR/report.html` | scene, summary tables, every image embedded | always |
//!
//! For `kresling compare` folders, each model's folder gets the full set and
//! `DIR/renders/compare.png` overlays the two trajectories with their switch
//! markers, with `DIR/report.html` linking the two.
//!
//! Sizes: PNGs are `[render] width × height` px, the GIF `gif_width ×
//! gif_height` (see [`crate::config::render`]). Output is deterministic: the same run gives
//! byte-identical files.

pub mod camera;
pub mod charts;
pub mod data;
pub mod draw3d;
pub mod font;
pub mod geom;
pub mod gif;
pub mod inputs;
pub mod raster;
pub mod report;
pub mod scene3d;

use std::path::{Path, PathBuf};

use rayon::prelude::*;

pub use crate::config::render::{Projection, RenderSpec};
pub use data::RunData;
pub use inputs::write_inputs;

use crate::output::atomic::write_atomic;

/// A failure while rendering.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A file the renderer needs is not there.
    #[error("{}: missing ({what})", path.display())]
    Missing {
        /// The file.
        path: PathBuf,
        /// What it is.
        what: &'static str,
    },
    /// Reading failed.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// Writing failed.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// A CSV or JSON file is malformed.
    #[error("{}:{line}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// Line (1-based).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The scene (or its copy) is invalid.
    #[error("scene")]
    Input(#[source] crate::InputError),
    /// The wall mesh could not be loaded.
    #[error("pipe wall")]
    Pipe(#[from] crate::geometry::pipe::PipeError),
    /// Drawing or encoding failed.
    #[error("drawing: {0}")]
    Draw(String),
}

impl RenderError {
    /// True for problems with the folder's files (exit code 2), false for
    /// failures while drawing or writing.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            RenderError::Missing { .. }
                | RenderError::Csv { .. }
                | RenderError::Input(_)
                | RenderError::Read { .. }
                | RenderError::Pipe(_)
        )
    }
}

/// An RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct Pic {
    /// Width (px).
    pub w: u32,
    /// Height (px).
    pub h: u32,
    /// Pixels, RGB, row-major.
    pub rgb: Vec<u8>,
}

impl Pic {
    /// Encode as PNG.
    pub fn png(&self) -> Result<Vec<u8>, RenderError> {
        use image::ImageEncoder as _;
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new_with_quality(
            &mut out,
            image::codecs::png::CompressionType::Default,
            image::codecs::png::FilterType::Adaptive,
        )
        .write_image(&self.rgb, self.w, self.h, image::ExtendedColorType::Rgb8)
        .map_err(|e| RenderError::Draw(format!("PNG: {e}")))?;
        Ok(out)
    }
}

/// One kind of image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImageKind {
    /// 1. Robot shape.
    Shape,
    /// 2. Tip orientation.
    Orientation,
    /// 3. Climb in free space.
    Trajectory,
    /// 4. Climb in the pipe.
    Pipe,
    /// 5. Height vs sample.
    Height,
    /// 6. Swept tube.
    Tube,
    /// 7a. Estimation error.
    Estimation,
    /// 7b. RMSE bars.
    Rmse,
    /// 8a. Clearance.
    Clearance,
    /// 8b. Contact timeline.
    Contacts,
    /// 8c. Wall forces and slip vs sample (dynamic runs).
    Forces,
    /// 8d. Wall forces in 3D (dynamic runs in a pipe).
    Forces3d,
    /// 8e. What the controller knew and chose (closed-loop runs).
    Control,
    /// 9. The animation.
    Animation,
}

impl ImageKind {
    /// Every kind, in report order.
    pub const ALL: [ImageKind; 14] = [
        ImageKind::Shape,
        ImageKind::Orientation,
        ImageKind::Trajectory,
        ImageKind::Pipe,
        ImageKind::Height,
        ImageKind::Tube,
        ImageKind::Estimation,
        ImageKind::Rmse,
        ImageKind::Clearance,
        ImageKind::Contacts,
        ImageKind::Forces,
        ImageKind::Forces3d,
        ImageKind::Control,
        ImageKind::Animation,
    ];

    /// File name in `renders/`.
    pub fn file(self) -> &'static str {
        match self {
            ImageKind::Shape => "shape.png",
            ImageKind::Orientation => "orientation.png",
            ImageKind::Trajectory => "trajectory.png",
            ImageKind::Pipe => "pipe.png",
            ImageKind::Height => "height.png",
            ImageKind::Tube => "tube.png",
            ImageKind::Estimation => "estimation.png",
            ImageKind::Rmse => "rmse.png",
            ImageKind::Clearance => "clearance.png",
            ImageKind::Contacts => "contacts.png",
            ImageKind::Forces => "forces.png",
            ImageKind::Forces3d => "forces3d.png",
            ImageKind::Control => "control.png",
            ImageKind::Animation => "climb.gif",
        }
    }

    /// Caption in the report.
    pub fn caption(self) -> &'static str {
        match self {
            ImageKind::Shape => {
                "robot shape in 3D: end and section disks, arcs, curvature radii, tip axes"
            }
            ImageKind::Orientation => "tip orientation along the run (model and estimators)",
            ImageKind::Trajectory => "climb trajectory: disk paths, cycle base points, final point",
            ImageKind::Pipe => "climb inside the semi-transparent pipe, to scale",
            ImageKind::Height => "height of both end disks vs sample, anchored end shaded",
            ImageKind::Tube => {
                "swept tube of the body radius along the moving disk's path, coloured by anchored end"
            }
            ImageKind::Estimation => "pose estimation error per estimator with 3σ bands",
            ImageKind::Rmse => "estimation RMSE per estimator",
            ImageKind::Clearance => "clearance to the wall per link group",
            ImageKind::Contacts => "contact timeline, halts and mode switches",
            ImageKind::Forces => {
                "wall normal force, friction force and slip speed of each end vs sample, anchor_force dashed, anchored end shaded, the fall marked"
            }
            ImageKind::Forces3d => {
                "the body along the simulated chain in the pipe at the sample of the largest total normal force, with the wall's force on every touching body"
            }
            ImageKind::Control => {
                "closed loop, per cycle: the controller's estimate of the anchored disk against the simulation, and the bend it chose over the planned one"
            }
            ImageKind::Animation => "the climb, animated (anchored disk highlighted)",
        }
    }

    /// Whether this kind is drawn for a run.
    pub fn applies(self, data: &RunData) -> bool {
        match self {
            ImageKind::Pipe | ImageKind::Clearance | ImageKind::Contacts => {
                data.scene.pipe.is_some()
            }
            ImageKind::Estimation | ImageKind::Rmse => {
                data.estimates.as_ref().is_some_and(|e| !e.is_empty())
            }
            ImageKind::Forces => data.forces.as_ref().is_some_and(|f| !f.is_empty()),
            ImageKind::Control => data.control.as_ref().is_some_and(|c| !c.is_empty()),
            ImageKind::Forces3d => {
                data.forces.as_ref().is_some_and(|f| !f.is_empty()) && data.scene.pipe.is_some()
            }
            _ => true,
        }
    }

    /// `(width, height)` of this kind's image for a run (px).
    pub fn size(self, data: &RunData) -> (u32, u32) {
        let s = &data.scene.render;
        match self {
            ImageKind::Animation => (s.gif_width, s.gif_height),
            _ => (s.width, s.height),
        }
    }
}

/// The kinds drawn for a run.
pub fn kinds(data: &RunData) -> Vec<ImageKind> {
    ImageKind::ALL
        .into_iter()
        .filter(|k| k.applies(data))
        .collect()
}

/// Render one kind, encoded (PNG or GIF).
pub fn render_kind(kind: ImageKind, data: &RunData) -> Result<Vec<u8>, RenderError> {
    let pic = match kind {
        ImageKind::Shape => scene3d::shape(data)?,
        ImageKind::Orientation => scene3d::orientation(data)?,
        ImageKind::Trajectory => scene3d::climb_free(data)?,
        ImageKind::Pipe => scene3d::climb_pipe(data)?,
        ImageKind::Height => charts::height(data)?,
        ImageKind::Tube => scene3d::tube(data)?,
        ImageKind::Estimation => {
            charts::estimation(data, data.estimates.as_deref().unwrap_or(&[]))?
        }
        ImageKind::Rmse => charts::rmse_chart(data, data.estimates.as_deref().unwrap_or(&[]))?,
        ImageKind::Clearance => charts::clearance(data)?,
        ImageKind::Contacts => charts::contacts(data)?,
        ImageKind::Forces => charts::forces(data)?,
        ImageKind::Forces3d => scene3d::forces3d(data)?,
        ImageKind::Control => charts::control(data, data.control.as_deref().unwrap_or(&[]))?,
        ImageKind::Animation => return gif::animation(data),
    };
    pic.png()
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    write_atomic(path, bytes).map_err(|source| RenderError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Render every image of a loaded run into `data.dir`; returns the files
/// written (images, then `report.html`).
pub fn render_loaded(data: &RunData) -> Result<Vec<PathBuf>, RenderError> {
    let ks = kinds(data);
    let images: Vec<(ImageKind, Vec<u8>)> = ks
        .par_iter()
        .map(|k| render_kind(*k, data).map(|b| (*k, b)))
        .collect::<Result<_, _>>()?;
    let rd = data.dir.join("renders");
    let mut files = Vec::new();
    for (k, b) in &images {
        let p = rd.join(k.file());
        write(&p, b)?;
        files.push(p);
    }
    let items: Vec<report::Item<'_>> = images
        .iter()
        .map(|(k, b)| report::Item {
            file: k.file(),
            caption: k.caption().to_string(),
            bytes: b,
        })
        .collect();
    let html = report::run_report(data, &items);
    let rp = data.dir.join("report.html");
    write(&rp, html.as_bytes())?;
    files.push(rp);
    Ok(files)
}

/// Render a run folder written by `kresling run`.
pub fn render_run(dir: &Path) -> Result<Vec<PathBuf>, RenderError> {
    let data = RunData::load(dir)?;
    render_loaded(&data)
}

/// Render a folder written by `kresling compare`: both models' folders,
/// `renders/compare.png` and `report.html`.
pub fn render_compare(dir: &Path) -> Result<Vec<PathBuf>, RenderError> {
    let a = RunData::load(&dir.join("analytic"))?;
    let p = RunData::load(&dir.join("physics"))?;
    let (fa, fp) = rayon::join(|| render_loaded(&a), || render_loaded(&p));
    let mut files = fa?;
    files.extend(fp?);
    let cp = dir.join("comparison.json");
    let comparison: serde_json::Value = match std::fs::read_to_string(&cp) {
        Ok(t) => serde_json::from_str(&t).map_err(|e| RenderError::Csv {
            path: cp.clone(),
            line: e.line(),
            message: format!("not valid JSON: {e}"),
        })?,
        Err(_) => serde_json::Value::Null,
    };
    let spec = &a.scene.render;
    let png = charts::compare(&a, &p, spec.width, spec.height)?.png()?;
    let path = dir.join("renders").join("compare.png");
    write(&path, &png)?;
    files.push(path);
    let html = report::compare_report(
        &a.scene.name,
        &comparison,
        &[report::Item {
            file: "compare.png",
            caption: "analytic and physics trajectories overlaid, with switch markers".into(),
            bytes: &png,
        }],
    );
    let rp = dir.join("report.html");
    write(&rp, html.as_bytes())?;
    files.push(rp);
    Ok(files)
}

/// Render a `run` or `compare` output folder (a `compare` folder has
/// `analytic/` and `physics/` sub-folders).
pub fn render_dir(dir: &Path) -> Result<Vec<PathBuf>, RenderError> {
    if dir.join("analytic").join("inputs").is_dir() && dir.join("physics").join("inputs").is_dir() {
        render_compare(dir)
    } else {
        render_run(dir)
    }
}
