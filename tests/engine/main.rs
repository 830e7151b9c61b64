//! rapier: the engine set-up, its agreement with the analytic model, its convergence, joints, faults and the drop-in plugin in a user's world, for every kind of robot.
//!
//! One test binary per area (each links the library and rapier once); one module per subject.

#[path = "../common/mod.rs"]
mod common;

mod agreement;
mod convergence;
mod dynamic_base;
mod faults;
mod joints;
mod setup;
mod two_robots;
