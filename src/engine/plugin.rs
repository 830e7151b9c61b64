//! The control plugin: owns a controller, and once per physics step reads the sensors, samples
//! the law once per control period (holding the torque in between), advances the controller's
//! internal state by explicit Euler over the period, and applies the torques for exactly that
//! step. It borrows the caller's world (or sets) for each call and never owns them: its two
//! halves, [`ControllerPlugin::before_step`] and [`ControllerPlugin::after_step`], go around
//! the caller's own `PhysicsPipeline::step`, so any number of robots share one world. Written
//! once for every kind of robot ([`EngineRobot`]): a point robot and a platform robot drop
//! into a world the same way.

use super::error::setting;
use super::rapier::prelude::{PhysicsWorld, RigidBodySet};
use super::{BuiltRobot, EngineError, KeptTorques, RobotHandles, Sensors};
use crate::control::{ControlLoop, Observation};
use crate::robot::Mechanism;

/// A controller attached to one built robot, whose handles are `H` (a point robot's
/// [`RobotHandles`], a platform robot's [`super::PlatformHandles`]) and whose task coordinates
/// have dimension `D`.
pub struct ControllerPlugin<H = RobotHandles, const D: usize = 2>
where
    H: BuiltRobot<D>,
{
    handles: H,
    control: ControlLoop<D>,
    period_steps: u64,
    steps: u64,
    clock: Clock,
    reading: Sensors<D>,
    /// The torques the pushed bodies carried before the current step, between
    /// `before_step` and `after_step`.
    kept: Option<KeptTorques>,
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

impl<H: BuiltRobot<D>, const D: usize> ControllerPlugin<H, D> {
    /// `period_steps` physics steps per control period (1: control every step). `bodies` is
    /// the set the robot was built in: the first reading is taken from it.
    pub fn new(
        handles: H,
        control: ControlLoop<D>,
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
            kept: None,
        })
    }

    /// One step of `world` with the robot under control: [`ControllerPlugin::before_step`],
    /// the world's own step (its `dt`), [`ControllerPlugin::after_step`].
    pub fn step(&mut self, world: &mut PhysicsWorld) -> Result<&Sensors<D>, EngineError> {
        let dt = world.integration_parameters.dt as f64;
        self.step_at(world, dt)
    }

    /// As [`ControllerPlugin::step`] with the world's `dt` as the caller knows it in f64 (in
    /// the f32 build the world stores a rounded value).
    pub fn step_at(
        &mut self,
        world: &mut PhysicsWorld,
        dt: f64,
    ) -> Result<&Sensors<D>, EngineError> {
        self.before_step(&mut world.bodies, dt)?;
        world.step();
        self.after_step(&mut world.bodies)
    }

    /// The first half of a step in the caller's own loop, just before their
    /// `PhysicsPipeline::step` of length `dt` s: at a control-period boundary the law is
    /// evaluated on the last reading and its internal state advanced over the period; then the
    /// torque for this step is added at the base joints (`+tau_i` on link 1 of branch i, the
    /// reaction on a dynamic ground), the torques the bodies already carried kept aside.
    /// Every `before_step` needs its [`ControllerPlugin::after_step`] after the physics step.
    pub fn before_step(&mut self, bodies: &mut RigidBodySet, dt: f64) -> Result<(), EngineError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(setting("dt", format!("must be finite and > 0, got {dt}")));
        }
        if self.kept.is_some() {
            return Err(setting(
                "before_step",
                "called twice: the last step's after_step is missing",
            ));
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
        self.kept = Some(self.handles.apply_torques(bodies, tau));
        Ok(())
    }

    /// The second half, just after the caller's physics step: every body the plugin pushed
    /// gets back exactly the torque it had before [`ControllerPlugin::before_step`] (the
    /// caller's own torques are never touched by round-off), and the sensors are read.
    pub fn after_step(&mut self, bodies: &mut RigidBodySet) -> Result<&Sensors<D>, EngineError> {
        let kept = self.kept.take().ok_or_else(|| {
            setting(
                "after_step",
                "called without before_step: the plugin applied no torque to this step",
            )
        })?;
        self.handles.restore_torques(bodies, &kept);
        self.steps += 1;
        self.reading = self.handles.read_sensors(bodies, Some(&self.reading))?;
        Ok(&self.reading)
    }

    /// At a control-period boundary: evaluates the law on the current reading and advances its
    /// internal state by explicit Euler over the period.
    fn control_sample(&mut self, dt: f64) -> Result<(), EngineError> {
        if self.steps.is_multiple_of(self.period_steps) {
            let s = &self.reading;
            let t = self.time();
            let reference = self.control.target().reference(t);
            let obs = Observation::new(t, (s.x, s.xdot), (s.q, s.qdot), reference);
            self.control.sample(&obs)?;
            self.control.advance(dt * self.period_steps as f64);
        }
        Ok(())
    }

    /// The reading after the last step (or at construction).
    pub fn sensors(&self) -> &Sensors<D> {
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
    pub fn handles(&self) -> &H {
        &self.handles
    }
    /// The robot's handles, to change the robot mid-run ([`BuiltRobot::carry`]).
    pub fn handles_mut(&mut self) -> &mut H {
        &mut self.handles
    }
    /// The controller loop (torque, weights, saturation counts).
    pub fn control(&self) -> &ControlLoop<D> {
        &self.control
    }
    /// Takes the robot out of `world` and gives the controller back.
    pub fn remove(self, world: &mut PhysicsWorld) -> ControlLoop<D> {
        self.handles.remove(world);
        self.control
    }
}
