//! Theorem 4's conditions: the bound (21) on `mu`, `gamma_p` and `gamma_d` of (28), `k_Delta` of
//! (17), and the Lyapunov function (22).

use crate::control::{NeuralPdGains, RbfNetwork};
use crate::model::{gravity_at, task_space_at};
use crate::robot::{MAX_BRANCHES, ModelError, Robot, sym2_eigenvalues};
use crate::runner::LyapunovTerms;
use nalgebra::{DMatrix, Matrix2, Vector2};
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
    /// The report at position `x` (joint angles from each robot's own inverse kinematics of the
    /// true configuration: `S-hat` is evaluated at the true q, as the controller measures it).
    pub fn at(
        truth: &Robot,
        estimated: &Robot,
        gains: &NeuralPdGains,
        x: &Vector2<f64>,
        c: f64,
    ) -> Result<Self, ModelError> {
        let q = truth.ik(x)?;
        let s = truth.s_matrix(&q)?;
        let s_hat = estimated.s_matrix(&q)?;
        let (ts, _) = task_space_at(truth, x, &Vector2::zeros())?;
        let lambda_min_kp = sym2_eigenvalues(&(0.5 * (gains.kp + gains.kp.transpose()))).0;
        let lambda_max_m = sym2_eigenvalues(&ts.m).1;
        let lambda_min_st_kd_s = sym2_eigenvalues(&s.st_k_s(&gains.kd)).0;
        let lambda_max_shat_kd_shat = sym2_eigenvalues(&s_hat.st_k_s(&gains.kd)).1;
        Ok(Self::from_parts(
            lambda_min_kp,
            lambda_max_m,
            lambda_min_st_kd_s,
            lambda_max_shat_kd_shat,
            c,
            gains.mu,
            s.diff_norm2(&s_hat),
            s.cond(),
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

/// The ideal weights `V` of eq. (15): the (truncated-SVD) least-squares fit of `Psi(q) = (S^T)^+ G` by
/// `V^T sigma(q)` over the given positions. Column-major `(N2+1) x m`.
pub fn fit_ideal_weights(
    truth: &Robot,
    network: &RbfNetwork,
    positions: &[Vector2<f64>],
) -> Result<Vec<f64>, ModelError> {
    let m = truth.n();
    let rows = network.neurons() + 1;
    let mut a = DMatrix::zeros(positions.len(), rows);
    let mut b = DMatrix::zeros(positions.len(), m);
    let mut sigma = vec![0.0; rows];
    for (r, x) in positions.iter().enumerate() {
        let q = truth.ik(x)?;
        let s = truth.s_matrix(&q)?;
        let g = gravity_at(truth, &q)?;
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
pub(super) fn truncated_fit(a: DMatrix<f64>, b: DMatrix<f64>) -> Result<Vec<f64>, ModelError> {
    let svd = a.svd(true, true);
    let tol = 1e-6 * svd.singular_values.max();
    let v = svd.solve(&b, tol).map_err(|_| ModelError::NonFinite {
        what: "ideal-weight fit",
    })?;
    Ok(v.as_slice().to_vec())
}

/// The Lyapunov function (22) at one state:
/// `1/2 X~'^T M X~' + 1/2 X~^T Kp X~ - mu f(X~)^T S-bar M X~' + 1/2 tr(V~^T Kv^-1 V~)`,
/// with `X~' = -X'`, `S-bar = S-hat^T (S^T)^+` and `V~ = V - V-hat`.
#[allow(clippy::too_many_arguments)]
pub fn lyapunov(
    truth: &Robot,
    estimated: &Robot,
    gains: &NeuralPdGains,
    x: &Vector2<f64>,
    xdot: &Vector2<f64>,
    x_d: &Vector2<f64>,
    v_hat: &[f64],
    v_ideal: &[f64],
    kv_inverse: &DMatrix<f64>,
) -> Result<LyapunovTerms, ModelError> {
    let q = truth.ik(x)?;
    let s = truth.s_matrix(&q)?;
    let s_hat = estimated.s_matrix(&q)?;
    let (ts, _) = task_space_at(truth, x, xdot)?;
    let xt = x_d - x;
    let xt_dot = -xdot;
    let f = xt / (1.0 + xt.norm());
    // S-bar = S-hat^T S (S^T S)^-1.
    let mut shat_t_s = Matrix2::zeros();
    for i in 0..s.m() {
        shat_t_s += s_hat.row(i).transpose() * s.row(i);
    }
    let s_bar = shat_t_s
        * s.sts().try_inverse().ok_or_else(|| ModelError::SingularS {
            cond: s.cond(),
            limit: f64::INFINITY,
        })?;
    let kinetic = 0.5 * xt_dot.dot(&(ts.m * xt_dot));
    let potential = 0.5 * xt.dot(&(gains.kp * xt));
    let cross = -gains.mu * f.dot(&(s_bar * ts.m * xt_dot));
    let rows = kv_inverse.nrows();
    let mut weight_part = 0.0;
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
