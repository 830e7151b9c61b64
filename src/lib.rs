//! # parallel_npd
//!
//! Redundantly actuated planar parallel robots on the rapier physics engine, the neural PD
//! controller of the paper in `shared/paper.txt` (its eqs. 18 and 20), and an independent
//! analytic D'Alembert model (eqs. 1-8) that checks the engine run by run.
//!
//! Layers, each usable alone:
//! - [`robot`]: description and kinematics (pure math);
//! - [`model`]: the analytic dynamics and integrators (pure math, no rapier);
//! - [`control`]: controllers that see only an [`control::Observation`] and return torques;
//! - [`engine`]: the rapier adapter (builder, sensors, actuators, plugin);
//! - [`sim`], [`scene`], [`record`]: runs, scene files, recordings and plots;
//! - [`perf`]: the timed workloads of the benchmarks.
#![warn(missing_docs)]

pub mod control;
pub mod engine;
pub mod model;
pub mod perf;
pub mod record;
pub mod robot;
pub mod scene;
pub mod sim;

/// The README's Rust snippets, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
