//! Why a run could not start, why it stopped early, and the limits that stop it.

use crate::control::ControlError;
use crate::engine::EngineError;
use crate::robot::ModelError;
use thiserror::Error;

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

impl Limits {
    /// Checks the limits: `max_cond_s` and `max_loop_gap` positive (infinity turns a limit
    /// off), `min_sin_phi` finite and `>= 0` (0 turns it off); NaN nowhere.
    pub fn check(&self) -> Result<(), SetupError> {
        for (field, v) in [
            ("max_cond_s", self.max_cond_s),
            ("max_loop_gap", self.max_loop_gap),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(SetupError::Setting {
                    field: field.into(),
                    reason: format!("must be > 0 (infinity for no limit), got {v}"),
                });
            }
        }
        if !(self.min_sin_phi.is_finite() && self.min_sin_phi >= 0.0) {
            return Err(SetupError::Setting {
                field: "min_sin_phi".into(),
                reason: format!(
                    "must be finite and >= 0 (0 for no limit), got {}",
                    self.min_sin_phi
                ),
            });
        }
        Ok(())
    }
}

/// A run that cannot be set up, or a run request that cannot be carried out (a negative
/// duration, `record_every = 0`).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SetupError {
    /// The robot or its initial state.
    #[error("{0}")]
    Model(#[from] ModelError),
    /// Building the robot in rapier.
    #[error("{0}")]
    Engine(#[from] EngineError),
    /// The controller.
    #[error("{0}")]
    Control(#[from] ControlError),
    /// A runner setting or run request (`dt`, `control_substeps`, `solver_iterations`, a
    /// limit, `duration`, `record_every`, ...).
    #[error("`{field}`: {reason}")]
    Setting {
        /// The setting (`disturbance[2].mass` for an entry of a list).
        field: String,
        /// Why.
        reason: String,
    },
}

pub(crate) fn setting(field: impl Into<String>, reason: impl Into<String>) -> SetupError {
    SetupError::Setting {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Why a run stopped before its end on its own: a fault of the model, the law or the engine, or
/// a limit passed. Each variant carries the time and the offending values.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Fault {
    /// The model failed (unreachable position, branch singularity).
    #[error("t = {t:.4} s: {source}")]
    Model {
        /// Time.
        t: f64,
        /// Cause.
        source: ModelError,
    },
    /// The controller failed.
    #[error("t = {t:.4} s: controller: {source}")]
    Control {
        /// Time.
        t: f64,
        /// Cause.
        source: ControlError,
    },
    /// rapier lost part of the robot.
    #[error("t = {t:.4} s: {source}")]
    Engine {
        /// Time.
        t: f64,
        /// Cause.
        source: EngineError,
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

impl Fault {
    /// When the run stopped, s.
    pub fn time(&self) -> f64 {
        match self {
            Fault::Model { t, .. }
            | Fault::Control { t, .. }
            | Fault::Engine { t, .. }
            | Fault::NonFinite { t, .. }
            | Fault::NearSingular { t, .. }
            | Fault::LoopGap { t, .. } => *t,
        }
    }

    /// A short name of the cause, for tables and CSV columns: `model`, `control`, `engine`,
    /// `non_finite`, `near_singular` or `loop_gap`.
    pub fn kind(&self) -> &'static str {
        match self {
            Fault::Model { .. } => "model",
            Fault::Control { .. } => "control",
            Fault::Engine { .. } => "engine",
            Fault::NonFinite { .. } => "non_finite",
            Fault::NearSingular { .. } => "near_singular",
            Fault::LoopGap { .. } => "loop_gap",
        }
    }

    /// The plugin's failure at time `t` as a run fault.
    pub fn from_engine(t: f64, e: EngineError) -> Self {
        match e {
            EngineError::Control(source) => Fault::Control { t, source },
            EngineError::Model(source) => Fault::Model { t, source },
            EngineError::NonFiniteTorque(v) => Fault::NonFinite {
                t,
                what: "torque",
                values: format!("{v:?}"),
            },
            source => Fault::Engine { t, source },
        }
    }
}
