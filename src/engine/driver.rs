//! A thin simulation driver for the common case: one rapier world holding the robot (and
//! anything else), the plugin, a fixed physics step and solver iterations.

use super::rapier::prelude::*;
use super::{BasePose, ControllerPlugin, RobotBuilder, Sensors, to_rapier};
use crate::control::ControlLoop;
use crate::robot::{ModelError, Robot};
use crate::sim::{Limits, Sample, SimError, Simulation, check_finite, check_singularity};
use nalgebra::Vector2;

/// Engine settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineConfig {
    /// Physics step, s.
    pub dt: f64,
    /// rapier's solver iterations.
    pub solver_iterations: usize,
    /// Physics steps per control period.
    pub control_substeps: usize,
}

impl Default for EngineConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            solver_iterations: 4,
            control_substeps: 1,
        }
    }
}

/// A rapier world with the robot and its controller.
pub struct EngineSim {
    /// The world; add other bodies freely.
    pub world: PhysicsWorld,
    /// The controller plugin.
    pub plugin: ControllerPlugin,
    /// Run-time safety limits.
    pub limits: Limits,
    config: EngineConfig,
    steps: u64,
    sensors: Sensors,
}

impl EngineSim {
    /// A new world (gravity from the robot description, rotated by the base pose) holding the
    /// robot at `x0` with velocity `xdot0`.
    pub fn new(
        robot: Robot,
        control: ControlLoop,
        x0: Vector2<f64>,
        xdot0: Vector2<f64>,
        base: BasePose,
        config: EngineConfig,
    ) -> Result<Self, ModelError> {
        let mut world = PhysicsWorld::new();
        world.gravity = to_rapier(&base.rotate(&robot.gravity_vec()));
        world.integration_parameters.dt = config.dt as Real;
        world.integration_parameters.num_solver_iterations = config.solver_iterations.max(1);
        let handles = RobotBuilder::new(robot, x0)
            .velocity(xdot0)
            .base_pose(base)
            .build(
                &mut world.bodies,
                &mut world.colliders,
                &mut world.impulse_joints,
                &mut world.multibody_joints,
            )?;
        let plugin = ControllerPlugin::new(handles, control, config.control_substeps);
        let sensors = plugin.sense(&world.bodies);
        Ok(Self {
            world,
            plugin,
            limits: Limits::default(),
            config,
            steps: 0,
            sensors,
        })
    }

    /// Time, s.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.config.dt
    }

    /// The sensor reading after the last step.
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }
}

impl Simulation for EngineSim {
    fn model_name(&self) -> &'static str {
        "engine"
    }
    fn dt(&self) -> f64 {
        self.config.dt
    }
    fn steps_done(&self) -> u64 {
        self.steps
    }
    fn commanded_tau(&self) -> &[f64] {
        self.plugin.control().tau()
    }
    fn saturation(&self) -> &crate::control::SaturationStats {
        self.plugin.control().stats()
    }

    /// One physics step with the plugin before it, then the fault checks. The sensors are read
    /// once per step: after it, for the checks, the record and the next control sample.
    fn step(&mut self) -> Result<(), SimError> {
        let t = self.time();
        self.plugin
            .act(&mut self.world.bodies, &self.sensors, t, self.config.dt)
            .map_err(|source| SimError::Control { t, source })?;
        check_finite(self.plugin.control().tau(), "torque", t)?;
        self.world.step();
        self.steps += 1;
        let t = self.time();
        self.sensors = self.plugin.sense(&self.world.bodies);
        let s = &self.sensors;
        check_finite(&[s.x[0], s.x[1], s.xdot[0], s.xdot[1]], "state", t)?;
        check_finite(
            self.plugin.control().state(),
            "controller state (weights)",
            t,
        )?;
        if s.loop_gap.is_nan() || s.loop_gap > self.limits.max_loop_gap {
            return Err(SimError::LoopGap {
                t,
                gap: s.loop_gap,
                limit: self.limits.max_loop_gap,
            });
        }
        check_singularity(
            &self.plugin.handles().robot.singularity(&s.q),
            &self.limits,
            t,
        )?;
        Ok(())
    }

    fn sample(&self) -> Sample {
        let s = &self.sensors;
        let c = self.plugin.control();
        let t = self.time();
        Sample {
            t,
            x: [s.x[0], s.x[1]],
            xdot: [s.xdot[0], s.xdot[1]],
            x_d: c.controller().target(t).into(),
            tau: c.tau().to_vec(),
            q: s.q.as_slice().to_vec(),
            loop_gap: s.loop_gap,
            cond_s: self.plugin.handles().robot.singularity(&s.q).cond_s,
            weights: c.state().to_vec(),
            lyapunov: None,
        }
    }
}
