//! The platform model linear in its dynamic parameters:
//! `M X_r'' + C X_r' + G = Y(X, X', X_r', X_r'') theta` with `X = (x, y, psi)`, the regressor
//! that Slotine and Li's adaptive law needs on a platform robot (Slotine & Li 1987; the model of
//! [`super::platform_task_space`]).
//!
//! Each branch contributes its five parameters `alpha, beta, delta, gamma_1, gamma_2` (see
//! [`super::Regressor`]) through `W_i^T Y_i` with `q_r' = W_i X_r'`,
//! `q_r'' = W_i X_r'' + W_i' X_r'`. The platform's terms are linear in four more: its mass `m`,
//! its first moment `m r = (m r_x, m r_y)` in its own frame, and its inertia about its origin
//! `J = I + m |r|^2`. A payload at the origin changes only `m`. `theta` has `5 k + 4`
//! entries: the branches' five in branch order, then `(m, m r_x, m r_y, J)`.

use super::regressor::{PARAMETERS_PER_BRANCH, branch_parameters, branch_regressor};
use crate::robot::{
    BranchTrig, ModelError, PlatformMotion, PlatformPose, PlatformRobot, TaskMatrix, branch_rows,
};
use nalgebra::{Vector2, Vector3};

/// Parameters of the platform itself: `m`, `m r_x`, `m r_y`, `J`.
pub const PLATFORM_PARAMETERS: usize = 4;

/// Number of dynamic parameters of a platform robot with `k` branches: `5 k + 4`.
pub fn platform_parameter_count(k: usize) -> usize {
    PARAMETERS_PER_BRANCH * k + PLATFORM_PARAMETERS
}

/// `theta` of `robot`'s description: the branches' five each, then `(m, m r_x, m r_y, J)`.
pub fn platform_parameters(robot: &PlatformRobot) -> Vec<f64> {
    let mut theta: Vec<f64> = robot
        .branches()
        .iter()
        .flat_map(|b| branch_parameters(&b.links))
        .collect();
    let p = robot.platform();
    let r = Vector2::from(p.com);
    theta.extend([
        p.mass,
        p.mass * r[0],
        p.mass * r[1],
        p.inertia + p.mass * r.norm_squared(),
    ]);
    theta
}

/// `Y(X, X', X_r', X_r'')`: 3 x `5 k + 4`, one column per parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformRegressor {
    columns: Vec<Vector3<f64>>,
}

impl PlatformRegressor {
    /// The regressor of `robot`'s kinematics at `(X, X')` with the motion and `W'` solved
    /// there ([`PlatformRobot::ik`], [`PlatformRobot::w_dot_at`]), under `robot`'s gravity.
    pub fn at(
        robot: &PlatformRobot,
        motion: &PlatformMotion,
        w_dot: &TaskMatrix,
        x: &PlatformPose,
        xdot: &Vector3<f64>,
        (xr_dot, xr_ddot): (&Vector3<f64>, &Vector3<f64>),
    ) -> Self {
        let g = robot.gravity_vec();
        let mut columns = Vec::with_capacity(platform_parameter_count(robot.k()));
        for i in 0..robot.k() {
            let w = motion.branch_w(i);
            let rates = w * xdot;
            let qr1 = w * xr_dot;
            let qr2 = w * xr_ddot + branch_rows(w_dot, i) * xr_dot;
            let trig = BranchTrig::of(motion.theta[i], motion.phi[i]);
            let [r1, r2] = branch_regressor(&trig, (rates[0], rates[1]), &qr1, &qr2, &g);
            let wt = w.transpose();
            columns.extend((0..PARAMETERS_PER_BRANCH).map(|j| wt * Vector2::new(r1[j], r2[j])));
        }
        columns.extend(platform_columns(x[2], xdot[2], xr_dot, xr_ddot, &g));
        Self { columns }
    }

    /// As [`PlatformRegressor::at`], solving the kinematics at `(X, X')`.
    pub fn solve(
        robot: &PlatformRobot,
        x: &PlatformPose,
        xdot: &Vector3<f64>,
        reference: (&Vector3<f64>, &Vector3<f64>),
    ) -> Result<Self, ModelError> {
        let motion = robot.ik(x)?;
        let w_dot = robot.w_dot_at(&motion, x, xdot)?;
        Ok(Self::at(robot, &motion, &w_dot, x, xdot, reference))
    }

    /// The columns, one per parameter.
    pub fn columns(&self) -> &[Vector3<f64>] {
        &self.columns
    }

    /// `Y theta` (the first [`platform_parameter_count`] entries of `theta`).
    pub fn times(&self, theta: &[f64]) -> Vector3<f64> {
        self.columns
            .iter()
            .zip(theta)
            .fold(Vector3::zeros(), |f, (col, t)| f + col * *t)
    }
}

/// The platform's four columns at orientation `psi` turning at `psi_dot`: with
/// `u = E R e_x`, `v = E R e_y` (the centre of mass's velocity per unit `psi'` is
/// `u r_x + v r_y`), `M_p X_r'' + C_p X_r' + G_p` split by `m`, `m r_x`, `m r_y`, `J`.
fn platform_columns(
    psi: f64,
    psi_dot: f64,
    xr_dot: &Vector3<f64>,
    xr_ddot: &Vector3<f64>,
    g: &Vector2<f64>,
) -> [Vector3<f64>; PLATFORM_PARAMETERS] {
    let (s, c) = psi.sin_cos();
    let a = Vector2::new(xr_ddot[0], xr_ddot[1]);
    let moment = |u: Vector2<f64>, u_dot: Vector2<f64>| {
        let f = u * xr_ddot[2] + u_dot * xr_dot[2];
        Vector3::new(f[0], f[1], u.dot(&a) - g.dot(&u))
    };
    [
        Vector3::new(a[0] - g[0], a[1] - g[1], 0.0),
        moment(Vector2::new(-s, c), -Vector2::new(c, s) * psi_dot),
        moment(Vector2::new(-c, -s), Vector2::new(s, -c) * psi_dot),
        Vector3::new(0.0, 0.0, xr_ddot[2]),
    ]
}
