//! The task-space model of a platform robot: eq. (8) with `X = (x, y, psi)` and the platform's
//! own dynamics added,
//! `M X'' + C X' + G = S^T tau_a + W^T tau_damping + F_ext`, where
//! `M = M_p + sum_i W_i^T M-bar_i W_i`, `C = C_p + sum_i W_i^T (M-bar_i W_i' + C-bar_i W_i)`,
//! `G = G_p + sum_i W_i^T G-bar_i` (`W_i` the 2 x 3 block of branch i's joints, eq. 5).
//!
//! The platform (mass `m`, centre of mass `r` in its frame, inertia `I` about it) with
//! `a = E R(psi) r` (the centre of mass's velocity per unit `psi'`):
//! `M_p = m [[I_2, a], [a^T, |r|^2]] + I e_3 e_3^T`, `C_p = m [[0, a'], [0, 0]]` with
//! `a' = -R(psi) r psi'` (so `M_p' = C_p + C_p^T`, Property 2), `G_p = -m [g; g . a]`.

use super::branch_dynamics::{branch_dynamics, branch_potential};
use super::integrate::OdeSystem;
use crate::robot::{ModelError, PlatformMotion, PlatformPose, PlatformRobot, TaskMatrix};
use nalgebra::{Matrix3, Vector2, Vector3};

/// `M`, `C`, `G` of a platform robot at one state, plus the generalized force of the joint
/// damping (all 3 x 3 / 3: rows and columns `(x, y, psi)`; N, N m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformTaskSpace {
    /// Task-space inertia (Property 1: symmetric positive definite).
    pub m: Matrix3<f64>,
    /// Task-space Coriolis matrix (Property 2: `M' = C + C^T`).
    pub c: Matrix3<f64>,
    /// Task-space gravity (the branches' and the platform's weight).
    pub g: Vector3<f64>,
    /// `W^T tau_damping` of the joints' viscous damping.
    pub damping_force: Vector3<f64>,
}

/// The platform's own `M_p`, `C_p`, `G_p` at pose `x` moving at `xdot`.
fn platform_terms(
    robot: &PlatformRobot,
    x: &PlatformPose,
    xdot: &Vector3<f64>,
) -> (Matrix3<f64>, Matrix3<f64>, Vector3<f64>) {
    let p = robot.platform();
    let r = Vector2::from(p.com);
    let (s, c) = x[2].sin_cos();
    let rr = Vector2::new(c * r[0] - s * r[1], s * r[0] + c * r[1]);
    let a = Vector2::new(-rr[1], rr[0]);
    let a_dot = -rr * xdot[2];
    let m = p.mass;
    #[rustfmt::skip]
    let mp = Matrix3::new(
        m, 0.0, m * a[0],
        0.0, m, m * a[1],
        m * a[0], m * a[1], m * r.norm_squared() + p.inertia,
    );
    #[rustfmt::skip]
    let cp = Matrix3::new(
        0.0, 0.0, m * a_dot[0],
        0.0, 0.0, m * a_dot[1],
        0.0, 0.0, 0.0,
    );
    let g = robot.gravity_vec();
    let gp = -m * Vector3::new(g[0], g[1], g.dot(&a));
    (mp, cp, gp)
}

/// The model's terms from the motion and `W'` already solved at `(x, xdot)` (see
/// [`PlatformRobot::ik`] and [`PlatformRobot::w_dot_at`]).
pub fn platform_task_space_from(
    robot: &PlatformRobot,
    motion: &PlatformMotion,
    w_dot: &TaskMatrix,
    x: &PlatformPose,
    xdot: &Vector3<f64>,
) -> PlatformTaskSpace {
    let (mut m, mut c, mut g) = platform_terms(robot, x, xdot);
    let gravity = robot.gravity_vec();
    let d = robot.damping();
    let mut damping_force = Vector3::zeros();
    for (i, br) in robot.branches().iter().enumerate() {
        let w = motion.branch_w(i);
        let wd = crate::robot::branch_rows(w_dot, i);
        let rates = w * xdot;
        let bd = branch_dynamics(
            &br.links,
            motion.theta[i],
            motion.phi[i],
            rates[0],
            rates[1],
            &gravity,
        );
        let wt = w.transpose();
        m += wt * bd.m * w;
        c += wt * (bd.m * wd + bd.c * w);
        g += wt * bd.g;
        damping_force -= wt * Vector2::new(d.active * rates[0], d.passive * rates[1]);
    }
    PlatformTaskSpace {
        m,
        c,
        g,
        damping_force,
    }
}

/// The model's terms at `(x, xdot)`, solving the inverse kinematics; the motion comes along.
pub fn platform_task_space(
    robot: &PlatformRobot,
    x: &PlatformPose,
    xdot: &Vector3<f64>,
) -> Result<(PlatformTaskSpace, PlatformMotion), ModelError> {
    let motion = robot.ik(x)?;
    let w_dot = robot.w_dot_at(&motion, x, xdot)?;
    let ts = platform_task_space_from(robot, &motion, &w_dot, x, xdot);
    Ok((ts, motion))
}

/// Forward dynamics `X'' = M^-1 (S^T tau_a + W^T tau_damping + F_ext - C X' - G)` with the
/// actuator torques `tau_a` (k values, N m) and an external wrench `f_ext` on the platform
/// (force in N at its origin, moment in N m).
pub fn platform_forward_dynamics(
    robot: &PlatformRobot,
    x: &PlatformPose,
    xdot: &Vector3<f64>,
    tau_a: &[f64],
    f_ext: &Vector3<f64>,
) -> Result<Vector3<f64>, ModelError> {
    if tau_a.len() != robot.k() || !tau_a.iter().all(|t| t.is_finite()) {
        return Err(ModelError::NonFinite {
            what: "actuator torques (one finite value per branch, N m)",
        });
    }
    let (ts, motion) = platform_task_space(robot, x, xdot)?;
    let tau = nalgebra::DVector::from_column_slice(tau_a);
    let st_tau: Vector3<f64> = motion.s.tr_mul(&tau);
    let rhs = st_tau + f_ext + ts.damping_force - ts.c * xdot - ts.g;
    let chol = ts.m.cholesky().ok_or(ModelError::NonFinite {
        what: "task-space inertia M (not positive definite)",
    })?;
    let a = chol.solve(&rhs);
    if !a.iter().all(|v| v.is_finite()) {
        return Err(ModelError::NonFinite {
            what: "acceleration X''",
        });
    }
    Ok(a)
}

/// The potential energy of the branches and the platform at pose `x`, J.
pub fn platform_potential(robot: &PlatformRobot, x: &PlatformPose) -> Result<f64, ModelError> {
    let motion = robot.ik(x)?;
    let g = robot.gravity_vec();
    let branches: f64 = robot
        .branches()
        .iter()
        .enumerate()
        .map(|(i, br)| branch_potential(&br.links, motion.theta[i], motion.phi[i], &g))
        .sum();
    Ok(branches - robot.platform().mass * g.dot(&robot.platform_com(x)))
}

/// Kinetic plus potential energy `1/2 X'^T M X' + U`, J.
pub fn platform_energy(
    robot: &PlatformRobot,
    x: &PlatformPose,
    xdot: &Vector3<f64>,
) -> Result<f64, ModelError> {
    let (ts, _) = platform_task_space(robot, x, xdot)?;
    Ok(0.5 * xdot.dot(&(ts.m * xdot)) + platform_potential(robot, x)?)
}

/// The platform robot as a first-order system for [`super::Rk4`] and [`super::Dopri5`]: state
/// `y = [x, y, psi, x', y', psi']`, the actuator torques and the external wrench held at the
/// values the caller sets (a zero-order hold when set once per step).
#[derive(Debug, Clone)]
pub struct PlatformDynamics {
    robot: PlatformRobot,
    /// Actuator torques, N m, one per branch.
    pub tau: Vec<f64>,
    /// External wrench on the platform: force (N) at its origin and moment (N m).
    pub f_ext: Vector3<f64>,
}

impl PlatformDynamics {
    /// The robot with zero torques and no external wrench.
    pub fn new(robot: PlatformRobot) -> Self {
        let tau = vec![0.0; robot.k()];
        Self {
            robot,
            tau,
            f_ext: Vector3::zeros(),
        }
    }

    /// The robot.
    pub fn robot(&self) -> &PlatformRobot {
        &self.robot
    }
}

impl OdeSystem for PlatformDynamics {
    type Error = ModelError;
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ModelError> {
        if y.len() != 6 || dy.len() != 6 {
            return Err(ModelError::NonFinite {
                what: "platform state (6 values: pose and twist)",
            });
        }
        let x = Vector3::new(y[0], y[1], y[2]);
        let xdot = Vector3::new(y[3], y[4], y[5]);
        let a = platform_forward_dynamics(&self.robot, &x, &xdot, &self.tau, &self.f_ext)?;
        dy[..3].copy_from_slice(xdot.as_slice());
        dy[3..].copy_from_slice(a.as_slice());
        Ok(())
    }
}
