//! The rapier adapter: builds the robot into a caller's world (revolute impulse joints, or a
//! multibody for the open chain, with revolute impulse joints closing the loops), reads its
//! sensors, applies the active torques, and runs a controller as a plugin once per step or per
//! control period. The plugin is written once for every kind of robot ([`EngineRobot`],
//! [`BuiltRobot`]); what differs per kind is how it is built and read.
//!
//! rapier's API speaks glam-style types in `Real` (f32, or f64 with the `f64` feature); this
//! module converts to nalgebra `f64` at its boundary, so nothing above it sees rapier types.
// `as Real` is a real conversion in f32 builds and a no-op with the `f64` feature.
#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

mod builder;
mod error;
mod frame;
mod handles;
mod kind;
mod link;
mod platform;
mod plugin;
mod sensors;

pub use builder::{JointModel, ROBOT_GROUP, RobotBuilder, RobotJoint, Sets};
pub use error::EngineError;
pub use frame::BasePose;
pub use handles::RobotHandles;
pub use kind::{BuiltRobot, EngineRobot};
pub use link::LinkSpec;
pub use platform::{PlatformBuilder, PlatformHandles};
pub use plugin::ControllerPlugin;
pub use sensors::{KeptTorques, Sensors, TipWrench};

#[cfg(feature = "f64")]
pub use parry2d_f64 as parry;
#[cfg(feature = "f64")]
pub use rapier2d_f64 as rapier;

#[cfg(not(feature = "f64"))]
pub use parry2d as parry;
#[cfg(not(feature = "f64"))]
pub use rapier2d as rapier;

use rapier::math::{Real, Vector};

/// nalgebra f64 to rapier.
pub(crate) fn to_rapier(v: &nalgebra::Vector2<f64>) -> Vector {
    Vector::new(v[0] as Real, v[1] as Real)
}

/// rapier to nalgebra f64.
pub(crate) fn from_rapier(v: Vector) -> nalgebra::Vector2<f64> {
    nalgebra::Vector2::new(v.x as f64, v.y as f64)
}
