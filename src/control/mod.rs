//! Controllers. Each sees only an [`Observation`] (X, X', q, q', t and the reference X_d(t))
//! and returns active torques, so the same object drives the analytic model and the rapier
//! engine. Every law is written once for any kind of robot ([`crate::robot::Mechanism`]): its
//! task coordinates `X` have dimension `D` (2 for a point robot, 3 for a platform's pose).
//!
//! Two kinds of law: a [`StaticLaw`] is a function of the observation alone (PD + gravity of
//! eq. 14, the joint PD); an [`AdaptiveLaw`] also carries an internal state with its own rate
//! (the network weights of eq. 20). [`Controller`] holds either, and [`ControlLoop`] adds the
//! reference, the torque limits and the saturation counts that both runners share.

mod augmented_pd;
mod baselines;
mod computed_torque;
mod control_loop;
mod drives;
mod gains;
mod model_based;
mod neural_pd;
mod neural_pd_lanes;
mod observation;
mod rbf;
pub mod sensing;
mod slotine_li;
mod slotine_li_lanes;
mod target;

pub use augmented_pd::AugmentedPd;
pub use baselines::{JointPd, PdGravity, ZeroTorque};
pub use computed_torque::ComputedTorque;
pub use control_loop::{ControlLoop, Preload, SaturationStats, TorqueLimits};
pub use drives::DriveModel;
pub(crate) use gains::finite_positive;
pub use gains::{GainError, GainProblem};
pub use model_based::GainRule;
pub use neural_pd::{NeuralPd, NeuralPdGains, NeuralPdTerms};
pub use neural_pd_lanes::{LaneObservation, NeuralPdLanes};
pub(crate) use observation::JointTrig;
pub use observation::Observation;
pub use rbf::{MAX_NEURONS, RbfError, RbfLanes, RbfNetwork};
pub use slotine_li::SlotineLi;
pub use slotine_li_lanes::SlotineLiLanes;

pub use target::{Heading, MAX_HARMONICS, Reference, Target, TargetError, TargetPoint, Trajectory};

use crate::robot::ModelError;
use thiserror::Error;

/// Why a controller could not be built or produce torques.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ControlError {
    /// The (estimated) kinematics are singular or unreachable at the measured state.
    #[error("{0}")]
    Kinematics(#[from] ModelError),
    /// A gain of the wrong size or not positive definite.
    #[error("{0}")]
    Gain(#[from] GainError),
    /// The network does not fit the robot.
    #[error("{0}")]
    Network(#[from] RbfError),
    /// A task-space force the torques cannot produce (a singular `S-hat`, torque bounds).
    #[error("{0}")]
    Resolution(#[from] crate::model::ResolutionError),
    /// A setting of the control loop that cannot be used: `torque_limit`, `preload`, or a
    /// drive's `actuation.lag`, `actuation.rate_limit`, `actuation.inner_damping`.
    #[error("{field}: {reason}")]
    Setting {
        /// The setting, as in a scene file.
        field: &'static str,
        /// Why it is rejected.
        reason: String,
    },
}

/// A law `tau_a = u(observation)` without internal state (eqs. 14 and the joint PD), for a
/// robot whose task coordinates have dimension `D`.
pub trait StaticLaw<const D: usize = 2>: Send {
    /// Number of actuators m.
    fn actuators(&self) -> usize;
    /// Torques into `tau` (length m).
    fn torque(&self, obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError>;
}

/// A law with an internal state `w` that evolves as `w' = rate(observation, w)`: the network
/// weights of eq. (20).
pub trait AdaptiveLaw<const D: usize = 2>: Send {
    /// Number of actuators m.
    fn actuators(&self) -> usize;
    /// Dimension of the internal state.
    fn state_dim(&self) -> usize;
    /// The initial internal state, into `state` (length [`AdaptiveLaw::state_dim`]).
    fn initial_state(&self, state: &mut [f64]);
    /// Torques into `tau` (length m) and the state's rate into `rate`.
    fn evaluate(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError>;
    /// The state's rate alone (what a runner that holds the torque needs between samples);
    /// the same value [`AdaptiveLaw::evaluate`] gives. Laws override it to skip the torque.
    fn rate(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let mut tau = [0.0; crate::robot::MAX_BRANCHES];
        let m = self.actuators().min(tau.len());
        self.evaluate(obs, state, &mut tau[..m], rate)
    }
    /// The law as [`std::any::Any`], for a runner that evaluates some laws in SIMD lanes
    /// (the neural PD); none by default.
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }
}

/// One control law of either kind.
#[non_exhaustive]
pub enum Controller<const D: usize = 2> {
    /// No internal state.
    Static(Box<dyn StaticLaw<D>>),
    /// With internal state (weights).
    Adaptive(Box<dyn AdaptiveLaw<D>>),
}

impl<const D: usize> Controller<D> {
    /// Wraps a static law.
    pub fn fixed(law: impl StaticLaw<D> + 'static) -> Self {
        Controller::Static(Box::new(law))
    }
    /// Wraps an adaptive law.
    pub fn adaptive(law: impl AdaptiveLaw<D> + 'static) -> Self {
        Controller::Adaptive(Box::new(law))
    }
    /// Number of actuators m.
    pub fn actuators(&self) -> usize {
        match self {
            Controller::Static(l) => l.actuators(),
            Controller::Adaptive(l) => l.actuators(),
        }
    }
    /// Dimension of the internal state (0 for static laws).
    pub fn state_dim(&self) -> usize {
        match self {
            Controller::Static(_) => 0,
            Controller::Adaptive(l) => l.state_dim(),
        }
    }
    /// Torque and state rate at `obs` with internal state `state`.
    pub fn evaluate(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        match self {
            Controller::Static(l) => l.torque(obs, tau),
            Controller::Adaptive(l) => l.evaluate(obs, state, tau, rate),
        }
    }
    /// The state's rate alone at `obs` (nothing for a static law).
    pub fn rate(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        match self {
            Controller::Static(_) => Ok(()),
            Controller::Adaptive(l) => l.rate(obs, state, rate),
        }
    }
}

/// `out -= K v` for an `m x m` gain: the joint-level damping `-Kd q_a'` of eqs. (14) and (18).
pub(crate) fn subtract_gain_times(k: &nalgebra::DMatrix<f64>, v: &[f64], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o -= (0..v.len()).map(|j| k[(i, j)] * v[j]).sum::<f64>();
    }
}
