//! Inverse dynamics of the closed chain: the actuator torques for a task-space motion
//! `(X, X', X'')`. Eq. (8) solved for the force the actuators must produce,
//! `S^T tau_a = M X'' + C X' + G - W^T tau_damping`, then that force resolved into torques
//! ([`Resolution`]: least weighted norm, torque limits, preload).

use super::redundancy::{Resolution, ResolutionError};
use super::task_space::task_space;
use crate::robot::{ActuationJacobian, BranchMotion, MAX_BRANCHES, ModelError, Robot};
use nalgebra::{RowVector2, Vector2};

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
pub fn required_force(
    robot: &Robot,
    x: &Vector2<f64>,
    xdot: &Vector2<f64>,
    xddot: &Vector2<f64>,
) -> Result<(Vector2<f64>, ActuationJacobian), ModelError> {
    let mut motions = [BranchMotion::default(); MAX_BRANCHES];
    let n = robot.n();
    robot.motions(x, xdot, &mut motions[..n])?;
    Ok(force_from(robot, &motions[..n], xdot, xddot))
}

/// [`required_force`] from branch motions already solved at `(X, X')`.
pub(crate) fn force_from(
    robot: &Robot,
    motions: &[BranchMotion],
    xdot: &Vector2<f64>,
    xddot: &Vector2<f64>,
) -> (Vector2<f64>, ActuationJacobian) {
    let ts = task_space(robot, motions);
    let f = ts.m * xddot + ts.c * xdot + ts.g - ts.damping_force;
    let mut rows = [RowVector2::zeros(); MAX_BRANCHES];
    for (r, mo) in rows.iter_mut().zip(motions) {
        *r = mo.w.row(0).into_owned();
    }
    // `motions` has one entry per branch (at most MAX_BRANCHES): from_rows cannot fail.
    let s = ActuationJacobian::from_rows(&rows[..motions.len()])
        .unwrap_or_else(|_| ActuationJacobian::zeros(motions.len()));
    (f, s)
}

/// The actuator torques that give `X''` at `(X, X')`, into `tau` (length N): eq. (8) and
/// `resolution`.
pub fn inverse_dynamics(
    robot: &Robot,
    (x, xdot, xddot): (&Vector2<f64>, &Vector2<f64>, &Vector2<f64>),
    resolution: &Resolution,
    tau: &mut [f64],
) -> Result<(), InverseDynamicsError> {
    let (f, s) = required_force(robot, x, xdot, xddot)?;
    resolution.solve(&s, &f, tau)?;
    Ok(())
}
