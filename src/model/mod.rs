//! The analytic model of record: D'Alembert's reduction of the open-chain dynamics (eq. 1) to the
//! end-effector coordinates (eq. 8). Pure math on nalgebra; it never touches rapier.

mod branch_dynamics;
mod integrate;
mod inverse_dynamics;
mod open_loop;
mod platform;
mod platform_regressor;
mod redundancy;
mod regressor;
mod task_space;

pub use branch_dynamics::{BranchDynamics, branch_dynamics, branch_potential};
pub use integrate::{Dopri5, OdeSystem, Rk4};
pub use inverse_dynamics::{InverseDynamicsError, inverse_dynamics, required_force};
pub use open_loop::OpenLoop;
pub use platform::{
    PlatformDynamics, PlatformTaskSpace, platform_energy, platform_forward_dynamics,
    platform_potential, platform_task_space, platform_task_space_from,
};
pub use platform_regressor::{
    PLATFORM_PARAMETERS, PlatformRegressor, platform_parameter_count, platform_parameters,
};
pub use redundancy::{Resolution, ResolutionError};
pub use regressor::{
    DynamicParameters, MAX_PARAMETERS, PARAMETERS_PER_BRANCH, Regressor, parameter_count,
};
pub use task_space::{
    TaskSpace, forward_dynamics, forward_dynamics_from, forward_dynamics_with, gravity_at,
    mechanical_energy, task_space, task_space_at,
};
