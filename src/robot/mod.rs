//! Robot description: N planar two-link (RR) branches whose tips meet at the end effector.
//!
//! This is the single source of truth for geometry and inertia (the MuJoCo "model" idea): the
//! analytic model, the rapier builder and the controllers' estimated kinematics all read it.
//! Conventions follow Section IV of the paper: `q = [theta_1..theta_N, phi_1..phi_N]`, where
//! `theta_i` is link 1's angle from +x and `phi_i` is link 2's angle relative to link 1.

mod atan2;
mod branch_kinematics;
mod configuration;
mod dim;
pub mod exact;
mod exp;
mod jacobian;
mod kinematics;
mod lanes;
mod mechanism;
mod platform;
mod platform_kinematics;
mod platform_lanes;
mod presets;
mod real;
pub use presets::{PRESET_NAMES, STANDARD_GRAVITY, table_i_branch};

pub(crate) use atan2::atan2_of;
pub use branch_kinematics::{
    BRANCH_SINGULAR_EPS, BranchLanes, BranchMotion, BranchParams, BranchTrig,
};
#[allow(unused_imports)]
pub(crate) use branch_kinematics::{
    check_reach, check_regular, inverse_jacobian, jacobian, jacobian_rate, motion, reach, trig_at,
};
pub use configuration::Configuration;
pub(crate) use configuration::{continued_angles, wrap_to_pi};
pub(crate) use dim::{inverse_lanes, mul, small_determinant, small_inverse, sym_eigen_range};
pub(crate) use exp::exp_of;
pub use jacobian::{ActuationJacobian, SingularityMeasure};
pub(crate) use jacobian::{mul_of, pinv_t_mul_lanes};
pub use kinematics::{AssemblyMode, POINT_FK_TOLERANCE};
pub use lanes::{MechanismLanes, Packed, PointLanes, check_regular_lanes, lane_of, trig_lane};
pub(crate) use mechanism::trig_of;
pub use mechanism::{
    EndEffectorList, EndEffectorTerms, MAX_END_EFFECTOR_PARAMETERS, Mechanism, RobotKind,
};
pub use platform::{
    FK_MAX_ITERATIONS, FK_TOLERANCE, Platform, PlatformBranch, PlatformDescription, PlatformPose,
    PlatformRobot,
};
pub use platform_lanes::PlatformLanes;
pub use real::{F64x4, LANES, LaneFaults, Real};

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A number for a message: as written between 1e-4 and 1e6, in powers of ten beyond (Rust's
/// plain form of 1e-300 is three hundred zeros). Every layer's messages write numbers so.
pub fn readable(v: f64) -> String {
    if v == 0.0 || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A measured value as a person reads it: four significant digits, plain for everyday
/// magnitudes (`1.341`, `0.0213`), in exponent form beyond (`3.200e-7`).
pub fn measured(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    if (1e-4..1e6).contains(&v.abs()) {
        let decimals = (3 - v.abs().log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// Largest number of branches any fixed-size buffer in the crate is sized for.
pub const MAX_BRANCHES: usize = 8;

/// The sign of the elbow angle `phi_i` a branch is assembled in (its working mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ElbowMode {
    /// `phi_i > 0`: link 2 turns counter-clockwise from link 1.
    Positive,
    /// `phi_i < 0`.
    Negative,
}

impl ElbowMode {
    /// +1 or -1.
    pub fn sign(self) -> f64 {
        match self {
            ElbowMode::Positive => 1.0,
            ElbowMode::Negative => -1.0,
        }
    }
}

/// One two-link branch (Table I per branch). Lengths in m, masses in kg, inertias in kg m^2
/// about each link's centre of mass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Branch {
    /// Base point `A_i` (the active joint), in the robot frame.
    #[serde(deserialize_with = "exact::array")]
    pub base: [f64; 2],
    /// Length of link 1, `a_i`.
    pub a: f64,
    /// Length of link 2, `b_i`.
    pub b: f64,
    /// Distance from the base to link 1's centre of mass, `a_ci`.
    pub a_c: f64,
    /// Distance from the elbow to link 2's centre of mass, `b_ci`.
    pub b_c: f64,
    /// Mass of link 1, `m1_i`.
    pub m1: f64,
    /// Mass of link 2, `m2_i`.
    pub m2: f64,
    /// Inertia of link 1 about its centre of mass, `I1_i`.
    pub i1: f64,
    /// Inertia of link 2 about its centre of mass, `I2_i`.
    pub i2: f64,
    /// Working mode (sign of `phi_i`).
    pub elbow: ElbowMode,
}

/// One branch as written: its two links and base point (Table I's quantities), and for a
/// platform robot where its last joint sits on the platform.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BranchSpec {
    /// Base point `A_i`, m.
    #[serde(deserialize_with = "exact::array")]
    pub base: [f64; 2],
    /// A platform robot's attachment point `c_i` in the platform frame, m (refused for a point
    /// robot).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "exact::option"
    )]
    pub attach: Option<[f64; 2]>,
    /// Length of link 1, m.
    pub a: f64,
    /// Length of link 2, m.
    pub b: f64,
    /// Distance from the base to link 1's centre of mass, m.
    pub a_c: f64,
    /// Distance from the elbow to link 2's centre of mass, m.
    pub b_c: f64,
    /// Mass of link 1, kg.
    pub m1: f64,
    /// Mass of link 2, kg.
    pub m2: f64,
    /// Inertia of link 1 about its centre of mass, kg m^2.
    pub i1: f64,
    /// Inertia of link 2 about its centre of mass, kg m^2.
    pub i2: f64,
    /// Working mode (sign of `phi_i`).
    pub elbow: ElbowMode,
}

impl BranchSpec {
    /// The links.
    pub fn links(&self) -> Branch {
        Branch {
            base: self.base,
            a: self.a,
            b: self.b,
            a_c: self.a_c,
            b_c: self.b_c,
            m1: self.m1,
            m2: self.m2,
            i1: self.i1,
            i2: self.i2,
            elbow: self.elbow,
        }
    }

    /// A point robot's branch as written.
    pub fn of(b: &Branch) -> Self {
        Self {
            base: b.base,
            attach: None,
            a: b.a,
            b: b.b,
            a_c: b.a_c,
            b_c: b.b_c,
            m1: b.m1,
            m2: b.m2,
            i1: b.i1,
            i2: b.i2,
            elbow: b.elbow,
        }
    }

    /// A platform robot's branch as written.
    pub fn of_platform(b: &PlatformBranch) -> Self {
        Self {
            attach: Some(b.attach),
            ..Self::of(&b.links)
        }
    }
}

/// A point mass carried at the end effector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// Mass in kg.
    pub mass: f64,
}

/// Viscous joint damping (N m s/rad). Zero by default: the paper's model is frictionless.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointDamping {
    /// On every active (base) joint.
    pub active: f64,
    /// On every passive (elbow) joint; the paper's `tau_p` as friction.
    pub passive: f64,
}

/// What describes a robot, as written in a scene file: any values. [`Robot::new`] checks them
/// and makes the [`Robot`] every model, law and builder takes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDescription {
    /// The branches; branch 1 carries the end effector in the open-chain form.
    pub branches: Vec<Branch>,
    /// Gravity vector in m/s^2.
    #[serde(deserialize_with = "exact::array")]
    pub gravity: [f64; 2],
    /// Optional point payload at the end effector.
    #[serde(default)]
    pub payload: Option<Payload>,
    /// Optional viscous joint damping.
    #[serde(default)]
    pub damping: JointDamping,
}

/// A redundantly (or exactly, N = 2) actuated planar parallel robot, checked: 2 to
/// [`MAX_BRANCHES`] physical branches, finite gravity, a payload and damping `>= 0`. Only
/// [`Robot::new`] (and the presets) make one, so every function of the crate may assume it is
/// valid; change one through its [`RobotDescription`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RobotDescription", into = "RobotDescription")]
pub struct Robot {
    desc: RobotDescription,
}

impl TryFrom<RobotDescription> for Robot {
    type Error = ModelError;
    fn try_from(desc: RobotDescription) -> Result<Self, ModelError> {
        Robot::new(desc)
    }
}

impl From<Robot> for RobotDescription {
    fn from(robot: Robot) -> Self {
        robot.desc
    }
}

/// A description or state the model cannot work with. Every variant names where it happened.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter outside its physical range.
    #[error("branch {branch}: field `{field}` = {value}: {reason}")]
    BadBranchParameter {
        /// 1-based branch number.
        branch: usize,
        /// Field name as in the description.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A robot-level parameter outside its range.
    #[error("robot: field `{field}`: {reason}")]
    BadRobotParameter {
        /// Field name.
        field: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// The point is out of a branch's reach.
    #[error("branch {branch}: point ({x:.6}, {y:.6}) m is unreachable ({reason})")]
    Unreachable {
        /// 1-based branch number.
        branch: usize,
        /// The point.
        x: f64,
        /// The point.
        y: f64,
        /// Too far or too near.
        reason: &'static str,
    },
    /// A branch is at (or too near) its serial singularity (`sin phi_i` ~ 0).
    #[error("branch {branch}: singular configuration, |sin(phi)| = {sin_phi:.3e}")]
    BranchSingular {
        /// 1-based branch number.
        branch: usize,
        /// `|sin phi_i|`.
        sin_phi: f64,
    },
    /// The actuation Jacobian S is rank deficient or badly conditioned.
    #[error("S is singular or ill-conditioned: condition number {cond:.3e} > limit {limit:.3e}")]
    SingularS {
        /// Condition number of S.
        cond: f64,
        /// The limit that was exceeded.
        limit: f64,
    },
    /// Forward kinematics found no assembly for the given active joints.
    #[error("forward kinematics: no assembly ({reason})")]
    NoAssembly {
        /// Why.
        reason: String,
    },
    /// A non-finite value met where a finite one is needed.
    #[error("non-finite value in `{what}`")]
    NonFinite {
        /// What held it.
        what: &'static str,
    },
}

impl Branch {
    /// Base point as a vector.
    pub fn base_point(&self) -> Vector2<f64> {
        Vector2::new(self.base[0], self.base[1])
    }

    /// Checks that the branch is physical; `index` is 0-based.
    pub(crate) fn validate(&self, index: usize) -> Result<(), ModelError> {
        let bad = |field, value, reason| ModelError::BadBranchParameter {
            branch: index + 1,
            field,
            value,
            reason,
        };
        for (field, v) in [("base[0]", self.base[0]), ("base[1]", self.base[1])] {
            if !v.is_finite() {
                return Err(bad(field, v, "must be finite"));
            }
        }
        for (field, v) in [
            ("a", self.a),
            ("b", self.b),
            ("m1", self.m1),
            ("m2", self.m2),
            ("i1", self.i1),
            ("i2", self.i2),
        ] {
            if !v.is_finite() || v <= 0.0 {
                return Err(bad(field, v, "must be finite and positive"));
            }
        }
        if !(self.a_c.is_finite() && (0.0..=self.a).contains(&self.a_c)) {
            return Err(bad(
                "a_c",
                self.a_c,
                "centre of mass must lie on link 1 (0 <= a_c <= a)",
            ));
        }
        if !(self.b_c.is_finite() && (0.0..=self.b).contains(&self.b_c)) {
            return Err(bad(
                "b_c",
                self.b_c,
                "centre of mass must lie on link 2 (0 <= b_c <= b)",
            ));
        }
        Ok(())
    }
}

impl Robot {
    /// Checks every parameter of `desc`: 2 to [`MAX_BRANCHES`] branches, each physical
    /// ([`Branch`]'s units), finite gravity, payload mass and damping finite and `>= 0`.
    pub fn new(desc: RobotDescription) -> Result<Robot, ModelError> {
        validate(&desc)?;
        Ok(Robot { desc })
    }

    /// A robot the crate builds itself from values it knows to be valid (the presets).
    pub(crate) fn trusted(desc: RobotDescription) -> Robot {
        Robot { desc }
    }

    /// The description it was made from.
    pub fn description(&self) -> &RobotDescription {
        &self.desc
    }

    /// The description, to change and check again with [`Robot::new`].
    pub fn into_description(self) -> RobotDescription {
        self.desc
    }

    /// Gravity, m/s^2.
    pub fn gravity(&self) -> [f64; 2] {
        self.desc.gravity
    }

    /// The point payload at the end effector, if any.
    pub fn payload(&self) -> Option<&Payload> {
        self.desc.payload.as_ref()
    }

    /// Payload mass (0 without payload).
    pub fn payload_mass(&self) -> f64 {
        self.desc.payload.as_ref().map_or(0.0, |p| p.mass)
    }

    /// The same robot carrying a point payload of `mass` kg at the end effector (0: none).
    pub fn with_payload_mass(mut self, mass: f64) -> Result<Robot, ModelError> {
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(ModelError::BadRobotParameter {
                field: "payload.mass",
                reason: format!("must be finite and >= 0 kg, got {mass}"),
            });
        }
        self.desc.payload = (mass > 0.0).then_some(Payload { mass });
        Ok(self)
    }
}

/// Every check of [`Robot::new`].
fn validate(desc: &RobotDescription) -> Result<(), ModelError> {
    let n = desc.branches.len();
    if !(2..=MAX_BRANCHES).contains(&n) {
        return Err(ModelError::BadRobotParameter {
            field: "branches",
            reason: format!("needs 2 to {MAX_BRANCHES} branches, got {n}"),
        });
    }
    for (i, br) in desc.branches.iter().enumerate() {
        br.validate(i)?;
    }
    if !desc.gravity.iter().all(|g| g.is_finite()) {
        return Err(ModelError::BadRobotParameter {
            field: "gravity",
            reason: "must be finite".into(),
        });
    }
    if let Some(p) = &desc.payload
        && (!p.mass.is_finite() || p.mass < 0.0)
    {
        return Err(ModelError::BadRobotParameter {
            field: "payload.mass",
            reason: format!("must be finite and >= 0 kg, got {}", p.mass),
        });
    }
    for (field, v) in [
        ("damping.active", desc.damping.active),
        ("damping.passive", desc.damping.passive),
    ] {
        if !v.is_finite() || v < 0.0 {
            return Err(ModelError::BadRobotParameter {
                field,
                reason: format!("must be finite and >= 0 N m s/rad, got {v}"),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{measured, readable};

    #[test]
    fn numbers_read_as_a_person_writes_them() {
        assert_eq!(readable(10.0), "10");
        assert_eq!(readable(1e-9), "1e-9");
        assert_eq!(measured(1.3412825016997347), "1.341");
        assert_eq!(measured(0.021346), "0.02135");
        assert_eq!(measured(1234.5678), "1235");
        assert_eq!(measured(3.2e-7), "3.200e-7");
        assert_eq!(measured(0.0), "0");
    }
}
