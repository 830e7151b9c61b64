//! What can go wrong while building or driving the robot in a rapier world.

use crate::control::ControlError;
use crate::robot::ModelError;
use thiserror::Error;

/// A robot that cannot be built or driven, naming the setting or the rapier object.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EngineError {
    /// The robot description or its initial state is invalid.
    #[error("{0}")]
    Model(#[from] ModelError),
    /// A builder or plugin setting that cannot be used.
    #[error("`{field}`: {reason}")]
    Setting {
        /// The setting (`base_pose`, `ground`, `link_radius`, `period_steps`, ...).
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// rapier refused or lost something the robot needs.
    #[error("rapier: {0}")]
    Rapier(String),
    /// The controller failed.
    #[error("controller: {0}")]
    Control(#[from] ControlError),
    /// The controller commanded a non-finite torque; it was not applied.
    #[error("non-finite torque {0:?}")]
    NonFiniteTorque(Vec<f64>),
}

pub(crate) fn setting(field: &'static str, reason: impl Into<String>) -> EngineError {
    EngineError::Setting {
        field,
        reason: reason.into(),
    }
}
