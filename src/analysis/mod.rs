//! Analysis of the neural PD law against the paper's stability proof: Theorem 4's conditions
//! (eqs. 17, 21, 28), the Lyapunov function (22) and the ideal weights of eq. (15) it needs,
//! for every kind of robot.

mod theorem4;

pub use crate::runner::LyapunovTerms;
pub use theorem4::{LyapunovState, Theorem4Report, fit_ideal_weights, lyapunov};
