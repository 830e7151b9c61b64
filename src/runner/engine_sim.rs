//! A thin simulation driver for the common case: one rapier world holding the robot (and
//! anything else), the plugin, a fixed physics step and solver iterations.
#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

use super::Disturbances;
use super::analytic::check_run_settings;
use super::error::setting;
use super::{
    Fault, FaultMonitor, Limits, ModelKind, RobotState, Sample, SetupError, Simulation,
    record_sample,
};
use crate::control::ControlLoop;
use crate::engine::rapier::prelude::*;
use crate::engine::{BasePose, BuiltRobot, ControllerPlugin, EngineRobot, JointModel, Sensors};
use crate::robot::Robot;
use nalgebra::{SVector, Vector2};

/// Largest number of solver iterations a run may ask for.
pub const MAX_SOLVER_ITERATIONS: usize = 1000;

/// Engine settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineConfig {
    /// Physics step, s.
    pub dt: f64,
    /// rapier's solver iterations (1..=[`MAX_SOLVER_ITERATIONS`]).
    pub solver_iterations: usize,
    /// Physics steps per control period (>= 1).
    pub control_substeps: usize,
    /// How the robot's base and elbow joints enter rapier.
    pub joints: JointModel,
    /// rapier's stabilization (position-correction) iterations per solver iteration
    /// (0..=[`MAX_SOLVER_ITERATIONS`]; rapier's default, 1). With impulse joints and no such
    /// pass the f32 rounding at dt = 0.1 ms falls from 71 um to 13 um, but joint friction
    /// (velocity motors) is then 10x off (`examples/solver_settings`, tests/engine/joints.rs).
    pub stabilization_iterations: usize,
}

impl Default for EngineConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            solver_iterations: 4,
            control_substeps: 1,
            joints: JointModel::default(),
            stabilization_iterations: 1,
        }
    }
}

/// A rapier world with the robot and its controller.
pub struct EngineSim<R = Robot, const D: usize = 2>
where
    R: EngineRobot<D>,
{
    /// The world; add other bodies freely.
    pub world: PhysicsWorld,
    plugin: ControllerPlugin<R::Handles, D>,
    monitor: FaultMonitor,
    config: EngineConfig,
    /// cond(S) at the current reading, from the step's own singularity check.
    cond_s: f64,
    disturbances: Disturbances,
}

impl<R: EngineRobot<D>, const D: usize> EngineSim<R, D> {
    /// A new world (gravity from the robot description, turned by the base pose) holding the
    /// robot at `x0` with velocity `xdot0`.
    pub fn new(
        robot: R,
        control: ControlLoop<D>,
        x0: SVector<f64, D>,
        xdot0: SVector<f64, D>,
        base: BasePose,
        config: EngineConfig,
    ) -> Result<Self, SetupError> {
        check_run_settings(&robot, &control, config.dt, config.control_substeps)?;
        if !(1..=MAX_SOLVER_ITERATIONS).contains(&config.solver_iterations) {
            return Err(setting(
                "solver_iterations",
                format!(
                    "must be in 1..={MAX_SOLVER_ITERATIONS}, got {}",
                    config.solver_iterations
                ),
            ));
        }
        if config.stabilization_iterations > MAX_SOLVER_ITERATIONS {
            return Err(setting(
                "stabilization_iterations",
                format!(
                    "must be in 0..={MAX_SOLVER_ITERATIONS}, got {}",
                    config.stabilization_iterations
                ),
            ));
        }
        let mut world = PhysicsWorld::new();
        world.gravity = crate::engine::to_rapier(&base.rotate(&robot.gravity_vec()));
        world.integration_parameters.dt = config.dt as Real;
        world.integration_parameters.num_solver_iterations = config.solver_iterations;
        world
            .integration_parameters
            .num_internal_stabilization_iterations = config.stabilization_iterations;
        let handles = robot.build_in_world((&x0, &xdot0), base, config.joints, &mut world)?;
        let plugin =
            ControllerPlugin::new(handles, control, config.control_substeps, &world.bodies)?;
        let reading = plugin.sensors();
        let cond_s = plugin
            .handles()
            .robot()
            .singularity_at(&reading.q, &reading.x)
            .cond_s;
        Ok(Self {
            world,
            plugin,
            monitor: FaultMonitor::new(Limits::default())?,
            config,
            cond_s,
            disturbances: Disturbances::default(),
        })
    }

    /// With forces on the end effector and payloads picked up during the run.
    pub fn with_disturbances(mut self, disturbances: Disturbances) -> Self {
        self.disturbances = disturbances;
        self
    }

    /// Applies what the disturbances ask at `t`: the payload picked up so far, and the force
    /// on the end effector over the coming step (returned, to be taken off after it).
    fn disturb(&mut self, t: f64) -> Result<Option<crate::engine::TipWrench>, Fault> {
        if self.disturbances.is_empty() {
            return Ok(None);
        }
        let mass = self.disturbances.payload_at(t);
        let world = &mut self.world;
        self.plugin
            .handles_mut()
            .carry(&mut world.bodies, mass)
            .map_err(|e| Fault::from_engine(t, e))?;
        let f = self.disturbances.force_at(t);
        if f == Vector2::zeros() {
            return Ok(None);
        }
        self.plugin
            .handles()
            .add_force(&mut world.bodies, &f)
            .map(Some)
            .map_err(|e| Fault::from_engine(t, e))
    }

    /// Stops at these limits instead of the defaults.
    pub fn with_limits(mut self, limits: Limits) -> Result<Self, SetupError> {
        self.monitor = FaultMonitor::new(limits)?;
        Ok(self)
    }

    /// Time, s.
    pub fn time(&self) -> f64 {
        self.plugin.time()
    }
    /// The sensor reading after the last step.
    pub fn sensors(&self) -> &Sensors<D> {
        self.plugin.sensors()
    }
    /// The controller plugin.
    pub fn plugin(&self) -> &ControllerPlugin<R::Handles, D> {
        &self.plugin
    }
    /// The world and the plugin apart, for driving the plugin by hand (benchmarks): steps
    /// taken this way bypass the fault checks.
    pub fn parts_mut(&mut self) -> (&mut PhysicsWorld, &mut ControllerPlugin<R::Handles, D>) {
        (&mut self.world, &mut self.plugin)
    }
    /// The settings.
    pub fn config(&self) -> &EngineConfig {
        &self.config
    }

    fn state(&self) -> RobotState<D> {
        let s = self.plugin.sensors();
        RobotState {
            x: s.x,
            xdot: s.xdot,
            q: s.q,
            loop_gap: Some(s.loop_gap),
        }
    }
}

impl<R: EngineRobot<D>, const D: usize> Simulation<D> for EngineSim<R, D> {
    fn model(&self) -> ModelKind {
        ModelKind::Engine
    }
    fn dt(&self) -> f64 {
        self.config.dt
    }
    fn steps_done(&self) -> u64 {
        self.plugin.steps()
    }
    fn commanded_tau(&self) -> &[f64] {
        self.plugin.control().tau()
    }
    fn saturation(&self) -> &crate::control::SaturationStats {
        self.plugin.control().stats()
    }

    /// One physics step with the plugin around it, then the shared fault checks.
    fn step(&mut self) -> Result<(), Fault> {
        let t = self.time();
        let wrench = self.disturb(t)?;
        let stepped = self
            .plugin
            .step_at(&mut self.world, self.config.dt)
            .map(|_| ());
        if let Some(w) = &wrench {
            self.plugin
                .handles()
                .remove_wrench(&mut self.world.bodies, w);
        }
        stepped.map_err(|e| Fault::from_engine(t, e))?;
        let t = self.time();
        let state = self.state();
        let measure = self
            .plugin
            .handles()
            .robot()
            .singularity_at(&state.q, &state.x);
        self.cond_s = measure.cond_s;
        self.monitor
            .check_step(&state, &measure, self.plugin.control().state(), t)?;
        Ok(())
    }

    fn sample(&self) -> Sample<D> {
        let state = self.state();
        record_sample(
            self.time(),
            self.plugin.handles().robot(),
            &state,
            self.cond_s,
            self.plugin.control(),
        )
    }
}
