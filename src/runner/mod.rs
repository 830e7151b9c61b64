//! Closed-loop runs on either model: the [`Simulation`] trait and its one recording loop, the
//! shared fault monitor and sample recorder, traces and summaries, and the two runners
//! ([`AnalyticSim`] on eq. 8, [`EngineSim`] on rapier), each written once for every kind of
//! robot ([`crate::robot::Mechanism`]; `D` the dimension of its task coordinates).

mod accuracy;
mod analytic;
mod disturbance;
mod engine_sim;
mod error;
mod lanes;
mod monitor;
mod outcome;
mod recording;
mod trace;

pub use accuracy::Accuracy;
pub use analytic::{AnalyticSim, ControlSampling};
pub use disturbance::{Disturbance, DisturbanceKind, Disturbances};
pub use engine_sim::{EngineConfig, EngineSim, MAX_SOLVER_ITERATIONS};
pub use error::{Fault, Limits, SetupError};
pub use lanes::AnalyticLanes;
pub(crate) use monitor::{FaultMonitor, RobotState, check_finite, record_sample};
pub use outcome::{RunOutcome, Stop};
pub use trace::{
    ANGLE_TUBE_RAD, DecimatedTrace, LyapunovTerms, RunSummary, Sample, SummaryBuilder,
    TRACKING_WINDOW_S, TUBE_RADIUS_M, Trace,
};

use serde::{Deserialize, Serialize};

/// Steps between two progress reports of [`Simulation::run_with_progress`].
pub(crate) const PROGRESS_EVERY: u64 = 1000;

/// Which model a run used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum ModelKind {
    /// rapier.
    Engine,
    /// The analytic D'Alembert model (eq. 8).
    Analytic,
}

impl ModelKind {
    /// `"engine"` or `"analytic"`, as in CSV files and recordings.
    pub fn as_str(self) -> &'static str {
        match self {
            ModelKind::Engine => "engine",
            ModelKind::Analytic => "analytic",
        }
    }
}

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Where the samples of a run go as it runs: a trace in memory, a file streamed to, a
/// recording. The run asks it after every step whether to stop (an interrupt, a failed output).
pub trait SampleSink<const D: usize = 2> {
    /// A recorded sample, in time order.
    fn record(&mut self, sample: &Sample<D>);
    /// `done` of `total` steps taken (every thousand steps and at the end).
    fn progress(&mut self, _done: u64, _total: u64) {}
    /// Whether the run should stop now (it then ends with [`Stop::Interrupted`]).
    fn stop_requested(&self) -> bool {
        false
    }
}

/// A [`SampleSink`] that keeps every sample in a [`Trace`], optionally reporting progress and
/// asking whether to stop.
pub struct Collector<'a, const D: usize = 2> {
    trace: Trace<D>,
    progress: Option<&'a mut dyn FnMut(u64, u64)>,
    stop: Option<&'a dyn Fn() -> bool>,
}

impl<'a, const D: usize> Collector<'a, D> {
    /// An empty trace of `model`.
    pub fn new(model: ModelKind) -> Self {
        Self {
            trace: Trace::new(model),
            progress: None,
            stop: None,
        }
    }
    /// Calls `progress(done, total)` as the run goes.
    pub fn with_progress(mut self, progress: &'a mut dyn FnMut(u64, u64)) -> Self {
        self.progress = Some(progress);
        self
    }
    /// Stops the run when `stop()` says so.
    pub fn with_stop(mut self, stop: &'a dyn Fn() -> bool) -> Self {
        self.stop = Some(stop);
        self
    }
    /// The trace.
    pub fn into_trace(self) -> Trace<D> {
        self.trace
    }
}

impl<const D: usize> SampleSink<D> for Collector<'_, D> {
    fn record(&mut self, sample: &Sample<D>) {
        self.trace.samples.push(sample.clone());
    }
    fn progress(&mut self, done: u64, total: u64) {
        if let Some(p) = self.progress.as_mut() {
            p(done, total);
        }
    }
    fn stop_requested(&self) -> bool {
        self.stop.is_some_and(|s| s())
    }
}

/// What a front end sees of long work (a run of a scene, a sweep, the task suite) as it goes:
/// progress, and a way to ask it to stop. Finished work is kept when it stops.
pub trait Observer: Sync {
    /// `done` of `total` units (steps of a run, samples of a sweep, runs of the suite) are
    /// finished.
    fn progress(&self, _done: u64, _total: u64) {}
    /// Whether to stop now.
    fn stop_requested(&self) -> bool {
        false
    }
}

/// No progress shown, never stopped.
impl Observer for () {}

/// A closed loop that advances in fixed steps and can be sampled: the analytic model and the
/// engine. [`Simulation::run`] is the one recording loop both share.
pub trait Simulation<const D: usize = 2> {
    /// Which model.
    fn model(&self) -> ModelKind;
    /// Step length, s.
    fn dt(&self) -> f64;
    /// Steps taken so far.
    fn steps_done(&self) -> u64;
    /// One step, then the fault checks.
    fn step(&mut self) -> Result<(), Fault>;
    /// The current instant.
    fn sample(&self) -> Sample<D>;
    /// The torque commanded over the last step.
    fn commanded_tau(&self) -> &[f64];
    /// Torque-limit hits so far.
    fn saturation(&self) -> &crate::control::SaturationStats;

    /// Runs for `duration` s, recording the start, every `record_every` steps and the end. A
    /// fault ends the run early: the outcome then holds the trace up to the fault and the
    /// fault in [`RunOutcome::stop`]. A request that cannot be run (a negative duration,
    /// `record_every = 0`) is the error.
    fn run(
        &mut self,
        duration: f64,
        record_every: usize,
    ) -> Result<RunOutcome<Trace<D>>, SetupError> {
        self.run_with_progress(duration, record_every, &mut |_, _| {})
    }

    /// As [`Simulation::run`], calling `progress(steps done, steps in all)` every thousand
    /// steps and at the end.
    fn run_with_progress(
        &mut self,
        duration: f64,
        record_every: usize,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<RunOutcome<Trace<D>>, SetupError> {
        let mut sink = Collector::new(self.model()).with_progress(progress);
        let end = run_loop(self, duration, record_every, &mut sink, &mut |_| {})?;
        Ok(end.with_trace(sink.into_trace()))
    }

    /// As [`Simulation::run`], handing every recorded sample to `sink` instead of keeping it
    /// (streamed outputs, bounded memory); the sink may stop the run.
    fn run_into(
        &mut self,
        duration: f64,
        record_every: usize,
        sink: &mut dyn SampleSink<D>,
    ) -> Result<RunOutcome<()>, SetupError> {
        run_loop(self, duration, record_every, sink, &mut |_| {})
    }

    /// As [`Simulation::run`], calling `hook` after every step with the simulation as it is
    /// then: the recording hook for anything the trace does not hold (for the engine, the whole
    /// rapier world, other bodies included).
    fn run_with_hook(
        &mut self,
        duration: f64,
        record_every: usize,
        hook: &mut dyn FnMut(&Self),
    ) -> Result<RunOutcome<Trace<D>>, SetupError>
    where
        Self: Sized,
    {
        let mut sink = Collector::new(self.model());
        let end = run_loop(self, duration, record_every, &mut sink, hook)?;
        Ok(end.with_trace(sink.into_trace()))
    }
}

/// The steps of a run of `duration` s at `dt`, or why there is no such run.
pub(super) fn steps_of(duration: f64, dt: f64, record_every: usize) -> Result<u64, SetupError> {
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(error::setting(
            "duration",
            format!("must be finite and >= 0 s, got {duration}"),
        ));
    }
    if record_every == 0 {
        return Err(error::setting("record_every", "must be at least 1"));
    }
    Ok((duration / dt).round() as u64)
}

/// The one recording loop behind [`Simulation::run`] and its variants.
fn run_loop<S: Simulation<D> + ?Sized, const D: usize>(
    sim: &mut S,
    duration: f64,
    record_every: usize,
    sink: &mut dyn SampleSink<D>,
    after_step: &mut dyn FnMut(&S),
) -> Result<RunOutcome<()>, SetupError> {
    let steps = steps_of(duration, sim.dt(), record_every)?;
    let stop = record_steps(sim, steps, record_every as u64, sink, after_step);
    Ok(RunOutcome {
        trace: (),
        stop,
        saturation: sim.saturation().clone(),
    })
}

/// Takes `steps` steps, recording the start, every `every` steps and the last; why it ended.
fn record_steps<S: Simulation<D> + ?Sized, const D: usize>(
    sim: &mut S,
    steps: u64,
    every: u64,
    sink: &mut dyn SampleSink<D>,
    after_step: &mut dyn FnMut(&S),
) -> Stop {
    let mut recording = recording::Recording::new(steps, every);
    for k in 0..steps {
        let before = recording::Recording::before(sim);
        let result = sim.step();
        if let Some(stop) = recording.stepped(before, result, sim, sink) {
            return stop;
        }
        after_step(sim);
        if let Some(stop) = recording.due(k, sim, sink) {
            return stop;
        }
    }
    Stop::Finished
}
