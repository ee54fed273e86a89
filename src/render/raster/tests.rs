//! Tests of the z-buffered rasteriser.

use super::*;

fn v(x: f32, y: f32, z: f32, c: f32) -> Vtx {
    Vtx { x, y, z, c: [c; 3] }
}

#[test]
fn nearer_triangle_wins_whatever_the_order() {
    for order in [0, 1] {
        let mut r = Raster::new(10, 10, [0.0; 3]);
        let near = [
            v(0.0, 0.0, 1.0, 1.0),
            v(10.0, 0.0, 1.0, 1.0),
            v(0.0, 10.0, 1.0, 1.0),
        ];
        let far = [
            v(0.0, 0.0, 2.0, 0.5),
            v(10.0, 0.0, 2.0, 0.5),
            v(0.0, 10.0, 2.0, 0.5),
        ];
        if order == 0 {
            r.triangle(&near, 1.0, true);
            r.triangle(&far, 1.0, true);
        } else {
            r.triangle(&far, 1.0, true);
            r.triangle(&near, 1.0, true);
        }
        assert_eq!(r.color[0], [1.0; 3]);
    }
}

#[test]
fn shared_edges_are_painted_once() {
    let mut r = Raster::new(16, 16, [0.0; 3]);
    let q = [
        v(0.0, 0.0, 1.0, 1.0),
        v(16.0, 0.0, 1.0, 1.0),
        v(16.0, 16.0, 1.0, 1.0),
        v(0.0, 16.0, 1.0, 1.0),
    ];
    r.quad(&q, 0.5, false);
    assert!(
        r.color.iter().all(|c| c[0] == 0.5),
        "a pixel blended twice or never"
    );
}
