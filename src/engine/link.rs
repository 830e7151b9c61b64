//! One rigid link as a rapier body: the unit the robot builder and the set-up checks share.

use super::rapier::prelude::*;
use super::to_rapier;
use nalgebra::Vector2;

/// One rigid link: a body whose origin is its proximal joint and whose x axis points along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkSpec {
    /// Length, m.
    pub length: f64,
    /// Centre of mass along the link from its origin, m.
    pub com: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Inertia about the centre of mass, kg m^2.
    pub inertia: f64,
}

impl LinkSpec {
    /// The link's body alone (no collider): at `origin` (world), pointing along `angle`.
    pub fn insert_body(
        &self,
        bodies: &mut RigidBodySet,
        origin: Vector2<f64>,
        angle: f64,
    ) -> RigidBodyHandle {
        let mp = MassProperties::new(
            Vector::new(self.com as Real, 0.0),
            self.mass as Real,
            self.inertia as Real,
        );
        bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(to_rapier(&origin))
                .rotation(angle as Real)
                .additional_mass_properties(mp)
                .can_sleep(false),
        )
    }

    /// Inserts the link as a dynamic body at `origin` (world), pointing along `angle` (world),
    /// with exactly these mass properties and a massless capsule collider of `radius` in
    /// `groups`. The robot builder makes every link this way; the single-link and
    /// double-pendulum checks use it directly.
    pub fn insert(
        &self,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        origin: Vector2<f64>,
        angle: f64,
        radius: f64,
        groups: InteractionGroups,
    ) -> (RigidBodyHandle, ColliderHandle) {
        let h = self.insert_body(bodies, origin, angle);
        let c = ColliderBuilder::capsule_from_endpoints(
            Vector::ZERO,
            Vector::new(self.length as Real, 0.0),
            radius as Real,
        )
        .density(0.0)
        .collision_groups(groups);
        (h, colliders.insert_with_parent(c, h, bodies))
    }
}
