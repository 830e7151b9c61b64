//! The tool's exit codes, decided here for every subcommand (and listed in `--help`).

use parallel_npd::record::RecordError;
use parallel_npd::runner::{Fault, Stop};
use parallel_npd::scene::RunError;
use parallel_npd::sweep::SweepError;

/// Success.
pub(crate) const OK: i32 = 0;
/// An output could not be written (a file, a directory, a recording).
pub(crate) const OUTPUT: i32 = 1;
/// Bad input: a scene, sweep or suite file, or an argument.
pub(crate) const INPUT: i32 = 2;
/// `compare`: the models disagree beyond `--max-dx`.
pub(crate) const DISAGREE: i32 = 15;

/// The table `--help` shows.
pub(crate) const TABLE: &str = "\
Exit codes:
  0    success
  1    an output could not be written (file, directory, recording)
  2    bad input: a scene, sweep or suite file, or an argument
  10   a run stopped on a model or engine fault (unreachable point, branch singularity)
  11   a run stopped on a controller fault
  12   a run stopped on a non-finite state, torque or weight
  13   a run stopped near a singularity (the scene's [limits])
  14   a run stopped on a loop-closure gap past its limit
  15   compare: the models disagree beyond --max-dx
  130  interrupted by SIGINT (outputs complete up to there); 143 by SIGTERM
A closed standard output (`... | head`) ends a command quietly with 0.";

/// The code of a fault that stopped a run.
pub(crate) fn of_fault(e: &Fault) -> i32 {
    match e {
        Fault::Model { .. } | Fault::Engine { .. } => 10,
        Fault::Control { .. } => 11,
        Fault::NonFinite { .. } => 12,
        Fault::NearSingular { .. } => 13,
        Fault::LoopGap { .. } => 14,
        _ => 10,
    }
}

/// The code of a run that ended with `stop`: 0, the signal's, or the fault's.
pub(crate) fn of_stop(stop: &Stop, signal: i32) -> i32 {
    match stop {
        Stop::Finished => OK,
        Stop::Interrupted { .. } => signal,
        Stop::Fault(f) => of_fault(f),
        _ => OK,
    }
}

/// The code of an error that ended a command: an output that failed, or bad input.
pub(crate) fn of_error(e: &anyhow::Error) -> i32 {
    let output = e.chain().any(|c| {
        c.downcast_ref::<RecordError>().is_some()
            || c.downcast_ref::<std::io::Error>().is_some()
            || matches!(c.downcast_ref::<RunError>(), Some(RunError::Output(_)))
            || c.downcast_ref::<SweepError>()
                .is_some_and(|s| !s.is_input())
    });
    if output { OUTPUT } else { INPUT }
}
