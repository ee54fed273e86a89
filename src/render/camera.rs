//! The 3D view: an orthographic or perspective camera looking at the scene
//! from an azimuth and elevation, with one scale for every axis (a circle in
//! the world stays a circle on screen), fitted to the points it must show.

use nalgebra::{Point3, Vector3};

use crate::config::render::{Projection, RenderSpec};

/// A camera with its viewport (pixels, y down).
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Screen right (world).
    pub right: Vector3<f64>,
    /// Screen up (world).
    pub up: Vector3<f64>,
    /// Viewing direction, into the screen (world).
    pub fwd: Vector3<f64>,
    /// The point at the viewport centre.
    pub target: Point3<f64>,
    /// Projection.
    pub projection: Projection,
    /// Orthographic: px per m. Perspective: focal length (px).
    pub scale: f64,
    /// Perspective: eye distance from the target (m).
    pub dist: f64,
    /// Viewport centre (px).
    pub centre: (f64, f64),
    fov: f64,
}

impl Camera {
    /// A camera looking from direction (azimuth, elevation) toward the
    /// origin; call [`Camera::fit`] before use. World z is up on screen
    /// (world y when looking straight down or up).
    pub fn new(azimuth: f64, elevation: f64, projection: Projection, fov: f64) -> Self {
        let (se, ce) = elevation.sin_cos();
        let (sa, ca) = azimuth.sin_cos();
        let to_eye = Vector3::new(ce * ca, ce * sa, se);
        let fwd = -to_eye;
        let mut right = fwd.cross(&Vector3::z());
        if right.norm() < 1e-6 {
            // looking along z: keep the azimuth's "right"
            right = Vector3::new(-sa, ca, 0.0) * (-se.signum());
            if right.norm() < 1e-6 {
                right = Vector3::x();
            }
        }
        let right = right.normalize();
        let up = right.cross(&fwd).normalize();
        Self {
            right,
            up,
            fwd,
            target: Point3::origin(),
            projection,
            scale: 1.0,
            dist: 1.0,
            centre: (0.0, 0.0),
            fov,
        }
    }

    /// The scene's camera.
    pub fn from_spec(spec: &RenderSpec) -> Self {
        Self::new(spec.azimuth, spec.elevation, spec.projection, spec.fov)
    }

    /// A camera looking along `-axis` (down a pipe), with `hint` pointing up
    /// on screen where possible.
    pub fn along(axis: &Vector3<f64>, hint: &Vector3<f64>) -> Self {
        let fwd = -axis.normalize();
        let mut up = hint - fwd * hint.dot(&fwd);
        if up.norm() < 1e-6 {
            up = crate::geometry::pipe::default_normal(&fwd);
        }
        let up = up.normalize();
        let right = fwd.cross(&up).normalize();
        Self {
            right,
            up,
            fwd,
            target: Point3::origin(),
            projection: Projection::Orthographic,
            scale: 1.0,
            dist: 1.0,
            centre: (0.0, 0.0),
            fov: 0.5,
        }
    }

    /// Fit the view to `points` in a `w × h` px viewport at `(x0, y0)` with
    /// `margin` px on each side.
    pub fn fit(&mut self, points: &[Point3<f64>], x0: f64, y0: f64, w: f64, h: f64, margin: f64) {
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for p in points {
            let v = Vector3::new(
                p.coords.dot(&self.right),
                p.coords.dot(&self.up),
                p.coords.dot(&self.fwd),
            );
            lo = lo.inf(&v);
            hi = hi.sup(&v);
        }
        if !lo.x.is_finite() {
            lo = Vector3::repeat(-0.1);
            hi = Vector3::repeat(0.1);
        }
        let mid = (lo + hi) * 0.5;
        self.target = Point3::from(self.right * mid.x + self.up * mid.y + self.fwd * mid.z);
        let ex = (hi.x - lo.x).max(1e-6);
        let ey = (hi.y - lo.y).max(1e-6);
        let aw = (w - 2.0 * margin).max(10.0);
        let ah = (h - 2.0 * margin).max(10.0);
        self.centre = (x0 + w * 0.5, y0 + h * 0.5);
        match self.projection {
            Projection::Orthographic => self.scale = (aw / ex).min(ah / ey),
            Projection::Perspective => {
                // the bounding sphere fits the smaller side of the viewport
                let radius = ((hi - lo).norm() * 0.5).max(1e-6);
                let half = self.fov * 0.5;
                self.dist = radius / half.sin();
                self.scale = (aw.min(ah) * 0.5) / half.tan();
            }
        }
    }

    /// Orthographic only: set the scale (px per m) and centre the view on
    /// `target` in a viewport.
    pub fn look_at(&mut self, target: Point3<f64>, scale: f64, x0: f64, y0: f64, w: f64, h: f64) {
        self.target = target;
        self.scale = scale;
        self.centre = (x0 + w * 0.5, y0 + h * 0.5);
    }

    /// Screen position (px, y down) and depth (smaller is nearer; linear in
    /// screen space for both projections). `None` behind a perspective eye.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64, f64)> {
        let d = p - self.target;
        let (x, y, z) = (d.dot(&self.right), d.dot(&self.up), d.dot(&self.fwd));
        match self.projection {
            Projection::Orthographic => Some((
                self.centre.0 + self.scale * x,
                self.centre.1 - self.scale * y,
                z,
            )),
            Projection::Perspective => {
                let ze = z + self.dist;
                if ze < self.dist * 0.02 {
                    return None;
                }
                Some((
                    self.centre.0 + self.scale * x / ze,
                    self.centre.1 - self.scale * y / ze,
                    -1.0 / ze,
                ))
            }
        }
    }

    /// Unit vector from `p` toward the eye.
    pub fn to_eye(&self, p: &Point3<f64>) -> Vector3<f64> {
        match self.projection {
            Projection::Orthographic => -self.fwd,
            Projection::Perspective => {
                let eye = self.target - self.fwd * self.dist;
                (eye - p).try_normalize(1e-12).unwrap_or(-self.fwd)
            }
        }
    }

    /// Pixels per metre at `p` (the scale bar's length).
    pub fn px_per_m(&self, p: &Point3<f64>) -> f64 {
        match self.projection {
            Projection::Orthographic => self.scale,
            Projection::Perspective => {
                let z = (p - self.target).dot(&self.fwd) + self.dist;
                self.scale / z.max(1e-9)
            }
        }
    }
}

#[cfg(test)]
mod tests;
