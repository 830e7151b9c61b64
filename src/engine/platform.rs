//! Inserts a [`PlatformRobot`] into a caller's rapier world and reads it back.
//!
//! The branches are built as a point robot's ([`RobotBuilder`]: every link a dynamic body with
//! the description's mass properties, the base and elbow joints multibody joints by default or
//! revolute impulse joints), left open, and each closed onto the platform by a revolute impulse
//! joint between its last link's tip and its attachment point. The platform is one dynamic body
//! whose origin is the platform frame's (mass, centre of mass and inertia exactly the
//! description's), with a massless convex collider through the attachment points.

use super::builder::{JointModel, RobotBuilder, Sets};
use super::error::setting;
use super::rapier::prelude::*;
use super::sensors::body;
use super::{
    BasePose, BuiltRobot, EngineError, EngineRobot, KeptTorques, RobotHandles, Sensors, TipWrench,
    from_rapier, to_rapier,
};
use crate::robot::{Mechanism, PlatformPose, PlatformRobot, wrap_to_pi};
use nalgebra::{Vector2, Vector3};

/// Configures the insertion of a platform robot: [`RobotBuilder`] at `D = 3`, its task
/// coordinates the platform's pose `(x, y, psi)` (m, m, rad) and its twist.
pub type PlatformBuilder = RobotBuilder<PlatformRobot, 3>;

/// A platform robot enters rapier as [`RobotBuilder`] says: its branches as a point robot's
/// open chains, the platform a dynamic body, each branch closed on it by a revolute joint.
impl EngineRobot<3> for PlatformRobot {
    type Handles = PlatformHandles;
    fn insert(
        builder: PlatformBuilder,
        sets: Sets<'_>,
        gravity: Vector2<f64>,
    ) -> Result<PlatformHandles, EngineError> {
        let Sets {
            bodies,
            colliders,
            impulse_joints,
            multibody_joints,
        } = sets;
        let g = builder.frame(bodies)?.unrotate(&gravity);
        let robot = builder.robot.with_gravity([g[0], g[1]])?;
        let (x0, xdot0) = (builder.x0, builder.xdot0);
        let q0 = robot.ik(&x0)?;
        let qdot0 = robot.joint_rates_at(&q0, &x0, &xdot0)?;
        let chains = builder.open_chains(robot.chains()?).insert_at(
            Sets {
                bodies: &mut *bodies,
                colliders: &mut *colliders,
                impulse_joints: &mut *impulse_joints,
                multibody_joints: &mut *multibody_joints,
            },
            gravity,
            &q0,
            &qdot0,
        )?;
        let (platform, platform_collider) =
            insert_platform(&robot, bodies, colliders, builder.collider_groups());
        let in_tree = builder.joints == JointModel::Multibody;
        let closures = join_platform(
            &robot,
            &chains,
            platform,
            in_tree,
            impulse_joints,
            multibody_joints,
        )?;
        let colliders = chains
            .colliders()
            .iter()
            .copied()
            .chain(platform_collider)
            .collect();
        let handles = PlatformHandles {
            unloaded: robot.clone(),
            robot,
            chains,
            platform,
            colliders,
            closures,
            carried: 0.0,
        };
        if in_tree {
            handles.set_platform_coordinate(bodies, multibody_joints, &x0, &xdot0)?;
        }
        handles.set_platform_state(bodies, &x0, &xdot0)?;
        Ok(handles)
    }
}

/// The platform body with the description's mass properties and, with colliders, a
/// massless convex polygon through the attachment points (its handle).
fn insert_platform(
    robot: &PlatformRobot,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    groups: Option<InteractionGroups>,
) -> (RigidBodyHandle, Option<ColliderHandle>) {
    let p = robot.platform();
    let mp = MassProperties::new(
        to_rapier(&Vector2::from(p.com)),
        p.mass as Real,
        p.inertia as Real,
    );
    let h = bodies.insert(
        RigidBodyBuilder::dynamic()
            .additional_mass_properties(mp)
            .can_sleep(false),
    );
    let Some(groups) = groups else {
        return (h, None);
    };
    let points: Vec<Vector> = robot
        .platform_branches()
        .iter()
        .map(|b| to_rapier(&Vector2::from(b.attach)))
        .collect();
    let collider = ColliderBuilder::convex_hull(&points)
        .map(|c| colliders.insert_with_parent(c.density(0.0).collision_groups(groups), h, bodies));
    (h, collider)
}

/// Joins the platform to the branches: with multibody joints it hangs from branch 1's tip in
/// that branch's tree and branches 2..k close on it by impulse joints; with impulse joints
/// every branch closes on it so (see [`PlatformHandles`]). The impulse joints, in branch order.
fn join_platform(
    robot: &PlatformRobot,
    chains: &RobotHandles,
    platform: RigidBodyHandle,
    in_tree: bool,
    impulse_joints: &mut ImpulseJointSet,
    multibody_joints: &mut MultibodyJointSet,
) -> Result<Vec<ImpulseJointHandle>, EngineError> {
    let first = if in_tree {
        let (_, tip_link) = chains.links()[0];
        let joint = closure_joint(&robot.platform_branches()[0]);
        multibody_joints
            .insert(tip_link, platform, joint, true)
            .ok_or_else(|| EngineError::Rapier("the platform's joint was refused".into()))?;
        1
    } else {
        0
    };
    Ok(close_on_platform(
        robot,
        chains,
        platform,
        impulse_joints,
        first,
    ))
}

/// The revolute joint between a branch's last link (at its tip) and the platform (at the
/// branch's attachment point), contacts off.
fn closure_joint(br: &crate::robot::PlatformBranch) -> RevoluteJointBuilder {
    RevoluteJointBuilder::new()
        .local_anchor1(to_rapier(&Vector2::new(br.links.b, 0.0)))
        .local_anchor2(to_rapier(&Vector2::from(br.attach)))
        .contacts_enabled(false)
}

/// Branches `first..k` closed on the platform by revolute impulse joints.
fn close_on_platform(
    robot: &PlatformRobot,
    chains: &RobotHandles,
    platform: RigidBodyHandle,
    impulse_joints: &mut ImpulseJointSet,
    first: usize,
) -> Vec<ImpulseJointHandle> {
    robot
        .platform_branches()
        .iter()
        .zip(chains.links())
        .skip(first)
        .map(|(br, (_, l2))| impulse_joints.insert(*l2, platform, closure_joint(br), true))
        .collect()
}

/// Handles of everything [`PlatformBuilder`] inserted.
///
/// With [`JointModel::Multibody`] the platform is a link of branch 1's multibody, hung from its
/// tip by a multibody revolute joint, and branches 2..k close on it by impulse joints (as a
/// point robot's branches close on branch 1's tip): rapier 0.36 transmits no torque to a free
/// body through an impulse joint whose other body is a multibody link, so a free platform
/// closed that way would never turn. With [`JointModel::Impulse`] every branch closes on the
/// free platform body by an impulse joint.
#[derive(Debug, Clone)]
pub struct PlatformHandles {
    robot: PlatformRobot,
    /// The robot without payload.
    unloaded: PlatformRobot,
    chains: RobotHandles,
    platform: RigidBodyHandle,
    closures: Vec<ImpulseJointHandle>,
    /// The links' colliders and the platform's.
    colliders: Vec<ColliderHandle>,
    /// The payload on the platform, kg.
    carried: f64,
}

impl PlatformHandles {
    /// The description as built: its gravity is the world's, in the robot frame.
    pub fn robot(&self) -> &PlatformRobot {
        &self.robot
    }
    /// The branches as built (links, base and elbow joints, ground), without closures.
    pub fn chains(&self) -> &RobotHandles {
        &self.chains
    }
    /// The platform body.
    pub fn platform(&self) -> RigidBodyHandle {
        self.platform
    }
    /// The revolute impulse joints closing each branch on the platform, in branch order.
    pub fn closures(&self) -> &[ImpulseJointHandle] {
        &self.closures
    }

    /// The platform's joint coordinate in branch 1's multibody: its angle from branch 1's last
    /// link, `psi - (theta_1 + phi_1)`, and that angle's rate, rapier's default damping off.
    fn set_platform_coordinate(
        &self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        x: &PlatformPose,
        xdot: &Vector3<f64>,
    ) -> Result<(), EngineError> {
        let q = self.robot.ik(x)?;
        let rates = self.robot.joint_rates_at(&q, x, xdot)?;
        let angle = x[2] - q.theta(0) - q.phi(0);
        let rate = xdot[2] - rates.theta(0) - rates.phi(0);
        let gone = || EngineError::Rapier("the platform left its multibody".into());
        let link = *multibody_joints
            .rigid_body_link(self.platform)
            .ok_or_else(gone)?;
        let mb = multibody_joints
            .get_multibody_mut(link.multibody)
            .ok_or_else(gone)?;
        mb.forward_kinematics(bodies, true);
        let (a, current) = {
            let l = mb.link(link.id).ok_or_else(gone)?;
            (l.assembly_id(), l.joint().coords()[2])
        };
        let mut displacement = vec![Real::default(); mb.ndofs()];
        displacement[a] = wrap_to_pi(angle - current as f64) as Real;
        mb.apply_displacements(&displacement);
        mb.generalized_velocity_mut()[a] = rate as Real;
        mb.damping_mut()[a] = 0.0;
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
        Ok(())
    }

    /// The platform body at pose `x` moving at twist `xdot` (robot frame).
    fn set_platform_state(
        &self,
        bodies: &mut RigidBodySet,
        x: &PlatformPose,
        xdot: &Vector3<f64>,
    ) -> Result<(), EngineError> {
        let frame = self.chains.base();
        let com = Vector2::from(self.robot.platform().com);
        let v_com = self.robot.platform_point_velocity(&com, x, xdot);
        let rb = bodies
            .get_mut(self.platform)
            .ok_or_else(|| EngineError::Rapier("the platform body is gone".into()))?;
        let origin = to_rapier(&frame.to_world(&Vector2::new(x[0], x[1])));
        rb.set_position(Pose::new(origin, (frame.angle + x[2]) as Real), true);
        rb.set_linvel(to_rapier(&frame.rotate(&v_com)), true);
        rb.set_angvel(xdot[2] as Real, true);
        Ok(())
    }

    /// Reads every sensor; `previous` (the last reading) keeps the angles continuous.
    pub fn read_sensors(
        &self,
        bodies: &RigidBodySet,
        previous: Option<&Sensors<3>>,
    ) -> Result<Sensors<3>, EngineError> {
        let (q, qdot) = self.chains.read_joints(bodies, previous.map(|p| &p.q))?;
        let g = body(bodies, self.chains.ground())?;
        let ag = g.rotation().angle() as f64;
        let p = body(bodies, self.platform)?;
        let origin = p.translation();
        let to_robot = |v: Vector| super::frame::rotate(-ag, &from_rapier(v));
        let position = to_robot(origin - g.translation());
        let mut psi = wrap_to_pi(p.rotation().angle() as f64 - ag);
        if let Some(prev) = previous {
            psi = prev.x[2] + wrap_to_pi(psi - prev.x[2]);
        }
        // rapier's linear velocity is the centre of mass's; the centre is the description's.
        let com = p.position() * to_rapier(&Vector2::from(self.robot.platform().com));
        let v_origin = p.linvel() + p.angvel() * (origin - com).perp();
        let v = to_robot(v_origin - g.velocity_at_point(origin));
        let spin = (p.angvel() - g.angvel()) as f64;
        let mut loop_gap = 0.0f64;
        for (br, (_, l2)) in self
            .robot
            .platform_branches()
            .iter()
            .zip(self.chains.links())
        {
            let tip = body(bodies, *l2)?.position() * Vector::new(br.links.b as Real, 0.0);
            let attach = p.position() * to_rapier(&Vector2::from(br.attach));
            loop_gap = loop_gap.max((tip - attach).length() as f64);
        }
        Ok(Sensors {
            x: Vector3::new(position[0], position[1], psi),
            xdot: Vector3::new(v[0], v[1], spin),
            q,
            qdot,
            loop_gap,
        })
    }

    /// Adds `f` (N, robot frame) at the platform's origin for one step: the force and its
    /// moment about the centre of mass, returned to be taken off again after the step.
    pub fn add_origin_force(
        &self,
        bodies: &mut RigidBodySet,
        f: &Vector2<f64>,
    ) -> Result<TipWrench, EngineError> {
        if !f.iter().all(|v| v.is_finite()) {
            return Err(setting("force", "must be finite (N)"));
        }
        let fw = self.chains.base().rotate(f);
        let rb = body(bodies, self.platform)?;
        let r = from_rapier(rb.translation()) - from_rapier(rb.center_of_mass());
        let wrench = TipWrench {
            link: self.platform,
            force: fw,
            torque: r.x * fw.y - r.y * fw.x,
        };
        wrench.apply(bodies, 1.0);
        Ok(wrench)
    }

    /// The platform carries a point payload of `mass` kg at its origin from now on, on top of
    /// what it was built with (its mass properties combined; its velocity unchanged).
    pub fn set_payload(&mut self, bodies: &mut RigidBodySet, mass: f64) -> Result<(), EngineError> {
        let robot = self.unloaded.with_payload(mass)?;
        let p = robot.platform();
        let mp = MassProperties::new(
            to_rapier(&Vector2::from(p.com)),
            p.mass as Real,
            p.inertia as Real,
        );
        let rb = bodies
            .get_mut(self.platform)
            .ok_or_else(|| EngineError::Rapier("the platform body is gone".into()))?;
        rb.set_additional_mass_properties(mp, true);
        self.robot = robot;
        self.carried = mass;
        Ok(())
    }

    /// Takes the robot out of `world`: the platform, the links with their joints and the
    /// ground bodies the builder made.
    pub fn remove(self, world: &mut PhysicsWorld) {
        world.remove_body_with_colliders(self.platform, true);
        self.chains.remove(world);
    }
}

impl BuiltRobot<3> for PlatformHandles {
    type Robot = PlatformRobot;
    fn robot(&self) -> &PlatformRobot {
        PlatformHandles::robot(self)
    }
    fn base(&self) -> BasePose {
        self.chains.base()
    }
    fn ground(&self) -> RigidBodyHandle {
        self.chains.ground()
    }
    fn colliders(&self) -> &[ColliderHandle] {
        &self.colliders
    }
    fn read_sensors(
        &self,
        bodies: &RigidBodySet,
        previous: Option<&Sensors<3>>,
    ) -> Result<Sensors<3>, EngineError> {
        PlatformHandles::read_sensors(self, bodies, previous)
    }
    fn apply_torques(&self, bodies: &mut RigidBodySet, tau: &[f64]) -> KeptTorques {
        self.chains.apply_torques(bodies, tau)
    }
    fn restore_torques(&self, bodies: &mut RigidBodySet, kept: &KeptTorques) {
        self.chains.restore_torques(bodies, kept)
    }
    fn add_force(
        &self,
        bodies: &mut RigidBodySet,
        f: &Vector2<f64>,
    ) -> Result<TipWrench, EngineError> {
        self.add_origin_force(bodies, f)
    }
    fn remove_wrench(&self, bodies: &mut RigidBodySet, wrench: &TipWrench) {
        wrench.apply(bodies, -1.0);
    }
    fn carry(&mut self, bodies: &mut RigidBodySet, mass: f64) -> Result<(), EngineError> {
        if mass != self.carried {
            self.set_payload(bodies, mass)?;
        }
        Ok(())
    }
    fn remove(self, world: &mut PhysicsWorld) {
        PlatformHandles::remove(self, world)
    }
}
