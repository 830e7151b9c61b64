//! The recording rule of a run, written once for every runner and for each lane of
//! [`super::AnalyticLanes`]: the start (with the torque commanded there), every `every` steps,
//! the last, and the state a fault or an interruption left.

use super::{Fault, PROGRESS_EVERY, Sample, SampleSink, Simulation, Stop};

/// Where a run of `steps` steps recording every `every` is.
pub(super) struct Recording {
    steps: u64,
    every: u64,
    /// The time of the last sample recorded: a fault that leaves the state of a recorded
    /// sample (a model that keeps its last good state) adds no second row of it.
    recorded: f64,
}

impl Recording {
    pub(super) fn new(steps: u64, every: u64) -> Self {
        Self {
            steps,
            every,
            recorded: f64::NAN,
        }
    }

    /// Before a step: the start's sample, while nothing has been stepped.
    pub(super) fn before<S: Simulation<D> + ?Sized, const D: usize>(sim: &S) -> Option<Sample<D>> {
        (sim.steps_done() == 0).then(|| sim.sample())
    }

    /// After step `k` (from 0) ended as `result`: the start's sample `before` recorded with the
    /// torque commanded there, and on a fault the state it left; the stop, if it ends here.
    pub(super) fn stepped<S: Simulation<D> + ?Sized, const D: usize>(
        &mut self,
        before: Option<Sample<D>>,
        result: Result<(), Fault>,
        sim: &S,
        sink: &mut dyn SampleSink<D>,
    ) -> Option<Stop> {
        if let Some(mut s0) = before {
            s0.tau = sim.commanded_tau().to_vec();
            sink.record(&s0);
            self.recorded = s0.t;
        }
        let e = result.err()?;
        let s = sim.sample();
        if s.t != self.recorded {
            sink.record(&s);
        }
        Some(Stop::Fault(e))
    }

    /// After a good step `k`: the samples due, the progress, and an interruption the sink
    /// asked for (with the state it left).
    pub(super) fn due<S: Simulation<D> + ?Sized, const D: usize>(
        &mut self,
        k: u64,
        sim: &S,
        sink: &mut dyn SampleSink<D>,
    ) -> Option<Stop> {
        let last = k + 1 == self.steps;
        let on_grid = (k + 1).is_multiple_of(self.every);
        if on_grid || last {
            let s = sim.sample();
            self.recorded = s.t;
            sink.record(&s);
        }
        if (k + 1).is_multiple_of(PROGRESS_EVERY) || last {
            sink.progress(k + 1, self.steps);
        }
        if !last && sink.stop_requested() {
            let s = sim.sample();
            if !on_grid {
                sink.record(&s);
            }
            return Some(Stop::Interrupted { t: s.t });
        }
        None
    }
}
