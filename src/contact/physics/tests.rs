//! Tests of the contact model: known distances against the faceted geometry, contact state
//! without lag or stale manifolds, shape changes, errors, and the centreline filter
//! ([`kernels`]: the manifold kernels, the dispatcher and the plane scan).

use super::*;
use crate::geometry::pipe::Pipe;
use nalgebra::Point3;
use rapier3d_f64::math::Rotation;
use std::f64::consts::PI;

mod kernels;

const R: f64 = 0.04;
const N: usize = 64;

fn wall() -> TriMesh {
    Pipe::straight(R, Point3::origin(), Vector3::z(), 1.0)
        .unwrap()
        .wall_mesh(N, 0.1)
        .unwrap()
}

/// Exact clearance of a capsule to the N-facet prism (faces at distance R from the axis),
/// for a segment inside it: `min_k (R − max(a·u_k, b·u_k)) − r`, with `u_k` the facet normals
/// at angles `2π(k + ½)/N` (vertices at `2πk/N`).
fn exact_clearance(c: &Capsule) -> f64 {
    let mut best = f64::INFINITY;
    for k in 0..N {
        let th = 2.0 * PI * (k as f64 + 0.5) / N as f64;
        let u = Vector3::new(th.cos(), th.sin(), 0.0);
        let d = R - c.a.coords.dot(&u).max(c.b.coords.dot(&u));
        best = best.min(d);
    }
    best - c.radius
}

/// A vertical capsule of radius 10 mm, length 30 mm, facing the middle of facet 0 with
/// `clearance` to it.
fn capsule_at(clearance: f64, z: f64) -> Capsule {
    let th = PI / N as f64;
    let u = Vector3::new(th.cos(), th.sin(), 0.0);
    let r = 0.01;
    let off = R - r - clearance;
    Capsule {
        a: Point3::from(u * off + Vector3::z() * z),
        b: Point3::from(u * off + Vector3::z() * (z + 0.03)),
        radius: r,
    }
}

fn eval1(pc: &mut PhysicsContact, c: Capsule) -> LinkContact {
    let mut out = Vec::new();
    pc.evaluate(&[c], &mut out).unwrap();
    out[0]
}

#[test]
fn known_distances_match_faceted_geometry() {
    let combos = [
        (WallSides::TwoSided, ClearanceMode::Bounded),
        (WallSides::TwoSided, ClearanceMode::Exact),
        (WallSides::OneSided, ClearanceMode::Bounded),
    ];
    let kernels = [
        ManifoldKernel::NearestFacet,
        ManifoldKernel::ExactFacets,
        ManifoldKernel::ExactTriangles,
        ManifoldKernel::Gjk,
    ];
    for ((sides, mode), kernel) in combos
        .into_iter()
        .flat_map(|c| kernels.into_iter().map(move |k| (c, k)))
    {
        let opts = PhysicsOptions {
            wall_sides: sides,
            clearance: mode,
            kernel,
            ..Default::default()
        };
        let pred = opts.prediction_distance;
        let far = capsule_at(0.02, 0.5);
        let mut pc = PhysicsContact::new(&wall(), &[far], &opts).unwrap();
        for clearance in [
            2e-2, 5e-4, 1e-4, 5e-5, 1e-6, 0.0, -1e-6, -5e-5, -1e-3, -5e-3,
        ] {
            let c = capsule_at(clearance, 0.5);
            assert!((exact_clearance(&c) - clearance).abs() < 1e-12);
            let lc = eval1(&mut pc, c);
            assert_eq!(
                lc.in_contact,
                clearance <= 0.0,
                "{sides:?} {clearance}: {lc:?}"
            );
            assert!(
                (lc.penetration - (-clearance).max(0.0)).abs() < 1e-9,
                "{sides:?} {clearance}: {lc:?}"
            );
            let expected = match mode {
                ClearanceMode::Bounded if clearance >= pred => pred,
                _ => clearance,
            };
            assert!(
                (lc.clearance - expected).abs() < 1e-9,
                "{sides:?} {mode:?} {lc:?}"
            );
        }
    }
}

#[test]
fn tilted_and_off_centre_capsules() {
    // Random-ish poses near the wall: compare with the exact prism geometry.
    for kernel in [
        ManifoldKernel::ExactFacets,
        ManifoldKernel::ExactTriangles,
        ManifoldKernel::Gjk,
    ] {
        tilted_and_off_centre_capsules_with(kernel);
    }
}

fn tilted_and_off_centre_capsules_with(kernel: ManifoldKernel) {
    let opts = PhysicsOptions {
        clearance: ClearanceMode::Exact,
        kernel,
        ..Default::default()
    };
    let mut pc = PhysicsContact::new(&wall(), &[capsule_at(0.02, 0.5)], &opts).unwrap();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..500 {
        let th = rnd() * 2.0 * PI;
        let rho = R - 0.01 - 0.002 + rnd() * 0.004; // clearance in [−2, 2] mm
        let z = 0.2 + rnd() * 0.6;
        let a = Point3::new(rho * th.cos(), rho * th.sin(), z);
        let dir = Vector3::new(rnd() - 0.5, rnd() - 0.5, 2.0).normalize();
        let mut b = a + dir * 0.03;
        // Keep b at most as far out as a so the capsule stays near-vertical, inside.
        let rb = (b.x * b.x + b.y * b.y).sqrt();
        if rb > rho {
            b.x *= rho / rb;
            b.y *= rho / rb;
        }
        let c = Capsule { a, b, radius: 0.01 };
        let ex = exact_clearance(&c);
        let lc = eval1(&mut pc, c);
        assert!((lc.clearance - ex).abs() < 1e-9, "{ex} vs {lc:?}");
        assert!(
            (lc.penetration - (-ex).max(0.0)).abs() < 1e-9,
            "{ex} vs {lc:?}"
        );
        assert_eq!(lc.in_contact, ex <= 1e-9, "{ex} vs {lc:?}");
    }
}

#[test]
fn contact_in_same_call_and_lost_immediately() {
    let mut pc = PhysicsContact::new(
        &wall(),
        &[capsule_at(0.02, 0.5)],
        &PhysicsOptions::default(),
    )
    .unwrap();
    let lc = eval1(&mut pc, capsule_at(0.02, 0.5));
    assert!(!lc.in_contact);
    assert_eq!(lc.clearance, 1e-4); // Bounded: the prediction distance.
    // Move into contact: reported by this very call.
    let lc = eval1(&mut pc, capsule_at(-5e-5, 0.5));
    assert!(
        lc.in_contact && (lc.penetration - 5e-5).abs() < 1e-9,
        "{lc:?}"
    );
    // Tiny moves (well under parry's 1 mm / 1° manifold-reuse window) update the depth.
    for k in 1..20 {
        let d = -5e-5 + k as f64 * 1e-6;
        let lc = eval1(&mut pc, capsule_at(d, 0.5 + k as f64 * 1e-5));
        assert!((lc.penetration - (-d).max(0.0)).abs() < 1e-9, "{d}: {lc:?}");
    }
    // Move away slightly: no stale manifold.
    let lc = eval1(&mut pc, capsule_at(1e-6, 0.5));
    assert!(!lc.in_contact && lc.penetration == 0.0, "{lc:?}");
    assert!((lc.clearance - 1e-6).abs() < 1e-9, "{lc:?}");
    // Into contact, then far away.
    let lc = eval1(&mut pc, capsule_at(-1e-4, 0.5));
    assert!(lc.in_contact);
    let lc = eval1(&mut pc, capsule_at(0.02, 0.5));
    assert!(!lc.in_contact && lc.penetration == 0.0, "{lc:?}");
    // Sliding along the wall in contact: the contact follows.
    for k in 0..50 {
        let z = 0.2 + k as f64 * 0.004;
        let lc = eval1(&mut pc, capsule_at(-2e-5, z));
        assert!(
            lc.in_contact && (lc.penetration - 2e-5).abs() < 1e-9,
            "{z}: {lc:?}"
        );
    }
}

#[test]
fn small_rotations_and_slides_are_not_reprojected() {
    // Parry reuses a manifold for moves < 1 mm / 1° and only re-projects its old points;
    // with the wall dispatcher every call is a fresh query, exact to 1e-9 here.
    let opts = PhysicsOptions::default();
    let base = capsule_at(-1e-4, 0.5);
    let mut pc = PhysicsContact::new(&wall(), &[base], &opts).unwrap();
    let th = PI / N as f64;
    let u = Vector3::new(th.cos(), th.sin(), 0.0);
    let mut worst: f64 = 0.0;
    for k in 0..200 {
        // Rock the capsule about its lower end by up to ±0.8° and slide it by ≤ 0.3 mm.
        let ang = 0.8f64.to_radians() * (k as f64 * 0.37).sin();
        let slide = 3e-4 * (k as f64 * 0.21).cos();
        let a = base.a + Vector3::z() * slide;
        let dir = Vector3::z() * ang.cos() - u * ang.sin();
        let c = Capsule {
            a,
            b: a + dir * 0.03,
            radius: base.radius,
        };
        let ex = exact_clearance(&c);
        let lc = eval1(&mut pc, c);
        worst = worst.max((lc.clearance - ex).abs());
        assert!(
            (lc.penetration - (-ex).max(0.0)).abs() < 1e-9,
            "{k}: {ex} vs {lc:?}"
        );
    }
    assert!(worst < 1e-9, "worst clearance error {worst}");
}

#[test]
fn winding_matters_only_when_one_sided() {
    let mut flipped = wall();
    for t in &mut flipped.indices {
        t.swap(1, 2);
    }
    let c = capsule_at(-5e-5, 0.5);
    for (sides, expect_contact) in [(WallSides::TwoSided, true), (WallSides::OneSided, false)] {
        let opts = PhysicsOptions {
            wall_sides: sides,
            ..Default::default()
        };
        let mut pc = PhysicsContact::new(&flipped, &[c], &opts).unwrap();
        let lc = eval1(&mut pc, c);
        assert_eq!(lc.in_contact, expect_contact, "{sides:?}: {lc:?}");
        if expect_contact {
            assert!((lc.penetration - 5e-5).abs() < 1e-9);
        }
    }
}

#[test]
fn shape_changes_and_multiple_links() {
    let links = [capsule_at(0.02, 0.2), capsule_at(0.02, 0.5)];
    let mut pc = PhysicsContact::new(&wall(), &links, &PhysicsOptions::default()).unwrap();
    let mut out = Vec::new();
    // Link 1 grows its radius into the wall; link 0 unchanged.
    let mut l1 = capsule_at(0.0, 0.5);
    l1.radius = 0.0101;
    pc.evaluate(&[links[0], l1], &mut out).unwrap();
    assert!(!out[0].in_contact);
    assert!(out[1].in_contact && (out[1].penetration - 1e-4).abs() < 1e-9);
    // Length change.
    let mut l1 = capsule_at(-3e-5, 0.5);
    l1.b.z += 0.05;
    pc.evaluate(&[links[0], l1], &mut out).unwrap();
    assert!(out[1].in_contact && (out[1].penetration - 3e-5).abs() < 1e-9);
    // Degenerate (sphere) link.
    let mut l1 = capsule_at(-3e-5, 0.5);
    l1.b = l1.a;
    pc.evaluate(&[links[0], l1], &mut out).unwrap();
    assert!(out[1].in_contact && (out[1].penetration - 3e-5).abs() < 1e-9);
}

#[test]
fn errors_not_panics() {
    let w = wall();
    let ok = [capsule_at(0.02, 0.5)];
    let bad_mesh = TriMesh {
        vertices: vec![Point3::origin()],
        indices: vec![[0, 1, 2]],
    };
    assert!(PhysicsContact::new(&bad_mesh, &ok, &PhysicsOptions::default()).is_err());
    assert!(PhysicsContact::new(&TriMesh::default(), &ok, &PhysicsOptions::default()).is_err());
    let bad = PhysicsOptions {
        prediction_distance: 0.0,
        ..Default::default()
    };
    assert!(PhysicsContact::new(&w, &ok, &bad).is_err());
    let mut pc = PhysicsContact::new(&w, &ok, &PhysicsOptions::default()).unwrap();
    let mut out = Vec::new();
    let e = pc.evaluate(&[], &mut out).unwrap_err();
    assert!(matches!(e, PhysicsError::LinkCount { .. }));
    let mut c = ok[0];
    c.radius = -1.0;
    let e = pc.evaluate(&[c], &mut out).unwrap_err();
    assert!(e.to_string().contains("radius"), "{e}");
    let mut c = ok[0];
    c.a.x = f64::NAN;
    assert!(pc.evaluate(&[c], &mut out).is_err());
}

/// Deterministic uniform numbers in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A random link near the wall of `pipe`: a point at arc length `s` of the centreline, at
/// angle θ around it and at a distance that gives a (true-circle) clearance in
/// [−0.3 mm, 1.2 mm] (a tenth of the links far from the wall), its core segment (0–8 mm,
/// some spheres) along the local tangent tilted by up to ~0.3 rad.
fn random_link(pipe: &Pipe, rng: &mut Lcg, radius: f64) -> Capsule {
    let l = pipe.centreline.length();
    let s = 0.05 * l + 0.9 * l * rng.next();
    let (c, f) = pipe.centreline.frame_at(s);
    let th = 2.0 * PI * rng.next();
    let u = f.normal * th.cos() + f.binormal * th.sin();
    let clearance = if rng.next() < 0.1 {
        2e-3 + 5e-3 * rng.next()
    } else {
        -3e-4 + 1.5e-3 * rng.next()
    };
    let len = if rng.next() < 0.15 {
        0.0
    } else {
        8e-3 * rng.next()
    };
    let tilt = 0.3 * (rng.next() - 0.5);
    let side = f.tangent.cross(&u);
    let dir = (f.tangent + u * tilt + side * 0.3 * (rng.next() - 0.5)).normalize();
    let mid = c + u * (pipe.radius - radius - clearance);
    Capsule {
        a: mid - dir * (len / 2.0),
        b: mid + dir * (len / 2.0),
        radius,
    }
}

fn test_pipes() -> Vec<(&'static str, Pipe, usize, f64)> {
    let r = 0.02625;
    let elbow = Pipe::elbow(
        r,
        Point3::new(0.01, -0.02, 0.0),
        Vector3::z(),
        Vector3::x(),
        crate::geometry::pipe::ElbowSpec {
            run_in: 0.2,
            bend_radius: 0.1,
            angle: PI / 2.0,
            run_out: 0.2,
        },
    )
    .unwrap();
    let vertical = Pipe::straight(r, Point3::origin(), Vector3::z(), 1.5).unwrap();
    let inclined = Pipe::straight(
        r,
        Point3::new(0.1, 0.2, 0.3),
        Vector3::new(1.0, 0.5, 2.0),
        1.0,
    )
    .unwrap();
    vec![
        ("vertical 64", vertical.clone(), 64, 0.01),
        ("vertical 256", vertical, 256, 0.01),
        ("inclined 64", inclined, 64, 0.01),
        ("elbow 64", elbow.clone(), 64, 0.005),
        ("elbow 32 coarse", elbow, 32, 0.03),
    ]
}

#[test]
fn centreline_filter_never_changes_contacts() {
    // The filter only skips links that cannot have a manifold point: contact state and
    // penetration are identical with and without it on random configurations (straight,
    // inclined, bent walls), and the bound it reports never exceeds the exact clearance.
    let mut rng = Lcg(2024);
    for (name, pipe, facets, step) in test_pipes() {
        let wall = pipe.wall_mesh(facets, step).unwrap();
        let bound = CentrelineBound::for_wall_mesh(&pipe, facets, step);
        for radius in [0.016, 0.01] {
            let links: Vec<Capsule> = (0..30)
                .map(|_| random_link(&pipe, &mut rng, radius))
                .collect();
            let opts = PhysicsOptions::default();
            let exact = PhysicsOptions {
                clearance: ClearanceMode::Exact,
                ..Default::default()
            };
            let mut plain = PhysicsContact::new(&wall, &links, &opts).unwrap();
            let mut filtered =
                PhysicsContact::with_bound(&wall, &links, &opts, Some(bound.clone())).unwrap();
            let mut reference = PhysicsContact::new(&wall, &links, &exact).unwrap();
            let (mut op, mut of, mut or) = (Vec::new(), Vec::new(), Vec::new());
            let (mut skipped, mut touching) = (0, 0);
            for _ in 0..30 {
                let links: Vec<Capsule> = (0..30)
                    .map(|_| random_link(&pipe, &mut rng, radius))
                    .collect();
                plain.evaluate(&links, &mut op).unwrap();
                filtered.evaluate(&links, &mut of).unwrap();
                reference.evaluate(&links, &mut or).unwrap();
                skipped += links.len() - filtered.active_links();
                for (i, ((p, f), r)) in op.iter().zip(&of).zip(&or).enumerate() {
                    assert_eq!(
                        p.in_contact, f.in_contact,
                        "{name} link {i}: {p:?} vs {f:?}"
                    );
                    assert_eq!(
                        p.penetration, f.penetration,
                        "{name} link {i}: {p:?} vs {f:?}"
                    );
                    if p.clearance < opts.prediction_distance {
                        assert_eq!(p.clearance, f.clearance, "{name} link {i}");
                    } else {
                        assert!(f.clearance >= opts.prediction_distance, "{name} {f:?}");
                        assert!(f.clearance <= r.clearance + 1e-12, "{name}: {f:?} vs {r:?}");
                    }
                    touching += usize::from(p.in_contact);
                }
            }
            assert!(
                skipped > 100 && touching > 50,
                "{name}: {skipped} skipped, {touching} touching"
            );
        }
    }
}

#[test]
fn wall_mesh_inset_bounds_bend_triangles() {
    // Every point of the elbow's (coarse) mesh is at least r − inset from the centreline:
    // sampled on a grid of barycentric coordinates of every triangle.
    for (_, pipe, facets, step) in test_pipes() {
        let mesh = pipe.wall_mesh(facets, step).unwrap();
        let inset = pipe.wall_mesh_inset(facets, step);
        let mut worst = f64::INFINITY;
        for i in 0..mesh.indices.len() {
            let [a, b, c] = mesh.triangle(i);
            for u in 0..=6 {
                for v in 0..=(6 - u) {
                    let (u, v) = (u as f64 / 6.0, v as f64 / 6.0);
                    let p = a + (b - a) * u + (c - a) * v;
                    worst = worst.min(pipe.distance_to_centreline(&p) - (pipe.radius - inset));
                }
            }
        }
        assert!(worst >= -1e-12, "mesh {worst} inside the inset bound");
    }
}
