//! Eq. (8) as a first-order system under a held torque, for [`super::Rk4`] and
//! [`super::Dopri5`]: the robot alone, without a controller or run-time checks.

use super::{OdeSystem, forward_dynamics_from};
use crate::robot::{BranchMotion, MAX_BRANCHES, ModelError, Robot};
use nalgebra::Vector2;

/// `y = [X, X']`, `y' = [X', M^-1 (S^T tau_a - C X' - G)]` with `tau_a` held.
pub struct OpenLoop<'a> {
    robot: &'a Robot,
    tau: [f64; MAX_BRANCHES],
    motions: [BranchMotion; MAX_BRANCHES],
}

impl<'a> OpenLoop<'a> {
    /// The robot under the active torques `tau` (one per branch), held.
    pub fn new(robot: &'a Robot, tau: &[f64]) -> Self {
        let mut held = [0.0; MAX_BRANCHES];
        held[..robot.n()].copy_from_slice(&tau[..robot.n()]);
        Self {
            robot,
            tau: held,
            motions: [BranchMotion::default(); MAX_BRANCHES],
        }
    }
}

impl OdeSystem for OpenLoop<'_> {
    type Error = ModelError;
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ModelError> {
        let n = self.robot.n();
        let (x, v) = (Vector2::new(y[0], y[1]), Vector2::new(y[2], y[3]));
        self.robot.motions(&x, &v, &mut self.motions[..n])?;
        let a = forward_dynamics_from(self.robot, &self.motions[..n], &v, &self.tau[..n])?;
        dy[..4].copy_from_slice(&[v[0], v[1], a[0], a[1]]);
        Ok(())
    }
}
