//! # parallel_npd
//!
//! Redundantly actuated planar parallel robots on the rapier physics engine, the neural PD
//! controller of the paper in `shared/paper.txt` (its eqs. 18 and 20), and an independent
//! analytic D'Alembert model (eqs. 1-8) that checks the engine run by run.
//!
//! Layers, each importing only from the ones before it (`tests/layers.rs` checks this):
//! 1. [`robot`]: description and kinematics (pure math);
//! 2. [`model`]: the analytic dynamics and integrators (pure math, no rapier);
//! 3. [`control`]: laws that see only a [`control::Observation`] and return torques;
//! 4. [`engine`]: the rapier adapter (builder, sensors, actuators, plugin);
//! 5. [`runner`]: closed-loop runs on either model, one fault monitor, traces;
//! 6. [`verify`] (engine against model) and [`analysis`] (Theorem 4, Lyapunov);
//! 7. [`scene`] (TOML scene files), then [`record`] (CSV, figures, rerun) and [`perf`]
//!    (benchmark workloads), then [`sweep`] (robustness campaigns over scenes); the
//!    `parallel-npd` tool (the `parallel_npd_cli` package) on top.
//!
//! Features, none on by default: `record` (CSV and PNG/SVG figures), `rerun` (recordings),
//! `sensing` (seeded sensor noise: rand), `sweep` (Monte-Carlo and grid sweeps and the task
//! suite: rayon, rand), `web_viewer` (rerun's web viewer), `f64` (the engine in double
//! precision). With the defaults the library depends on rapier2d, parry2d, nalgebra, serde,
//! serde_json, serde_path_to_error, toml and thiserror only.
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]
#![cfg_attr(docsrs, feature(doc_cfg))]

pub mod analysis;
pub mod control;
pub mod engine;
pub mod model;
pub mod perf;
pub mod record;
pub mod robot;
pub mod runner;
pub mod scene;
#[cfg(feature = "sweep")]
#[cfg_attr(docsrs, doc(cfg(feature = "sweep")))]
pub mod suite;
#[cfg(feature = "sweep")]
#[cfg_attr(docsrs, doc(cfg(feature = "sweep")))]
pub mod sweep;
pub mod verify;

/// The README's Rust snippets, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
