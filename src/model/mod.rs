//! The analytic model of record: D'Alembert's reduction of the open-chain dynamics (eq. 1) to the
//! task coordinates (eq. 8), for every kind of robot ([`crate::robot::Mechanism`]). Pure math
//! on nalgebra; it never touches rapier.

mod branch_dynamics;
mod integrate;
mod inverse_dynamics;
mod open_loop;
mod redundancy;
mod regressor;
mod task_space;

pub use branch_dynamics::{BranchDynamics, branch_dynamics, branch_potential};
pub use integrate::{Dopri5, Dopri5Error, OdeSystem, Rk4};
#[cfg(feature = "calibrate")]
pub(crate) use inverse_dynamics::force_from;
pub(crate) use inverse_dynamics::s_of_motions;
pub use inverse_dynamics::{InverseDynamicsError, inverse_dynamics, required_force};
pub use open_loop::OpenLoop;
pub(crate) use redundancy::least_norm_lanes;
pub use redundancy::{Resolution, ResolutionError};
pub(crate) use regressor::branch_columns;
#[cfg(feature = "calibrate")]
pub(crate) use regressor::branch_parameters;
pub use regressor::{
    DynamicParameters, MAX_PARAMETERS, PARAMETERS_PER_BRANCH, Regressor, parameter_count,
};
pub(crate) use task_space::damping_force_of;
pub use task_space::{
    TaskSpace, forward_dynamics, forward_dynamics_from, forward_dynamics_lanes,
    forward_dynamics_with, gravity_at, mechanical_energy, potential_energy, task_space,
    task_space_at,
};
