//! Sensors and actuators of a built robot, in the robot frame (the ground body's frame).
//!
//! `X` and `X'` are measured at the end effector itself (the paper's Remark 7: by a camera, not
//! by forward kinematics): the tip point of branch 1's last link. Joint angles come from relative
//! link orientations and are kept continuous against the previous reading.

use super::frame::rotate;
use super::rapier::prelude::*;
use super::{EngineError, RobotHandles, from_rapier};
use crate::robot::{Configuration, Mechanism, wrap_to_pi};
use nalgebra::{SVector, Vector2};

/// One reading of a robot's sensors (robot frame), its task coordinates of dimension `D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors<const D: usize = 2> {
    /// The task coordinates, measured on the end effector (a platform's pose on the platform
    /// body, `psi` continuous along the run), m (rad).
    pub x: SVector<f64, D>,
    /// Their rates (a platform's twist: its origin's velocity and spin), m/s (rad/s).
    pub xdot: SVector<f64, D>,
    /// Joint angles `[theta.., phi..]`.
    pub q: Configuration,
    /// Joint rates.
    pub qdot: Configuration,
    /// Largest distance between two points the loop closures hold together (branch 1's tip
    /// and another branch's; a branch's tip and its attachment point on the platform), m.
    pub loop_gap: f64,
}

pub(super) fn body(bodies: &RigidBodySet, h: RigidBodyHandle) -> Result<&RigidBody, EngineError> {
    bodies
        .get(h)
        .ok_or_else(|| EngineError::Rapier("a body of the robot was removed from the set".into()))
}

impl RobotHandles {
    fn tip_world(&self, bodies: &RigidBodySet, branch: usize) -> Result<Vector, EngineError> {
        let rb = body(bodies, self.links()[branch].1)?;
        Ok(rb.position() * Vector::new(self.robot().branches()[branch].b as Real, 0.0))
    }

    /// Reads every sensor; `previous` (the last reading) keeps the angles continuous.
    pub fn read_sensors(
        &self,
        bodies: &RigidBodySet,
        previous: Option<&Sensors>,
    ) -> Result<Sensors, EngineError> {
        self.read_point(bodies, previous.map(|p| &p.q))
    }

    /// The point robot's reading, in one piece (the plugin's hot path: split in two it cost
    /// the plugin's step 7-9 %), `previous_q` keeping the angles continuous.
    fn read_point(
        &self,
        bodies: &RigidBodySet,
        previous_q: Option<&Configuration>,
    ) -> Result<Sensors, EngineError> {
        let g = body(bodies, self.ground())?;
        let (ag, wg) = (g.rotation().angle() as f64, g.angvel() as f64);
        let n = self.robot().n();
        let mut q = Configuration::zeros(n)?;
        let mut qd = Configuration::zeros(n)?;
        for (i, (l1, l2)) in self.links().iter().enumerate() {
            let (b1, b2) = (body(bodies, *l1)?, body(bodies, *l2)?);
            let a1 = b1.rotation().angle() as f64;
            let a2 = b2.rotation().angle() as f64;
            q.set(i, a1 - ag, a2 - a1);
            qd.set(
                i,
                b1.angvel() as f64 - wg,
                (b2.angvel() - b1.angvel()) as f64,
            );
        }
        match previous_q {
            Some(p) => q.unwrap_near(p),
            // Principal values, as the inverse kinematics gives them.
            None => q
                .as_mut_slice()
                .iter_mut()
                .for_each(|v| *v = wrap_to_pi(*v)),
        }
        let tip = self.tip_world(bodies, 0)?;
        let tip_body = body(bodies, self.links()[0].1)?;
        let to_robot = |v: Vector| rotate(-ag, &from_rapier(v));
        let x = to_robot(tip - g.translation());
        // rapier's linear velocity is the centre of mass's; the centre is taken from the
        // description rather than from rapier, which knows it only after a first step.
        let com = super::builder::link_specs(self.robot(), 0).1.com;
        let tip_com = tip_body.position() * Vector::new(com as Real, 0.0);
        let v_tip = tip_body.linvel() + tip_body.angvel() * (tip - tip_com).perp();
        let xdot = to_robot(v_tip - g.velocity_at_point(tip));
        let mut loop_gap = 0.0f64;
        for i in 1..n {
            loop_gap = loop_gap.max((self.tip_world(bodies, i)? - tip).length() as f64);
        }
        Ok(Sensors {
            x,
            xdot,
            q,
            qdot: qd,
            loop_gap,
        })
    }

    /// The joint angles and rates alone (what a platform robot's branches report; their tips
    /// are read against the platform instead), from the point robot's reading so that it stays
    /// one piece of code.
    pub(crate) fn read_joints(
        &self,
        bodies: &RigidBodySet,
        previous: Option<&Configuration>,
    ) -> Result<(Configuration, Configuration), EngineError> {
        self.read_point(bodies, previous).map(|s| (s.q, s.qdot))
    }

    /// Adds `tau` (N m) at the base joints, `+tau_i` on link 1 of branch i and the reaction
    /// `-sum tau_i` on the ground body when it is dynamic, and returns the torques those bodies
    /// carried before, for [`RobotHandles::restore_torques`] after the step.
    pub(crate) fn apply_torques(&self, bodies: &mut RigidBodySet, tau: &[f64]) -> KeptTorques {
        let mut kept = KeptTorques::default();
        let mut reaction = 0.0;
        for (i, ((l1, _), t)) in self.links().iter().zip(tau).enumerate() {
            if let Some(rb) = bodies.get_mut(*l1) {
                kept.links[i] = rb.user_torque();
                rb.add_torque(*t as Real, true);
            }
            reaction -= t;
        }
        kept.n = tau.len().min(kept.links.len());
        if let Some(g) = bodies.get_mut(self.ground())
            && g.is_dynamic()
        {
            kept.ground = Some(g.user_torque());
            g.add_torque(reaction as Real, true);
        }
        kept
    }

    /// Puts back exactly the torques [`RobotHandles::apply_torques`] found on the bodies.
    pub(crate) fn restore_torques(&self, bodies: &mut RigidBodySet, kept: &KeptTorques) {
        let mut set = |h: RigidBodyHandle, torque: Real| {
            if let Some(rb) = bodies.get_mut(h) {
                rb.reset_torques(false);
                rb.add_torque(torque, false);
            }
        };
        for ((l1, _), t) in self.links().iter().zip(&kept.links[..kept.n]) {
            set(*l1, *t);
        }
        if let Some(t) = kept.ground {
            set(self.ground(), t);
        }
    }

    /// Adds `f` (N, robot frame) at the end effector (branch 1's tip) to that link as a force
    /// and a torque about its centre of mass, and returns them so that exactly the same can be
    /// taken off after the step with [`RobotHandles::remove_wrench`] (the body moves meanwhile).
    pub fn add_tip_force(
        &self,
        bodies: &mut RigidBodySet,
        f: &Vector2<f64>,
    ) -> Result<TipWrench, EngineError> {
        let ag = body(bodies, self.ground())?.rotation().angle() as f64;
        let tip = self.tip_world(bodies, 0)?;
        let link = self.links()[0].1;
        let rb = body(bodies, link)?;
        let r = from_rapier(tip) - from_rapier(rb.center_of_mass());
        let fw = rotate(ag, f);
        let wrench = TipWrench {
            link,
            force: fw,
            torque: r.x * fw.y - r.y * fw.x,
        };
        self.apply_wrench(bodies, &wrench, 1.0);
        Ok(wrench)
    }

    /// Takes a wrench added by [`RobotHandles::add_tip_force`] off again.
    pub fn remove_wrench(&self, bodies: &mut RigidBodySet, wrench: &TipWrench) {
        self.apply_wrench(bodies, wrench, -1.0);
    }

    fn apply_wrench(&self, bodies: &mut RigidBodySet, w: &TipWrench, sign: f64) {
        w.apply(bodies, sign);
    }
}

/// A force and torque added to one body for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipWrench {
    pub(super) link: RigidBodyHandle,
    pub(super) force: Vector2<f64>,
    pub(super) torque: f64,
}

/// The torques the bodies a plugin pushes carried before its step (what
/// [`super::BuiltRobot::restore_torques`] puts back).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KeptTorques {
    links: [Real; crate::robot::MAX_BRANCHES],
    n: usize,
    ground: Option<Real>,
}

impl TipWrench {
    /// Adds `sign` times the wrench to its body.
    pub(super) fn apply(&self, bodies: &mut RigidBodySet, sign: f64) {
        if let Some(rb) = bodies.get_mut(self.link) {
            rb.add_force(super::to_rapier(&(sign * self.force)), true);
            rb.add_torque((sign * self.torque) as Real, true);
        }
    }
}
