//! What the builder inserted: handles into the caller's sets, the description as built, and
//! the two operations on the whole robot (writing a configuration, taking it out again).

use super::builder::{JointModel, Parts, RobotJoint};
use super::rapier::prelude::*;
use super::{
    BasePose, BuiltRobot, EngineError, EngineRobot, KeptTorques, RobotBuilder, Sensors, TipWrench,
    to_rapier,
};
use crate::robot::{Configuration, Mechanism, Robot};
use nalgebra::Vector2;

/// Handles of everything the builder inserted.
#[derive(Debug, Clone)]
pub struct RobotHandles {
    robot: Robot,
    /// The payload the robot was built with, kg.
    built_payload: f64,
    base: BasePose,
    ground: RigidBodyHandle,
    owns_ground: bool,
    joints: JointModel,
    links: Vec<(RigidBodyHandle, RigidBodyHandle)>,
    base_joints: Vec<RobotJoint>,
    elbow_joints: Vec<RobotJoint>,
    closures: Vec<ImpulseJointHandle>,
    colliders: Vec<ColliderHandle>,
    branch_roots: Vec<RigidBodyHandle>,
}

impl RobotHandles {
    pub(super) fn new(
        robot: Robot,
        base: BasePose,
        ground: RigidBodyHandle,
        owns_ground: bool,
        joints: JointModel,
        parts: Parts,
    ) -> Self {
        Self {
            built_payload: robot.payload_mass(),
            robot,
            base,
            ground,
            owns_ground,
            joints,
            links: parts.links,
            base_joints: parts.base_joints,
            elbow_joints: parts.elbow_joints,
            closures: parts.closures,
            colliders: parts.colliders,
            branch_roots: parts.branch_roots,
        }
    }

    /// The description as built: its gravity is the world's, in the robot frame.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    /// Sets the point payload at the end effector to `mass` kg (finite, >= 0; 0: none) mid-run:
    /// branch 1's second link takes the combined mass properties, its velocity unchanged (the
    /// payload moves with the end effector when picked up).
    pub fn set_payload(&mut self, bodies: &mut RigidBodySet, mass: f64) -> Result<(), EngineError> {
        self.robot = self.robot.clone().with_payload_mass(mass)?;
        let (_, link2) = super::builder::link_specs(&self.robot, 0);
        if let Some(rb) = bodies.get_mut(self.links[0].1) {
            let mp = MassProperties::new(
                Vector::new(link2.com as Real, 0.0),
                link2.mass as Real,
                link2.inertia as Real,
            );
            rb.set_additional_mass_properties(mp, true);
        }
        Ok(())
    }
    /// Where the robot frame was when the robot was built.
    pub fn base(&self) -> BasePose {
        self.base
    }
    /// The multibody root (the fixed ground the builder made, or the caller's body).
    pub fn ground(&self) -> RigidBodyHandle {
        self.ground
    }
    /// `(link 1, link 2)` bodies per branch.
    pub fn links(&self) -> &[(RigidBodyHandle, RigidBodyHandle)] {
        &self.links
    }
    /// How the base and elbow joints were built.
    pub fn joint_model(&self) -> JointModel {
        self.joints
    }
    /// Active (base) joints, one per branch.
    pub fn base_joints(&self) -> &[RobotJoint] {
        &self.base_joints
    }
    /// Passive elbow joints, one per branch.
    pub fn elbow_joints(&self) -> &[RobotJoint] {
        &self.elbow_joints
    }
    /// Loop closures: branch i + 2's tip to branch 1's tip.
    pub fn closures(&self) -> &[ImpulseJointHandle] {
        &self.closures
    }
    /// Link colliders.
    pub fn colliders(&self) -> &[ColliderHandle] {
        &self.colliders
    }

    /// Takes the robot out of `world`: its links with their colliders and joints, and the
    /// ground body if the builder made it (a body of yours it was rooted at stays).
    pub fn remove(self, world: &mut PhysicsWorld) {
        for (l1, l2) in &self.links {
            world.remove_body_with_colliders(*l2, true);
            world.remove_body_with_colliders(*l1, true);
        }
        for r in &self.branch_roots {
            world.remove_body_with_colliders(*r, true);
        }
        if self.owns_ground {
            world.remove_body_with_colliders(self.ground, true);
        }
    }

    /// Puts the robot at joint angles `q` moving at joint rates `qdot`, its ground at rest: the
    /// links' poses and velocities directly (impulse joints), or the generalized coordinates of
    /// every joint followed by the multibody's forward kinematics (multibody, whose rapier
    /// default joint damping is zeroed unless the description asks for damping).
    pub(crate) fn set_joint_state(
        &self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        q: &Configuration,
        qdot: &Configuration,
    ) -> Result<(), EngineError> {
        let qdot = *qdot;
        match self.joints {
            JointModel::Impulse => self.place_links(bodies, q)?,
            JointModel::Multibody => self.set_coordinates(bodies, multibody_joints, q, &qdot)?,
        }
        self.set_body_velocities(bodies, q, &qdot)
    }

    /// The robot frame now: the ground body's pose.
    fn frame_now(&self, bodies: &RigidBodySet) -> Result<BasePose, EngineError> {
        let p = bodies
            .get(self.ground)
            .ok_or_else(|| EngineError::Rapier("the robot's ground body is gone".into()))?
            .position();
        BasePose::new(
            [p.translation.x as f64, p.translation.y as f64],
            p.rotation.angle() as f64,
        )
    }

    /// Every link body at its pose for the angles `q`, in the ground body's frame.
    fn place_links(&self, bodies: &mut RigidBodySet, q: &Configuration) -> Result<(), EngineError> {
        let frame = self.frame_now(bodies)?;
        for (i, (l1, l2)) in self.links.iter().enumerate() {
            let br = &self.robot.branches()[i];
            let (theta, phi) = (q.theta(i), q.phi(i));
            for (h, origin, angle) in [
                (*l1, br.base_point(), theta),
                (*l2, br.elbow_point(theta), theta + phi),
            ] {
                if let Some(rb) = bodies.get_mut(h) {
                    let p = to_rapier(&frame.to_world(&origin));
                    rb.set_position(Pose::new(p, (frame.angle + angle) as Real), true);
                }
            }
        }
        Ok(())
    }

    /// The multibody joints' coordinates and rates, then the multibody's forward kinematics.
    fn set_coordinates(
        &self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        q: &Configuration,
        qdot: &Configuration,
    ) -> Result<(), EngineError> {
        let ids = self.link_ids(multibody_joints)?;
        let mut trees: Vec<MultibodyIndex> = ids.iter().map(|l| l.0).collect();
        trees.dedup();
        for tree in trees {
            let branches: Vec<(usize, usize, usize)> = ids
                .iter()
                .enumerate()
                .filter(|(_, l)| l.0 == tree)
                .map(|(i, l)| (i, l.1, l.2))
                .collect();
            let mb = multibody_joints
                .get_multibody_mut(tree)
                .ok_or_else(|| EngineError::Rapier("the robot's multibody is gone".into()))?;
            // The fixed root reports free dofs until its type is refreshed: do that first.
            mb.forward_kinematics(bodies, true);
            self.check_dofs(mb.ndofs(), branches.len())?;
            self.write_coordinates(mb, &branches, q, qdot)?;
            mb.forward_kinematics(bodies, true);
            mb.update_rigid_bodies(bodies, true);
        }
        Ok(())
    }

    /// The multibody and the link ids of `(link 1, link 2)` per branch.
    fn link_ids(
        &self,
        mbj: &MultibodyJointSet,
    ) -> Result<Vec<(MultibodyIndex, usize, usize)>, EngineError> {
        let link = |h: RigidBodyHandle| {
            mbj.rigid_body_link(h)
                .copied()
                .ok_or_else(|| EngineError::Rapier("a link left the multibody".into()))
        };
        self.links
            .iter()
            .map(|(l1, l2)| {
                let (a, b) = (link(*l1)?, link(*l2)?);
                Ok((a.multibody, a.id, b.id))
            })
            .collect()
    }

    /// A fixed root adds no dofs; a dynamic one (a floating or mobile base) adds its three.
    fn check_dofs(&self, ndofs: usize, branches: usize) -> Result<(), EngineError> {
        let joints = 2 * branches;
        if ndofs != joints && ndofs != joints + 3 {
            return Err(super::error::setting(
                "ground",
                format!(
                    "the multibody has {ndofs} dofs, expected {joints} (fixed base) or {} \
                     (dynamic base)",
                    joints + 3
                ),
            ));
        }
        Ok(())
    }

    /// Joint coordinates, rates and damping; the root's own coordinates and velocity are left
    /// as they are.
    fn write_coordinates(
        &self,
        mb: &mut Multibody,
        branches: &[(usize, usize, usize)],
        q: &Configuration,
        qdot: &Configuration,
    ) -> Result<(), EngineError> {
        let ndofs = mb.ndofs();
        let zeros = || vec![Real::default(); ndofs];
        let (mut target, mut damping, mut current) = (zeros(), zeros(), zeros());
        let mut rates = mb.generalized_velocity().as_slice().to_vec();
        let d = self.robot.damping();
        for &(i, id1, id2) in branches {
            for (id, value, rate, d) in [
                (id1, q.theta(i), qdot.theta(i), d.active),
                (id2, q.phi(i), qdot.phi(i), d.passive),
            ] {
                let link = mb
                    .link(id)
                    .ok_or_else(|| EngineError::Rapier(format!("no multibody link {id}")))?;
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
        Ok(())
    }

    /// Body velocities consistent with the joint rates: each link's centre of mass moves with
    /// `v_origin + w x r_com` (rapier's linear velocity is the centre of mass's).
    fn set_body_velocities(
        &self,
        bodies: &mut RigidBodySet,
        q: &Configuration,
        qdot: &Configuration,
    ) -> Result<(), EngineError> {
        let frame = self.frame_now(bodies)?;
        let cross = |w: f64, r: Vector2<f64>| w * Vector2::new(-r[1], r[0]);
        for (i, (l1, l2)) in self.links.iter().enumerate() {
            let br = &self.robot.branches()[i];
            let (theta, phi) = (q.theta(i), q.phi(i));
            let w1 = qdot.theta(i);
            let w2 = w1 + qdot.phi(i);
            let along = |angle: f64, d: f64| d * Vector2::new(angle.cos(), angle.sin());
            let v_elbow = cross(w1, along(theta, br.a));
            let (spec1, spec2) = super::builder::link_specs(&self.robot, i);
            let v1 = cross(w1, along(theta, spec1.com));
            let v2 = v_elbow + cross(w2, along(theta + phi, spec2.com));
            for (h, w, v) in [(*l1, w1, v1), (*l2, w2, v2)] {
                if let Some(rb) = bodies.get_mut(h) {
                    rb.set_linvel(to_rapier(&frame.rotate(&v)), true);
                    rb.set_angvel(w as Real, true);
                }
            }
        }
        Ok(())
    }
}

impl BuiltRobot<2> for RobotHandles {
    type Robot = Robot;
    fn robot(&self) -> &Robot {
        RobotHandles::robot(self)
    }
    fn base(&self) -> BasePose {
        RobotHandles::base(self)
    }
    fn ground(&self) -> RigidBodyHandle {
        RobotHandles::ground(self)
    }
    fn colliders(&self) -> &[ColliderHandle] {
        RobotHandles::colliders(self)
    }
    fn read_sensors(
        &self,
        bodies: &RigidBodySet,
        previous: Option<&Sensors>,
    ) -> Result<Sensors, EngineError> {
        RobotHandles::read_sensors(self, bodies, previous)
    }
    fn apply_torques(&self, bodies: &mut RigidBodySet, tau: &[f64]) -> KeptTorques {
        RobotHandles::apply_torques(self, bodies, tau)
    }
    fn restore_torques(&self, bodies: &mut RigidBodySet, kept: &KeptTorques) {
        RobotHandles::restore_torques(self, bodies, kept)
    }
    fn add_force(
        &self,
        bodies: &mut RigidBodySet,
        f: &Vector2<f64>,
    ) -> Result<TipWrench, EngineError> {
        self.add_tip_force(bodies, f)
    }
    fn remove_wrench(&self, bodies: &mut RigidBodySet, wrench: &TipWrench) {
        RobotHandles::remove_wrench(self, bodies, wrench)
    }
    fn carry(&mut self, bodies: &mut RigidBodySet, mass: f64) -> Result<(), EngineError> {
        let total = self.built_payload + mass;
        if total != self.robot.payload_mass() {
            self.set_payload(bodies, total)?;
        }
        Ok(())
    }
    fn remove(self, world: &mut PhysicsWorld) {
        RobotHandles::remove(self, world)
    }
}

/// A point robot enters rapier as [`RobotBuilder`] says: links as dynamic bodies, base and
/// elbow joints multibody or impulse joints, branches 2..N closed on branch 1's tip.
impl EngineRobot<2> for Robot {
    type Handles = RobotHandles;
    fn insert(
        builder: RobotBuilder,
        sets: super::Sets<'_>,
        gravity: Vector2<f64>,
    ) -> Result<RobotHandles, EngineError> {
        let q0 = builder.robot.ik(&builder.x0)?;
        let qdot0 = builder
            .robot
            .joint_rates_at(&q0, &builder.x0, &builder.xdot0)?;
        builder.insert_at(sets, gravity, &q0, &qdot0)
    }
}
