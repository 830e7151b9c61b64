//! A thin simulation driver for the common case: one rapier world holding the robot (and
//! anything else), the plugin, a fixed physics step and solver iterations.

use super::rapier::prelude::*;
use super::{BasePose, ControllerPlugin, RobotBuilder, to_rapier};
use crate::control::ControlLoop;
use crate::robot::{ModelError, Robot};
use crate::sim::{Limits, Sample, SimError, Trace, check_finite, check_singularity};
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
        let handles = RobotBuilder::new(robot, x0).base_pose(base).build(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.impulse_joints,
            &mut world.multibody_joints,
        )?;
        let q0 = handles.robot.ik(&x0)?;
        handles.set_configuration(&mut world.bodies, &mut world.multibody_joints, &q0, &xdot0)?;
        let plugin = ControllerPlugin::new(handles, control, config.control_substeps);
        Ok(Self {
            world,
            plugin,
            limits: Limits::default(),
            config,
            steps: 0,
        })
    }

    /// Time, s.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.config.dt
    }

    /// One physics step with the plugin before it, then the fault checks.
    pub fn step(&mut self) -> Result<(), SimError> {
        let t = self.time();
        self.plugin
            .before_step(&mut self.world.bodies, t, self.config.dt)
            .map_err(|source| SimError::Control { t, source })?;
        check_finite(self.plugin.control().tau(), "torque", t)?;
        self.world.step();
        self.steps += 1;
        let t = self.time();
        let s = self.plugin.sense(&self.world.bodies);
        check_finite(&[s.x[0], s.x[1], s.xdot[0], s.xdot[1]], "state", t)?;
        check_finite(
            self.plugin.control().state(),
            "controller state (weights)",
            t,
        )?;
        if !(s.loop_gap <= self.limits.max_loop_gap) {
            return Err(SimError::LoopGap {
                t,
                gap: s.loop_gap,
                limit: self.limits.max_loop_gap,
            });
        }
        check_singularity(&self.plugin.handles().robot, &s.q, &self.limits, t)?;
        Ok(())
    }

    /// The current instant as a trace sample.
    pub fn sample(&self) -> Sample {
        let s = self.plugin.sense(&self.world.bodies);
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
            weights_norm: c.controller().weights_norm(c.state()).unwrap_or(0.0),
            lyapunov: None,
        }
    }

    /// Runs for `duration` s recording every `record_every` steps; on a fault the trace so far
    /// comes back with the error.
    pub fn run(&mut self, duration: f64, record_every: usize) -> (Trace, Option<SimError>) {
        let mut trace = Trace {
            model: "engine".into(),
            samples: vec![],
        };
        let steps = (duration / self.config.dt).round() as u64;
        for k in 0..steps {
            let before = (self.steps == 0).then(|| self.sample());
            let r = self.step();
            if let Some(mut s0) = before {
                // The state at t = 0 with the torque commanded there.
                s0.tau = self.plugin.control().tau().to_vec();
                trace.samples.push(s0);
            }
            if let Err(e) = r {
                trace.samples.push(self.sample());
                return (trace, Some(e));
            }
            if (k + 1) % record_every.max(1) as u64 == 0 || k + 1 == steps {
                trace.samples.push(self.sample());
            }
        }
        (trace, None)
    }
}
