//! Robustness campaigns: Monte-Carlo and grid sweeps of a scene over perturbed robots, estimated
//! kinematics, start and target points, gains and control periods, with several laws run on
//! identical draws (feature `sweep`).
//!
//! Each sample's random stream is derived from `(seed, sample id)` alone (ChaCha8 with the id as
//! its stream), so the results do not depend on the thread count or on how the samples are split
//! into shards. Finished samples are appended and flushed one at a time: an interrupted sweep
//! loses at most the samples in flight, and [`execute`] with `resume` finishes it.

#[cfg(feature = "calibrate")]
mod calibration;
mod digest;
mod draw;
mod exec;
mod index;
mod lanes;
mod merge;
mod outcome;
mod params;
mod plan;
mod plots;
mod spec;
mod store;
mod summary;

#[cfg(feature = "calibrate")]
pub use calibration::{STUDY_COLUMNS, StudyPlan, StudyRow, read_study_rows, run_study};
pub use draw::{Draw, MAX_TRIES, Rejection};
pub use exec::{
    DirLock, MAX_THREADS, RunOptions, Shard, execute, finalize, finalize_observed, thread_pool,
};
pub use merge::{merge, merge_observed, plan_of};
pub use outcome::{Outcome, OutcomeSink};
pub use params::{Dist, Gain, PARAMS, Param, ParamInfo, Vary};
pub use plan::{MAX_SAMPLES, SweepPlan};
pub use spec::{LawEntry, Margin, SweepFile, VarySpec};
pub use store::{columns, read_rows, worst_rows};
pub use summary::{LawSummary, SweepSummary, wilson_interval, worst_order};

use crate::scene::SceneError;
use thiserror::Error;

/// A sweep that cannot start, cannot go on, or was stopped.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The sweep file or a scene it names is wrong (file, line and field in the message).
    #[error("{0}")]
    Scene(#[from] SceneError),
    /// A value that parses but makes no sense.
    #[error("`{path}`: {reason}")]
    Field {
        /// The field (`vary[2].hi`, `--shard`, ...).
        path: String,
        /// Why.
        reason: String,
    },
    /// Too many draws were rejected: the parameter responsible and the commonest reason.
    #[error("{rejected} of {draws} draws were rejected, mostly because of `{param}`: {reason}")]
    Rejected {
        /// Rejected draws among the first samples.
        rejected: u64,
        /// Draws made.
        draws: u64,
        /// The swept parameter blamed.
        param: String,
        /// The commonest reason.
        reason: String,
    },
    /// An output that cannot be read or written.
    #[error("{what}: {reason}")]
    Output {
        /// The file.
        what: String,
        /// Why.
        reason: String,
    },
    /// Stopped on request before anything was written.
    #[error("interrupted: {what}")]
    Stopped {
        /// What was not done.
        what: String,
    },
    /// Stopped on request; the finished samples are kept.
    #[error("interrupted with {done} of {total} samples done; `--resume` finishes the sweep")]
    Interrupted {
        /// Samples finished (of this shard).
        done: u64,
        /// Samples of this shard.
        total: u64,
    },
}

impl SweepError {
    pub(crate) fn field(path: impl Into<String>, reason: impl Into<String>) -> Self {
        SweepError::Field {
            path: path.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn output(what: impl std::fmt::Display) -> impl Fn(std::io::Error) -> Self {
        let what = what.to_string();
        move |e| SweepError::Output {
            what: what.clone(),
            reason: e.to_string(),
        }
    }

    /// Whether the error is the user's input (exit code 2) rather than an output failure or an
    /// interruption.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            SweepError::Scene(_) | SweepError::Field { .. } | SweepError::Rejected { .. }
        )
    }
}
