//! Eq. (8) as a first-order system under a held torque, for [`super::Rk4`] and
//! [`super::Dopri5`]: the robot alone, without a controller or run-time checks.

use super::{OdeSystem, forward_dynamics_with};
use crate::robot::{BranchMotion, MAX_BRANCHES, Mechanism, ModelError, Robot};
use nalgebra::SVector;

/// `y = [X, X']`, `y' = [X', M^-1 (S^T tau_a + W^T tau_damping + F_ext - C X' - G)]` with the
/// actuator torques `tau_a` and the external force `F_ext` held at the values set (a
/// zero-order hold when set once per step).
#[derive(Debug, Clone)]
pub struct OpenLoop<R = Robot, const D: usize = 2> {
    robot: R,
    tau: [f64; MAX_BRANCHES],
    /// The external force on the end effector (for a platform, force at its origin and
    /// moment), N (N m).
    pub force: SVector<f64, D>,
    motions: [BranchMotion<D>; MAX_BRANCHES],
}

impl<R: Mechanism<D>, const D: usize> OpenLoop<R, D> {
    /// The robot under the active torques `tau` (one per branch, N m), held, no external
    /// force.
    pub fn new(robot: R, tau: &[f64]) -> Self {
        let mut s = Self {
            robot,
            tau: [0.0; MAX_BRANCHES],
            force: SVector::zeros(),
            motions: [BranchMotion::default(); MAX_BRANCHES],
        };
        s.set_torques(tau);
        s
    }

    /// Holds the torques `tau` (one per branch, N m) from now on.
    pub fn set_torques(&mut self, tau: &[f64]) {
        let n = self.robot.n().min(tau.len());
        self.tau[..n].copy_from_slice(&tau[..n]);
    }

    /// The robot.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The state's dimension, `2 D`.
    pub fn dim(&self) -> usize {
        2 * D
    }
}

impl<R: Mechanism<D>, const D: usize> OdeSystem for OpenLoop<R, D> {
    type Error = ModelError;
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ModelError> {
        if y.len() != 2 * D || dy.len() != 2 * D {
            return Err(ModelError::NonFinite {
                what: "state (the task coordinates and their rates)",
            });
        }
        let n = self.robot.n();
        let x = SVector::<f64, D>::from_column_slice(&y[..D]);
        let v = SVector::<f64, D>::from_column_slice(&y[D..]);
        self.robot.motions(&x, &v, &mut self.motions[..n])?;
        let a = forward_dynamics_with(
            &self.robot,
            &self.motions[..n],
            (&x, &v),
            &self.tau[..n],
            &self.force,
        )?;
        dy[..D].copy_from_slice(v.as_slice());
        dy[D..].copy_from_slice(a.as_slice());
        Ok(())
    }
}
