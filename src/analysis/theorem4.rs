//! Theorem 4's conditions: the bound (21) on `mu`, `gamma_p` and `gamma_d` of (28), `k_Delta` of
//! (17), and the Lyapunov function (22), for every kind of robot.
//!
//! They are taken in the scaled task coordinates `X_s = T X`, `T = diag(task_scale)` of the
//! estimated robot ([`Mechanism::task_scale`]: the identity for a point robot,
//! `diag(1, 1, L)` for a platform): there every coordinate is in metres, `Kp_s = T^-1 Kp T^-1`,
//! `M_s = T^-1 M T^-1`, `S_s = S T^-1`, and the neural PD is exactly the paper's law (eqs. 18,
//! 20) written in `X_s` (its `(S-hat^T)^+ Kp X~` is the same torque, its sizes `|X~|`, `|X'|` are
//! `|X~_s|`, `|X'_s|`).

use crate::control::{NeuralPdGains, RbfNetwork};
use crate::model::{gravity_at, task_space_at};
use crate::robot::{
    ActuationJacobian, MAX_BRANCHES, Mechanism, ModelError, small_inverse, sym_eigen_range,
};
use crate::runner::LyapunovTerms;
use nalgebra::{DMatrix, SMatrix, SVector};
use serde::Serialize;

/// The quantities of Theorem 4 at one end-effector position (or their worst values over many).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Theorem4Report {
    /// `lambda_m{Kp}`.
    pub lambda_min_kp: f64,
    /// `lambda_M{M}` of the true robot.
    pub lambda_max_m: f64,
    /// `lambda_m{S^T Kd S}` of the true robot.
    pub lambda_min_st_kd_s: f64,
    /// `lambda_M{S-hat^T Kd S-hat}` of the estimated kinematics.
    pub lambda_max_shat_kd_shat: f64,
    /// The constant `c` of the proof (a parameter).
    pub c: f64,
    /// The three terms of (21): `sqrt(lm{Kp}/lM{M})`, `lm{S^T Kd S}/(2c)`, `2 lm{Kp}/lM{S-hat^T Kd S-hat}`.
    pub mu_bounds: [f64; 3],
    /// Their minimum: (21) asks `mu` below it.
    pub mu_bound: f64,
    /// The scene's `mu`.
    pub mu: f64,
    /// Whether `mu` satisfies (21).
    pub mu_satisfies_21: bool,
    /// `gamma_p = lm{Kp} - mu/2 lM{S-hat^T Kd S-hat}` (28).
    pub gamma_p: f64,
    /// `gamma_d = 1/2 lm{S^T Kd S} - mu c` (28).
    pub gamma_d: f64,
    /// `k_Delta = |S - S-hat|` (17), spectral norm.
    pub k_delta: f64,
    /// Condition number of the true S.
    pub cond_s: f64,
}

impl Theorem4Report {
    /// The report at task coordinates `x` (joint angles from the true robot's inverse
    /// kinematics: `S-hat` is evaluated at the true q, as the controller measures it), in the
    /// scaled coordinates of the estimated robot.
    pub fn at<R: Mechanism<D>, const D: usize>(
        truth: &R,
        estimated: &R,
        gains: &NeuralPdGains<D>,
        x: &SVector<f64, D>,
        c: f64,
    ) -> Result<Self, ModelError> {
        let (s, s_hat) = s_and_s_hat(truth, estimated, x)?;
        let (ts, _) = task_space_at(truth, x, &SVector::zeros())?;
        let inv = inverse_scale(estimated);
        let lambda_min_kp = sym_eigen_range(&congruence(
            &(0.5 * (gains.kp + gains.kp.transpose())),
            &inv,
        ))
        .0;
        let lambda_max_m = sym_eigen_range(&congruence(&ts.m, &inv)).1;
        let lambda_min_st_kd_s = sym_eigen_range(&congruence(&s.st_k_s(&gains.kd), &inv)).0;
        let lambda_max_shat_kd_shat =
            sym_eigen_range(&congruence(&s_hat.st_k_s(&gains.kd), &inv)).1;
        Ok(Self::from_parts(
            lambda_min_kp,
            lambda_max_m,
            lambda_min_st_kd_s,
            lambda_max_shat_kd_shat,
            c,
            gains.mu,
            scaled(&s, &inv).diff_norm2(&scaled(&s_hat, &inv)),
            s.cond_scaled(&estimated.task_scale()),
        ))
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn from_parts(
        lambda_min_kp: f64,
        lambda_max_m: f64,
        lambda_min_st_kd_s: f64,
        lambda_max_shat_kd_shat: f64,
        c: f64,
        mu: f64,
        k_delta: f64,
        cond_s: f64,
    ) -> Self {
        let mu_bounds = [
            (lambda_min_kp / lambda_max_m).sqrt(),
            lambda_min_st_kd_s / (2.0 * c),
            2.0 * lambda_min_kp / lambda_max_shat_kd_shat,
        ];
        let mu_bound = mu_bounds.iter().copied().fold(f64::INFINITY, f64::min);
        Self {
            lambda_min_kp,
            lambda_max_m,
            lambda_min_st_kd_s,
            lambda_max_shat_kd_shat,
            c,
            mu_bounds,
            mu_bound,
            mu,
            mu_satisfies_21: mu < mu_bound,
            gamma_p: lambda_min_kp - 0.5 * mu * lambda_max_shat_kd_shat,
            gamma_d: 0.5 * lambda_min_st_kd_s - mu * c,
            k_delta,
            cond_s,
        }
    }

    /// The worst case over several reports (smallest lower eigenvalues, largest upper ones).
    pub fn worst(reports: &[Self]) -> Option<Self> {
        let first = reports.first()?;
        let fold = |f: fn(&Self) -> f64, better_low: bool| {
            reports.iter().map(f).fold(
                if better_low {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                },
                |a, b| if better_low { a.min(b) } else { a.max(b) },
            )
        };
        Some(Self::from_parts(
            first.lambda_min_kp,
            fold(|r| r.lambda_max_m, false),
            fold(|r| r.lambda_min_st_kd_s, true),
            fold(|r| r.lambda_max_shat_kd_shat, false),
            first.c,
            first.mu,
            fold(|r| r.k_delta, false),
            fold(|r| r.cond_s, false),
        ))
    }
}

/// `T^-1 = diag(1 / task_scale)` of `robot`.
fn inverse_scale<R: Mechanism<D>, const D: usize>(robot: &R) -> SVector<f64, D> {
    robot.task_scale().map(|l| 1.0 / l)
}

/// `T^-1 M T^-1`.
fn congruence<const D: usize>(m: &SMatrix<f64, D, D>, inv: &SVector<f64, D>) -> SMatrix<f64, D, D> {
    SMatrix::from_fn(|i, j| m[(i, j)] * inv[i] * inv[j])
}

/// `S T^-1`.
fn scaled<const D: usize>(s: &ActuationJacobian<D>, inv: &SVector<f64, D>) -> ActuationJacobian<D> {
    let mut out = *s;
    for i in 0..s.m() {
        out.set_row(i, s.row(i).component_mul(&inv.transpose()));
    }
    out
}

/// The true `S` and the estimated `S-hat` at the true `x`, `S-hat` evaluated at the true joint
/// angles (and a platform's orientation), as the controller measures them.
fn s_and_s_hat<R: Mechanism<D>, const D: usize>(
    truth: &R,
    estimated: &R,
    x: &SVector<f64, D>,
) -> Result<(ActuationJacobian<D>, ActuationJacobian<D>), ModelError> {
    let q = truth.ik(x)?;
    Ok((truth.s_at(&q, x)?, estimated.s_at(&q, x)?))
}

/// The ideal weights `V` of eq. (15): the (truncated-SVD) least-squares fit of `Psi(q) = (S^T)^+ G` by
/// `V^T sigma(q)` over the given task coordinates. Column-major `(N2+1) x m`.
pub fn fit_ideal_weights<R: Mechanism<D>, const D: usize>(
    truth: &R,
    network: &RbfNetwork,
    positions: &[SVector<f64, D>],
) -> Result<Vec<f64>, ModelError> {
    let m = truth.n();
    let rows = network.neurons() + 1;
    let mut a = DMatrix::zeros(positions.len(), rows);
    let mut b = DMatrix::zeros(positions.len(), m);
    let mut sigma = vec![0.0; rows];
    for (r, x) in positions.iter().enumerate() {
        let q = truth.ik(x)?;
        let s = truth.s_at(&q, x)?;
        let g = gravity_at(truth, &q, x)?;
        let mut psi = [0.0; MAX_BRANCHES];
        s.pinv_t_mul(&g, &mut psi[..m])?;
        network.activations(q.as_slice(), &mut sigma);
        for j in 0..rows {
            a[(r, j)] = sigma[j];
        }
        for k in 0..m {
            b[(r, k)] = psi[k];
        }
    }
    truncated_fit(a, b)
}

/// The least-squares `V` of `a V = b` (activations by rows, targets by rows), column-major.
/// Gaussians this wide are nearly collinear over a small workspace: the singular values are
/// truncated relative to the largest, or the "ideal" weights blow up to fit noise.
fn truncated_fit(a: DMatrix<f64>, b: DMatrix<f64>) -> Result<Vec<f64>, ModelError> {
    let svd = a.svd(true, true);
    let tol = 1e-6 * svd.singular_values.max();
    let v = svd.solve(&b, tol).map_err(|_| ModelError::NonFinite {
        what: "ideal-weight fit",
    })?;
    Ok(v.as_slice().to_vec())
}

/// One state of a run for [`lyapunov`].
#[derive(Debug, Clone, Copy)]
pub struct LyapunovState<'a, const D: usize = 2> {
    /// `X`.
    pub x: SVector<f64, D>,
    /// `X'`.
    pub xdot: SVector<f64, D>,
    /// The reference `X_d` (a set point: `X_d' = 0`).
    pub x_d: SVector<f64, D>,
    /// The law's weights `V-hat`, column-major `(N2+1) x m`.
    pub v_hat: &'a [f64],
}

/// The Lyapunov function (22) at one state, in the scaled coordinates:
/// `1/2 X~'^T M X~' + 1/2 X~^T Kp X~ - mu f(X~_s)^T S-bar_s M_s X~_s' + 1/2 tr(V~^T Kv^-1 V~)`,
/// with `X~' = -X'`, `S-bar_s = S-hat_s^T (S_s^T)^+` and `V~ = V - V-hat` (the first two terms do
/// not depend on the scaling).
pub fn lyapunov<R: Mechanism<D>, const D: usize>(
    (truth, estimated): (&R, &R),
    gains: &NeuralPdGains<D>,
    state: &LyapunovState<'_, D>,
    v_ideal: &[f64],
    kv_inverse: &DMatrix<f64>,
) -> Result<LyapunovTerms, ModelError> {
    let (x, xdot) = (&state.x, &state.xdot);
    let (s, s_hat) = s_and_s_hat(truth, estimated, x)?;
    let (ts, _) = task_space_at(truth, x, xdot)?;
    let scale = estimated.task_scale();
    let inv = inverse_scale(estimated);
    let xt = state.x_d - x;
    let xt_dot = -xdot;
    let (xt_s, xt_dot_s) = (xt.component_mul(&scale), xt_dot.component_mul(&scale));
    let f = xt_s / (1.0 + xt_s.norm());
    // S-bar_s = S-hat_s^T S_s (S_s^T S_s)^-1.
    let (s_s, s_hat_s) = (scaled(&s, &inv), scaled(&s_hat, &inv));
    let mut shat_t_s = SMatrix::<f64, D, D>::zeros();
    for i in 0..s_s.m() {
        shat_t_s += s_hat_s.row(i).transpose() * s_s.row(i);
    }
    let s_bar = shat_t_s
        * small_inverse(&s_s.sts()).ok_or_else(|| ModelError::SingularS {
            cond: s_s.cond(),
            limit: f64::INFINITY,
        })?;
    let kinetic = 0.5 * xt_dot.dot(&(ts.m * xt_dot));
    let potential = 0.5 * xt.dot(&(gains.kp * xt));
    let cross = -gains.mu * f.dot(&(s_bar * congruence(&ts.m, &inv) * xt_dot_s));
    let rows = kv_inverse.nrows();
    let (v_hat, mut weight_part) = (state.v_hat, 0.0);
    for k in 0..v_hat.len() / rows {
        for j in 0..rows {
            for l in 0..rows {
                weight_part += (v_ideal[j + rows * k] - v_hat[j + rows * k])
                    * kv_inverse[(j, l)]
                    * (v_ideal[l + rows * k] - v_hat[l + rows * k]);
            }
        }
    }
    Ok(LyapunovTerms {
        kinetic,
        potential,
        cross,
        weights: 0.5 * weight_part,
    })
}
