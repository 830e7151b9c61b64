//! How a run ended, in one value: what it recorded, why it stopped, the torque-limit counts.

use super::{Fault, ModelKind, RunSummary, SummaryBuilder, Trace};
use crate::control::SaturationStats;

/// Why a run ended.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Stop {
    /// It ran its whole duration.
    Finished,
    /// It was asked to stop (a signal, an output that failed, the caller's sink) at `t` s;
    /// every sample up to there is recorded.
    Interrupted {
        /// Time reached, s.
        t: f64,
    },
    /// A fault stopped it; the samples up to the fault are recorded.
    Fault(Fault),
}

impl Stop {
    /// Whether the run reached its end.
    pub fn is_finished(&self) -> bool {
        matches!(self, Stop::Finished)
    }

    /// Whether it was asked to stop.
    pub fn is_interrupted(&self) -> bool {
        matches!(self, Stop::Interrupted { .. })
    }

    /// The fault, if one stopped it.
    pub fn fault(&self) -> Option<&Fault> {
        match self {
            Stop::Fault(f) => Some(f),
            _ => None,
        }
    }

    /// When it stopped early (None when it finished), s.
    pub fn time(&self) -> Option<f64> {
        match self {
            Stop::Finished => None,
            Stop::Interrupted { t } => Some(*t),
            Stop::Fault(f) => Some(f.time()),
        }
    }
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Finished => f.write_str("finished"),
            Stop::Interrupted { t } => write!(f, "t = {t:.4} s: interrupted"),
            Stop::Fault(fault) => write!(f, "{fault}"),
        }
    }
}

/// What a run gives back. `T` is what it kept of its samples: the [`Trace`], or `()` when they
/// went to the caller's [`super::SampleSink`] instead.
#[derive(Debug, Clone)]
pub struct RunOutcome<T = Trace> {
    /// The recorded samples (or nothing, for a run into a sink).
    pub trace: T,
    /// Why it ended.
    pub stop: Stop,
    /// Torque-limit hits over the whole run (every control sample, recorded or not).
    pub saturation: SaturationStats,
}

impl<T> RunOutcome<T> {
    /// The fault, if one stopped the run.
    pub fn fault(&self) -> Option<&Fault> {
        self.stop.fault()
    }

    /// The fault as an error, for `?`: `Ok(self)` when the run finished or was interrupted.
    pub fn or_fault(self) -> Result<Self, Fault> {
        match self.stop {
            Stop::Fault(f) => Err(f),
            _ => Ok(self),
        }
    }

    /// The same end with `trace` as what was kept.
    pub fn with_trace<U>(self, trace: U) -> RunOutcome<U> {
        RunOutcome {
            trace,
            stop: self.stop,
            saturation: self.saturation,
        }
    }
}

impl<const D: usize> RunOutcome<Trace<D>> {
    /// The summary numbers of the recorded run (default tracking window and tube).
    pub fn summary(&self) -> RunSummary {
        let mut b = SummaryBuilder::new(self.trace.model);
        self.trace.samples.iter().for_each(|s| b.add(s));
        b.finish(&self.saturation)
    }

    /// Which model ran.
    pub fn model(&self) -> ModelKind {
        self.trace.model
    }
}
