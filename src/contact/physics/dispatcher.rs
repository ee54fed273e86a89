//! The narrow phase's query dispatcher: parry's default one, except for the pairs that involve
//! the wall's triangle mesh (fresh, culled manifolds: see [`super::manifolds`]).

use rapier3d_f64::geometry::{ContactData, ContactManifoldData};
use rapier3d_f64::math::{Pose, Real, Vector};
use rapier3d_f64::parry::query::details::NormalConstraints;
use rapier3d_f64::parry::query::details::contact_manifolds_trimesh_shape_shapes;
use rapier3d_f64::parry::query::{
    ClosestPoints, Contact, ContactManifold, ContactManifoldsWorkspace, DefaultQueryDispatcher,
    NonlinearRigidMotion, PersistentQueryDispatcher, QueryDispatcher, ShapeCastHit,
    ShapeCastOptions, ShapeDistance, ShapeIntersection, TrackedContact, Unsupported,
};
use rapier3d_f64::parry::shape::{Capsule as ParryCapsule, Shape, Triangle};

use super::ManifoldKernel;
use super::facets::{WallFace, plane_culls};
use super::manifolds::wall_capsule_manifolds;
use super::wall::WallDispatcher;

/// Largest motion of a contact point between two steps for its solver data
/// (warm-start impulses) to carry over (m).
const CARRY_DISTANCE: Real = 1e-3;

/// The same with the nearest-facet kernel (m): a link resting where two
/// facets meet switches between them from step to step, which moves its
/// contact points by a facet's width (1.7 mm for a 17.5 mm pipe of 64
/// facets); its old impulses still hold for the new points.
const NEAREST_CARRY_DISTANCE: Real = 5e-3;

impl WallDispatcher {
    /// With [`Self::pad`] (the dynamic model): the old contact points, by
    /// subshape, to carry their solver data over to the fresh ones.
    fn snapshot(
        &self,
        manifolds: &[ContactManifold<ContactManifoldData, ContactData>],
    ) -> Vec<(u32, u32, Vec<TrackedContact<ContactData>>)> {
        if !self.pad {
            return Vec::new();
        }
        manifolds
            .iter()
            .filter(|m| !m.points.is_empty())
            .map(|m| (m.subshape1, m.subshape2, m.points.clone()))
            .collect()
    }

    /// Warm start for the dynamic model: the fresh manifolds are rebuilt from
    /// scratch every step, which would restart every contact impulse from
    /// zero (the solver warm-starts from the impulses stored in the points).
    /// Each new point takes the solver data of an old point of the same
    /// subshape (any, with the nearest-facet kernel) within [`CARRY_DISTANCE`] (parry's
    /// `ContactManifold::match_contacts_using_positions`).
    fn carry_over(
        &self,
        manifolds: &mut [ContactManifold<ContactManifoldData, ContactData>],
        old: &[(u32, u32, Vec<TrackedContact<ContactData>>)],
    ) {
        // The nearest facet may change from step to step (a link resting
        // where two facets meet): then every old point of the pair counts.
        let any_subshape = self.kernel == ManifoldKernel::NearestFacet;
        let reach = if any_subshape {
            NEAREST_CARRY_DISTANCE
        } else {
            CARRY_DISTANCE
        };
        for m in manifolds.iter_mut() {
            for (s1, s2, pts) in old {
                if any_subshape || (*s1 == m.subshape1 && *s2 == m.subshape2) {
                    m.match_contacts_using_positions(pts, reach);
                }
            }
        }
    }

    /// With [`Self::pad`], empty manifolds up to the list's length before
    /// the call (and at least one): the list never shrinks.
    fn pad_manifolds(
        &self,
        manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
        before: usize,
    ) {
        if self.pad {
            while manifolds.len() < before.max(1) {
                manifolds.push(ContactManifold::with_data(
                    0,
                    0,
                    ContactManifoldData::default(),
                ));
            }
        }
    }
}

impl QueryDispatcher for WallDispatcher {
    fn intersection_test(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
    ) -> Result<ShapeIntersection, Unsupported> {
        DefaultQueryDispatcher.intersection_test(pos12, g1, g2)
    }

    fn distance(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
    ) -> Result<ShapeDistance, Unsupported> {
        DefaultQueryDispatcher.distance(pos12, g1, g2)
    }

    fn contact(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
    ) -> Result<Option<Contact>, Unsupported> {
        DefaultQueryDispatcher.contact(pos12, g1, g2, prediction)
    }

    fn closest_points(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        max_dist: Real,
    ) -> Result<ClosestPoints, Unsupported> {
        DefaultQueryDispatcher.closest_points(pos12, g1, g2, max_dist)
    }

    fn cast_shapes(
        &self,
        pos12: &Pose,
        local_vel12: Vector,
        g1: &dyn Shape,
        g2: &dyn Shape,
        options: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes(pos12, local_vel12, g1, g2, options)
    }

    fn cast_shapes_nonlinear(
        &self,
        motion1: &NonlinearRigidMotion,
        g1: &dyn Shape,
        motion2: &NonlinearRigidMotion,
        g2: &dyn Shape,
        start_time: Real,
        end_time: Real,
        stop_at_penetration: bool,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes_nonlinear(
            motion1,
            g1,
            motion2,
            g2,
            start_time,
            end_time,
            stop_at_penetration,
        )
    }
}

impl PersistentQueryDispatcher<ContactManifoldData, ContactData> for WallDispatcher {
    fn contact_manifolds(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
        manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
        workspace: &mut Option<ContactManifoldsWorkspace>,
    ) -> Result<(), Unsupported> {
        let before = manifolds.len();
        let old = self.snapshot(manifolds);
        if let (Some(mesh), Some(cap)) = (g1.as_trimesh(), g2.as_capsule()) {
            wall_capsule_manifolds(self, pos12, mesh, g2, cap, prediction, manifolds, false);
            self.carry_over(manifolds, &old);
            self.pad_manifolds(manifolds, before);
            Ok(())
        } else if let (Some(cap), Some(mesh)) = (g1.as_capsule(), g2.as_trimesh()) {
            wall_capsule_manifolds(
                self,
                &pos12.inverse(),
                mesh,
                g1,
                cap,
                prediction,
                manifolds,
                true,
            );
            self.carry_over(manifolds, &old);
            self.pad_manifolds(manifolds, before);
            Ok(())
        } else if g1.as_trimesh().is_some() || g2.as_trimesh().is_some() {
            contact_manifolds_trimesh_shape_shapes(
                self, pos12, g1, g2, prediction, manifolds, workspace,
            );
            Ok(())
        } else {
            DefaultQueryDispatcher
                .contact_manifolds(pos12, g1, g2, prediction, manifolds, workspace)
        }
    }

    fn contact_manifold_convex_convex(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        normal_constraints1: Option<&dyn NormalConstraints>,
        normal_constraints2: Option<&dyn NormalConstraints>,
        prediction: Real,
        manifold: &mut ContactManifold<ContactManifoldData, ContactData>,
    ) -> Result<(), Unsupported> {
        let culls = |tri: &Triangle, cap: &ParryCapsule, pos_tc: &Pose| {
            let face = WallFace::of(tri);
            face.normal != Vector::ZERO
                && plane_culls(
                    &face,
                    pos_tc.transform_point(cap.segment.a),
                    pos_tc.transform_point(cap.segment.b),
                    cap.radius + prediction,
                )
        };
        let culled = match (g1.as_triangle(), g2.as_capsule()) {
            (Some(tri), Some(cap)) => culls(tri, cap, pos12),
            _ => match (g1.as_capsule(), g2.as_triangle()) {
                (Some(cap), Some(tri)) => culls(tri, cap, &pos12.inverse()),
                _ => false,
            },
        };
        if culled {
            manifold.points.clear();
            return Ok(());
        }
        manifold.mark_shapes_deformed();
        DefaultQueryDispatcher.contact_manifold_convex_convex(
            pos12,
            g1,
            g2,
            normal_constraints1,
            normal_constraints2,
            prediction,
            manifold,
        )
    }
}
