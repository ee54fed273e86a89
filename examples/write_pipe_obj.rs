//! Write the wall mesh of a straight 2-inch pipe to `models/pipes/straight-2in.obj`
//! (the shipped example of a mesh pipe): `cargo run --release --example write_pipe_obj`.

use kresling::geometry::pipe::Pipe;
use nalgebra::{Point3, Vector3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let pipe = Pipe::straight(0.02625, Point3::origin(), Vector3::z(), 1.5)?;
    let mesh = pipe.wall_mesh(64, 1.5)?;
    mesh.write_obj("models/pipes/straight-2in.obj")?;
    println!(
        "{} vertices, {} triangles",
        mesh.vertices.len(),
        mesh.indices.len()
    );
    Ok(())
}
