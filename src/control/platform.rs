//! Laws for platform robots: the task coordinates are the platform's pose `X = (x, y, psi)`
//! (m, m, rad), so `X~`, `Kp` and the task-space forces have three components (N, N, N m).
//!
//! Where a law needs the size of `X~` or `X'` (the neural PD's `f(X~)` and leakage, eq. 20)
//! it measures them in metres, `|(x, y, L psi)|`, with `L` the estimated robot's
//! [`PlatformRobot::characteristic_length`]: a turn of `psi` moves the attachment points by
//! about `L psi`. Gains stay per coordinate (`Kp` in N/m on the position rows and N m/rad on
//! the angle row).

use super::gains::{scalar, spd_matrix};
use super::{ControlError, RbfNetwork, Trajectory};
use crate::model::platform_task_space;
use crate::robot::{
    Configuration, ModelError, PlatformPose, PlatformRobot, TaskMatrix, pinv_transpose_mul,
};
use nalgebra::{DMatrix, DMatrixView, Matrix3, Vector3};

/// The desired motion of the platform at one instant: pose, twist and its rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformReference {
    /// `X_d`, (m, m, rad).
    pub x: PlatformPose,
    /// `X_d'`, (m/s, m/s, rad/s).
    pub xdot: Vector3<f64>,
    /// `X_d''`, (m/s^2, m/s^2, rad/s^2).
    pub xddot: Vector3<f64>,
}

/// The platform's orientation along a path: `psi(t) = psi0 + amplitude sin(2 pi t / period)`
/// (rad, rad, s): held when `amplitude` is 0, turning back and forth otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    /// The mean orientation, rad.
    pub psi0: f64,
    /// The swing about it, rad.
    pub amplitude: f64,
    /// The time of one swing, s (> 0).
    pub period: f64,
}

/// Where the platform should go.
#[derive(Debug, Clone, PartialEq)]
enum Motion {
    /// `(from, pose)`, times increasing, the first at 0 s.
    Steps(Vec<(f64, PlatformPose)>),
    /// A path of the platform's origin with a heading.
    Path {
        position: Trajectory,
        heading: Heading,
    },
}

/// Where the platform should go: a pose held, a schedule of poses each held from its time, or
/// a path of its origin (a circle, a figure-eight) with its orientation held or turning.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformTarget {
    motion: Motion,
}

impl PlatformTarget {
    /// One pose held (finite values).
    pub fn fixed(pose: PlatformPose) -> Result<Self, ControlError> {
        Self::schedule(vec![(0.0, pose)])
    }

    /// Poses each held from its time (s): the times start at 0 and increase, the poses are
    /// finite.
    pub fn schedule(steps: Vec<(f64, PlatformPose)>) -> Result<Self, ControlError> {
        let bad = |reason: &str| ControlError::Setting {
            field: "target",
            reason: reason.into(),
        };
        match steps.first() {
            None => return Err(bad("needs at least one pose")),
            Some((t, _)) if *t != 0.0 => return Err(bad("the first pose starts at 0 s")),
            _ => {}
        }
        if steps.iter().any(|s| !s.0.is_finite()) || steps.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err(bad("the times (s) must be finite and increase"));
        }
        if !steps.iter().all(|(_, p)| p.iter().all(|v| v.is_finite())) {
            return Err(bad("every pose must be finite (m, m, rad)"));
        }
        Ok(Self {
            motion: Motion::Steps(steps),
        })
    }

    /// The origin along `position` (a [`Trajectory`]: circle, figure-eight, ...) with the
    /// orientation of `heading` (finite, period > 0).
    pub fn path(position: Trajectory, heading: Heading) -> Result<Self, ControlError> {
        let ok = heading.psi0.is_finite()
            && heading.amplitude.is_finite()
            && heading.period.is_finite()
            && heading.period > 0.0;
        if !ok {
            return Err(ControlError::Setting {
                field: "target.path",
                reason: "the heading needs finite psi and psi_amplitude (rad) and a period > 0 s"
                    .into(),
            });
        }
        Ok(Self {
            motion: Motion::Path { position, heading },
        })
    }

    /// The poses of the target: a schedule's, or a path's at 64 instants over two heading
    /// periods (where Theorem 4 is checked).
    pub fn poses(&self) -> Vec<PlatformPose> {
        match &self.motion {
            Motion::Steps(steps) => steps.iter().map(|(_, p)| *p).collect(),
            Motion::Path { heading, .. } => (0..64)
                .map(|i| self.reference(2.0 * heading.period * i as f64 / 64.0).x)
                .collect(),
        }
    }

    /// The reference at time `t` (s).
    pub fn reference(&self, t: f64) -> PlatformReference {
        match &self.motion {
            Motion::Steps(steps) => {
                let pose = steps
                    .iter()
                    .rev()
                    .find(|(from, _)| t >= *from)
                    .or(steps.first())
                    .map_or_else(Vector3::zeros, |(_, p)| *p);
                PlatformReference {
                    x: pose,
                    xdot: Vector3::zeros(),
                    xddot: Vector3::zeros(),
                }
            }
            Motion::Path { position, heading } => {
                let r = position.reference(t);
                let w = std::f64::consts::TAU / heading.period;
                let (s, c) = (w * t).sin_cos();
                let a = heading.amplitude;
                PlatformReference {
                    x: Vector3::new(r.x[0], r.x[1], heading.psi0 + a * s),
                    xdot: Vector3::new(r.xdot[0], r.xdot[1], a * w * c),
                    xddot: Vector3::new(r.xddot[0], r.xddot[1], -a * w * w * s),
                }
            }
        }
    }
}

/// What a platform law may measure at one instant, and where the platform should go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformObservation {
    /// Time, s.
    pub t: f64,
    /// The platform's pose, measured on the platform (m, m, rad).
    pub x: PlatformPose,
    /// Its twist (m/s, m/s, rad/s).
    pub xdot: Vector3<f64>,
    /// Joint angles `[theta.., phi..]`, continuous along the run, rad.
    pub q: Configuration,
    /// Joint rates, rad/s.
    pub qdot: Configuration,
    /// The desired motion at `t`.
    pub reference: PlatformReference,
}

impl PlatformObservation {
    /// `X~ = X_d - X`.
    pub fn x_tilde(&self) -> Vector3<f64> {
        self.reference.x - self.x
    }
}

/// The size of a task-space vector in metres: `|(x, y, L psi)|`.
pub fn platform_norm(v: &Vector3<f64>, length: f64) -> f64 {
    Vector3::new(v[0], v[1], length * v[2]).norm()
}

/// A law for a platform robot, with an internal state (empty for static laws) that evolves as
/// `w' = rate(observation, w)`.
pub trait PlatformLaw: Send {
    /// Number of actuators (branches).
    fn actuators(&self) -> usize;
    /// Dimension of the internal state (0 for a static law).
    fn state_dim(&self) -> usize {
        0
    }
    /// The initial internal state into `state`.
    fn initial_state(&self, _state: &mut [f64]) {}
    /// Torques (N m) into `tau`.
    fn torque(
        &self,
        obs: &PlatformObservation,
        state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError>;
    /// The state's rate into `rate` (nothing for a static law).
    fn rate(
        &self,
        _obs: &PlatformObservation,
        _state: &[f64],
        _rate: &mut [f64],
    ) -> Result<(), ControlError> {
        Ok(())
    }
}

pub(super) fn write_torques(tau: &mut [f64], values: &nalgebra::DVector<f64>) {
    for (t, v) in tau.iter_mut().zip(values.iter()) {
        *t = *v;
    }
}

fn gain3(name: &'static str, k: &Matrix3<f64>) -> Result<(), ControlError> {
    let dm = DMatrix::from_column_slice(3, 3, k.as_slice());
    Ok(spd_matrix(name, &dm, 3)?)
}

/// Any platform law with a constant internal force added: `p` N m along the null space of
/// `S-hat^T` at the measured joint angles and orientation, as redundantly actuated rigs preload
/// their loops against backlash. The direction is the internal force at a reference pose (see
/// [`crate::robot::internal_force_direction`]) projected into the current null space, so that
/// it turns smoothly with the motion and keeps its sign. It moves nothing when `S-hat = S`.
pub struct PlatformPreload {
    law: Box<dyn PlatformLaw>,
    magnitude: f64,
    estimated: PlatformRobot,
    reference: nalgebra::DVector<f64>,
}

impl PlatformPreload {
    /// `law` with `magnitude` N m (finite) in the null space of `S-hat` of `estimated`, which
    /// must be redundantly actuated (more than 3 branches) and drive `law`'s actuators; the
    /// internal force at the pose `at` (m, m, rad; the first target) fixes its direction.
    pub fn new(
        law: Box<dyn PlatformLaw>,
        magnitude: f64,
        estimated: PlatformRobot,
        at: &PlatformPose,
    ) -> Result<Self, ControlError> {
        let bad = |reason: String| ControlError::Setting {
            field: "preload",
            reason,
        };
        if !magnitude.is_finite() {
            return Err(bad(format!("must be finite, got {magnitude} N m")));
        }
        if estimated.k() <= 3 || law.actuators() != estimated.k() {
            return Err(bad(format!(
                "a robot with {} branches has no internal forces (needs more than 3)",
                estimated.k()
            )));
        }
        let s = estimated.ik(at)?.s;
        let reference = crate::robot::internal_force_direction(&s, None)
            .ok_or_else(|| bad(format!("S is singular at {at:?}: no internal force there")))?;
        Ok(Self {
            law,
            magnitude,
            estimated,
            reference,
        })
    }
}

impl PlatformLaw for PlatformPreload {
    fn actuators(&self) -> usize {
        self.law.actuators()
    }
    fn state_dim(&self) -> usize {
        self.law.state_dim()
    }
    fn initial_state(&self, state: &mut [f64]) {
        self.law.initial_state(state);
    }
    fn torque(
        &self,
        obs: &PlatformObservation,
        state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        self.law.torque(obs, state, tau)?;
        let s = self.estimated.s_at(&obs.q, obs.x[2])?;
        // Where S-hat loses rank the law's own torque is already in trouble: no preload added.
        if let Some(n) = crate::robot::internal_force_direction(&s, Some(&self.reference)) {
            for (t, v) in tau.iter_mut().zip(n.iter()) {
                *t += self.magnitude * v;
            }
        }
        Ok(())
    }
    fn rate(
        &self,
        obs: &PlatformObservation,
        state: &[f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        self.law.rate(obs, state, rate)
    }
}

/// No torque at all: the platform falls (a baseline, and a check of the plant alone).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlatformZeroTorque {
    k: usize,
}

impl PlatformZeroTorque {
    /// For `k` actuators.
    pub fn new(k: usize) -> Self {
        Self { k }
    }
}

impl PlatformLaw for PlatformZeroTorque {
    fn actuators(&self) -> usize {
        self.k
    }
    fn torque(
        &self,
        _obs: &PlatformObservation,
        _state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        tau.fill(0.0);
        Ok(())
    }
}

/// PD with exact gravity compensation in the platform's task space (eq. 14 with `X` of
/// dimension 3): `tau = (S^T)^+ (Kp X~ - Kd X' + G(X))`, `S` and `G` of the robot the law is
/// given at the measured pose; the least-norm torques on a redundant robot.
#[derive(Debug, Clone)]
pub struct PlatformPdGravity {
    kp: Matrix3<f64>,
    kd: Matrix3<f64>,
    model: PlatformRobot,
}

impl PlatformPdGravity {
    /// The law; `Kp` and `Kd` symmetric positive definite.
    pub fn new(
        kp: Matrix3<f64>,
        kd: Matrix3<f64>,
        model: PlatformRobot,
    ) -> Result<Self, ControlError> {
        gain3("kp", &kp)?;
        gain3("kd", &kd)?;
        Ok(Self { kp, kd, model })
    }
}

impl PlatformLaw for PlatformPdGravity {
    fn actuators(&self) -> usize {
        self.model.k()
    }
    fn torque(
        &self,
        obs: &PlatformObservation,
        _state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        let (ts, motion) = platform_task_space(&self.model, &obs.x, &Vector3::zeros())?;
        let force = self.kp * obs.x_tilde() - self.kd * obs.xdot + ts.g;
        write_torques(tau, &pinv_transpose_mul(&motion.s, &force)?);
        Ok(())
    }
}

/// The joint-space PD baseline on a platform robot: `tau_i = kq_i (theta_d,i - theta_i) -
/// kd_i theta_i'`, `theta_d` the actuated angles of the reference pose by the *estimated*
/// kinematics (a user who knows only a model's inverse kinematics).
#[derive(Debug, Clone)]
pub struct PlatformJointPd {
    kq: Vec<f64>,
    kd: Vec<f64>,
    estimated: PlatformRobot,
}

impl PlatformJointPd {
    /// The law; `kq` (N m/rad) and `kd` (N m s/rad) one positive value per actuator.
    pub fn new(kq: Vec<f64>, kd: Vec<f64>, estimated: PlatformRobot) -> Result<Self, ControlError> {
        let k = estimated.k();
        for (name, g) in [("kq", &kq), ("kd", &kd)] {
            if g.len() != k {
                return Err(ControlError::Setting {
                    field: name,
                    reason: format!("needs {k} values, one per actuator, got {}", g.len()),
                });
            }
            for v in g {
                scalar(name, *v, false)?;
            }
        }
        Ok(Self { kq, kd, estimated })
    }
}

impl PlatformLaw for PlatformJointPd {
    fn actuators(&self) -> usize {
        self.estimated.k()
    }
    fn torque(
        &self,
        obs: &PlatformObservation,
        _state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        let wanted = self.estimated.ik(&obs.reference.x)?.theta;
        let (q, qd) = (obs.q.active(), obs.qdot.active());
        for (i, t) in tau.iter_mut().enumerate().take(wanted.len()) {
            let change = crate::robot::wrap_to_pi(wanted[i] - q[i]);
            *t = self.kq[i] * change - self.kd[i] * qd[i];
        }
        Ok(())
    }
}

/// Gains of the platform neural PD (eqs. 18 and 20 with `X` of dimension 3).
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformNeuralPdGains {
    /// `Kp` (3 x 3, positive definite): N/m on the position rows, N m/rad on the angle row.
    pub kp: Matrix3<f64>,
    /// `Kd` (k x k, positive definite), damping at the actuated joints, N m s/rad.
    pub kd: DMatrix<f64>,
    /// `Kv` ((N2+1) x (N2+1), positive definite), the learning rate.
    pub kv: DMatrix<f64>,
    /// `kappa_1`.
    pub kappa1: f64,
    /// `kappa_2`.
    pub kappa2: f64,
    /// `mu`.
    pub mu: f64,
}

/// The paper's neural PD on a platform robot:
/// `tau_a = (S-hat^T)^+ Kp X~ - Kd q_a' + V-hat^T sigma(q)` (eq. 18), with
/// `V-hat' = -Kv [sigma r^T + (kappa_1 |X~| |X'| + kappa_2 |X'|) V-hat]`,
/// `r = S-hat (X' - mu f(X~))`, `f(X~) = X~ / (1 + |X~|)` (eq. 20); `S-hat` from the estimated
/// kinematics at the measured joint angles and orientation ([`PlatformRobot::s_at`]), norms
/// as [`platform_norm`] with the estimated robot's characteristic length.
#[derive(Debug, Clone)]
pub struct PlatformNeuralPd {
    gains: PlatformNeuralPdGains,
    network: RbfNetwork,
    estimated: PlatformRobot,
    length: f64,
}

impl PlatformNeuralPd {
    /// The law with zero initial weights; fails on gains of the wrong size or not positive
    /// definite, or a network that does not take the 2k joint angles and give k torques.
    pub fn new(
        gains: PlatformNeuralPdGains,
        network: RbfNetwork,
        estimated: PlatformRobot,
    ) -> Result<Self, ControlError> {
        let k = estimated.k();
        if network.inputs() != 2 * k || network.outputs() != k {
            return Err(ControlError::Network(super::RbfError::Size {
                inputs: network.inputs(),
                outputs: network.outputs(),
                need_inputs: 2 * k,
                need_outputs: k,
            }));
        }
        gain3("kp", &gains.kp)?;
        spd_matrix("kd", &gains.kd, k)?;
        spd_matrix("kv", &gains.kv, network.neurons() + 1)?;
        scalar("kappa1", gains.kappa1, true)?;
        scalar("kappa2", gains.kappa2, true)?;
        scalar("mu", gains.mu, false)?;
        let length = estimated.characteristic_length();
        Ok(Self {
            gains,
            network,
            estimated,
            length,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &PlatformNeuralPdGains {
        &self.gains
    }

    /// `S-hat` at the observation.
    fn s_hat(&self, obs: &PlatformObservation) -> Result<TaskMatrix, ModelError> {
        self.estimated.s_at(&obs.q, obs.x[2])
    }

    fn activations(&self, obs: &PlatformObservation) -> Vec<f64> {
        let mut sigma = vec![0.0; self.network.neurons() + 1];
        self.network.activations(obs.q.as_slice(), &mut sigma);
        sigma
    }
}

impl PlatformLaw for PlatformNeuralPd {
    fn actuators(&self) -> usize {
        self.estimated.k()
    }
    fn state_dim(&self) -> usize {
        self.network.weight_count()
    }
    fn torque(
        &self,
        obs: &PlatformObservation,
        state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        let k = self.estimated.k();
        let s_hat = self.s_hat(obs)?;
        let proportional = pinv_transpose_mul(&s_hat, &(self.gains.kp * obs.x_tilde()))?;
        let damping = &self.gains.kd * nalgebra::DVector::from_column_slice(obs.qdot.active());
        let sigma = self.activations(obs);
        let mut network = vec![0.0; k];
        self.network.output(state, &sigma, &mut network);
        for (i, t) in tau.iter_mut().enumerate().take(k) {
            *t = proportional[i] - damping[i] + network[i];
        }
        Ok(())
    }
    fn rate(
        &self,
        obs: &PlatformObservation,
        state: &[f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let g = &self.gains;
        let k = self.estimated.k();
        let x_tilde = obs.x_tilde();
        let size = platform_norm(&x_tilde, self.length);
        let speed = platform_norm(&obs.xdot, self.length);
        let f = x_tilde / (1.0 + size);
        let r = self.s_hat(obs)? * (obs.xdot - g.mu * f);
        let sigma = self.activations(obs);
        let rows = sigma.len();
        let leak = g.kappa1 * size * speed + g.kappa2 * speed;
        let v = DMatrixView::from_slice(state, rows, k);
        let kv_sigma = &g.kv * nalgebra::DVector::from_column_slice(&sigma);
        let out = -(&g.kv * v * leak) - kv_sigma * r.transpose();
        rate.copy_from_slice(out.as_slice());
        Ok(())
    }
}
