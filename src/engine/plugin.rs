//! The control plugin: owns a controller, and once per physics step reads the sensors, samples
//! the law once per control period (holding the torque in between), advances the controller's
//! internal state by explicit Euler over the period, and applies the torques. It borrows the
//! caller's `RigidBodySet` for each call and never owns the world.

use super::rapier::prelude::RigidBodySet;
use super::{RobotHandles, Sensors};
use crate::control::{ControlError, ControlLoop, Observation};
use crate::robot::Configuration;

/// A controller attached to one built robot.
pub struct ControllerPlugin {
    handles: RobotHandles,
    control: ControlLoop,
    period_steps: u64,
    step: u64,
    applied: Vec<f64>,
    q_prev: Option<Configuration>,
}

impl ControllerPlugin {
    /// `period_steps` physics steps per control period (1: control every step).
    pub fn new(handles: RobotHandles, control: ControlLoop, period_steps: usize) -> Self {
        let m = handles.robot.n();
        Self {
            handles,
            control,
            period_steps: period_steps.max(1) as u64,
            step: 0,
            applied: vec![0.0; m],
            q_prev: None,
        }
    }

    /// Call before every physics step of length `dt` at time `t`: reads the sensors, then
    /// [`ControllerPlugin::act`]s on them.
    pub fn before_step(
        &mut self,
        bodies: &mut RigidBodySet,
        t: f64,
        dt: f64,
    ) -> Result<Sensors, ControlError> {
        let s = self.sense(bodies);
        self.act(bodies, &s, t, dt)?;
        Ok(s)
    }

    /// The control part of a step, on a reading the caller already has (taken since the last
    /// physics step): samples the law at control-period boundaries, advances its internal state
    /// by explicit Euler over the period, and applies the held torque.
    pub fn act(
        &mut self,
        bodies: &mut RigidBodySet,
        s: &Sensors,
        t: f64,
        dt: f64,
    ) -> Result<(), ControlError> {
        self.q_prev = Some(s.q);
        if self.step.is_multiple_of(self.period_steps) {
            let obs = Observation {
                t,
                x: s.x,
                xdot: s.xdot,
                q: s.q.as_slice(),
                qdot: s.qdot.as_slice(),
            };
            self.control.sample(&obs)?;
            self.control.advance(dt * self.period_steps as f64);
        }
        self.handles
            .apply_torques(bodies, self.control.tau(), &mut self.applied);
        self.step += 1;
        Ok(())
    }

    /// Reads the sensors without stepping the controller.
    pub fn sense(&self, bodies: &RigidBodySet) -> Sensors {
        self.handles.read_sensors(bodies, self.q_prev.as_ref())
    }
    /// The robot's handles.
    pub fn handles(&self) -> &RobotHandles {
        &self.handles
    }
    /// The controller loop (torque, weights, saturation counts).
    pub fn control(&self) -> &ControlLoop {
        &self.control
    }
    /// Removes the plugin's torques from the bodies (before dropping it).
    pub fn release(&mut self, bodies: &mut RigidBodySet) {
        let zeros = vec![0.0; self.applied.len()];
        self.handles
            .apply_torques(bodies, &zeros, &mut self.applied);
    }
}
