//! What the engine needs of a kind of robot, and nothing more: how it enters a rapier world
//! ([`EngineRobot`]) and what its handles then do ([`BuiltRobot`]): read its sensors, add the
//! actuator torques for one step and take them back exactly, push its end effector, carry a
//! payload, leave the world. The plugin and the engine runner are written once against these;
//! a point robot ([`crate::robot::Robot`], [`super::RobotHandles`]) and a platform robot
//! ([`crate::robot::PlatformRobot`], [`super::PlatformHandles`]) implement them.

use super::rapier::prelude::{ColliderHandle, PhysicsWorld, RigidBodyHandle, RigidBodySet};
use super::{
    BasePose, EngineError, JointModel, KeptTorques, RobotBuilder, Sensors, Sets, TipWrench,
};
use crate::robot::Mechanism;
use nalgebra::{SVector, Vector2};

/// A robot built into a rapier world: the handles of its bodies and joints and what the
/// plugin does with them at every step. Every method takes the caller's sets; none owns them.
pub trait BuiltRobot<const D: usize>: Send + Sync + 'static {
    /// The kind of robot.
    type Robot: Mechanism<D>;
    /// The description as built: its gravity is the world's, in the robot frame (and any
    /// payload carried so far).
    fn robot(&self) -> &Self::Robot;
    /// Where the robot frame was when the robot was built.
    fn base(&self) -> BasePose;
    /// The body the robot is rooted at (the fixed ground the builder made, or the caller's).
    fn ground(&self) -> RigidBodyHandle;
    /// The robot's colliders (its links', and a platform's), for contacts with the caller's
    /// bodies; empty when it was built without colliders.
    fn colliders(&self) -> &[ColliderHandle];
    /// Reads every sensor; `previous` (the last reading) keeps the angles continuous.
    fn read_sensors(
        &self,
        bodies: &RigidBodySet,
        previous: Option<&Sensors<D>>,
    ) -> Result<Sensors<D>, EngineError>;
    /// Adds `tau` (N m) at the base joints for one step and returns the torques those bodies
    /// carried before, for [`BuiltRobot::restore_torques`] after the step.
    fn apply_torques(&self, bodies: &mut RigidBodySet, tau: &[f64]) -> KeptTorques;
    /// Puts back exactly the torques [`BuiltRobot::apply_torques`] found on the bodies.
    fn restore_torques(&self, bodies: &mut RigidBodySet, kept: &KeptTorques);
    /// Adds the force `f` (N, robot frame) at the end effector (a platform's origin) for one
    /// step, and returns it as a wrench on the body that carries it, to be taken off again with
    /// [`BuiltRobot::remove_wrench`].
    fn add_force(
        &self,
        bodies: &mut RigidBodySet,
        f: &Vector2<f64>,
    ) -> Result<TipWrench, EngineError>;
    /// Takes a wrench added by [`BuiltRobot::add_force`] off again.
    fn remove_wrench(&self, bodies: &mut RigidBodySet, wrench: &TipWrench);
    /// From now on the robot carries `mass` kg (finite, >= 0) at the end effector (a
    /// platform's origin) on top of what it was built with; its velocity unchanged (the
    /// payload moves with it when picked up).
    fn carry(&mut self, bodies: &mut RigidBodySet, mass: f64) -> Result<(), EngineError>;
    /// Takes the robot out of `world` (bodies it was rooted at that are the caller's stay).
    fn remove(self, world: &mut PhysicsWorld)
    where
        Self: Sized;
}

/// A kind of robot the engine can build: how it enters a world.
pub trait EngineRobot<const D: usize>: Mechanism<D> {
    /// Its handles once built.
    type Handles: BuiltRobot<D, Robot = Self>;
    /// Inserts the robot as `builder` configures it (checked: the settings are valid) into
    /// `sets` under world gravity `gravity` (world frame, m/s^2). Called by
    /// [`RobotBuilder::build_in`]; a kind's own code, not a user's.
    fn insert(
        builder: RobotBuilder<Self, D>,
        sets: Sets<'_>,
        gravity: Vector2<f64>,
    ) -> Result<Self::Handles, EngineError>;

    /// Inserts the robot at task coordinates `state.0` moving at `state.1` (robot frame), its
    /// frame at `base` on a new fixed ground body, its base and elbow joints as `joints` says,
    /// under the world's gravity.
    fn build_in_world(
        &self,
        (x0, xdot0): (&SVector<f64, D>, &SVector<f64, D>),
        base: BasePose,
        joints: JointModel,
        world: &mut PhysicsWorld,
    ) -> Result<Self::Handles, EngineError> {
        RobotBuilder::new(self.clone(), *x0)
            .velocity(*xdot0)
            .base_pose(base)
            .joints(joints)
            .build(world)
    }
}
