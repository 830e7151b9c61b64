//! Inserts a [`Robot`] into a caller's rapier sets.
//!
//! Every link is a dynamic body whose origin is its proximal joint and whose x axis points along
//! the link; its mass properties are exactly the description's (centre of mass at `a_c` or `b_c`
//! along the link, inertia about the centre of mass), its collider a massless capsule. The open
//! chain is one multibody tree rooted at the ground body; branches 2..N close on branch 1's tip by
//! revolute impulse joints.

use super::rapier::prelude::*;
use super::to_rapier;
use crate::robot::{ModelError, Robot};
use nalgebra::Vector2;

/// A rigid placement of the robot frame in the world.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BasePose {
    /// Translation of the robot frame, m.
    pub translation: [f64; 2],
    /// Rotation of the robot frame, rad.
    pub angle: f64,
}

impl BasePose {
    /// Robot-frame point to world.
    pub fn to_world(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.angle.sin_cos();
        Vector2::new(
            c * p[0] - s * p[1] + self.translation[0],
            s * p[0] + c * p[1] + self.translation[1],
        )
    }
    /// Robot-frame direction to world.
    pub fn rotate(&self, v: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.angle.sin_cos();
        Vector2::new(c * v[0] - s * v[1], s * v[0] + c * v[1])
    }
    /// World direction to robot frame.
    pub fn unrotate(&self, v: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.angle.sin_cos();
        Vector2::new(c * v[0] + s * v[1], -s * v[0] + c * v[1])
    }
    /// World point to robot frame.
    pub fn to_robot(&self, p: &Vector2<f64>) -> Vector2<f64> {
        self.unrotate(&(p - Vector2::new(self.translation[0], self.translation[1])))
    }
}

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
        let mp = MassProperties::new(
            Vector::new(self.com as Real, 0.0),
            self.mass as Real,
            self.inertia as Real,
        );
        let h = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(to_rapier(&origin))
                .rotation(angle as Real)
                .additional_mass_properties(mp)
                .can_sleep(false),
        );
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

/// Configures the insertion of a robot.
#[derive(Debug, Clone)]
pub struct RobotBuilder {
    robot: Robot,
    base: BasePose,
    x0: Vector2<f64>,
    xdot0: Vector2<f64>,
    ground: Option<RigidBodyHandle>,
    link_radius: f64,
    groups: InteractionGroups,
    open_chain: bool,
}

/// Handles of everything the builder inserted.
#[derive(Debug, Clone)]
pub struct RobotHandles {
    /// The description the robot was built from.
    pub robot: Robot,
    /// Where the robot frame is.
    pub base: BasePose,
    /// The multibody root (fixed ground, or the caller's body).
    pub ground: RigidBodyHandle,
    /// `(link 1, link 2)` bodies per branch.
    pub links: Vec<(RigidBodyHandle, RigidBodyHandle)>,
    /// Active (base) joints, one per branch.
    pub base_joints: Vec<MultibodyJointHandle>,
    /// Passive elbow joints, one per branch.
    pub elbow_joints: Vec<MultibodyJointHandle>,
    /// Loop closures: branch i + 2's tip to branch 1's tip.
    pub closures: Vec<ImpulseJointHandle>,
    /// Link colliders.
    pub colliders: Vec<ColliderHandle>,
}

/// The collision group of robot links: they never touch each other, only other objects.
pub const ROBOT_GROUP: Group = Group::GROUP_32;

impl RobotBuilder {
    /// The robot in its initial configuration at `x0` (robot frame), at the world origin.
    pub fn new(robot: Robot, x0: Vector2<f64>) -> Self {
        Self {
            robot,
            base: BasePose::default(),
            x0,
            xdot0: Vector2::zeros(),
            ground: None,
            link_radius: 0.004,
            groups: InteractionGroups::new(
                ROBOT_GROUP,
                Group::ALL ^ ROBOT_GROUP,
                InteractionTestMode::And,
            ),
            open_chain: false,
        }
    }
    /// Initial end-effector velocity (robot frame), m/s; zero by default.
    pub fn velocity(mut self, xdot0: Vector2<f64>) -> Self {
        self.xdot0 = xdot0;
        self
    }
    /// Places the robot frame in the world.
    pub fn base_pose(mut self, base: BasePose) -> Self {
        self.base = base;
        self
    }
    /// Roots the multibody at an existing body of the caller's (dynamic or fixed) instead of a
    /// new fixed ground body; the base points are then in that body's frame. A dynamic base
    /// (a mobile or floating platform) takes the reaction of every active torque; it must be at
    /// rest when the robot is built.
    pub fn ground(mut self, body: RigidBodyHandle) -> Self {
        self.ground = Some(body);
        self
    }
    /// Leaves the loops open (no closure joints): every branch is then a free double pendulum.
    /// For checking the engine set-up against serial-arm dynamics.
    pub fn open_chain(mut self, open: bool) -> Self {
        self.open_chain = open;
        self
    }
    /// Capsule radius of the link colliders, m.
    pub fn link_radius(mut self, r: f64) -> Self {
        self.link_radius = r;
        self
    }

    /// Inserts the robot into the caller's sets.
    pub fn build(
        self,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        impulse_joints: &mut ImpulseJointSet,
        multibody_joints: &mut MultibodyJointSet,
    ) -> Result<RobotHandles, ModelError> {
        let robot = self.robot;
        robot.validate()?;
        let q0 = robot.ik(&self.x0)?;
        let base = self.base;
        let (ground, base) = match self.ground {
            Some(h) => {
                let p = bodies
                    .get(h)
                    .ok_or_else(|| ModelError::BadRobotParameter {
                        field: "ground",
                        reason: "no such body".into(),
                    })?
                    .position();
                (
                    h,
                    BasePose {
                        translation: [p.translation.x as f64, p.translation.y as f64],
                        angle: p.rotation.angle() as f64,
                    },
                )
            }
            None => {
                let t = to_rapier(&Vector2::new(base.translation[0], base.translation[1]));
                (
                    bodies.insert(
                        RigidBodyBuilder::fixed()
                            .translation(t)
                            .rotation(base.angle as Real),
                    ),
                    base,
                )
            }
        };
        let mut links = Vec::new();
        let mut base_joints = Vec::new();
        let mut elbow_joints = Vec::new();
        let mut coll = Vec::new();
        for (i, br) in robot.branches.iter().enumerate() {
            let (theta, phi) = (q0.theta(i), q0.phi(i));
            let mut link = |origin: Vector2<f64>, angle: f64, spec: LinkSpec| {
                let (h, c) = spec.insert(
                    bodies,
                    colliders,
                    base.to_world(&origin),
                    base.angle + angle,
                    self.link_radius,
                    self.groups,
                );
                coll.push(c);
                h
            };
            let l1 = link(
                br.base_point(),
                theta,
                LinkSpec {
                    length: br.a,
                    com: br.a_c,
                    mass: br.m1,
                    inertia: br.i1,
                },
            );
            // The payload is a point mass at the end effector: carried by branch 1's tip.
            let (com2, m2, i2) = match (i, robot.payload_mass()) {
                (0, mp) if mp > 0.0 => {
                    let m = br.m2 + mp;
                    let c = (br.m2 * br.b_c + mp * br.b) / m;
                    (
                        c,
                        m,
                        br.i2 + br.m2 * (br.b_c - c).powi(2) + mp * (br.b - c).powi(2),
                    )
                }
                _ => (br.b_c, br.m2, br.i2),
            };
            let l2 = link(
                br.elbow_point(theta),
                theta + phi,
                LinkSpec {
                    length: br.b,
                    com: com2,
                    mass: m2,
                    inertia: i2,
                },
            );
            let j1 = RevoluteJointBuilder::new()
                .local_anchor1(to_rapier(&br.base_point()))
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false);
            let j2 = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(br.a as Real, 0.0))
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false);
            let h1 = multibody_joints
                .insert(ground, l1, j1, true)
                .ok_or_else(|| ModelError::BadRobotParameter {
                    field: "branches",
                    reason: format!("branch {}: rapier refused the base joint", i + 1),
                })?;
            let h2 = multibody_joints.insert(l1, l2, j2, true).ok_or_else(|| {
                ModelError::BadRobotParameter {
                    field: "branches",
                    reason: format!("branch {}: rapier refused the elbow joint", i + 1),
                }
            })?;
            links.push((l1, l2));
            base_joints.push(h1);
            elbow_joints.push(h2);
        }
        let mut closures = Vec::new();
        let b1 = robot.branches[0].b;
        for (i, br) in robot
            .branches
            .iter()
            .enumerate()
            .skip(1)
            .filter(|_| !self.open_chain)
        {
            let j = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(b1 as Real, 0.0))
                .local_anchor2(Vector::new(br.b as Real, 0.0))
                .contacts_enabled(false);
            closures.push(impulse_joints.insert(links[0].1, links[i].1, j, true));
        }
        let handles = RobotHandles {
            robot,
            base,
            ground,
            links,
            base_joints,
            elbow_joints,
            closures,
            colliders: coll,
        };
        handles.set_configuration(bodies, multibody_joints, &q0, &self.xdot0)?;
        Ok(handles)
    }
}

impl RobotHandles {
    /// Writes the generalized coordinates of every joint (and the rates for `xdot`), then runs
    /// the multibody's forward kinematics and moves the rigid bodies there. Zeroes rapier's
    /// default joint damping unless the description asks for damping.
    pub fn set_configuration(
        &self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        q: &crate::robot::Configuration,
        xdot: &Vector2<f64>,
    ) -> Result<(), ModelError> {
        let qdot = self.robot.joint_rates(q, xdot)?;
        let ids: Vec<(usize, usize)> = self
            .links
            .iter()
            .map(|(l1, l2)| {
                (
                    multibody_joints.rigid_body_link(*l1).expect("link").id,
                    multibody_joints.rigid_body_link(*l2).expect("link").id,
                )
            })
            .collect();
        let mb_index = multibody_joints
            .rigid_body_link(self.links[0].0)
            .expect("link of the multibody")
            .multibody;
        let mb = multibody_joints
            .get_multibody_mut(mb_index)
            .expect("multibody");
        // The fixed root reports free dofs until its type is refreshed: do that before writing.
        mb.forward_kinematics(bodies, true);
        let ndofs = mb.ndofs();
        // A fixed root adds no dofs; a dynamic one (a floating or mobile base) adds its three.
        let joints = 2 * self.robot.n();
        if ndofs != joints && ndofs != joints + 3 {
            return Err(ModelError::BadRobotParameter {
                field: "ground",
                reason: format!(
                    "the multibody has {ndofs} dofs, expected {joints} (fixed base) or {} (dynamic base)",
                    joints + 3
                ),
            });
        }
        let zeros = || vec![Real::default(); ndofs];
        // The root's own coordinates and velocity are left as they are.
        let (mut target, mut damping, mut current) = (zeros(), zeros(), zeros());
        let mut rates = mb.generalized_velocity().as_slice().to_vec();
        for (i, (id1, id2)) in ids.iter().enumerate() {
            for (id, value, rate, d) in [
                (*id1, q.theta(i), qdot.theta(i), self.robot.damping.active),
                (*id2, q.phi(i), qdot.phi(i), self.robot.damping.passive),
            ] {
                let link = mb.link(id).expect("link");
                let a = link.assembly_id();
                target[a] = value as Real;
                rates[a] = rate as Real;
                damping[a] = d as Real;
                current[a] = link.joint().coords()[2];
            }
        }
        let disp: Vec<Real> = target.iter().zip(&current).map(|(t, c)| t - c).collect();
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().copy_from_slice(&rates);
        mb.damping_mut().copy_from_slice(&damping);
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
        // Body velocities consistent with the generalized ones.
        for (i, (l1, l2)) in self.links.iter().enumerate() {
            let br = &self.robot.branches[i];
            let w1 = qdot.theta(i);
            let w2 = w1 + qdot.phi(i);
            let e = br.elbow_point(q.theta(i)) - br.base_point();
            let v_elbow = w1 * Vector2::new(-e[1], e[0]);
            for (h, w, v) in [(*l1, w1, Vector2::zeros()), (*l2, w2, v_elbow)] {
                let rb = &mut bodies[h];
                rb.set_linvel(to_rapier(&self.base.rotate(&v)), true);
                rb.set_angvel(w as Real, true);
            }
        }
        Ok(())
    }
}
