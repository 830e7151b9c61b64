//! What the model-based laws share: the estimated model evaluated at the measured state (the
//! task-space `M-hat`, `C-hat`, `G-hat` of eq. 8 and `S-hat`), the resolution of a task-space
//! force into torques, and the one written rule their gains come from.

use super::ControlError;
use crate::model::{
    Resolution, ResolutionError, TaskSpace, s_of_motions, task_space, task_space_at,
};
use crate::robot::{ActuationJacobian, BranchMotion, MAX_BRANCHES, Mechanism};
use nalgebra::{SMatrix, SVector};

/// Gives a model-based law holding its [`Estimated`] model in `model` its `with_resolution`.
macro_rules! resolved_by {
    ($law:ident) => {
        impl<R: Mechanism<D>, const D: usize> $law<R, D> {
            /// Resolving forces with `resolution` (torque limits, a one-sided preload, weights;
            /// see [`crate::model::Resolution`]) instead of least norm; a force out of its
            /// reach falls back to least norm, which the loop's torque limits clip and count as
            /// saturation.
            pub fn with_resolution(
                mut self,
                resolution: crate::model::Resolution,
            ) -> Result<Self, ControlError> {
                self.model = self.model.with_resolution(resolution)?;
                Ok(self)
            }
        }
    };
}
pub(crate) use resolved_by;

/// The gains of every model-based law from two numbers, so a comparison between them is fair:
/// the closed loop's natural frequency `omega` (rad/s) and damping ratio `zeta`. With a perfect
/// model each law's error then obeys `e'' + 2 zeta omega e' + omega^2 e = 0`:
/// - computed torque (acceleration units): `Kp = omega^2 I`, `Kd = 2 zeta omega I`;
/// - augmented PD (force units): `Kp = omega^2 M-hat(X_d)`, `Kd = 2 zeta omega M-hat(X_d)`;
/// - Slotine-Li: `K_D = 2 zeta omega M-hat(X_d)` and `Lambda = omega / (2 zeta) I`, the same
///   equivalent PD (`K_D Lambda = omega^2 M-hat`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainRule {
    omega: f64,
    zeta: f64,
}

impl GainRule {
    /// `omega` rad/s and `zeta`, both finite and positive.
    pub fn new(omega: f64, zeta: f64) -> Result<Self, ControlError> {
        for (field, v, unit) in [("omega", omega, " rad/s"), ("zeta", zeta, "")] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::Setting {
                    field,
                    reason: format!("must be finite and > 0{unit}, got {v}"),
                });
            }
        }
        Ok(Self { omega, zeta })
    }
    /// The natural frequency, rad/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }
    /// The damping ratio.
    pub fn zeta(&self) -> f64 {
        self.zeta
    }
    /// `(Kp, Kd)` in acceleration units: `omega^2 I`, `2 zeta omega I`.
    pub fn acceleration_gains<const D: usize>(&self) -> (SMatrix<f64, D, D>, SMatrix<f64, D, D>) {
        let i = SMatrix::<f64, D, D>::identity();
        (i * self.omega.powi(2), i * (2.0 * self.zeta * self.omega))
    }
    /// `(Kp, Kd)` in force units, scaled by `robot`'s task-space inertia at rest at `x`.
    pub fn force_gains<R: Mechanism<D>, const D: usize>(
        &self,
        robot: &R,
        x: &SVector<f64, D>,
    ) -> Result<(SMatrix<f64, D, D>, SMatrix<f64, D, D>), ControlError> {
        let m = task_space_at(robot, x, &SVector::zeros())?.0.m;
        Ok((m * self.omega.powi(2), m * (2.0 * self.zeta * self.omega)))
    }
}

/// The estimated model a model-based law computes with, and how it resolves forces.
#[derive(Debug, Clone)]
pub(crate) struct Estimated<R, const D: usize> {
    pub(crate) robot: R,
    resolution: Resolution,
    /// Unbounded least norm, for a force the bounds cannot produce.
    fallback: Resolution,
}

/// The estimated model at one measured state.
pub(crate) struct AtState<const D: usize> {
    pub(crate) ts: TaskSpace<D>,
    pub(crate) s: ActuationJacobian<D>,
    pub(crate) motions: [BranchMotion<D>; MAX_BRANCHES],
}

impl<R: Mechanism<D>, const D: usize> Estimated<R, D> {
    /// `robot` with least-norm resolution.
    pub(crate) fn new(robot: R) -> Result<Self, ControlError> {
        let resolution = Resolution::new(robot.n())?;
        Ok(Self {
            robot,
            fallback: resolution.clone(),
            resolution,
        })
    }

    /// Resolving with `resolution` (its weights, limits and preload) instead of least norm.
    pub(crate) fn with_resolution(mut self, resolution: Resolution) -> Result<Self, ControlError> {
        if resolution.actuators() != self.robot.n() {
            return Err(ControlError::Setting {
                field: "resolution",
                reason: format!(
                    "is for {} actuators, the robot has {}",
                    resolution.actuators(),
                    self.robot.n()
                ),
            });
        }
        self.resolution = resolution;
        Ok(self)
    }

    /// `M-hat`, `C-hat`, `G-hat` and `S-hat` at the measured `(X, X')`, from the estimated
    /// inverse kinematics.
    pub(crate) fn at(
        &self,
        x: &SVector<f64, D>,
        xdot: &SVector<f64, D>,
    ) -> Result<AtState<D>, ControlError> {
        let n = self.robot.n();
        let mut motions = [BranchMotion::default(); MAX_BRANCHES];
        self.robot.motions(x, xdot, &mut motions[..n])?;
        let ts = task_space(&self.robot, x, xdot, &motions[..n]);
        let s = s_of_motions(&motions[..n]);
        Ok(AtState { ts, s, motions })
    }

    /// Torques into `tau` that produce `f` through `S-hat`: the resolution's; for a force its
    /// bounds cannot produce, the least-norm torque, which the loop's torque limits then clip
    /// and count as saturation (a run reports it, never hides it).
    pub(crate) fn resolve(
        &self,
        s: &ActuationJacobian<D>,
        f: &SVector<f64, D>,
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        match self.resolution.solve(s, f, tau) {
            Err(ResolutionError::Infeasible { .. }) => Ok(self.fallback.min_norm(s, f, tau)?),
            other => Ok(other?),
        }
    }

    /// How it resolves forces.
    pub(crate) fn resolution(&self) -> &Resolution {
        &self.resolution
    }

    /// Number of actuators.
    pub(crate) fn m(&self) -> usize {
        self.robot.n()
    }
}
