//! The serde shape of a scene file: one format for every kind of robot. Task coordinates
//! (`initial.x`, `target.x`, a schedule's points, a minimum-jerk move's ends) are lists checked
//! against the kind when the scene is built: `[x, y]` (m) for a point robot, `[x, y, psi]`
//! (m, m, rad) for a platform robot.

use crate::engine::BasePose;
pub use crate::robot::BranchSpec;
use crate::robot::{JointDamping, Payload, Platform, RobotKind, exact};
use crate::runner::{ControlSampling, Limits};
use serde::{Deserialize, Serialize};

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// One line saying what the scene shows.
    pub description: String,
    /// What a reader of the scene's result should know (printed with it by `run` and
    /// `check`): a published result it reproduces, a limit it shows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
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
    /// Forces on the end effector and payloads picked up during the run (`[[disturbance]]`).
    #[serde(default)]
    pub disturbance: Vec<crate::runner::Disturbance>,
    /// What the law measures (absent: exact, continuous X, X', q, q').
    #[serde(default)]
    pub sensing: Option<SensingSpec>,
    /// The drives between the command and the joints (absent: ideal torque sources).
    #[serde(default)]
    pub actuation: Option<ActuationSpec>,
    /// Where the tracking metrics start and the tube they measure entry into.
    #[serde(default)]
    pub metrics: MetricsSpec,
}

/// Tracking metrics: RMS and max `|X~|` after `window`, the time `|X~|` enters a tube of
/// radius `tube` about the reference (and a platform's `|psi~|` one of `angle_tube`) for good.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsSpec {
    /// Start of the window, s.
    pub window: f64,
    /// Tube radius, m.
    pub tube: f64,
    /// A platform's tube about the reference orientation, rad.
    pub angle_tube: f64,
}

impl Default for MetricsSpec {
    fn default() -> Self {
        Self {
            window: crate::runner::TRACKING_WINDOW_S,
            tube: crate::runner::TUBE_RADIUS_M,
            angle_tube: crate::runner::ANGLE_TUBE_RAD,
        }
    }
}

/// Drive dynamics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActuationSpec {
    /// Time constant of a first-order lag, s.
    pub lag: Option<f64>,
    /// Largest torque rate, N m/s.
    pub rate_limit: Option<f64>,
    /// Remark 6: close the law's `-Kd q_a'` in the drive at every physics step (the rest of
    /// the law at the control period).
    pub inner_damping: bool,
}

/// The sensor models between the plant and the law.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensingSpec {
    /// Seed of the noise.
    pub seed: u64,
    /// The camera measuring X (absent: ideal).
    pub camera: Option<ChannelSpec>,
    /// The encoders measuring q (absent: ideal).
    pub encoders: Option<ChannelSpec>,
}

/// One sensor: sampling, latency, noise, resolution, velocity estimate.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChannelSpec {
    /// Time between frames, s: a multiple of the control period (default: every sample).
    pub period: Option<f64>,
    /// Frames of latency (default 0).
    pub latency: u32,
    /// Standard deviation of the noise: m (camera) or rad (encoders).
    pub noise: f64,
    /// The camera's resolution, m (default: none).
    pub resolution: Option<f64>,
    /// The encoders' counts per revolution (default: none).
    pub counts_per_rev: Option<u32>,
    /// How the velocity is obtained (default: the true velocity, sampled like the positions).
    pub velocity: Option<VelocitySpec>,
}

/// A velocity estimator: `kind` and its fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocitySpec {
    /// `ideal`, `difference` (backward difference and a first-order low-pass) or `alpha_beta`.
    pub kind: VelocityKind,
    /// Cut-off of the low-pass, Hz (`difference`).
    #[serde(default)]
    pub cutoff_hz: Option<f64>,
    /// Position gain (`alpha_beta`).
    #[serde(default)]
    pub alpha: Option<f64>,
    /// Velocity gain (`alpha_beta`).
    #[serde(default)]
    pub beta: Option<f64>,
}

/// The kind of velocity estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum VelocityKind {
    /// The true velocity.
    Ideal,
    /// Backward difference through a low-pass.
    Difference,
    /// Alpha-beta filter.
    AlphaBeta,
}

/// The robot: a preset, optionally with its fields overridden, or full branches. Its kind is
/// `kind`, or what the preset is, or `platform` when a `[robot.platform]` table is given, or
/// `point`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSpec {
    /// `point` (branches meeting at the end effector) or `platform` (branches holding a
    /// rigid platform); implied by the preset or the `platform` table when absent.
    pub kind: Option<RobotKind>,
    /// A point robot's `paper`, `five_bar`, `four_branch`, or a platform robot's `three_rrr`,
    /// `four_rrr`.
    pub preset: Option<String>,
    /// Full branch descriptions (instead of a preset); a platform robot's each with its
    /// attachment point `attach`.
    pub branches: Option<Vec<BranchSpec>>,
    /// A platform robot's platform: mass (kg), centre of mass (platform frame, m), inertia
    /// about it (kg m^2); with `branches` (a preset has its own).
    pub platform: Option<Platform>,
    /// Gravity override, m/s^2.
    #[serde(deserialize_with = "exact::option")]
    pub gravity: Option<[f64; 2]>,
    /// A point mass carried at the end effector (a platform's origin).
    pub payload: Option<Payload>,
    /// Viscous joint damping.
    pub damping: Option<JointDamping>,
    /// Where the robot sits in the engine's world.
    pub base_pose: BasePose,
    /// The actuated joints' encoder zero offsets, rad, one per branch: encoder i reads
    /// `theta_i - offset_i` (default: none). The laws see the reading corrected by
    /// `[estimate] encoder_offsets`.
    pub encoder_offsets: Option<Vec<f64>>,
}

/// Estimated kinematics for the controller (the default: nothing estimated differently from
/// the truth).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimateSpec {
    /// Every length of the geometry scaled by `1 + relative_error` (a fraction in (-1, 1]):
    /// the links, their centres of mass, and a platform's attachment points (those not given
    /// in `attach`).
    pub relative_error: Option<f64>,
    /// Per-branch link lengths `[a, b]`, m.
    #[serde(deserialize_with = "exact::option_list")]
    pub lengths: Option<Vec<[f64; 2]>>,
    /// Per-branch base points, m.
    #[serde(deserialize_with = "exact::option_list")]
    pub bases: Option<Vec<[f64; 2]>>,
    /// Per-branch attachment points of a platform robot (platform frame), m.
    #[serde(deserialize_with = "exact::option_list")]
    pub attach: Option<Vec<[f64; 2]>>,
    /// The whole estimated description (kinematics and the nominal dynamics that a
    /// model-based baseline uses), instead of the true robot's; `lengths`, `bases`, `attach`
    /// and `relative_error` then apply to it.
    pub branches: Option<Vec<BranchSpec>>,
    /// The platform a platform robot's estimate assumes (only with `branches`; the true
    /// robot's when absent).
    pub platform: Option<Platform>,
    /// The payload the estimate assumes (only with `branches`; none when absent).
    pub payload: Option<Payload>,
    /// The encoder zero offsets the controller corrects its readings by, rad, one per branch
    /// (a calibration's estimate of `[robot] encoder_offsets`; default: none).
    pub encoder_offsets: Option<Vec<f64>>,
    /// The joints' viscous damping the estimate assumes (default: the true robot's).
    pub damping: Option<JointDamping>,
}

/// Which robot description the PD + gravity law computes `S` and `G` from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum GravityModel {
    /// The true robot: the textbook baseline of eq. (14).
    #[default]
    True,
    /// The controller's estimate (`[estimate]`): what a user without the network would run.
    Estimated,
}

/// Initial state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// `X(t0)`: `[x, y]` m, or a platform's `[x, y, psi]` (m, m, rad).
    pub x: Vec<f64>,
    /// `X'(t0)` (default at rest): m/s (and rad/s).
    #[serde(default)]
    pub xdot: Option<Vec<f64>>,
}

/// The set point, a schedule, or a path.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetSpec {
    /// A static `X_d` (as `initial.x`).
    pub x: Option<Vec<f64>>,
    /// Set points over time.
    pub schedule: Option<Vec<TargetPointSpec>>,
    /// A path to follow.
    pub path: Option<PathSpec>,
}

/// One set point of a schedule, active from `t` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetPointSpec {
    /// Start time, s.
    pub t: f64,
    /// The set point (as `initial.x`).
    pub x: Vec<f64>,
}

/// A path target: `kind` and the fields it uses. Flat so that an error names the field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// `circle`, `lemniscate` (figure-eight), `min_jerk` (point to point) or `fourier` (a
    /// finite Fourier series of every coordinate: an excitation trajectory).
    pub kind: PathKind,
    /// Centre (a platform's origin's), m (`circle`, `lemniscate`).
    #[serde(default, deserialize_with = "exact::option")]
    pub centre: Option<[f64; 2]>,
    /// Radius, m (`circle`).
    #[serde(default)]
    pub radius: Option<f64>,
    /// Half width, m (`lemniscate`).
    #[serde(default)]
    pub half_width: Option<f64>,
    /// Time per turn, s (`circle`, `lemniscate`, `fourier`).
    #[serde(default)]
    pub period: Option<f64>,
    /// Angle at t = 0, rad (`circle`, default 0).
    #[serde(default)]
    pub phase: Option<f64>,
    /// Start point (a platform's pose), as `initial.x` (`min_jerk`).
    #[serde(default)]
    pub from: Option<Vec<f64>>,
    /// End point, as `initial.x` (`min_jerk`).
    #[serde(default)]
    pub to: Option<Vec<f64>>,
    /// Start time, s (`min_jerk`, default 0).
    #[serde(default)]
    pub start: Option<f64>,
    /// Duration, s (`min_jerk`).
    #[serde(default)]
    pub duration: Option<f64>,
    /// A platform's mean orientation along a circle or figure-eight, rad (default 0).
    #[serde(default)]
    pub psi: Option<f64>,
    /// Its swing about it, rad (default 0: held).
    #[serde(default)]
    pub psi_amplitude: Option<f64>,
    /// The time of one swing, s (default: the path's period).
    #[serde(default)]
    pub psi_period: Option<f64>,
    /// The series' constant term, as `initial.x` (`fourier`).
    #[serde(default)]
    pub offset: Option<Vec<f64>>,
    /// The sine coefficients, one row per harmonic `l = 1..L`, as `initial.x` (`fourier`).
    #[serde(default)]
    pub sine: Option<Vec<Vec<f64>>>,
    /// The cosine coefficients, as many rows as `sine` (`fourier`).
    #[serde(default)]
    pub cosine: Option<Vec<Vec<f64>>>,
}

impl PathSpec {
    /// A path of `kind` with none of its fields given yet.
    pub fn of_kind(kind: PathKind) -> Self {
        Self {
            kind,
            centre: None,
            radius: None,
            half_width: None,
            period: None,
            phase: None,
            from: None,
            to: None,
            start: None,
            duration: None,
            psi: None,
            psi_amplitude: None,
            psi_period: None,
            offset: None,
            sine: None,
            cosine: None,
        }
    }
}

/// The shape of a path target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum PathKind {
    /// A circle at constant speed.
    Circle,
    /// Gerono's figure-eight.
    Lemniscate,
    /// Minimum-jerk point-to-point motion.
    MinJerk,
    /// A finite Fourier series of every task coordinate.
    Fourier,
}

/// A gain: one number for every diagonal entry, or the diagonal itself. Written by hand rather
/// than as an untagged enum so that a wrong value says what was expected.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Diagonal {
    /// The same value on the whole diagonal.
    Scalar(f64),
    /// The diagonal.
    Entries(Vec<f64>),
}

impl<'de> Deserialize<'de> for Diagonal {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Diagonal;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a list of numbers")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Diagonal, E> {
                Ok(Diagonal::Scalar(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Diagonal, E> {
                Ok(Diagonal::Scalar(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Diagonal, E> {
                Ok(Diagonal::Scalar(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<Diagonal, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(Diagonal::Entries(v))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// How the network's centres are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Layout {
    /// The paper's: `neurons` centres on the diagonal from `[span..]` to `[-span..]`, all of
    /// width `width`.
    Diagonal,
    /// `per_axis^N1` centres on a grid over `[lo, hi]` per input, all of width `width`.
    Grid,
    /// Explicit `centres` (N2 rows of N1) and one of `widths` per neuron.
    Explicit,
}

/// The network's centres: a `layout` and the fields it uses. Flat rather than a tagged enum so
/// that an error names the field (`controller.network.neurons`) at its value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// The layout.
    pub layout: Layout,
    /// N2 (`diagonal`).
    #[serde(default)]
    pub neurons: Option<usize>,
    /// Half extent of the diagonal (`diagonal`).
    #[serde(default)]
    pub span: Option<f64>,
    /// Width `p` of every neuron (`diagonal`, `grid`).
    #[serde(default)]
    pub width: Option<f64>,
    /// Centres per input axis (`grid`).
    #[serde(default)]
    pub per_axis: Option<usize>,
    /// Lower corner (`grid`).
    #[serde(default)]
    pub lo: Option<f64>,
    /// Upper corner (`grid`).
    #[serde(default)]
    pub hi: Option<f64>,
    /// Centres (`explicit`).
    #[serde(default)]
    pub centres: Option<Vec<Vec<f64>>>,
    /// Widths, one per neuron (`explicit`).
    #[serde(default)]
    pub widths: Option<Vec<f64>>,
}

/// Which control law: a built-in one, or one registered under its name (see
/// [`super::Registry`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Law {
    /// Eqs. (18) and (20): needs `kp`, `kd`, `kv`, `kappa1`, `kappa2`, `mu`, `network` (the
    /// paper's law, and the default of [`ControllerSpec::default`]).
    #[default]
    NeuralPd,
    /// Eq. (14) with the true S and G: needs `kp`, `kd`.
    PdGravity,
    /// Joint-level PD: needs `kq`, `kd`.
    JointPd,
    /// No torque.
    ZeroTorque,
    /// Computed torque in task space on the estimated model: needs `omega`, `zeta`.
    ComputedTorque,
    /// The augmented PD on the estimated model: needs `omega`, `zeta`.
    AugmentedPd,
    /// Slotine-Li adaptive control on the estimated model: needs `omega`, `zeta`, `gamma`.
    SlotineLi,
    /// A law registered under this name; its parameters in `[controller.params]`.
    Registered(String),
}

impl Law {
    /// The built-in laws, in the order the tools list them.
    pub const BUILT_IN: [Law; 7] = [
        Law::NeuralPd,
        Law::PdGravity,
        Law::JointPd,
        Law::ZeroTorque,
        Law::ComputedTorque,
        Law::AugmentedPd,
        Law::SlotineLi,
    ];

    /// The name in scene files.
    pub fn name(&self) -> &str {
        match self {
            Law::NeuralPd => "neural_pd",
            Law::PdGravity => "pd_gravity",
            Law::JointPd => "joint_pd",
            Law::ZeroTorque => "zero_torque",
            Law::ComputedTorque => "computed_torque",
            Law::AugmentedPd => "augmented_pd",
            Law::SlotineLi => "slotine_li",
            Law::Registered(name) => name,
        }
    }

    /// What the law is, and the `[controller]` fields it needs, in one line.
    pub fn summary(&self) -> &str {
        match self {
            Law::NeuralPd => {
                "the paper's neural PD, eqs. (18, 20): kp, kd, kv, kappa1, kappa2, mu, network"
            }
            Law::PdGravity => "PD + gravity, eq. (14): kp, kd (gravity_model)",
            Law::JointPd => "PD on the actuated joints: kq, kd",
            Law::ZeroTorque => "no torque",
            Law::ComputedTorque => "computed torque in task space, estimated model: omega, zeta",
            Law::AugmentedPd => "the augmented PD, estimated model's feed-forward: omega, zeta",
            Law::SlotineLi => "Slotine-Li adaptive control, estimated model: omega, zeta, gamma",
            Law::Registered(_) => "a registered law: its parameters in [controller.params]",
        }
    }

    /// The law of a name: a built-in one, or else a registered one (checked when the scene is
    /// built).
    pub fn from_name(name: &str) -> Law {
        Law::BUILT_IN
            .into_iter()
            .find(|l| l.name() == name)
            .unwrap_or_else(|| Law::Registered(name.to_string()))
    }
}

impl Serialize for Law {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Law {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Law, D::Error> {
        let name = String::deserialize(d)?;
        Ok(Law::from_name(&name))
    }
}

/// A registered law's parameters, the `[controller.params]` table as written; the law's own
/// parameter type reads them when the scene is built.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct LawParams(pub toml::Table);

/// The control law and its gains. Flat rather than a tagged enum so that an error names the
/// field (`controller.kp`) at its value; which fields a law needs is checked after parsing.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// The law.
    pub law: Law,
    /// `Kp` diagonal (2).
    #[serde(default)]
    pub kp: Option<Diagonal>,
    /// `Kd` diagonal (m).
    #[serde(default)]
    pub kd: Option<Diagonal>,
    /// `Kv` diagonal (N2 + 1).
    #[serde(default)]
    pub kv: Option<Diagonal>,
    /// `Kq` diagonal (m), the joint PD's stiffness.
    #[serde(default)]
    pub kq: Option<Diagonal>,
    /// `kappa_1`.
    #[serde(default)]
    pub kappa1: Option<f64>,
    /// `kappa_2`.
    #[serde(default)]
    pub kappa2: Option<f64>,
    /// `mu`.
    #[serde(default)]
    pub mu: Option<f64>,
    /// The constant `c` of eq. (21) (default 1).
    #[serde(default)]
    pub c: Option<f64>,
    /// Network layout.
    #[serde(default)]
    pub network: Option<NetworkSpec>,
    /// Per-actuator torque limits, N m.
    #[serde(default)]
    pub torque_limit: Option<Diagonal>,
    /// `pd_gravity` only: `true` (default) or `estimated` kinematics and dynamics.
    #[serde(default)]
    pub gravity_model: Option<GravityModel>,
    /// Any law: a constant internal force of this many N m added along the null space of
    /// `S-hat^T` (redundant robots only).
    #[serde(default)]
    pub preload: Option<f64>,
    /// The model-based laws: the closed loop's natural frequency, rad/s.
    #[serde(default)]
    pub omega: Option<f64>,
    /// The model-based laws: the closed loop's damping ratio (1 is critical).
    #[serde(default)]
    pub zeta: Option<f64>,
    /// `slotine_li`: the adaptation gain, `Gamma = gamma diag(theta_0^2)`, 1/(s m^2).
    #[serde(default)]
    pub gamma: Option<f64>,
    /// The model-based laws on a redundant robot: every drive kept loaded to one side (the
    /// sides of the internal force at `X_d`) by at least this many N m, the torques
    /// distributed exactly within `torque_limit` (an antagonistic preload against backlash).
    #[serde(default)]
    pub drive_preload: Option<f64>,
    /// A registered law's parameters.
    #[serde(default)]
    pub params: Option<LawParams>,
}

impl ControllerSpec {
    /// `law` with no gains or settings (a law that needs some fails when the scene is built,
    /// naming them).
    pub fn of(law: Law) -> Self {
        Self {
            law,
            ..Self::default()
        }
    }
}

/// Which model(s) to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum ModelChoice {
    /// rapier.
    Engine,
    /// The D'Alembert model.
    Analytic,
    /// Both, side by side.
    Both,
}

impl ModelChoice {
    /// The models it names, the engine first.
    pub fn models(self) -> Vec<crate::runner::ModelKind> {
        use crate::runner::ModelKind;
        match self {
            ModelChoice::Engine => vec![ModelKind::Engine],
            ModelChoice::Analytic => vec![ModelKind::Analytic],
            ModelChoice::Both => vec![ModelKind::Engine, ModelKind::Analytic],
        }
    }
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
#[serde(try_from = "RawSimulation", into = "RawSimulation")]
pub struct SimulationSpec {
    /// Which model(s).
    pub model: ModelChoice,
    /// Physics (and RK4) step, s.
    pub dt: f64,
    /// An accuracy preset of the engine: it sets `solver_iterations` and `joints` (a scene
    /// gives the preset or those keys, not both; see [`crate::runner::Accuracy`]).
    pub accuracy: Option<crate::runner::Accuracy>,
    /// rapier solver iterations.
    pub solver_iterations: usize,
    /// How the robot's base and elbow joints enter rapier: `multibody` (default) or `impulse`
    /// (about half the engine step; see [`crate::engine::JointModel`]).
    pub joints: crate::engine::JointModel,
    /// rapier's stabilization iterations per solver iteration (default 1, rapier's).
    pub stabilization_iterations: usize,
    /// Control period, s (a multiple of dt; default dt: the law at every step).
    pub control_period: Option<f64>,
    /// Duration, s.
    pub duration: f64,
    /// Record one sample every this many steps (default: every 10 ms).
    pub record_every: Option<usize>,
    /// How the analytic model samples the law: `zoh` (default: held over each control
    /// period, like the engine) or `continuous` (re-evaluated at every RK4 stage).
    pub control: ControlSampling,
}

impl SimulationSpec {
    /// The settings with `preset`'s iterations and joints (`None`: the preset dropped, its
    /// values kept as explicit settings).
    pub fn with_accuracy(self, preset: Option<crate::runner::Accuracy>) -> Self {
        match preset {
            Some(a) => Self {
                accuracy: Some(a),
                solver_iterations: a.solver_iterations(),
                joints: a.joints(),
                ..self
            },
            None => Self {
                accuracy: None,
                ..self
            },
        }
    }
}

/// `[simulation]` as written: the engine's settings either from a preset or given one by one.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    model: ModelChoice,
    dt: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    accuracy: Option<crate::runner::Accuracy>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    solver_iterations: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    joints: Option<crate::engine::JointModel>,
    #[serde(default = "default_stabilization")]
    stabilization_iterations: usize,
    #[serde(default)]
    control_period: Option<f64>,
    duration: f64,
    #[serde(default)]
    record_every: Option<usize>,
    #[serde(default)]
    control: ControlSampling,
}

impl TryFrom<RawSimulation> for SimulationSpec {
    type Error = String;
    fn try_from(r: RawSimulation) -> Result<Self, String> {
        if let Some(preset) = r.accuracy {
            let given = [
                ("solver_iterations", r.solver_iterations.is_some()),
                ("joints", r.joints.is_some()),
            ];
            if let Some((key, _)) = given.iter().find(|(_, g)| *g) {
                return Err(format!(
                    "`accuracy = \"{}\"` sets `solver_iterations` and `joints`; give the preset \
                     or `{key}`, not both",
                    preset.as_str()
                ));
            }
        }
        let spec = SimulationSpec {
            model: r.model,
            dt: r.dt,
            accuracy: None,
            solver_iterations: r.solver_iterations.unwrap_or_else(default_iterations),
            joints: r.joints.unwrap_or_default(),
            stabilization_iterations: r.stabilization_iterations,
            control_period: r.control_period,
            duration: r.duration,
            record_every: r.record_every,
            control: r.control,
        };
        Ok(spec.with_accuracy(r.accuracy))
    }
}

impl From<SimulationSpec> for RawSimulation {
    fn from(s: SimulationSpec) -> Self {
        let explicit = s.accuracy.is_none();
        RawSimulation {
            model: s.model,
            dt: s.dt,
            accuracy: s.accuracy,
            solver_iterations: explicit.then_some(s.solver_iterations),
            joints: explicit.then_some(s.joints),
            stabilization_iterations: s.stabilization_iterations,
            control_period: s.control_period,
            duration: s.duration,
            record_every: s.record_every,
            control: s.control,
        }
    }
}

fn default_iterations() -> usize {
    4
}

fn default_stabilization() -> usize {
    1
}

/// Outputs of `run` (paths relative to the working directory; the CLI flags override them).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// Rerun recording. In every path, `{scene}` is the scene file's name (its stem).
    pub rrd: Option<String>,
    /// CSV trace.
    pub csv: Option<String>,
    /// Directory for the PNG figures.
    pub plots: Option<String>,
}
