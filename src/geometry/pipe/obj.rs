//! Wavefront OBJ files of triangle meshes: writing a [`TriMesh`] ([`TriMesh::to_obj_string`],
//! [`TriMesh::write_obj`]) and loading a pipe's wall mesh ([`load_obj`]).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Point3;

use super::{PipeError, TriMesh};

impl TriMesh {
    /// The mesh as Wavefront OBJ text (`v x y z` lines, then 1-based `f i j k` lines).
    pub fn to_obj_string(&self) -> String {
        let mut s = String::new();
        for v in &self.vertices {
            let _ = writeln!(s, "v {:.17e} {:.17e} {:.17e}", v.x, v.y, v.z);
        }
        for t in &self.indices {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }

    /// Writes the mesh as an OBJ file (see [`Self::to_obj_string`]).
    pub fn write_obj(&self, path: impl AsRef<Path>) -> Result<(), PipeError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_obj_string()).map_err(|source| PipeError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// Loads a triangle mesh of the pipe's inner wall from a Wavefront OBJ file.
///
/// Every object/group of the file is merged into one mesh; polygons are fan-triangulated; normals
/// and texture coordinates are ignored. The winding is kept as given: for the contact model the
/// triangles' normals `(v1 − v0) × (v2 − v0)` should face the inside of the pipe (toward the
/// robot), as those of [`Pipe::wall_mesh`](super::Pipe::wall_mesh) do. Errors (never panics)
/// on a missing/unreadable file, a malformed file, an empty mesh, non-finite coordinates or
/// out-of-range indices.
pub fn load_obj(path: impl AsRef<Path>) -> Result<TriMesh, PipeError> {
    let path = path.as_ref();
    // Read ourselves first so a missing file is an I/O error naming the file.
    let text = std::fs::read(path).map_err(|source| PipeError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |reason: String| PipeError::BadMeshFile {
        path: path.to_path_buf(),
        reason,
    };
    prescan(&text).map_err(bad)?;
    let opts = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let mut reader = std::io::BufReader::new(&text[..]);
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &opts, |_| {
        // Materials are irrelevant for collision: never open .mtl files.
        Ok(Default::default())
    })
    .map_err(|e| bad(format!("OBJ parse error: {e}")))?;

    let mut mesh = TriMesh::default();
    for model in &models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0 {
            return Err(bad(format!(
                "object '{}' has {} position values, not a multiple of 3",
                model.name,
                m.positions.len()
            )));
        }
        if m.indices.len() % 3 != 0 {
            return Err(bad(format!(
                "object '{}' has {} indices after triangulation, not a multiple of 3",
                model.name,
                m.indices.len()
            )));
        }
        let base = mesh.vertices.len();
        let nv = m.positions.len() / 3;
        for (k, v) in m.positions.chunks_exact(3).enumerate() {
            let p = Point3::new(v[0], v[1], v[2]);
            if !p.iter().all(|c| c.is_finite()) {
                return Err(bad(format!(
                    "object '{}' vertex {} = {:?} is not finite",
                    model.name,
                    k + 1,
                    v
                )));
            }
            mesh.vertices.push(p);
        }
        for (k, t) in m.indices.chunks_exact(3).enumerate() {
            if let Some(&i) = t.iter().find(|&&i| i as usize >= nv) {
                return Err(bad(format!(
                    "object '{}' triangle {k} uses vertex {} but the object has {nv}",
                    model.name,
                    i + 1
                )));
            }
            let idx = |i: u32| -> Result<u32, PipeError> {
                u32::try_from(base + i as usize)
                    .map_err(|_| bad("more than u32::MAX vertices".into()))
            };
            mesh.indices.push([idx(t[0])?, idx(t[1])?, idx(t[2])?]);
        }
    }
    if mesh.indices.is_empty() {
        return Err(bad("the file contains no triangles".into()));
    }
    Ok(mesh)
}

/// Check the vertices and face indices in the file's own numbering before
/// tobj parses it: tobj renumbers the vertices of each object in the order
/// the faces use them, so its indices would name the wrong vertex (the
/// file's 5th vertex as "vertex 10"). A line scan is all this needs; the
/// parsing itself stays tobj's.
fn prescan(text: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(text);
    let mut vertices = 0usize;
    let mut faces: Vec<(usize, i64)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                vertices += 1;
                let xyz: Vec<&str> = words.take(3).collect();
                let ok = xyz.len() == 3
                    && xyz
                        .iter()
                        .all(|w| w.parse::<f64>().is_ok_and(f64::is_finite));
                if !ok {
                    return Err(format!(
                        "vertex {vertices} (line {}) = {:?}: a vertex needs three finite coordinates",
                        n + 1,
                        xyz.join(" ")
                    ));
                }
            }
            Some("f") => {
                for w in words {
                    let first = w.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| {
                        format!("line {}: face index {w:?} is not a whole number", n + 1)
                    })?;
                    // A negative index counts back from the last vertex so far.
                    let resolved = if i < 0 { vertices as i64 + 1 + i } else { i };
                    faces.push((n + 1, resolved));
                    if i == 0 {
                        return Err(format!("line {}: face index 0 (OBJ counts from 1)", n + 1));
                    }
                }
            }
            _ => {}
        }
    }
    if let Some((line, i)) = faces
        .iter()
        .find(|(_, i)| *i < 1 || *i as u64 > vertices as u64)
    {
        return Err(format!(
            "line {line}: a face uses vertex {i}, but the file has {vertices} vertices"
        ));
    }
    Ok(())
}
