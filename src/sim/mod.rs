//! Closed-loop runs: the analytic runner, shared traces and run-time fault checks, and the
//! engine-versus-analytic agreement harness.

mod agreement;
mod analytic;
mod convergence;
mod trace;

pub use agreement::{Agreement, compare_traces, run_both_models};
pub use analytic::AnalyticSim;
pub use convergence::{ConvergencePoint, ConvergenceStudy, convergence_study, log_log_slope};
pub use trace::{Sample, Summary, Trace};

use crate::control::ControlError;
use crate::robot::ModelError;
use thiserror::Error;

/// Steps between two progress reports of [`Simulation::run_with_progress`].
pub const PROGRESS_EVERY: u64 = 1000;

/// A closed loop that advances in fixed steps and can be sampled: the analytic model and the
/// engine. [`Simulation::run`] is the one recording loop both share.
pub trait Simulation {
    /// `"engine"` or `"analytic"`.
    fn model_name(&self) -> &'static str;
    /// Step length, s.
    fn dt(&self) -> f64;
    /// Steps taken so far.
    fn steps_done(&self) -> u64;
    /// One step, then the fault checks.
    fn step(&mut self) -> Result<(), SimError>;
    /// The current instant.
    fn sample(&self) -> Sample;
    /// The torque commanded over the last step.
    fn commanded_tau(&self) -> &[f64];
    /// Torque-limit hits so far.
    fn saturation(&self) -> &crate::control::SaturationStats;

    /// Runs for `duration` s, recording the start, every `record_every` steps and the end. On
    /// a fault the trace up to the fault comes back with the error.
    fn run(&mut self, duration: f64, record_every: usize) -> (Trace, Option<SimError>) {
        self.run_with_progress(duration, record_every, &mut |_, _| {})
    }

    /// As [`Simulation::run`], calling `progress(steps done, steps in all)` every
    /// [`PROGRESS_EVERY`] steps and at the end.
    fn run_with_progress(
        &mut self,
        duration: f64,
        record_every: usize,
        progress: &mut dyn FnMut(u64, u64),
    ) -> (Trace, Option<SimError>) {
        run_loop(self, duration, record_every, progress, &mut |_| {})
    }

    /// As [`Simulation::run`], calling `hook` after every step with the simulation as it is
    /// then: the recording hook for anything the trace does not hold (for the engine, the whole
    /// rapier world, other bodies included).
    fn run_with_hook(
        &mut self,
        duration: f64,
        record_every: usize,
        hook: &mut dyn FnMut(&Self),
    ) -> (Trace, Option<SimError>)
    where
        Self: Sized,
    {
        run_loop(self, duration, record_every, &mut |_, _| {}, hook)
    }
}

/// The one recording loop behind [`Simulation::run`] and its variants.
fn run_loop<S: Simulation + ?Sized>(
    sim: &mut S,
    duration: f64,
    record_every: usize,
    progress: &mut dyn FnMut(u64, u64),
    after_step: &mut dyn FnMut(&S),
) -> (Trace, Option<SimError>) {
    let mut trace = Trace {
        model: sim.model_name().into(),
        ..Trace::default()
    };
    let steps = (duration / sim.dt()).round() as u64;
    for k in 0..steps {
        let before = (sim.steps_done() == 0).then(|| sim.sample());
        let result = sim.step();
        if let Some(mut s0) = before {
            // The state at t = 0 with the torque commanded there.
            s0.tau = sim.commanded_tau().to_vec();
            trace.samples.push(s0);
        }
        if let Err(e) = result {
            trace.samples.push(sim.sample());
            trace.saturation = sim.saturation().clone();
            return (trace, Some(e));
        }
        after_step(sim);
        if (k + 1) % record_every.max(1) as u64 == 0 || k + 1 == steps {
            trace.samples.push(sim.sample());
        }
        if (k + 1) % PROGRESS_EVERY == 0 || k + 1 == steps {
            progress(k + 1, steps);
        }
    }
    trace.saturation = sim.saturation().clone();
    (trace, None)
}

/// Run-time safety limits: a run that passes one stops with a diagnostic.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Largest admissible condition number of S.
    pub max_cond_s: f64,
    /// Smallest admissible `|sin phi_i|` of any branch.
    pub min_sin_phi: f64,
    /// Largest admissible loop-closure gap in the engine, m.
    pub max_loop_gap: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_cond_s: 200.0,
            min_sin_phi: 0.02,
            max_loop_gap: 1e-3,
        }
    }
}

/// Why a run stopped early. Each variant carries the time and the offending values.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// The model failed (unreachable position, branch singularity).
    #[error("t = {t:.4} s: {source}")]
    Model {
        /// Time.
        t: f64,
        /// Cause.
        source: ModelError,
    },
    /// The controller failed.
    #[error("t = {t:.4} s: {source}")]
    Control {
        /// Time.
        t: f64,
        /// Cause.
        source: ControlError,
    },
    /// A non-finite state, torque or weight.
    #[error("t = {t:.4} s: non-finite {what} ({values})")]
    NonFinite {
        /// Time.
        t: f64,
        /// Which quantity.
        what: &'static str,
        /// The offending values, formatted.
        values: String,
    },
    /// Too near a singular configuration.
    #[error(
        "t = {t:.4} s: near a singularity: cond(S) = {cond_s:.3e} (limit {max_cond_s:.3e}), min |sin phi| = {min_sin_phi:.3e} (limit {limit_sin_phi:.3e})"
    )]
    NearSingular {
        /// Time.
        t: f64,
        /// Condition number of S.
        cond_s: f64,
        /// Its limit.
        max_cond_s: f64,
        /// Smallest `|sin phi_i|`.
        min_sin_phi: f64,
        /// Its limit.
        limit_sin_phi: f64,
    },
    /// The engine's loops came apart.
    #[error("t = {t:.4} s: loop-closure gap {gap:.3e} m exceeds {limit:.3e} m")]
    LoopGap {
        /// Time.
        t: f64,
        /// Gap.
        gap: f64,
        /// Limit.
        limit: f64,
    },
}

impl SimError {
    /// A distinct process exit code per cause (used by the CLI).
    pub fn exit_code(&self) -> i32 {
        match self {
            SimError::Model { .. } => 10,
            SimError::Control { .. } => 11,
            SimError::NonFinite { .. } => 12,
            SimError::NearSingular { .. } => 13,
            SimError::LoopGap { .. } => 14,
        }
    }
}

/// Checks the singularity limits against a measure (see [`crate::robot::Robot::singularity`]).
pub fn check_singularity(
    s: &crate::robot::SingularityMeasure,
    limits: &Limits,
    t: f64,
) -> Result<f64, SimError> {
    if s.cond_s.is_nan()
        || s.cond_s > limits.max_cond_s
        || s.min_abs_sin_phi.is_nan()
        || s.min_abs_sin_phi < limits.min_sin_phi
    {
        return Err(SimError::NearSingular {
            t,
            cond_s: s.cond_s,
            max_cond_s: limits.max_cond_s,
            min_sin_phi: s.min_abs_sin_phi,
            limit_sin_phi: limits.min_sin_phi,
        });
    }
    Ok(s.cond_s)
}

/// Fails on any non-finite value.
pub fn check_finite(values: &[f64], what: &'static str, t: f64) -> Result<(), SimError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(SimError::NonFinite {
            t,
            what,
            values: format!("{values:?}"),
        })
    }
}
