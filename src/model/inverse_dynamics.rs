//! Inverse dynamics of the closed chain: the actuator torques for a task-space motion
//! `(X, X', X'')`. Eq. (8) solved for the force the actuators must produce,
//! `S^T tau_a = M X'' + C X' + G - W^T tau_damping`, then that force resolved into torques
//! ([`Resolution`]: least weighted norm, torque limits, preload).

use super::redundancy::{Resolution, ResolutionError};
use super::task_space::task_space;
use crate::robot::{ActuationJacobian, BranchMotion, MAX_BRANCHES, Mechanism, ModelError};
use nalgebra::SVector;

/// Why no torque gives the motion.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InverseDynamicsError {
    /// The state itself: unreachable, singular.
    #[error("{0}")]
    Model(#[from] ModelError),
    /// The force cannot be resolved into torques (a singular S, the torque bounds).
    #[error("{0}")]
    Resolution(#[from] ResolutionError),
}

/// The task-space force the actuators must produce for `X''` at `(X, X')` (eq. 8), and the
/// `S` it must be produced through.
pub fn required_force<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x: &SVector<f64, D>,
    xdot: &SVector<f64, D>,
    xddot: &SVector<f64, D>,
) -> Result<(SVector<f64, D>, ActuationJacobian<D>), ModelError> {
    let mut motions = [BranchMotion::default(); MAX_BRANCHES];
    let n = robot.n();
    robot.motions(x, xdot, &mut motions[..n])?;
    Ok(force_from(robot, &motions[..n], (x, xdot), xddot))
}

/// [`required_force`] from branch motions already solved at `(X, X')`.
pub(crate) fn force_from<R: Mechanism<D>, const D: usize>(
    robot: &R,
    motions: &[BranchMotion<D>],
    (x, xdot): (&SVector<f64, D>, &SVector<f64, D>),
    xddot: &SVector<f64, D>,
) -> (SVector<f64, D>, ActuationJacobian<D>) {
    let ts = task_space(robot, x, xdot, motions);
    let f = ts.m * xddot + ts.c * xdot + ts.g - ts.damping_force;
    (f, s_of_motions(motions))
}

/// `S` from solved branch motions: their first rows of `W_i`.
pub(crate) fn s_of_motions<const D: usize>(motions: &[BranchMotion<D>]) -> ActuationJacobian<D> {
    let mut s = ActuationJacobian::zeros(motions.len());
    for (i, mo) in motions.iter().enumerate().take(MAX_BRANCHES) {
        s.set_row(i, mo.w.row(0).into_owned());
    }
    s
}

/// The actuator torques that give `X''` at `(X, X')`, into `tau` (length N): eq. (8) and
/// `resolution`.
pub fn inverse_dynamics<R: Mechanism<D>, const D: usize>(
    robot: &R,
    (x, xdot, xddot): (&SVector<f64, D>, &SVector<f64, D>, &SVector<f64, D>),
    resolution: &Resolution,
    tau: &mut [f64],
) -> Result<(), InverseDynamicsError> {
    let (f, s) = required_force(robot, x, xdot, xddot)?;
    resolution.solve(&s, &f, tau)?;
    Ok(())
}
