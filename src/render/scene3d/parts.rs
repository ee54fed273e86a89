//! The pieces several 3D views draw: the body at a sample and the pipe
//! wall (generated from its centreline, or the triangles of a mesh file).

use nalgebra::{Point3, Vector3};

use super::{C_ANCHOR, C_BODY, C_DISK, C_PIPE, bounds};
use crate::config::scene::ScenePipe;
use crate::geometry::pipe::{self, Pipe, TriMesh};
use crate::locomotion::gait::End;
use crate::render::RenderError;
use crate::render::draw3d::{Drawing, Rgb, Tri};
use crate::render::geom::BodyShape;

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

/// Facets around the generated pipe wall.
const FACETS: usize = 56;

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
    if let Some(g) = &p.geometry {
        add_generated_wall(d, g, around, margin, alpha, marks);
    } else if let Some(f) = &p.mesh_file {
        let mesh = pipe::load_obj(f)?;
        add_mesh_wall(d, &mesh, around, margin + p.radius * 1.5, alpha);
    }
    Ok(())
}

/// A ring of the wall at arc length `s`: (point, outward unit normal) per
/// facet corner.
fn ring(g: &Pipe, s: f64) -> Vec<(Point3<f64>, Vector3<f64>)> {
    let (c, f) = g.centreline.frame_at(s);
    (0..FACETS)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / FACETS as f64;
            let dir = f.normal * a.cos() + f.binormal * a.sin();
            (c + dir * g.radius, dir)
        })
        .collect()
}

/// A ring's points, closed (the first again at the end).
fn closed(v: &[(Point3<f64>, Vector3<f64>)]) -> Vec<Point3<f64>> {
    let mut pts: Vec<Point3<f64>> = v.iter().map(|x| x.0).collect();
    pts.push(v[0].0);
    pts
}

/// The generated wall over the axial range of `around` plus `margin`: quads
/// between rings (none when `alpha` is 0), the two end rings, and ring
/// marks every `marks` m.
fn add_generated_wall(
    d: &mut Drawing,
    g: &Pipe,
    around: &[Point3<f64>],
    margin: f64,
    alpha: f32,
    marks: Option<f64>,
) {
    let (s0, s1) = axial_range(g, around, margin);
    let ds = (g.radius * 0.8).min((s1 - s0) / 2.0).max(1e-4);
    let n = ((s1 - s0) / ds).ceil() as usize;
    let mut prev = ring(g, s0);
    let end_c = [0.30, 0.34, 0.42];
    d.polyline(&closed(&prev), end_c, 1.6, None);
    for i in 1..=n {
        let s = s0 + (s1 - s0) * i as f64 / n as f64;
        let cur = ring(g, s);
        for k in (0..FACETS).filter(|_| alpha > 0.0) {
            let k1 = (k + 1) % FACETS;
            d.quad([prev[k], prev[k1], cur[k1], cur[k]], C_PIPE, alpha, 0.25);
        }
        prev = cur;
    }
    d.polyline(&closed(&prev), end_c, 1.6, None);
    if let Some(m) = marks.filter(|m| *m > 0.0) {
        let mut s = (s0 / m).ceil() * m;
        let mut count = 0;
        while s < s1 - 1e-9 && count < 400 {
            let v = ring(g, s);
            d.polyline(&closed(&v), [0.55, 0.58, 0.64], 1.0, None);
            s += m;
            count += 1;
        }
    }
}

/// The arc-length range of `around` on the centreline plus `margin`,
/// clamped to the pipe (the whole pipe when `around` is empty).
fn axial_range(g: &Pipe, around: &[Point3<f64>], margin: f64) -> (f64, f64) {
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
    (s0, s1)
}

/// The mesh's triangles whose centroid lies in the bounding box of
/// `around` grown by `pad` m.
fn add_mesh_wall(d: &mut Drawing, mesh: &TriMesh, around: &[Point3<f64>], pad: f64, alpha: f32) {
    let (lo, hi) = bounds(around);
    let pad = Vector3::repeat(pad);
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
