//! The serde shape of a platform-robot scene: the sections of a point-robot scene, with the
//! task coordinates `X = (x, y, psi)` (m, m, rad) wherever a pose is written.

use super::super::spec::{Diagonal, Law, LawParams, ModelChoice, NetworkSpec};
use crate::robot::{JointDamping, Platform, PlatformBranch};
use crate::runner::Limits;
use serde::{Deserialize, Serialize};

/// A whole platform-robot scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformScene {
    /// One line saying what the scene shows.
    pub description: String,
    /// The true robot.
    pub robot: PlatformRobotSpec,
    /// The controller's estimated kinematics (exact when absent).
    #[serde(default)]
    pub estimate: Option<PlatformEstimateSpec>,
    /// The initial pose (at rest).
    pub initial: PlatformInitialSpec,
    /// The pose(s) to reach.
    pub target: PlatformTargetSpec,
    /// The law and its gains.
    pub controller: PlatformControllerSpec,
    /// Simulation settings.
    pub simulation: PlatformSimulationSpec,
    /// Fault limits (`max_cond_s` bounds the condition number of `S diag(1, 1, 1/L)`).
    #[serde(default)]
    pub limits: Limits,
    /// Outputs written by `run`.
    #[serde(default)]
    pub outputs: PlatformOutputSpec,
    /// The tolerances the run's summary measures settling against.
    #[serde(default)]
    pub metrics: PlatformMetricsSpec,
    /// Forces at the platform's origin and payloads put on it during the run
    /// (`[[disturbance]]`, as a point robot's: `kind`, `start`, `duration`, `force`, `mass`).
    #[serde(default)]
    pub disturbance: Vec<crate::runner::Disturbance>,
    /// What the law measures (`[sensing]`, as a point robot's: `seed`, `camera`, `encoders`);
    /// the camera sees the pose, its `noise` and `resolution` in metres, `/ L` radians for the
    /// orientation. Absent: ideal.
    #[serde(default)]
    pub sensing: Option<super::super::spec::SensingSpec>,
    /// The drives between the law and the joints (`[actuation]`, as a point robot's: `lag`,
    /// `rate_limit`; `inner_damping` has no inner loop to close here, the law running at every
    /// step). Absent: ideal torque sources.
    #[serde(default)]
    pub actuation: Option<super::super::spec::ActuationSpec>,
}

/// `[robot]`: a platform preset (`three_rrr`, `four_rrr`) or the branches and the platform
/// written out (then `branches` with each branch's `attach` point and `[robot.platform]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformRobotSpec {
    /// `three_rrr` or `four_rrr`.
    #[serde(default)]
    pub preset: Option<String>,
    /// Every branch: links, base point, elbow mode and attachment point `attach` (platform
    /// frame, m).
    #[serde(default)]
    pub branches: Option<Vec<PlatformBranch>>,
    /// The platform's mass (kg), centre of mass (platform frame, m) and inertia about it
    /// (kg m^2).
    #[serde(default)]
    pub platform: Option<Platform>,
    /// Gravity, m/s^2 (default 9.8 along -y).
    #[serde(default)]
    pub gravity: Option<[f64; 2]>,
    /// Viscous joint damping, N m s/rad.
    #[serde(default)]
    pub damping: Option<JointDamping>,
}

/// `[estimate]`: the kinematics the controller believes in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformEstimateSpec {
    /// Every link length and attachment radius scaled by `1 + relative_error`.
    #[serde(default)]
    pub relative_error: Option<f64>,
    /// Per-branch attachment points, platform frame, m.
    #[serde(default)]
    pub attach: Option<Vec<[f64; 2]>>,
    /// Per-branch base points, m.
    #[serde(default)]
    pub bases: Option<Vec<[f64; 2]>>,
}

/// `[initial]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformInitialSpec {
    /// `X(t0) = (x, y, psi)`: m, m, rad.
    pub x: [f64; 3],
}

/// `[target]`: one pose (`x`) or a schedule of poses (`schedule`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformTargetSpec {
    /// `X_d = (x, y, psi)`: m, m, rad.
    #[serde(default)]
    pub x: Option<[f64; 3]>,
    /// Poses each held from its time `t` (s), the first at 0.
    #[serde(default)]
    pub schedule: Option<Vec<PlatformStepSpec>>,
    /// A path of the platform's origin with its orientation held or turning.
    #[serde(default)]
    pub path: Option<PlatformPathSpec>,
}

/// The shapes a platform path takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlatformPathKind {
    /// `center + radius (cos w t, sin w t)`.
    Circle,
    /// Gerono's figure-eight `center + half_width (sin w t, sin w t cos w t)`.
    Lemniscate,
}

/// `[target] path`: the origin's path and the orientation along it,
/// `psi(t) = psi + psi_amplitude sin(2 pi t / psi_period)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformPathSpec {
    /// `circle` or `lemniscate`.
    pub kind: PlatformPathKind,
    /// The circle's centre or the figure-eight's crossing point, m.
    pub center: [f64; 2],
    /// The circle's radius, m.
    #[serde(default)]
    pub radius: Option<f64>,
    /// The figure-eight's half width, m.
    #[serde(default)]
    pub half_width: Option<f64>,
    /// Time per turn or figure, s.
    pub period: f64,
    /// The mean orientation, rad.
    #[serde(default)]
    pub psi: f64,
    /// The orientation's swing about it, rad (0: held).
    #[serde(default)]
    pub psi_amplitude: f64,
    /// The time of one swing, s (default: the path's period).
    #[serde(default)]
    pub psi_period: Option<f64>,
}

/// One pose of a schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformStepSpec {
    /// From this time, s.
    pub t: f64,
    /// The pose, (m, m, rad).
    pub x: [f64; 3],
}

/// `[controller]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformControllerSpec {
    /// The law: a built-in one (`neural_pd`, `pd_gravity`, `joint_pd`, `zero_torque`,
    /// `computed_torque`, `augmented_pd`, `slotine_li`) or one registered for platform robots
    /// ([`crate::scene::Registry::with_platform_law`]).
    pub law: Law,
    /// `Kp`'s diagonal `(x, y, psi)`: N/m, N/m, N m/rad (one number: all three; not for
    /// `joint_pd`).
    #[serde(default)]
    pub kp: Option<Diagonal>,
    /// `neural_pd`, `joint_pd`: `Kd` per actuator, N m s/rad; `pd_gravity`: the task-space `Kd`
    /// diagonal `(x, y, psi)`, N s/m, N s/m, N m s/rad (not for the model-based laws).
    #[serde(default)]
    pub kd: Option<Diagonal>,
    /// `joint_pd`: the joint stiffness per actuator, N m/rad.
    #[serde(default)]
    pub kq: Option<Diagonal>,
    /// `Kv` (`neural_pd`).
    #[serde(default)]
    pub kv: Option<Diagonal>,
    /// `kappa_1` (`neural_pd`).
    #[serde(default)]
    pub kappa1: Option<f64>,
    /// `kappa_2` (`neural_pd`).
    #[serde(default)]
    pub kappa2: Option<f64>,
    /// `mu` (`neural_pd`).
    #[serde(default)]
    pub mu: Option<f64>,
    /// The network (`neural_pd`), fed with all 2k joint angles.
    #[serde(default)]
    pub network: Option<NetworkSpec>,
    /// The constant `c` of Theorem 4's proof, for `check` (`neural_pd`; default 1).
    #[serde(default)]
    pub c: Option<f64>,
    /// The model-based laws' closed-loop natural frequency, rad/s
    /// ([`crate::control::GainRule`]).
    #[serde(default)]
    pub omega: Option<f64>,
    /// Their damping ratio.
    #[serde(default)]
    pub zeta: Option<f64>,
    /// `slotine_li`: the adaptation gain `Gamma = gamma diag(theta_0^2)`.
    #[serde(default)]
    pub gamma: Option<f64>,
    /// `pd_gravity`: `S` and `G` of the true robot (`true`, default) or of the estimate.
    #[serde(default)]
    pub gravity_model: Option<super::super::spec::GravityModel>,
    /// Per-actuator torque limits, N m (one number: all): every law's torques clipped to them,
    /// and the model-based laws' wrench distributed within them.
    #[serde(default)]
    pub torque_limit: Option<Diagonal>,
    /// The model-based laws on a redundant robot (k > 3): every drive kept loaded to its side
    /// of the internal force at the first target pose by at least this many N m.
    #[serde(default)]
    pub drive_preload: Option<f64>,
    /// A registered law's parameters (`[controller.params]`), read by its own type.
    #[serde(default)]
    pub params: Option<LawParams>,
    /// Any law on a redundant robot (k > 3): a constant internal force of this many N m added
    /// along the null space of `S-hat^T` ([`crate::control::PlatformPreload`]).
    #[serde(default)]
    pub preload: Option<f64>,
}

/// `[simulation]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformSimulationSpec {
    /// Which model(s).
    pub model: ModelChoice,
    /// The physics (and RK4) step, which is also the control period, s.
    pub dt: f64,
    /// The run's length, s.
    pub duration: f64,
    /// rapier's solver iterations.
    #[serde(default = "default_iterations")]
    pub solver_iterations: usize,
    /// How the branches' joints enter rapier: `multibody` (default) or `impulse`.
    #[serde(default)]
    pub joints: crate::engine::JointModel,
    /// Record one sample every this many steps (default: every 10 ms).
    #[serde(default)]
    pub record_every: Option<usize>,
}

fn default_iterations() -> usize {
    4
}

/// `[outputs]`: paths, `{scene}` replaced by the scene's file stem.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformOutputSpec {
    /// A rerun recording.
    #[serde(default)]
    pub rrd: Option<String>,
    /// A CSV of every recorded sample.
    #[serde(default)]
    pub csv: Option<String>,
}

/// `[metrics]`: settled means within both tolerances for good.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlatformMetricsSpec {
    /// Position tolerance, m.
    pub position_tolerance: f64,
    /// Orientation tolerance, rad.
    pub angle_tolerance: f64,
}

impl Default for PlatformMetricsSpec {
    fn default() -> Self {
        Self {
            position_tolerance: 1e-3,
            angle_tolerance: 1e-3,
        }
    }
}
