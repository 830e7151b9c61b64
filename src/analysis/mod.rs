//! Analysis of the neural PD law against the paper's stability proof: Theorem 4's conditions
//! (eqs. 17, 21, 28), the Lyapunov function (22) and the ideal weights of eq. (15) it needs.

mod platform;
mod theorem4;

pub use crate::runner::LyapunovTerms;
pub use platform::{
    PlatformState, fit_platform_ideal_weights, platform_lyapunov, platform_theorem4,
};
pub use theorem4::{Theorem4Report, fit_ideal_weights, lyapunov};
