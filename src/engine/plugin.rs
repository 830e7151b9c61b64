//! The control plugin: owns a controller, and once per physics step reads the sensors, samples
//! the law once per control period (holding the torque in between), advances the controller's
//! internal state by explicit Euler over the period, and applies the torques for exactly that
//! step. It borrows the caller's world (or sets) for each call and never owns them.

use super::error::setting;
use super::rapier::prelude::{PhysicsWorld, RigidBodySet};
use super::{EngineError, RobotHandles, Sensors};
use crate::control::{ControlLoop, Observation};

/// A controller attached to one built robot.
pub struct ControllerPlugin {
    handles: RobotHandles,
    control: ControlLoop,
    period_steps: u64,
    steps: u64,
    clock: Clock,
    reading: Sensors,
}

/// The plugin's time: `t0 + (k - k0) dt` since the last change of `dt`, so that a constant step
/// gives `k dt` exactly as the analytic runner counts it, not a growing sum of rounded steps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Clock {
    t0: f64,
    k0: u64,
    dt: f64,
}

impl Clock {
    fn time(&self, k: u64) -> f64 {
        self.t0 + (k - self.k0) as f64 * self.dt
    }
    /// Before step `k` of length `dt`.
    fn set_step(&mut self, k: u64, dt: f64) {
        if dt != self.dt {
            *self = Clock {
                t0: self.time(k),
                k0: k,
                dt,
            };
        }
    }
}

impl ControllerPlugin {
    /// `period_steps` physics steps per control period (1: control every step). `bodies` is
    /// the set the robot was built in: the first reading is taken from it.
    pub fn new(
        handles: RobotHandles,
        control: ControlLoop,
        period_steps: usize,
        bodies: &RigidBodySet,
    ) -> Result<Self, EngineError> {
        if period_steps == 0 {
            return Err(setting("period_steps", "must be at least 1"));
        }
        let n = handles.robot().n();
        if control.actuators() != n {
            return Err(setting(
                "control",
                format!(
                    "the law drives {} actuators, the robot has {n}",
                    control.actuators()
                ),
            ));
        }
        let reading = handles.read_sensors(bodies, None)?;
        Ok(Self {
            handles,
            control,
            period_steps: period_steps as u64,
            steps: 0,
            clock: Clock::default(),
            reading,
        })
    }

    /// One step of `world` with the robot under control: the law at control-period boundaries
    /// (on the reading after the last step), the torque applied for this step only, the
    /// world's step (its own `dt`), then the new reading.
    pub fn step(&mut self, world: &mut PhysicsWorld) -> Result<&Sensors, EngineError> {
        let dt = world.integration_parameters.dt as f64;
        self.step_at(world, dt)
    }

    /// As [`ControllerPlugin::step`] with the world's `dt` as the caller knows it in f64 (in
    /// the f32 build the world stores a rounded value).
    pub fn step_at(&mut self, world: &mut PhysicsWorld, dt: f64) -> Result<&Sensors, EngineError> {
        self.before_physics(&mut world.bodies, dt)?;
        world.step();
        self.after_physics(&mut world.bodies)
    }

    /// As [`ControllerPlugin::step`] for callers who run their own pipeline on split sets:
    /// `physics_step` must take one step of length `dt` on the bodies it is given.
    pub fn step_with(
        &mut self,
        bodies: &mut RigidBodySet,
        dt: f64,
        physics_step: impl FnOnce(&mut RigidBodySet),
    ) -> Result<&Sensors, EngineError> {
        self.before_physics(bodies, dt)?;
        physics_step(bodies);
        self.after_physics(bodies)
    }

    fn before_physics(&mut self, bodies: &mut RigidBodySet, dt: f64) -> Result<(), EngineError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(setting("dt", format!("must be finite and > 0, got {dt}")));
        }
        self.clock.set_step(self.steps, dt);
        self.control_sample(dt)?;
        let rates = self
            .control
            .drives_need_rates()
            .then_some(self.reading.qdot);
        let tau = self.control.actuate(rates.as_ref().map(|q| q.active()), dt);
        if !tau.iter().all(|t| t.is_finite()) {
            return Err(EngineError::NonFiniteTorque(tau.to_vec()));
        }
        self.handles.add_torques(bodies, tau, 1.0);
        Ok(())
    }

    fn after_physics(&mut self, bodies: &mut RigidBodySet) -> Result<&Sensors, EngineError> {
        self.handles
            .add_torques(bodies, self.control.applied(), -1.0);
        self.steps += 1;
        self.reading = self.handles.read_sensors(bodies, Some(&self.reading.q))?;
        Ok(&self.reading)
    }

    /// At a control-period boundary: evaluates the law on the current reading and advances its
    /// internal state by explicit Euler over the period.
    fn control_sample(&mut self, dt: f64) -> Result<(), EngineError> {
        if self.steps.is_multiple_of(self.period_steps) {
            let s = &self.reading;
            let t = self.time();
            let obs = Observation {
                t,
                x: s.x,
                xdot: s.xdot,
                q: s.q,
                qdot: s.qdot,
                reference: self.control.target().reference(t),
                joint_trig: None,
            };
            self.control.sample(&obs)?;
            self.control.advance(dt * self.period_steps as f64);
        }
        Ok(())
    }

    /// The reading after the last step (or at construction).
    pub fn sensors(&self) -> &Sensors {
        &self.reading
    }
    /// The plugin's clock: the sum of the steps taken, s.
    pub fn time(&self) -> f64 {
        self.clock.time(self.steps)
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// The robot's handles.
    pub fn handles(&self) -> &RobotHandles {
        &self.handles
    }
    /// The robot's handles, to change the robot mid-run ([`RobotHandles::set_payload`]).
    pub fn handles_mut(&mut self) -> &mut RobotHandles {
        &mut self.handles
    }
    /// The controller loop (torque, weights, saturation counts).
    pub fn control(&self) -> &ControlLoop {
        &self.control
    }
    /// Takes the robot out of `world` and gives the controller back.
    pub fn remove(self, world: &mut PhysicsWorld) -> ControlLoop {
        self.handles.remove(world);
        self.control
    }
}
