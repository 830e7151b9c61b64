//! The task-space model, eq. (8): `M X'' + C X' + G = S^T tau_a`, with
//! `M = W^T M-bar W`, `C = W^T M-bar W' + W^T C-bar W`, `G = W^T G-bar`.
//!
//! `M-bar` is block diagonal (one block per branch), so every product is a sum over branches of
//! 2x2 products: `M = sum_i W_i^T M-bar_i W_i`, and nothing here allocates.

use super::branch_dynamics::{branch_dynamics_trig, branch_potential};
use crate::robot::{BranchMotion, BranchTrig, MAX_BRANCHES, ModelError, Robot};
use nalgebra::{Matrix2, Vector2};

/// `M`, `C`, `G` of eq. (8) at one state, plus the generalized force of the joint damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSpace {
    /// Task-space inertia (Property 1: symmetric positive definite).
    pub m: Matrix2<f64>,
    /// Task-space Coriolis matrix (Property 2: `M' = C + C^T`).
    pub c: Matrix2<f64>,
    /// Task-space gravity `W^T G-bar` (plus the payload's weight).
    pub g: Vector2<f64>,
    /// `W^T tau_damping` of the robot's viscous joint damping (zero without damping).
    pub damping_force: Vector2<f64>,
}

/// Eq. (8) from the branch motions (see [`Robot::motions`]).
pub fn task_space(robot: &Robot, motions: &[BranchMotion]) -> TaskSpace {
    let g_vec = robot.gravity_vec();
    let mp = robot.payload_mass();
    let mut m = Matrix2::identity() * mp;
    let mut c = Matrix2::zeros();
    let mut g = -mp * g_vec;
    let mut damping_force = Vector2::zeros();
    for (br, mo) in robot.branches().iter().zip(motions) {
        let d = branch_dynamics_trig(br, &mo.trig, mo.theta_dot, mo.phi_dot, &g_vec);
        let wt = mo.w.transpose();
        m += wt * d.m * mo.w;
        c += wt * (d.m * mo.w_dot + d.c * mo.w);
        g += wt * d.g;
        let tau_damp = Vector2::new(
            -robot.damping().active * mo.theta_dot,
            -robot.damping().passive * mo.phi_dot,
        );
        damping_force += wt * tau_damp;
    }
    TaskSpace {
        m,
        c,
        g,
        damping_force,
    }
}

/// Eq. (8) at `(X, X')`, solving the inverse kinematics of every branch.
pub fn task_space_at(
    robot: &Robot,
    x: &Vector2<f64>,
    xdot: &Vector2<f64>,
) -> Result<(TaskSpace, [BranchMotion; MAX_BRANCHES]), ModelError> {
    let mut motions = [BranchMotion::default(); MAX_BRANCHES];
    robot.motions(x, xdot, &mut motions[..robot.n()])?;
    Ok((task_space(robot, &motions[..robot.n()]), motions))
}

/// Forward dynamics `X'' = M^-1 (S^T tau_a + W^T tau_damping - C X' - G)`.
pub fn forward_dynamics(
    robot: &Robot,
    x: &Vector2<f64>,
    xdot: &Vector2<f64>,
    tau_a: &[f64],
) -> Result<Vector2<f64>, ModelError> {
    let (_, motions) = task_space_at(robot, x, xdot)?;
    forward_dynamics_from(robot, &motions[..robot.n()], xdot, tau_a)
}

/// As [`forward_dynamics`], from branch motions already solved (see [`Robot::motions`]), so a
/// caller that also needs `q` solves the inverse kinematics once.
pub fn forward_dynamics_from(
    robot: &Robot,
    motions: &[BranchMotion],
    xdot: &Vector2<f64>,
    tau_a: &[f64],
) -> Result<Vector2<f64>, ModelError> {
    forward_dynamics_with(robot, motions, xdot, tau_a, &Vector2::zeros())
}

/// As [`forward_dynamics_from`] with an external force `f_ext` (N) on the end effector:
/// `M X'' + C X' + G = S^T tau_a + f_ext` (a task-space force does virtual work `f_ext . dX`,
/// so it enters eq. 8 as is).
pub fn forward_dynamics_with(
    robot: &Robot,
    motions: &[BranchMotion],
    xdot: &Vector2<f64>,
    tau_a: &[f64],
    f_ext: &Vector2<f64>,
) -> Result<Vector2<f64>, ModelError> {
    let ts = task_space(robot, motions);
    let st_tau: Vector2<f64> = motions
        .iter()
        .zip(tau_a)
        .map(|(mo, t)| *t * mo.w.row(0).transpose())
        .sum();
    let rhs = st_tau + f_ext + ts.damping_force - ts.c * xdot - ts.g;
    let chol = ts.m.cholesky().ok_or(ModelError::NonFinite {
        what: "task-space inertia M (not positive definite)",
    })?;
    let a = chol.solve(&rhs);
    if !(a[0].is_finite() && a[1].is_finite()) {
        // Only reachable from a description that `Robot::validate` rejects (e.g. NaN gravity).
        return Err(ModelError::NonFinite {
            what: "acceleration X'' (is the description valid?)",
        });
    }
    Ok(a)
}

/// Kinetic plus potential energy `1/2 X'^T M X' + sum_i U_i - m_p g.X`.
pub fn mechanical_energy(
    robot: &Robot,
    x: &Vector2<f64>,
    xdot: &Vector2<f64>,
) -> Result<f64, ModelError> {
    let (ts, motions) = task_space_at(robot, x, xdot)?;
    let g = robot.gravity_vec();
    let potential: f64 = robot
        .branches()
        .iter()
        .zip(&motions[..robot.n()])
        .map(|(br, mo)| branch_potential(br, mo.theta(), mo.phi(), &g))
        .sum::<f64>()
        - robot.payload_mass() * g.dot(x);
    Ok(0.5 * xdot.dot(&(ts.m * xdot)) + potential)
}

/// The task-space gravity `G = W^T G-bar` (eq. 8) at joint angles `q`, payload included.
pub fn gravity_at(
    robot: &Robot,
    q: &crate::robot::Configuration,
) -> Result<Vector2<f64>, ModelError> {
    let g_vec = robot.gravity_vec();
    let mut g = -robot.payload_mass() * g_vec;
    for (i, br) in robot.branches().iter().enumerate() {
        // One set of sines and cosines for both W_i and G-bar_i.
        let trig = BranchTrig::of(q.theta(i), q.phi(i));
        let w = br.inverse_jacobian_trig(&trig, i)?;
        let d = branch_dynamics_trig(br, &trig, 0.0, 0.0, &g_vec);
        g += w.transpose() * d.g;
    }
    Ok(g)
}
