//! The wall dispatcher's data: the wall's precomputed faces and plane scan,
//! the manifold kernel and the dynamic model's options. Its parry traits are
//! implemented in [`super::dispatcher`]; the manifolds it builds in
//! [`super::manifolds`].

use std::sync::Arc;

use rapier3d_f64::math::{Real, Vector};
use rapier3d_f64::parry;

use super::ManifoldKernel;
use super::facets::{NO_PARTNER, PLANE_SCAN_MAX_FACES, PlaneScan, WallFace, wall_faces};

/// Parry's `DefaultQueryDispatcher`, except for pairs involving a triangle mesh:
/// * trimesh–capsule (the wall and a link): [`wall_capsule_manifolds`] — fresh manifolds every
///   call, plane-culled triangles skipped, only non-empty manifolds kept;
/// * trimesh–other shape: parry's `contact_manifolds_trimesh_shape_shapes` with `self` as the
///   dispatcher (the default dispatcher would pass itself down), so that triangle–capsule calls
///   still get the plane culling and `ContactManifold::mark_shapes_deformed` (no reuse of old
///   contact points) of [`PersistentQueryDispatcher::contact_manifold_convex_convex`] below.
///
/// It holds the wall's precomputed faces (used when their count matches the mesh) and the
/// manifold kernel.
#[derive(Clone, Debug, Default)]
pub(super) struct WallDispatcher {
    pub(super) faces: Arc<[WallFace]>,
    /// For walls of at most [`PLANE_SCAN_MAX_FACES`] faces (facets and lone triangles): their
    /// planes `(n, n·v0)` and representative triangle ids, scanned instead of querying the BVH.
    pub(super) scan: Option<Arc<PlaneScan>>,
    pub(super) kernel: ManifoldKernel,
    /// Never let a wall–capsule pair's manifold list shrink (empty manifolds
    /// fill it up to its earlier length, and to one). The
    /// dynamic model needs this: rapier's solver keeps references to a pair's
    /// manifolds by ordinal between steps and panics ("stale ContactRef
    /// manifold ordinal") when the list shrinks. With the nearest-facet kernel
    /// a pair then always has exactly one manifold. The kinematic model does
    /// not pad (no solver; its manifolds are only read).
    pub(super) pad: bool,
    /// With the nearest-facet kernel, give the nearest facet its clipped
    /// manifold (two points for a link lying on it) instead of its
    /// closest-point contact alone: a single point per link lets a link
    /// pivot about it, and the dynamic model's friction needs the support.
    pub(super) clip_nearest: bool,
}

impl WallDispatcher {
    pub(super) fn new(mesh: Option<&parry::shape::TriMesh>, kernel: ManifoldKernel) -> Self {
        let faces = mesh
            .map(|m| {
                let merge = matches!(
                    kernel,
                    ManifoldKernel::ExactFacets | ManifoldKernel::NearestFacet
                );
                wall_faces(m, merge)
            })
            .unwrap_or_default();
        let reps: Vec<u32> = (0..faces.len() as u32)
            .filter(|&id| {
                let p = faces[id as usize].partner;
                p == NO_PARTNER || id < p
            })
            .collect();
        let scan = (reps.len() <= PLANE_SCAN_MAX_FACES).then(|| {
            let normals: Vec<Vector> = reps.iter().map(|&id| faces[id as usize].normal).collect();
            let offsets: Vec<Real> = reps.iter().map(|&id| faces[id as usize].offset).collect();
            let facets = reps
                .iter()
                .all(|&id| faces[id as usize].partner != NO_PARTNER);
            Arc::new(PlaneScan::new(reps, &normals, &offsets, facets))
        });
        WallDispatcher {
            faces: faces.into(),
            scan,
            kernel,
            pad: false,
            clip_nearest: false,
        }
    }

    /// The dispatcher for the dynamic model: manifold padding (see
    /// [`Self::pad`]) and clipped nearest-facet manifolds.
    pub(super) fn for_dynamics(mut self) -> Self {
        self.pad = true;
        self.clip_nearest = true;
        self
    }
}
