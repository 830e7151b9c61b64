//! Controllers. Each sees only an [`Observation`] (X, X', q, q', t) and returns active torques,
//! so the same object drives the analytic model and the rapier engine.

mod baselines;
mod control_loop;
mod neural_pd;
mod rbf;
mod target;
mod theorem4;

pub use baselines::{JointPd, PdGravity, ZeroTorque};
pub use control_loop::{ControlLoop, SaturationStats};
pub use neural_pd::{NeuralPd, NeuralPdGains};
pub use rbf::{MAX_NEURONS, RbfNetwork};
pub use target::{Target, TargetPoint};
pub use theorem4::{Theorem4Report, fit_ideal_weights, lyapunov};

use nalgebra::Vector2;
use thiserror::Error;

/// What a controller may measure at one instant. `q = [theta_1..theta_N, phi_1..phi_N]`.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Time in s.
    pub t: f64,
    /// End-effector position, measured directly (Remark 7).
    pub x: Vector2<f64>,
    /// End-effector velocity.
    pub xdot: Vector2<f64>,
    /// Joint angles, continuous along the run.
    pub q: &'a [f64],
    /// Joint rates.
    pub qdot: &'a [f64],
}

/// Why a controller could not produce torques.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// The (estimated) kinematics are singular at the measured q.
    #[error("controller `{controller}`: {source}")]
    Model {
        /// The controller's name.
        controller: &'static str,
        /// The kinematic failure.
        source: crate::robot::ModelError,
    },
}

impl ControlError {
    /// Wraps a kinematic failure of the named controller (for `map_err`).
    pub fn model(controller: &'static str) -> impl Fn(crate::robot::ModelError) -> Self + Copy {
        move |source| ControlError::Model { controller, source }
    }
}

/// `out -= K v` for an `m x m` gain: the joint-level damping `-Kd q_a'` of eqs. (14) and (18).
pub(crate) fn subtract_gain_times(k: &nalgebra::DMatrix<f64>, v: &[f64], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o -= (0..v.len()).map(|j| k[(i, j)] * v[j]).sum::<f64>();
    }
}

/// A control law `tau_a = u(observation, internal state)` with an optional internal state that
/// evolves as `state' = rate(observation, state)` (the network weights of eq. 20).
pub trait Controller: Send {
    /// Short name for reports.
    fn name(&self) -> &'static str;
    /// Number of actuators m.
    fn actuators(&self) -> usize;
    /// The target position at time `t` (for error reporting).
    fn target(&self, t: f64) -> Vector2<f64>;
    /// Dimension of the internal state (0 for static laws).
    fn state_dim(&self) -> usize {
        0
    }
    /// Initial internal state.
    fn init_state(&self, _state: &mut [f64]) {}
    /// Torques into `tau` (length m) and the internal state's rate into `rate`.
    fn evaluate(
        &self,
        obs: &Observation,
        state: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError>;
}
