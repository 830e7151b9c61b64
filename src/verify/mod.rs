//! Verification of the engine by the analytic model: the agreement of two runs from the same
//! state under the same law, and the convergence of that agreement over the physics step.

mod agreement;
mod convergence;

pub use agreement::{Agreement, AgreementError, compare_traces, run_both_models};
pub use convergence::{ConvergencePoint, ConvergenceStudy, convergence_study, log_log_slope};
