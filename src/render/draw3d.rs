//! A 3D drawing: lit triangles (opaque or transparent), lines, arrows,
//! markers and labels in world coordinates, rendered through a [`Camera`]
//! by the z-buffered [`Raster`].

use nalgebra::{Point3, Vector3};

use super::camera::Camera;
use super::raster::{Raster, Vtx};

/// An RGB colour, 0–1.
pub type Rgb = [f32; 3];

/// A triangle with per-vertex normals.
#[derive(Debug, Clone, Copy)]
pub struct Tri {
    /// Corners.
    pub p: [Point3<f64>; 3],
    /// Unit normals at the corners.
    pub n: [Vector3<f64>; 3],
    /// Colour.
    pub color: Rgb,
    /// Opacity (1 = opaque).
    pub alpha: f32,
    /// Specular strength.
    pub shine: f32,
}

/// A line segment.
#[derive(Debug, Clone, Copy)]
pub struct Line {
    /// Start.
    pub a: Point3<f64>,
    /// End.
    pub b: Point3<f64>,
    /// Colour.
    pub color: Rgb,
    /// Width (px).
    pub width: f32,
    /// Dash length (px); `None` for solid.
    pub dash: Option<f32>,
    /// Arrowhead at `b`.
    pub arrow: bool,
}

/// A round marker of constant screen size.
#[derive(Debug, Clone, Copy)]
pub struct Mark {
    /// Where.
    pub p: Point3<f64>,
    /// Fill.
    pub color: Rgb,
    /// Radius (px).
    pub r: f32,
    /// Drawn over everything (not hidden by surfaces).
    pub on_top: bool,
}

/// A text label at a world point (drawn after rasterising).
#[derive(Debug, Clone)]
pub struct Label {
    /// Where.
    pub p: Point3<f64>,
    /// Text.
    pub text: String,
    /// Colour.
    pub color: Rgb,
    /// Offset (px).
    pub offset: (f64, f64),
}

/// Everything of one 3D view.
#[derive(Debug, Clone, Default)]
pub struct Drawing {
    /// Triangles.
    pub tris: Vec<Tri>,
    /// Lines.
    pub lines: Vec<Line>,
    /// Markers.
    pub marks: Vec<Mark>,
    /// Labels.
    pub labels: Vec<Label>,
}

/// Unit vectors perpendicular to `t` and each other.
pub fn perp(t: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let n = crate::geometry::pipe::default_normal(t);
    let b = t.cross(&n).normalize();
    (n, b)
}

impl Drawing {
    /// A quad `q0 q1 q2 q3` (corner, unit normal) as the triangles
    /// `q0 q1 q2` and `q0 q2 q3`.
    pub fn quad(
        &mut self,
        q: [(Point3<f64>, Vector3<f64>); 4],
        color: Rgb,
        alpha: f32,
        shine: f32,
    ) {
        for (b, c) in [(1, 2), (2, 3)] {
            self.tris.push(Tri {
                p: [q[0].0, q[b].0, q[c].0],
                n: [q[0].1, q[b].1, q[c].1],
                color,
                alpha,
                shine,
            });
        }
    }

    /// Every point (for fitting a camera).
    pub fn points(&self) -> Vec<Point3<f64>> {
        let mut v = Vec::with_capacity(self.tris.len() * 3 + self.lines.len() * 2);
        for t in &self.tris {
            v.extend_from_slice(&t.p);
        }
        for l in &self.lines {
            v.push(l.a);
            v.push(l.b);
        }
        v.extend(self.marks.iter().map(|m| m.p));
        v
    }

    /// A tube along a polyline with a radius per point and a colour per
    /// segment, parallel-transported rings of `sides` vertices, optional end
    /// caps.
    #[allow(clippy::too_many_arguments)]
    pub fn tube(
        &mut self,
        pts: &[Point3<f64>],
        radii: &[f64],
        colors: &[Rgb],
        alpha: f32,
        sides: usize,
        caps: bool,
    ) {
        if pts.len() < 2 || radii.len() < pts.len() || colors.len() + 1 < pts.len() {
            return;
        }
        let n = pts.len();
        let tangent = |i: usize| -> Vector3<f64> {
            let a = pts[i.saturating_sub(1)];
            let b = pts[(i + 1).min(n - 1)];
            (b - a).try_normalize(1e-12).unwrap_or_else(Vector3::z)
        };
        let mut t0 = tangent(0);
        let (mut u, _) = perp(&t0);
        let mut rings: Vec<Vec<(Point3<f64>, Vector3<f64>)>> = Vec::with_capacity(n);
        for i in 0..n {
            let t = tangent(i);
            // parallel transport of u from t0 to t
            let axis = t0.cross(&t);
            let s = axis.norm();
            if s > 1e-12 {
                let ang = s.atan2(t0.dot(&t));
                let rot =
                    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), ang);
                u = rot * u;
            }
            u = (u - t * u.dot(&t))
                .try_normalize(1e-12)
                .unwrap_or_else(|| perp(&t).0);
            let v = t.cross(&u);
            t0 = t;
            let ring = (0..sides)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / sides as f64;
                    let d = u * a.cos() + v * a.sin();
                    (pts[i] + d * radii[i], d)
                })
                .collect();
            rings.push(ring);
        }
        for i in 0..n - 1 {
            let c = colors[i];
            for k in 0..sides {
                let k1 = (k + 1) % sides;
                let q = [rings[i][k], rings[i][k1], rings[i + 1][k1], rings[i + 1][k]];
                self.quad(q, c, alpha, 0.35);
            }
        }
        if caps {
            for (i, sgn) in [(0usize, -1.0), (n - 1, 1.0)] {
                let nn = tangent(i) * sgn;
                let c = colors[i.min(colors.len() - 1)];
                for k in 0..sides {
                    let k1 = (k + 1) % sides;
                    self.tris.push(Tri {
                        p: [pts[i], rings[i][k].0, rings[i][k1].0],
                        n: [nn; 3],
                        color: c,
                        alpha,
                        shine: 0.2,
                    });
                }
            }
        }
    }

    /// A solid disk (a short cylinder) of `radius` and `thickness` centred
    /// at `c` with axis `normal`: the "end and section disks".
    pub fn disk(
        &mut self,
        c: &Point3<f64>,
        normal: &Vector3<f64>,
        radius: f64,
        thickness: f64,
        color: Rgb,
        sides: usize,
    ) {
        let nz = normal.try_normalize(1e-12).unwrap_or_else(Vector3::z);
        let (u, v) = perp(&nz);
        let h = nz * (thickness * 0.5);
        let ring: Vec<Vector3<f64>> = (0..sides)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / sides as f64;
                u * a.cos() + v * a.sin()
            })
            .collect();
        for s in [-1.0, 1.0] {
            let cc = c + h * s;
            for k in 0..sides {
                let k1 = (k + 1) % sides;
                self.tris.push(Tri {
                    p: [cc, cc + ring[k] * radius, cc + ring[k1] * radius],
                    n: [nz * s; 3],
                    color,
                    alpha: 1.0,
                    shine: 0.3,
                });
            }
        }
        let rim = [color[0] * 0.8, color[1] * 0.8, color[2] * 0.8];
        for k in 0..sides {
            let k1 = (k + 1) % sides;
            let (a, b) = (c + ring[k] * radius, c + ring[k1] * radius);
            let q = [
                (a - h, ring[k]),
                (b - h, ring[k1]),
                (b + h, ring[k1]),
                (a + h, ring[k]),
            ];
            self.quad(q, rim, 1.0, 0.3);
        }
    }

    /// A polyline.
    pub fn polyline(&mut self, pts: &[Point3<f64>], color: Rgb, width: f32, dash: Option<f32>) {
        for w in pts.windows(2) {
            self.lines.push(Line {
                a: w[0],
                b: w[1],
                color,
                width,
                dash,
                arrow: false,
            });
        }
    }

    /// An arrow from `a` to `b`.
    pub fn arrow(&mut self, a: Point3<f64>, b: Point3<f64>, color: Rgb, width: f32) {
        self.lines.push(Line {
            a,
            b,
            color,
            width,
            dash: None,
            arrow: true,
        });
    }

    /// A marker.
    pub fn mark(&mut self, p: Point3<f64>, color: Rgb, r: f32) {
        self.marks.push(Mark {
            p,
            color,
            r,
            on_top: false,
        });
    }

    /// A marker drawn over everything.
    pub fn mark_on_top(&mut self, p: Point3<f64>, color: Rgb, r: f32) {
        self.marks.push(Mark {
            p,
            color,
            r,
            on_top: true,
        });
    }

    /// A label.
    pub fn label(
        &mut self,
        p: Point3<f64>,
        text: impl Into<String>,
        color: Rgb,
        offset: (f64, f64),
    ) {
        self.labels.push(Label {
            p,
            text: text.into(),
            color,
            offset,
        });
    }

    /// Render into a raster of `w × h` final px at `ss`× supersampling
    /// (the camera is in final px), over `bg`.
    pub fn render(&self, cam: &Camera, w: usize, h: usize, ss: usize, bg: Rgb) -> Raster {
        let mut r = Raster::new(w * ss, h * ss, bg);
        self.render_into(&mut r, cam, ss);
        r
    }

    /// Render into an existing raster (several viewports in one image).
    pub fn render_into(&self, r: &mut Raster, cam: &Camera, ss: usize) {
        let view = View { cam, ss };
        // 1. opaque triangles
        let mut transparent = Vec::new();
        for t in &self.tris {
            if t.alpha < 1.0 {
                transparent.push(t);
                continue;
            }
            if let Some(v) = view.lit(t) {
                r.triangle(&v, 1.0, true);
            }
        }
        // 2. lines and markers, pulled a little toward the eye so that lines
        // lying on a surface are not lost in it
        for l in &self.lines {
            view.line(r, l);
        }
        for m in self.marks.iter().filter(|m| !m.on_top) {
            view.mark(r, m);
        }
        // 3. transparent triangles back to front, blended, no depth write
        let mut tv: Vec<([Vtx; 3], f32, f32)> = transparent
            .iter()
            .filter_map(|t| {
                view.lit(t).map(|v| {
                    let depth = (v[0].z + v[1].z + v[2].z) / 3.0;
                    (v, t.alpha, depth)
                })
            })
            .collect();
        tv.sort_by(|a, b| b.2.total_cmp(&a.2));
        for (v, a, _) in &tv {
            r.triangle(v, *a, false);
        }
        for m in self.marks.iter().filter(|m| m.on_top) {
            view.mark(r, m);
        }
    }

    /// Screen positions (final px) of the labels that are in front of the eye.
    pub fn placed_labels(&self, cam: &Camera) -> Vec<(f64, f64, &Label)> {
        self.labels
            .iter()
            .filter_map(|l| {
                cam.project(&l.p)
                    .map(|(x, y, _)| (x + l.offset.0, y + l.offset.1, l))
            })
            .collect()
    }
}

/// One camera's view into a raster at `ss`× supersampling: projection to
/// raster px, lighting, and the pull of lines and markers toward the eye.
struct View<'c> {
    cam: &'c Camera,
    ss: usize,
}

impl View<'_> {
    /// Pull toward the eye (final px) of lines and markers.
    const BIAS_PX: f64 = 1.5;

    /// Raster position and depth of a world point.
    fn proj(&self, p: &Point3<f64>) -> Option<(f64, f64, f64)> {
        let s = self.ss as f64;
        self.cam.project(p).map(|(x, y, z)| (x * s, y * s, z))
    }

    /// The colour of a surface point: ambient, a diffuse key light above
    /// left of the eye, a head light and a specular highlight.
    fn light(&self, p: &Point3<f64>, n: &Vector3<f64>, base: Rgb, shine: f32) -> Rgb {
        let cam = self.cam;
        let v = cam.to_eye(p);
        let n = if n.dot(&v) < 0.0 { -n } else { *n };
        let l = (v * 0.6 + cam.up * 0.5 - cam.right * 0.65).normalize();
        let diff = n.dot(&l).max(0.0) as f32;
        let head = n.dot(&v).max(0.0) as f32;
        let hv = (l + v).normalize();
        let spec = (n.dot(&hv).max(0.0) as f32).powi(32) * shine;
        let k = 0.20 + 0.72 * diff + 0.16 * head;
        [base[0] * k + spec, base[1] * k + spec, base[2] * k + spec]
    }

    /// A raster vertex of colour `c`, `None` behind the eye.
    fn vtx(&self, p: &Point3<f64>, c: Rgb) -> Option<Vtx> {
        self.proj(p).map(|(x, y, z)| Vtx {
            x: x as f32,
            y: y as f32,
            z: z as f32,
            c,
        })
    }

    /// A triangle's lit raster corners, `None` when one is behind the eye.
    fn lit(&self, t: &Tri) -> Option<[Vtx; 3]> {
        let v: Option<Vec<Vtx>> = (0..3)
            .map(|i| self.vtx(&t.p[i], self.light(&t.p[i], &t.n[i], t.color, t.shine)))
            .collect();
        v.map(|v| [v[0], v[1], v[2]])
    }

    /// `p` moved [`Self::BIAS_PX`] toward the eye.
    fn pull(&self, p: &Point3<f64>) -> Point3<f64> {
        let cam = self.cam;
        p + cam.to_eye(p) * (Self::BIAS_PX / cam.px_per_m(p).max(1e-9))
    }

    /// A line, solid or dashed, with its arrowhead.
    fn line(&self, r: &mut Raster, l: &Line) {
        let ss = self.ss;
        let (Some(a), Some(b)) = (
            self.vtx(&self.pull(&l.a), l.color),
            self.vtx(&self.pull(&l.b), l.color),
        ) else {
            return;
        };
        let wpx = l.width * ss as f32;
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let len = (dx * dx + dy * dy).sqrt();
        let mut end = b;
        if l.arrow && len > 1e-3 {
            end = arrowhead(r, b, (dx / len, dy / len), len, wpx);
        }
        match l.dash {
            None => r.line(a, end, wpx, !l.arrow),
            Some(d) => {
                let d = d * ss as f32;
                let n = ((len / d).ceil() as usize).max(1);
                for i in (0..n).step_by(2) {
                    let f0 = i as f32 / n as f32;
                    let f1 = ((i + 1) as f32 / n as f32).min(1.0);
                    let at = |f: f32| Vtx {
                        x: a.x + f * dx,
                        y: a.y + f * dy,
                        z: a.z + f * (b.z - a.z),
                        c: a.c,
                    };
                    r.line(at(f0), at(f1), wpx, false);
                }
            }
        }
    }

    /// A marker: a dark disc with the coloured one on it (over everything
    /// when `on_top`).
    fn mark(&self, r: &mut Raster, m: &Mark) {
        let ss = self.ss;
        if let Some(mut c) = self.vtx(&self.pull(&self.pull(&m.p)), [0.05, 0.05, 0.05]) {
            if m.on_top {
                c.z = -1e30;
            }
            let rr = m.r * ss as f32;
            r.disc(c, rr + 1.2 * ss as f32, 1.0);
            r.disc(
                Vtx {
                    z: if m.on_top { -2e30 } else { c.z - 1e-5 },
                    c: m.color,
                    ..c
                },
                rr,
                1.0,
            );
        }
    }
}

/// The arrowhead at `b` of a line of direction `(ux, uy)`, `len` px long
/// and `wpx` px wide; returns where the shaft ends (the head's base).
fn arrowhead(r: &mut Raster, b: Vtx, (ux, uy): (f32, f32), len: f32, wpx: f32) -> Vtx {
    let hl = (wpx * 4.0).min(len * 0.6);
    let hw = wpx * 2.2;
    let base = Vtx {
        x: b.x - ux * hl,
        y: b.y - uy * hl,
        ..b
    };
    let tip = Vtx { z: b.z, ..b };
    let left = Vtx {
        x: base.x - uy * hw,
        y: base.y + ux * hw,
        ..base
    };
    let right = Vtx {
        x: base.x + uy * hw,
        y: base.y - ux * hw,
        ..base
    };
    r.triangle(&[tip, left, right], 1.0, true);
    base
}
