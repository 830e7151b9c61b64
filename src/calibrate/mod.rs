//! From a robot's measurements to its model (feature `calibrate`).
//!
//! - [`measurement`]: a measurement set (actuated angles, the elbows' where they are read, and
//!   the measured pose at each pose), its CSV form, checked by row and column;
//! - [`collect`](mod@collect): a simulated rig (seeded poses in the workspace, encoders and
//!   camera with noise and zero offsets) on a robot of known geometry;
//! - [`calibrate`](fn@calibrate): kinematic calibration by the loop residuals of every branch
//!   ([`kinematic`]), Levenberg-Marquardt, the identifiable set named, standard errors, the
//!   error on held-out poses, and the observability indices ([`observability`]);
//! - [`select_poses`]: the pose set from a candidate grid that maximises an index;
//! - [`identify_dynamics`]: the base dynamic parameters of eq. (8) from `(X, X', X'', tau)`;
//! - [`identify_consistent`]: the physical parameters behind them, consistent by construction;
//! - [`design_excitation`]: the Fourier-series trajectory that excites them best.

pub mod collect;
pub mod consistent;
pub mod derivatives;
pub mod dynamics;
pub mod excitation;
mod fit;
pub mod kinematic;
mod lm;
pub mod measurement;
pub mod observability;
mod select;

pub use collect::{Rig, collect, read_states, workspace_poses};
pub use consistent::{ConsistentDynamics, LinkDynamics, PhysicalEstimate, identify_consistent};
pub use dynamics::{
    BaseEstimate, DynamicIdentification, DynamicSample, Log, LogTorque, identify_dynamics,
    parameter_names,
};
pub use excitation::{
    Criterion, Excitation, ExcitationDesign, ExcitationLimits, design_excitation,
    excitation_condition,
};
pub use fit::{Calibration, Estimate, RANK_TOLERANCE, Undetermined, calibrate};
pub use kinematic::{Geometry, Parameter, Quantity};
pub use lm::Minimisation;
pub use measurement::{DataError, MeasuredJoints, Measurement, MeasurementSet};
pub use observability::{Index, Observability};
pub use select::{Selection, select_poses};

/// The sensors' noise a calibration weights its residuals with: standard deviations of the
/// camera's position (m) and orientation (rad), of the actuated joints' encoders and of the
/// elbows' (rad, where they are read). All zero: every residual weighs the same.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Noise {
    /// Camera position noise, m.
    pub camera: f64,
    /// Camera orientation noise, rad (a platform's `psi`).
    pub camera_angle: f64,
    /// Encoder noise, rad.
    pub encoder: f64,
    /// The passive (elbow) joints' encoder noise, rad (used where a set measures them).
    pub elbow: f64,
}

impl Noise {
    /// The noise checked: every value finite and `>= 0`, the camera's at most 1 m and the
    /// angles' at most pi rad (beyond, a measurement says nothing).
    pub fn checked(self) -> Result<Self, CalibrationError> {
        use std::f64::consts::PI;
        for (v, name, most, range) in [
            (self.camera, "camera_noise", 1.0, "[0, 1] m"),
            (self.camera_angle, "camera_angle_noise", PI, "[0, pi] rad"),
            (self.encoder, "encoder_noise", PI, "[0, pi] rad"),
            (self.elbow, "elbow_noise", PI, "[0, pi] rad"),
        ] {
            if !(v.is_finite() && (0.0..=most).contains(&v)) {
                return Err(CalibrationError::Noise {
                    field: name,
                    reason: format!(
                        "a standard deviation in {range}, got {}",
                        crate::robot::readable(v)
                    ),
                });
            }
        }
        Ok(self)
    }

    /// The camera's noise on task coordinate `k` (`x`, `y` in m; `psi` in rad).
    pub(crate) fn of_coordinate(&self, k: usize) -> f64 {
        if k < 2 {
            self.camera
        } else {
            self.camera_angle
        }
    }
}

/// Why a calibration cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// The data were measured on a robot with another number of branches.
    #[error("the measurements have {data} actuated angles per pose; the robot has {robot}")]
    Branches {
        /// Angles per pose in the data.
        data: usize,
        /// Branches of the robot.
        robot: usize,
    },
    /// A noise level that cannot be used.
    #[error("`{field}`: {reason}")]
    Noise {
        /// The setting.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// The measurements determine none of the parameters.
    #[error("the measurements determine none of the parameters (do the poses move the robot?)")]
    NothingDetermined,
    /// The candidate poses of a selection cannot be used.
    #[error("candidate poses: {0}")]
    Candidates(String),
    /// Stopped before it finished (a signal).
    #[error("stopped before the search finished")]
    Interrupted,
    /// An excitation design that cannot be made.
    #[error("`{field}`: {reason}")]
    Excitation {
        /// The setting.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// Fewer residuals than parameters to fit.
    #[error(
        "{poses} poses give {residuals} loop residuals for {parameters} parameters: measure more poses"
    )]
    TooFewPoses {
        /// Poses.
        poses: usize,
        /// Residuals (poses x branches, twice where the elbows are measured).
        residuals: usize,
        /// Parameters the data determine.
        parameters: usize,
    },
}
