//! The analytic model: kinematics and dynamics identities, inverse dynamics, redundancy resolution and Theorem 4, for every kind of robot.
//!
//! One test binary per area (each links the library and rapier once); one module per subject.

#[path = "../common/mod.rs"]
mod common;

#[cfg(feature = "calibrate")]
mod calibration;
#[cfg(feature = "calibrate")]
mod consistent;
mod dynamics;
#[cfg(feature = "calibrate")]
mod elbow_calibration;
#[cfg(feature = "calibrate")]
mod excitation;
mod identities;
mod inverse_dynamics;
mod kinematics;
mod platform_kinematics;
mod properties;
mod redundancy;
mod resolution;
mod theorem4;
