//! The serde shape of a scene file.

use crate::engine::BasePose;
use crate::robot::{Branch, JointDamping, Payload};
use crate::runner::{ControlSampling, Limits};
use serde::{Deserialize, Serialize};

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// One line saying what the scene shows.
    pub description: String,
    /// The true robot.
    pub robot: RobotSpec,
    /// The controller's estimated kinematics (exact when absent).
    #[serde(default)]
    pub estimate: Option<EstimateSpec>,
    /// Initial state.
    pub initial: InitialSpec,
    /// Set point(s).
    pub target: TargetSpec,
    /// Control law and gains.
    pub controller: ControllerSpec,
    /// Simulation settings.
    pub simulation: SimulationSpec,
    /// Fault limits.
    #[serde(default)]
    pub limits: Limits,
    /// Outputs written by `run`.
    #[serde(default)]
    pub outputs: OutputSpec,
}

/// The robot: a preset, optionally with its fields overridden, or full branches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// `paper`, `five_bar` or `four_branch`.
    #[serde(default)]
    pub preset: Option<String>,
    /// Full branch descriptions (instead of a preset).
    #[serde(default)]
    pub branches: Option<Vec<Branch>>,
    /// Gravity override, m/s^2.
    #[serde(default)]
    pub gravity: Option<[f64; 2]>,
    /// Point payload at the end effector.
    #[serde(default)]
    pub payload: Option<Payload>,
    /// Viscous joint damping.
    #[serde(default)]
    pub damping: Option<JointDamping>,
    /// Where the robot sits in the engine's world.
    #[serde(default)]
    pub base_pose: BasePose,
}

/// Estimated kinematics for the controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimateSpec {
    /// Every link length scaled by `1 + relative_error`.
    #[serde(default)]
    pub relative_error: Option<f64>,
    /// Per-branch link lengths `[a, b]`.
    #[serde(default)]
    pub lengths: Option<Vec<[f64; 2]>>,
    /// Per-branch base points.
    #[serde(default)]
    pub bases: Option<Vec<[f64; 2]>>,
}

/// Initial state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// `X(t0)`, m.
    pub x: [f64; 2],
    /// `X'(t0)`, m/s.
    #[serde(default)]
    pub xdot: [f64; 2],
}

/// The set point, or a schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// A static `X_d`, m.
    #[serde(default)]
    pub x: Option<[f64; 2]>,
    /// Set points over time.
    #[serde(default)]
    pub schedule: Option<Vec<crate::control::TargetPoint>>,
}

/// A gain: one number for every diagonal entry, or the diagonal itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Diagonal {
    /// The same value on the whole diagonal.
    Scalar(f64),
    /// The diagonal.
    Entries(Vec<f64>),
}

/// The network's centres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "layout", rename_all = "snake_case")]
pub enum NetworkSpec {
    /// The paper's: `neurons` centres on the diagonal from `[span..]` to `[-span..]`.
    Diagonal {
        /// N2.
        neurons: usize,
        /// Half extent of the diagonal.
        span: f64,
        /// Width `p`.
        width: f64,
    },
    /// `per_axis^N1` centres on a grid over `[lo, hi]` per input.
    Grid {
        /// Centres per input axis.
        per_axis: usize,
        /// Lower corner.
        lo: f64,
        /// Upper corner.
        hi: f64,
        /// Width.
        width: f64,
    },
    /// Explicit centres (N2 rows of N1) and one width per neuron.
    Explicit {
        /// Centres.
        centres: Vec<Vec<f64>>,
        /// Widths, one per neuron.
        widths: Vec<f64>,
    },
}

/// The control law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "law", rename_all = "snake_case")]
pub enum ControllerSpec {
    /// Eqs. (18) and (20).
    NeuralPd {
        /// `Kp` diagonal (2).
        kp: Diagonal,
        /// `Kd` diagonal (m).
        kd: Diagonal,
        /// `Kv` diagonal (N2 + 1).
        kv: Diagonal,
        /// `kappa_1`.
        kappa1: f64,
        /// `kappa_2`.
        kappa2: f64,
        /// `mu`.
        mu: f64,
        /// The constant `c` of eq. (21) (default 1).
        #[serde(default)]
        c: Option<f64>,
        /// Network layout.
        network: NetworkSpec,
        /// Per-actuator torque limits, N m.
        #[serde(default)]
        torque_limit: Option<Diagonal>,
    },
    /// Eq. (14) with the true S and G.
    PdGravity {
        /// `Kp` diagonal.
        kp: Diagonal,
        /// `Kd` diagonal.
        kd: Diagonal,
        /// Torque limits.
        #[serde(default)]
        torque_limit: Option<Diagonal>,
    },
    /// Joint-level PD.
    JointPd {
        /// `Kq` diagonal.
        kq: Diagonal,
        /// `Kd` diagonal.
        kd: Diagonal,
        /// Torque limits.
        #[serde(default)]
        torque_limit: Option<Diagonal>,
    },
    /// No torque.
    ZeroTorque {},
}

/// Which model(s) to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelChoice {
    /// rapier.
    Engine,
    /// The D'Alembert model.
    Analytic,
    /// Both, side by side.
    Both,
}

impl std::str::FromStr for ModelChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "engine" => Ok(ModelChoice::Engine),
            "analytic" => Ok(ModelChoice::Analytic),
            "both" => Ok(ModelChoice::Both),
            _ => Err(format!(
                "`{s}` is not a model: expected `engine`, `analytic` or `both`"
            )),
        }
    }
}

/// Simulation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// Which model(s).
    pub model: ModelChoice,
    /// Physics (and RK4) step, s.
    pub dt: f64,
    /// rapier solver iterations.
    #[serde(default = "default_iterations")]
    pub solver_iterations: usize,
    /// Control period, s (a multiple of dt).
    pub control_period: f64,
    /// Duration, s.
    pub duration: f64,
    /// Record one sample every this many steps (default: every 10 ms).
    #[serde(default)]
    pub record_every: Option<usize>,
    /// How the analytic model samples the law: `zoh` (default: held over each control
    /// period, like the engine) or `continuous` (re-evaluated at every RK4 stage).
    #[serde(default)]
    pub control: ControlSampling,
}

fn default_iterations() -> usize {
    4
}

/// Outputs of `run` (paths relative to the working directory; the CLI flags override them).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Rerun recording.
    #[serde(default)]
    pub rrd: Option<String>,
    /// CSV trace.
    #[serde(default)]
    pub csv: Option<String>,
    /// Directory for the PNG figures.
    #[serde(default)]
    pub plots: Option<String>,
}
