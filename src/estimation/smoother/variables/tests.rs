//! Tests of the variables: keys print, parse and encode like GTSAM
//! symbols, layout offsets tile the block, and `local` inverts `retract`.

use super::*;

#[test]
fn keys_print_parse_and_encode_like_gtsam_symbols() {
    for k in [
        Key::Pose(b(0)),
        Key::Pose(t(12)),
        Key::Bias(g(End::Bottom, 7)),
        Key::Bias(g(End::Top, 99_999)),
        Key::Walk(WalkKey {
            section: 2,
            sample: 4,
        }),
        Key::Calib(CalibKey {
            section: 1,
            sample: 8,
        }),
    ] {
        assert_eq!(Key::parse(&k.to_string()), Some(k));
    }
    assert_eq!(Key::Pose(b(5)).to_string(), "b5");
    // gtsam.symbol('b', 5) == 7061644215716937733
    assert_eq!(Key::Pose(b(5)).symbol(), 7_061_644_215_716_937_733);
    assert_eq!(
        Key::Calib(CalibKey {
            section: 2,
            sample: 0
        })
        .to_string(),
        "e0"
    );
    assert_eq!(Key::parse("x3"), None);
    assert_eq!(Key::parse("b"), None);
    assert_eq!(Key::parse("b-1"), None);
}

#[test]
fn layout_offsets_tile_the_block() {
    for l in [
        Layout {
            bias: true,
            walk: 3,
            calib: 0,
        },
        Layout {
            bias: true,
            walk: 3,
            calib: 3,
        },
        Layout {
            bias: false,
            walk: 0,
            calib: 2,
        },
    ] {
        let mut covered = vec![0; l.dim()];
        for k in l.keys(3) {
            let o = l.offset(&k).unwrap();
            for c in &mut covered[o..o + k.dim()] {
                *c += 1;
            }
        }
        assert!(covered.iter().all(|&c| c == 1), "{l:?}");
    }
    assert_eq!(
        Layout {
            bias: true,
            walk: 3,
            calib: 3
        }
        .dim(),
        36
    );
    assert_eq!(
        Layout {
            bias: false,
            walk: 0,
            calib: 0
        }
        .offset(&Key::Bias(g(End::Top, 0))),
        None
    );
}

#[test]
fn retract_then_local_is_identity() {
    let l = Layout {
        bias: true,
        walk: 1,
        calib: 1,
    };
    let s = SampleState {
        bottom: Isometry3::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.3, -0.2, 0.1)),
        top: Isometry3::new(Vector3::new(-0.1, 0.0, 0.5), Vector3::new(-0.4, 0.2, 0.9)),
        bias_bottom: Vector3::new(0.01, 0.0, -0.02),
        bias_top: Vector3::new(0.0, 0.03, 0.0),
        walk: [
            Vector3::new(1e-4, 0.0, -2e-4),
            Vector3::new(0.0, 3e-4, 0.0),
            Vector3::zeros(),
        ],
        calib: [
            Vector3::new(0.02, -0.01, 1e-3),
            Vector3::zeros(),
            Vector3::zeros(),
        ],
    };
    assert_eq!(l.dim(), 24);
    let delta: Vec<f64> = (0..24).map(|i| 0.01 * (i as f64 - 8.0)).collect();
    let back = s.retract(l, &delta).local(l, &s);
    for (a, b) in back.iter().zip(&delta) {
        assert!((a - b).abs() < 1e-12);
    }
}
