//! A small z-buffered triangle rasteriser.
//!
//! Why not plotters for the 3D views: plotters draws 3D series as painter's
//! algorithm polygons and lines with flat colours. It has no depth buffer,
//! so surfaces that intersect or overlap in depth (a body inside a pipe, a
//! disk crossing its arc) are drawn in submission order and hidden parts
//! show through, and it cannot shade a solid (no per-vertex lighting). This
//! rasteriser keeps a per-pixel depth: opaque triangles are depth-tested and
//! write depth; transparent ones (the pipe) are drawn afterwards, sorted back
//! to front, depth-tested against the opaque scene and alpha-blended without
//! writing depth, so the pipe is see-through and never hides the body.
//!
//! Colours are interpolated across a triangle (Gouraud shading: the caller
//! lights the vertices). Coverage follows the top-left rule, so triangles
//! that share an edge never paint a pixel twice (no seams and no double
//! blending in transparent meshes). Everything is `f32` in a fixed order: the
//! same input gives the same pixels.

/// A screen-space vertex: pixel coordinates (y down), depth (smaller is
/// nearer) and colour (0–1 RGB).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vtx {
    /// x (px).
    pub x: f32,
    /// y (px, down).
    pub y: f32,
    /// Depth, smaller is nearer.
    pub z: f32,
    /// Colour.
    pub c: [f32; 3],
}

/// A colour and depth buffer.
#[derive(Debug, Clone)]
pub struct Raster {
    /// Width (px).
    pub w: usize,
    /// Height (px).
    pub h: usize,
    color: Vec<[f32; 3]>,
    depth: Vec<f32>,
}

impl Raster {
    /// A `w × h` buffer filled with `bg`, depth at infinity.
    pub fn new(w: usize, h: usize, bg: [f32; 3]) -> Self {
        Self {
            w,
            h,
            color: vec![bg; w * h],
            depth: vec![f32::INFINITY; w * h],
        }
    }

    /// Draw a triangle. `alpha < 1` blends over what is there; `write_depth`
    /// is false for transparent surfaces.
    ///
    /// Vertices are snapped to 1/16 px and the edge functions evaluated in
    /// exact integer arithmetic, stepped pixel by pixel: coverage of a
    /// shared edge is decided identically by both triangles.
    pub fn triangle(&mut self, v: &[Vtx; 3], alpha: f32, write_depth: bool) {
        const SUB: i64 = 16;
        let fx = |x: f32| (x.clamp(-1.0e7, 1.0e7) * SUB as f32).round() as i64;
        let (mut a, mut b, c) = (v[0], v[1], v[2]);
        if !(a.z.is_finite() && b.z.is_finite() && c.z.is_finite()) {
            return;
        }
        let (mut ax, mut ay, mut bx, mut by) = (fx(a.x), fx(a.y), fx(b.x), fx(b.y));
        let (cx, cy) = (fx(c.x), fx(c.y));
        let mut area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
        if area == 0 {
            return;
        }
        if area < 0 {
            std::mem::swap(&mut a, &mut b);
            std::mem::swap(&mut ax, &mut bx);
            std::mem::swap(&mut ay, &mut by);
            area = -area;
        }
        let minx = (ax.min(bx).min(cx).div_euclid(SUB)).max(0);
        let maxx = (ax.max(bx).max(cx).div_euclid(SUB)).min(self.w as i64 - 1);
        let miny = (ay.min(by).min(cy).div_euclid(SUB)).max(0);
        let maxy = (ay.max(by).max(cy).div_euclid(SUB)).min(self.h as i64 - 1);
        if minx > maxx || miny > maxy {
            return;
        }
        let inv = 1.0 / area as f32;
        // edge (p → q): w(P) = (qx − px)(Py − py) − (qy − py)(Px − px); a
        // pixel exactly on an edge belongs to it only if it is a top or left
        // edge (bias −1 otherwise, so the test is w + bias ≥ 0)
        let setup = |px: i64, py: i64, qx: i64, qy: i64| {
            let tl = (qy - py) < 0 || (qy == py && qx > px);
            let x0 = minx * SUB + SUB / 2;
            let y0 = miny * SUB + SUB / 2;
            let w = (qx - px) * (y0 - py) - (qy - py) * (x0 - px);
            (
                w,
                -(qy - py) * SUB,
                (qx - px) * SUB,
                if tl { 0 } else { -1 },
            )
        };
        let (mut r0, sx0, sy0, b0) = setup(bx, by, cx, cy);
        let (mut r1, sx1, sy1, b1) = setup(cx, cy, ax, ay);
        let (mut r2, sx2, sy2, b2) = setup(ax, ay, bx, by);
        for y in miny..=maxy {
            let row = y as usize * self.w;
            let (mut w0, mut w1, mut w2) = (r0, r1, r2);
            let mut inside = false;
            for x in minx..=maxx {
                if (w0 + b0) | (w1 + b1) | (w2 + b2) >= 0 {
                    inside = true;
                    let (l0, l1, l2) = (w0 as f32 * inv, w1 as f32 * inv, w2 as f32 * inv);
                    let z = l0 * a.z + l1 * b.z + l2 * c.z;
                    let i = row + x as usize;
                    if z < self.depth[i] {
                        let col = [
                            l0 * a.c[0] + l1 * b.c[0] + l2 * c.c[0],
                            l0 * a.c[1] + l1 * b.c[1] + l2 * c.c[1],
                            l0 * a.c[2] + l1 * b.c[2] + l2 * c.c[2],
                        ];
                        if alpha >= 1.0 {
                            self.color[i] = col;
                        } else {
                            let d = &mut self.color[i];
                            for k in 0..3 {
                                d[k] += alpha * (col[k] - d[k]);
                            }
                        }
                        if write_depth {
                            self.depth[i] = z;
                        }
                    }
                } else if inside {
                    // convex: once out of the span, the rest of the row is out
                    break;
                }
                w0 += sx0;
                w1 += sx1;
                w2 += sx2;
            }
            r0 += sy0;
            r1 += sy1;
            r2 += sy2;
        }
    }

    /// A screen-space quad (two triangles) `a b c d` in order.
    pub fn quad(&mut self, q: &[Vtx; 4], alpha: f32, write_depth: bool) {
        self.triangle(&[q[0], q[1], q[2]], alpha, write_depth);
        self.triangle(&[q[0], q[2], q[3]], alpha, write_depth);
    }

    /// A thick line from `a` to `b` (`width` px), depth interpolated, with a
    /// round join disc at `b` when `join` is set.
    pub fn line(&mut self, a: Vtx, b: Vtx, width: f32, join: bool) {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let len = (dx * dx + dy * dy).sqrt();
        if len > 1e-6 {
            let (nx, ny) = (-dy / len * width * 0.5, dx / len * width * 0.5);
            let v = |p: Vtx, s: f32| Vtx {
                x: p.x + s * nx,
                y: p.y + s * ny,
                ..p
            };
            self.quad(&[v(a, 1.0), v(b, 1.0), v(b, -1.0), v(a, -1.0)], 1.0, true);
        }
        if join && width > 2.0 {
            self.disc(b, width * 0.5, 1.0);
        }
    }

    /// A filled screen-space disc of radius `r` px at constant depth.
    pub fn disc(&mut self, c: Vtx, r: f32, alpha: f32) {
        let n = ((r * 1.2) as usize).clamp(8, 48);
        let mut prev = Vtx { x: c.x + r, ..c };
        for i in 1..=n {
            let t = std::f32::consts::TAU * i as f32 / n as f32;
            let p = Vtx {
                x: c.x + r * t.cos(),
                y: c.y + r * t.sin(),
                ..c
            };
            self.triangle(&[c, prev, p], alpha, alpha >= 1.0);
            prev = p;
        }
    }

    /// Box-filter down by `ss` and convert to 8-bit RGB.
    pub fn to_rgb(&self, ss: usize) -> (usize, usize, Vec<u8>) {
        let ss = ss.max(1);
        let (w, h) = (self.w / ss, self.h / ss);
        let mut out = vec![0u8; w * h * 3];
        if ss == 1 {
            for (o, c) in out.chunks_exact_mut(3).zip(&self.color) {
                for k in 0..3 {
                    o[k] = (c[k].clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                }
            }
            return (w, h, out);
        }
        let norm = 1.0 / (ss * ss) as f32;
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0.0f32; 3];
                for sy in 0..ss {
                    let row = (y * ss + sy) * self.w + x * ss;
                    for c in &self.color[row..row + ss] {
                        acc[0] += c[0];
                        acc[1] += c[1];
                        acc[2] += c[2];
                    }
                }
                let o = (y * w + x) * 3;
                for k in 0..3 {
                    out[o + k] = ((acc[k] * norm).clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                }
            }
        }
        (w, h, out)
    }
}

#[cfg(test)]
mod tests;
