//! Eq. (8) linear in the robot's dynamic parameters: `M X_r'' + C X_r' + G = Y(X, X', X_r',
//! X_r'') theta`, the task-space regressor that Slotine and Li's adaptive law needs (Slotine &
//! Li 1987, with the task-space form of eq. 8).
//!
//! Per branch, eq. (1) of a two-link arm is linear in five parameters: `alpha = m1 a_c^2 + I1 +
//! m2 (a^2 + b_c^2) + I2`, `beta = m2 a b_c`, `delta = m2 b_c^2 + I2`, `gamma_1 = m1 a_c + m2 a`,
//! `gamma_2 = m2 b_c`; with `q_r' = W_i X_r'` and `q_r'' = W_i X_r'' + W_i' X_r'`,
//! `M-bar_i q_r'' + C-bar_i q_r' + G-bar_i = Y_i theta_i` (the Christoffel `C-bar` of
//! [`super::branch_dynamics`]), and `Y = sum_i W_i^T Y_i` side by side, plus the end
//! effector's columns ([`Mechanism::end_effector_columns`]): a point payload's `X_r'' - g`;
//! a platform's four, for its mass `m`, first moment `m r = (m r_x, m r_y)` in its own frame
//! and inertia about its origin `J = I + m |r|^2`. `theta` has `5 N` entries for the branches'
//! five in branch order, then the end effector's (`5 N + 1` for a point robot, `5 N + 4` for
//! a platform). Written once for every kind.

use crate::robot::{
    BranchMotion, BranchTrig, MAX_BRANCHES, MAX_END_EFFECTOR_PARAMETERS, Mechanism, Real, mul,
};
use nalgebra::{SVector, Vector2};

/// Parameters per branch.
pub const PARAMETERS_PER_BRANCH: usize = 5;

/// The most parameters a robot has: `5 N` for [`MAX_BRANCHES`] branches and the end
/// effector's.
pub const MAX_PARAMETERS: usize =
    PARAMETERS_PER_BRANCH * MAX_BRANCHES + MAX_END_EFFECTOR_PARAMETERS;

/// Number of dynamic parameters of `robot`: `5 N` and its end effector's.
pub fn parameter_count<R: Mechanism<D>, const D: usize>(robot: &R) -> usize {
    PARAMETERS_PER_BRANCH * robot.n() + robot.end_effector_parameters().count
}

/// `theta`: a robot's dynamic parameters, its branches' `(alpha, beta, delta, gamma_1,
/// gamma_2)` in branch order, then the end effector's.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicParameters {
    values: [f64; MAX_PARAMETERS],
    count: usize,
}

impl DynamicParameters {
    /// The parameters of `robot`'s description.
    pub fn of<R: Mechanism<D>, const D: usize>(robot: &R) -> Self {
        let mut values = [0.0; MAX_PARAMETERS];
        for (br, p) in robot
            .branches()
            .iter()
            .zip(values.chunks_exact_mut(PARAMETERS_PER_BRANCH))
        {
            p.copy_from_slice(&branch_parameters(br));
        }
        let start = PARAMETERS_PER_BRANCH * robot.n();
        let end = robot.end_effector_parameters();
        values[start..start + end.count].copy_from_slice(end.as_slice());
        Self {
            values,
            count: start + end.count,
        }
    }

    /// The values, [`parameter_count`] of them.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.count]
    }
}

/// One branch's `(alpha, beta, delta, gamma_1, gamma_2)`.
pub(crate) fn branch_parameters(br: &crate::robot::Branch) -> [f64; PARAMETERS_PER_BRANCH] {
    let (a, ac, bc) = (br.a, br.a_c, br.b_c);
    [
        br.m1 * ac * ac + br.i1 + br.m2 * (a * a + bc * bc) + br.i2,
        br.m2 * a * bc,
        br.m2 * bc * bc + br.i2,
        br.m1 * ac + br.m2 * a,
        br.m2 * bc,
    ]
}

/// `Y(X, X', X_r', X_r'')`: `D` x [`parameter_count`], one column per dynamic parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Regressor<const D: usize = 2> {
    columns: [SVector<f64, D>; MAX_PARAMETERS],
    count: usize,
}

impl<const D: usize> Regressor<D> {
    /// The regressor of `robot`'s kinematics at the branch motions of `(X, X')` (as
    /// [`super::task_space_at`] gives them), under `robot`'s gravity.
    pub fn at<R: Mechanism<D>>(
        robot: &R,
        (x, xdot): (&SVector<f64, D>, &SVector<f64, D>),
        motions: &[BranchMotion<D>],
        xr: (&SVector<f64, D>, &SVector<f64, D>),
    ) -> Self {
        let mut columns = [SVector::zeros(); MAX_PARAMETERS];
        let n = robot.n();
        branch_columns(
            &motions[..n.min(motions.len())],
            xr,
            &robot.gravity_vec(),
            &mut columns,
        );
        let start = PARAMETERS_PER_BRANCH * n;
        let end = robot.end_effector_columns(x, xdot, xr);
        columns[start..start + end.count].copy_from_slice(end.as_slice());
        Self {
            columns,
            count: start + end.count,
        }
    }

    /// The columns, one per parameter.
    pub fn columns(&self) -> &[SVector<f64, D>] {
        &self.columns[..self.count]
    }

    /// `Y theta` (the first [`parameter_count`] entries of `theta`).
    pub fn times(&self, theta: &[f64]) -> SVector<f64, D> {
        self.columns()
            .iter()
            .zip(theta)
            .fold(SVector::zeros(), |f, (col, t)| f + col * *t)
    }
}

/// The branches' columns of `Y` (`W_i^T Y_i`, five per branch in branch order) at their
/// motions, for the reference rates `(X_r', X_r'')` under gravity `g`, into `columns`; for any
/// scalar (the Slotine-Li law in SIMD lanes computes them with four robots at once).
pub(crate) fn branch_columns<T: Real, const D: usize>(
    motions: &[BranchMotion<D, T>],
    (xr_dot, xr_ddot): (&SVector<T, D>, &SVector<T, D>),
    g: &Vector2<T>,
    columns: &mut [SVector<T, D>],
) {
    for (mo, cols) in motions
        .iter()
        .zip(columns.chunks_exact_mut(PARAMETERS_PER_BRANCH))
    {
        let qr1 = mul(&mo.w, xr_dot);
        let qr2 = mul(&mo.w, xr_ddot) + mul(&mo.w_dot, xr_dot);
        let rates = (mo.theta_dot, mo.phi_dot);
        let [row_1, row_2] = branch_regressor(&mo.trig, rates, &qr1, &qr2, g);
        let wt = mo.w.transpose();
        for ((col, r1), r2) in cols.iter_mut().zip(row_1).zip(row_2) {
            *col = mul(&wt, &Vector2::new(r1, r2));
        }
    }
}

/// One branch's joint-space regressor `Y_i` (2 x 5) at its angles' sines and cosines `t` and
/// rates `(theta', phi')`, for the reference joint rates `qr1` and accelerations `qr2`, under
/// gravity `g`; for any scalar.
pub(crate) fn branch_regressor<T: Real>(
    t: &BranchTrig<T>,
    (td, pd): (T, T),
    qr1: &Vector2<T>,
    qr2: &Vector2<T>,
    g: &Vector2<T>,
) -> [[T; PARAMETERS_PER_BRANCH]; 2] {
    let (sp, cp) = (t.sp, t.cp);
    let g1 = -g.dot(&Vector2::new(-t.s1, t.c1));
    let g12 = -g.dot(&Vector2::new(-t.s12, t.c12));
    let two = T::of(2.0);
    let beta_1 = two * cp * qr2[0] + cp * qr2[1] - sp * pd * qr1[0] - sp * (td + pd) * qr1[1];
    let beta_2 = cp * qr2[0] + sp * td * qr1[0];
    let zero = T::zero();
    [
        [qr2[0], beta_1, qr2[1], g1, g12],
        [zero, beta_2, qr2[0] + qr2[1], zero, g12],
    ]
}
