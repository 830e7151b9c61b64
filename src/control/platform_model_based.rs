//! The model-based baselines on a platform robot, in the task space `X = (x, y, psi)` of
//! [`crate::model::platform_task_space`] with the *estimated* robot evaluated at the measured
//! pose and twist; the task-space force resolved into the least-norm torques
//! `tau = (S-hat^T)^+ F` (eq. 13). The same laws, and the same [`GainRule`], as for point
//! robots ([`super::ComputedTorque`], [`super::AugmentedPd`], [`super::SlotineLi`]):
//!
//! - computed torque: `F = M-hat (X_d'' + Kd e' + Kp e) + C-hat X' + G-hat - W-hat^T tau_d`,
//!   `Kp = omega^2 I`, `Kd = 2 zeta omega I`;
//! - augmented PD: `F = M-hat X_d'' + C-hat X_d' + G-hat - W-hat^T tau_d + Kp e + Kd e'`,
//!   `Kp = omega^2 M-hat(X_d)`, `Kd = 2 zeta omega M-hat(X_d)`;
//! - Slotine-Li: `s = e' + Lambda e`, `F = Y theta-hat + K_D s`, `theta-hat' = Gamma Y^T s`,
//!   `K_D = 2 zeta omega M-hat(X_d)`, `Lambda = omega / (2 zeta)`, with the platform regressor
//!   ([`crate::model::PlatformRegressor`]: five parameters per branch and the platform's
//!   `m, m r_x, m r_y, J`).
//!
//! With a perfect model each error obeys `e'' + 2 zeta omega e' + omega^2 e = 0` per coordinate
//! (rad on the angle row, m on the others). `with_resolution` distributes the wrench within
//! torque limits and a one-sided preload instead ([`Resolution::solve_platform`]); a wrench out
//! of their reach falls back to least norm, which the runner's torque limits clip.

use super::platform::{PlatformLaw, PlatformObservation, write_torques};
use super::{ControlError, GainRule};
use crate::model::{
    PlatformRegressor, PlatformTaskSpace, Resolution, ResolutionError, platform_parameters,
    platform_task_space_from,
};
use crate::robot::{PlatformMotion, PlatformPose, PlatformRobot, pinv_transpose_mul};
use nalgebra::{Matrix3, Vector3};

/// The estimated model at the measured state: its terms, its motion and `W-hat'`.
struct AtState {
    ts: PlatformTaskSpace,
    motion: PlatformMotion,
    w_dot: crate::robot::TaskMatrix,
}

/// The estimated robot a platform law computes with, and how it resolves wrenches.
#[derive(Debug, Clone)]
struct Estimated {
    robot: PlatformRobot,
    /// `None`: least norm.
    resolution: Option<Resolution>,
}

impl Estimated {
    fn new(robot: PlatformRobot) -> Self {
        Self {
            robot,
            resolution: None,
        }
    }

    fn with_resolution(mut self, resolution: Resolution) -> Result<Self, ControlError> {
        if resolution.actuators() != self.robot.k() {
            return Err(ControlError::Setting {
                field: "resolution",
                reason: format!(
                    "is for {} actuators, the robot has {}",
                    resolution.actuators(),
                    self.robot.k()
                ),
            });
        }
        self.resolution = Some(resolution);
        Ok(self)
    }

    fn at(&self, obs: &PlatformObservation) -> Result<AtState, ControlError> {
        let robot = &self.robot;
        let motion = robot.ik(&obs.x)?;
        let w_dot = robot.w_dot_at(&motion, &obs.x, &obs.xdot)?;
        let ts = platform_task_space_from(robot, &motion, &w_dot, &obs.x, &obs.xdot);
        Ok(AtState { ts, motion, w_dot })
    }

    /// Torques into `tau` that produce the wrench `f` through `S-hat`: the resolution's, or
    /// least norm (also for a wrench its bounds cannot produce).
    fn resolve(&self, at: &AtState, f: &Vector3<f64>, tau: &mut [f64]) -> Result<(), ControlError> {
        if let Some(r) = &self.resolution {
            match r.solve_platform(&at.motion.s, f, tau) {
                Err(ResolutionError::Infeasible { .. }) => {}
                other => return Ok(other?),
            }
        }
        write_torques(tau, &pinv_transpose_mul(&at.motion.s, f)?);
        Ok(())
    }
}

/// `with_resolution` of a law holding an [`Estimated`].
macro_rules! with_resolution {
    () => {
        /// Resolving wrenches with `resolution` (torque limits, a one-sided preload, weights;
        /// see [`Resolution::solve_platform`]) instead of least norm; a wrench out of its reach
        /// falls back to least norm, which the runner's torque limits clip and count.
        pub fn with_resolution(mut self, resolution: Resolution) -> Result<Self, ControlError> {
            self.model = self.model.with_resolution(resolution)?;
            Ok(self)
        }
    };
}

/// `(omega^2 M-hat(x_d), 2 zeta omega M-hat(x_d))`: the force-unit gains of the rule at rest
/// at `x_d`.
fn force_gains(
    robot: &PlatformRobot,
    rule: &GainRule,
    x_d: &PlatformPose,
) -> Result<(Matrix3<f64>, Matrix3<f64>), ControlError> {
    let (ts, _) = crate::model::platform_task_space(robot, x_d, &Vector3::zeros())?;
    let (w, z) = (rule.omega(), rule.zeta());
    Ok((ts.m * w * w, ts.m * (2.0 * z * w)))
}

/// Computed torque on a platform robot with the estimated model.
#[derive(Debug, Clone)]
pub struct PlatformComputedTorque {
    model: Estimated,
    kp: f64,
    kd: f64,
}

impl PlatformComputedTorque {
    /// The law for the `estimated` robot, gains from `rule` (`Kp = omega^2 I`,
    /// `Kd = 2 zeta omega I`).
    pub fn new(estimated: PlatformRobot, rule: GainRule) -> Self {
        let (w, z) = (rule.omega(), rule.zeta());
        Self {
            model: Estimated::new(estimated),
            kp: w * w,
            kd: 2.0 * z * w,
        }
    }

    with_resolution!();
}

impl PlatformLaw for PlatformComputedTorque {
    fn actuators(&self) -> usize {
        self.model.robot.k()
    }
    fn torque(
        &self,
        obs: &PlatformObservation,
        _state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        let at = self.model.at(obs)?;
        let r = &obs.reference;
        let a = r.xddot + self.kd * (r.xdot - obs.xdot) + self.kp * obs.x_tilde();
        let ts = &at.ts;
        let f = ts.m * a + ts.c * obs.xdot + ts.g - ts.damping_force;
        self.model.resolve(&at, &f, tau)
    }
}

/// Augmented PD on a platform robot with the estimated model.
#[derive(Debug, Clone)]
pub struct PlatformAugmentedPd {
    model: Estimated,
    kp: Matrix3<f64>,
    kd: Matrix3<f64>,
}

impl PlatformAugmentedPd {
    /// The law for the `estimated` robot, gains from `rule` scaled by its inertia at `x_d`.
    pub fn new(
        estimated: PlatformRobot,
        rule: GainRule,
        x_d: &PlatformPose,
    ) -> Result<Self, ControlError> {
        let (kp, kd) = force_gains(&estimated, &rule, x_d)?;
        Ok(Self {
            model: Estimated::new(estimated),
            kp,
            kd,
        })
    }

    with_resolution!();
}

impl PlatformLaw for PlatformAugmentedPd {
    fn actuators(&self) -> usize {
        self.model.robot.k()
    }
    fn torque(
        &self,
        obs: &PlatformObservation,
        _state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        let at = self.model.at(obs)?;
        let r = &obs.reference;
        let ts = &at.ts;
        let f = ts.m * r.xddot + ts.c * r.xdot + ts.g - ts.damping_force
            + self.kp * obs.x_tilde()
            + self.kd * (r.xdot - obs.xdot);
        self.model.resolve(&at, &f, tau)
    }
}

/// Slotine-Li adaptive control on a platform robot with the estimated kinematics; its state is
/// the parameter estimate `theta-hat`, starting at the estimated robot's own.
#[derive(Debug, Clone)]
pub struct PlatformSlotineLi {
    model: Estimated,
    k_d: Matrix3<f64>,
    lambda: f64,
    /// `Gamma`'s diagonal, one per parameter.
    gamma: Vec<f64>,
    initial: Vec<f64>,
}

impl PlatformSlotineLi {
    /// The law for the `estimated` robot, gains from `rule` (its inertia at `x_d`), adaptation
    /// gain `Gamma = gamma * diag(theta_0^2)` (each parameter adapting at the scale of its
    /// estimate, a zero one at a tenth of the largest; `gamma` finite and > 0).
    pub fn new(
        estimated: PlatformRobot,
        rule: GainRule,
        x_d: &PlatformPose,
        gamma: f64,
    ) -> Result<Self, ControlError> {
        let (_, k_d) = force_gains(&estimated, &rule, x_d)?;
        let initial = platform_parameters(&estimated);
        let gamma = super::slotine_li::adaptation_gains(&initial, gamma)?;
        Ok(Self {
            model: Estimated::new(estimated),
            k_d,
            lambda: rule.omega() / (2.0 * rule.zeta()),
            gamma,
            initial,
        })
    }

    with_resolution!();

    /// `(Y, s)` at the observation.
    fn regressor(
        &self,
        obs: &PlatformObservation,
    ) -> Result<(AtState, PlatformRegressor, Vector3<f64>), ControlError> {
        let at = self.model.at(obs)?;
        let r = &obs.reference;
        let (e, e_dot) = (obs.x_tilde(), r.xdot - obs.xdot);
        let xr_dot = r.xdot + self.lambda * e;
        let xr_ddot = r.xddot + self.lambda * e_dot;
        let y = PlatformRegressor::at(
            &self.model.robot,
            &at.motion,
            &at.w_dot,
            &obs.x,
            &obs.xdot,
            (&xr_dot, &xr_ddot),
        );
        Ok((at, y, xr_dot - obs.xdot))
    }
}

impl PlatformLaw for PlatformSlotineLi {
    fn actuators(&self) -> usize {
        self.model.robot.k()
    }
    fn state_dim(&self) -> usize {
        self.initial.len()
    }
    fn initial_state(&self, state: &mut [f64]) {
        state.copy_from_slice(&self.initial);
    }
    fn torque(
        &self,
        obs: &PlatformObservation,
        theta: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        let (at, y, s) = self.regressor(obs)?;
        // The joint damping is known: compensated as the other laws do.
        let f = y.times(theta) + self.k_d * s - at.ts.damping_force;
        self.model.resolve(&at, &f, tau)
    }
    fn rate(
        &self,
        obs: &PlatformObservation,
        _theta: &[f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let (_, y, s) = self.regressor(obs)?;
        for ((out, col), g) in rate.iter_mut().zip(y.columns()).zip(&self.gamma) {
            *out = g * col.dot(&s);
        }
        Ok(())
    }
}
