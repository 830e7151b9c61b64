//! The laws, the control loop, sensing, drives, targets, disturbances and laws of one's own, for every kind of robot.
//!
//! One test binary per area (each links the library and rapier once); one module per subject.

#[path = "../common/mod.rs"]
mod common;

mod actuation;
mod controllers;
mod disturbances;
mod limits;
mod model_based_laws;
mod registry;
#[cfg(feature = "sensing")]
mod sensing;
mod trajectories;
