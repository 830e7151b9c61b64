//! Runs of a scene on either model, with the scene's decimation, control sampling and limits,
//! and the Lyapunov function (22) evaluated along neural PD runs.

use super::build::{field, setup_error};
use super::{Prepared, SceneError};
use crate::analysis::{fit_ideal_weights, lyapunov};
use crate::runner::{AnalyticSim, EngineConfig, EngineSim, SimError, Simulation, Trace};
use nalgebra::Vector2;

impl Prepared {
    /// Steps between records: the scene's `record_every`, or one record per 10 ms (every step
    /// when dt is longer than that).
    pub fn record_every(&self) -> usize {
        let sim = &self.scene.simulation;
        match sim.record_every {
            Some(n) => n,
            None if sim.dt >= 0.01 => 1,
            None => (0.01 / sim.dt).round() as usize,
        }
    }

    /// Builds the analytic closed loop.
    pub fn analytic(&self) -> Result<AnalyticSim, SceneError> {
        let sim = AnalyticSim::new(
            self.robot.clone(),
            self.controller()?,
            self.x0,
            self.xdot0,
            self.scene.simulation.dt,
            self.substeps,
        )
        .and_then(|s| s.with_limits(self.scene.limits))
        .map_err(setup_error)?;
        Ok(sim.with_sampling(self.scene.simulation.control))
    }

    /// Builds the engine world.
    pub fn engine(&self) -> Result<EngineSim, SceneError> {
        let sim = &self.scene.simulation;
        let config = EngineConfig {
            dt: sim.dt,
            solver_iterations: sim.solver_iterations,
            control_substeps: self.substeps,
        };
        EngineSim::new(
            self.robot.clone(),
            self.controller()?,
            self.x0,
            self.xdot0,
            self.scene.robot.base_pose,
            config,
        )
        .and_then(|s| s.with_limits(self.scene.limits))
        .map_err(setup_error)
    }

    /// Runs the analytic model.
    pub fn run_analytic(&self, duration: f64) -> Result<(Trace, Option<SimError>), SceneError> {
        self.run_analytic_with_progress(duration, &mut |_, _| {})
    }

    /// Runs the analytic model, reporting progress (see [`Simulation::run_with_progress`]).
    pub fn run_analytic_with_progress(
        &self,
        duration: f64,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<(Trace, Option<SimError>), SceneError> {
        Ok(self.record(&mut self.analytic()?, duration, progress))
    }

    /// Runs the engine.
    pub fn run_engine(&self, duration: f64) -> Result<(Trace, Option<SimError>), SceneError> {
        self.run_engine_with_progress(duration, &mut |_, _| {})
    }

    /// Runs the engine, reporting progress (see [`Simulation::run_with_progress`]).
    pub fn run_engine_with_progress(
        &self,
        duration: f64,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<(Trace, Option<SimError>), SceneError> {
        Ok(self.record(&mut self.engine()?, duration, progress))
    }

    /// The shared recording run of both models: the scene's decimation, then eq. (22).
    fn record(
        &self,
        sim: &mut dyn Simulation,
        duration: f64,
        progress: &mut dyn FnMut(u64, u64),
    ) -> (Trace, Option<SimError>) {
        let (mut trace, err) = sim.run_with_progress(duration, self.record_every(), progress);
        self.annotate_lyapunov(&mut trace);
        (trace, err)
    }

    /// Evaluates the Lyapunov function (22) on every sample of a neural PD run. The ideal
    /// weights `V` of eq. (15) are unknown; we take the least-squares fit of
    /// `(S^T)^+ G` over the positions the run visited (and the targets).
    pub fn annotate_lyapunov(&self, trace: &mut Trace) {
        let Ok(Some((gains, net, _))) = self.neural_gains() else {
            return;
        };
        let Some(kv_inverse) = gains.kv.clone().try_inverse() else {
            return;
        };
        let mut positions: Vec<Vector2<f64>> =
            trace.samples.iter().map(|s| Vector2::from(s.x)).collect();
        positions.extend(self.target.points().iter().map(|(_, x)| *x));
        let Ok(v_ideal) = fit_ideal_weights(&self.robot, &net, &positions) else {
            return;
        };
        for s in &mut trace.samples {
            s.lyapunov = lyapunov(
                &self.robot,
                &self.estimated,
                &gains,
                &Vector2::from(s.x),
                &Vector2::from(s.xdot),
                &Vector2::from(s.x_d),
                &s.weights,
                &v_ideal,
                &kv_inverse,
            )
            .ok();
        }
    }

    /// Checks that `duration` (a command-line override) is a run this scene can take.
    pub fn check_duration(&self, duration: f64) -> Result<(), SceneError> {
        super::build::positive(duration, "--duration", false)?;
        let steps = duration / self.scene.simulation.dt;
        if steps > super::MAX_STEPS {
            return Err(field(
                "--duration",
                format!(
                    "{duration:e} s is {steps:.3e} steps; at most {:.0e}",
                    super::MAX_STEPS
                ),
            ));
        }
        Ok(())
    }
}
