//! Theorem 4 for platform robots, in the scaled task coordinates `X_s = T X`,
//! `T = diag(1, 1, L)` (`L` the estimated robot's characteristic length): there every
//! coordinate is in metres, `Kp_s = T^-1 Kp T^-1`, `M_s = T^-1 M T^-1`, `S_s = S T^-1`, and the
//! platform neural PD is exactly the paper's law (eqs. 18, 20) written in `X_s` (its
//! `(S-hat^T)^+ Kp X~` is the same torque, its sizes `|X~|`, `|X'|` are `|X~_s|`, `|X'_s|`), so
//! the bound (21) on `mu`, `gamma_p` and `gamma_d` of (28), `k_Delta` of (17) and the Lyapunov
//! function (22) are those quantities of `X_s`.

use super::Theorem4Report;
use crate::control::{PlatformNeuralPdGains, RbfNetwork};
use crate::model::platform_task_space;
use crate::robot::{ModelError, PlatformPose, PlatformRobot, TaskMatrix, pinv_transpose_mul};
use crate::runner::LyapunovTerms;
use nalgebra::{DMatrix, Matrix3, Vector3};

/// `T^-1 = diag(1, 1, 1/L)`.
fn t_inverse(estimated: &PlatformRobot) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(
        1.0,
        1.0,
        1.0 / estimated.characteristic_length(),
    ))
}

fn eigen_range(m: &Matrix3<f64>) -> (f64, f64) {
    let e = (0.5 * (m + m.transpose())).symmetric_eigenvalues();
    (e.min(), e.max())
}

/// `S^T Kd S` (3 x 3).
fn st_kd_s(s: &TaskMatrix, kd: &DMatrix<f64>) -> Matrix3<f64> {
    let p = s.transpose() * kd * s;
    Matrix3::from_fn(|i, j| p[(i, j)])
}

/// The true `S` and the estimated `S-hat` at the true pose `x`, `S-hat` evaluated at the true
/// joint angles and orientation (as the controller measures them).
fn s_and_s_hat(
    truth: &PlatformRobot,
    estimated: &PlatformRobot,
    x: &PlatformPose,
) -> Result<(TaskMatrix, TaskMatrix), ModelError> {
    let m = truth.ik(x)?;
    let q = crate::robot::Configuration::from_slice(&[m.theta.clone(), m.phi.clone()].concat())?;
    let s_hat = estimated.s_at(&q, x[2])?;
    Ok((m.s, s_hat))
}

/// Theorem 4's quantities at pose `x` in the scaled coordinates; `c` is the proof's constant.
pub fn platform_theorem4(
    truth: &PlatformRobot,
    estimated: &PlatformRobot,
    gains: &PlatformNeuralPdGains,
    x: &PlatformPose,
    c: f64,
) -> Result<Theorem4Report, ModelError> {
    let ti = t_inverse(estimated);
    let (s, s_hat) = s_and_s_hat(truth, estimated, x)?;
    let (ts, _) = platform_task_space(truth, x, &Vector3::zeros())?;
    let (lambda_min_kp, _) = eigen_range(&(ti * gains.kp * ti));
    let (_, lambda_max_m) = eigen_range(&(ti * ts.m * ti));
    let (lambda_min_st_kd_s, _) = eigen_range(&(ti * st_kd_s(&s, &gains.kd) * ti));
    let (_, lambda_max_shat_kd_shat) = eigen_range(&(ti * st_kd_s(&s_hat, &gains.kd) * ti));
    let (s_s, s_hat_s) = (&s * ti, &s_hat * ti);
    let k_delta = (&s_s - &s_hat_s).singular_values().max();
    let sv = s_s.singular_values();
    let cond_s = if sv.min() > 0.0 {
        sv.max() / sv.min()
    } else {
        f64::INFINITY
    };
    Ok(Theorem4Report::from_parts(
        lambda_min_kp,
        lambda_max_m,
        lambda_min_st_kd_s,
        lambda_max_shat_kd_shat,
        c,
        gains.mu,
        k_delta,
        cond_s,
    ))
}

/// The ideal weights `V` of eq. (15) for a platform robot: the truncated least-squares fit of
/// `Psi = (S^T)^+ G` by `V^T sigma(q)` over `poses`. Column-major `(N2+1) x k`.
pub fn fit_platform_ideal_weights(
    truth: &PlatformRobot,
    network: &RbfNetwork,
    poses: &[PlatformPose],
) -> Result<Vec<f64>, ModelError> {
    let k = truth.k();
    let rows = network.neurons() + 1;
    let mut a = DMatrix::zeros(poses.len(), rows);
    let mut b = DMatrix::zeros(poses.len(), k);
    let mut sigma = vec![0.0; rows];
    for (r, x) in poses.iter().enumerate() {
        let (ts, m) = platform_task_space(truth, x, &Vector3::zeros())?;
        let psi = pinv_transpose_mul(&m.s, &ts.g)?;
        let q = [m.theta.clone(), m.phi.clone()].concat();
        network.activations(&q, &mut sigma);
        for j in 0..rows {
            a[(r, j)] = sigma[j];
        }
        for i in 0..k {
            b[(r, i)] = psi[i];
        }
    }
    super::theorem4::truncated_fit(a, b)
}

/// One state of a platform run for [`platform_lyapunov`].
#[derive(Debug, Clone, Copy)]
pub struct PlatformState<'a> {
    /// The pose.
    pub x: PlatformPose,
    /// The twist.
    pub xdot: Vector3<f64>,
    /// The reference pose (a set point: `X_d' = 0`).
    pub x_d: PlatformPose,
    /// The law's weights `V-hat`, column-major `(N2+1) x k`.
    pub v_hat: &'a [f64],
}

/// The Lyapunov function (22) of a platform run in the scaled coordinates:
/// `1/2 X~'^T M X~' + 1/2 X~^T Kp X~ - mu f(X~_s)^T S-bar_s M_s X~_s' + 1/2 tr(V~^T Kv^-1 V~)`,
/// with `X~' = -X'`, `S-bar_s = S-hat_s^T (S_s^T)^+` and `V~ = V - V-hat` (the first two terms do
/// not depend on the scaling).
pub fn platform_lyapunov(
    truth: &PlatformRobot,
    estimated: &PlatformRobot,
    gains: &PlatformNeuralPdGains,
    state: &PlatformState<'_>,
    v_ideal: &[f64],
    kv_inverse: &DMatrix<f64>,
) -> Result<LyapunovTerms, ModelError> {
    let ti = t_inverse(estimated);
    let t = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, estimated.characteristic_length()));
    let (s, s_hat) = s_and_s_hat(truth, estimated, &state.x)?;
    let (ts, _) = platform_task_space(truth, &state.x, &state.xdot)?;
    let xt = state.x_d - state.x;
    let xt_dot = -state.xdot;
    let (xt_s, xt_dot_s) = (t * xt, t * xt_dot);
    let f = xt_s / (1.0 + xt_s.norm());
    let (s_s, s_hat_s) = (&s * ti, &s_hat * ti);
    let sts = s_s.transpose() * &s_s;
    let sts = Matrix3::from_fn(|i, j| sts[(i, j)]);
    let inv = sts.try_inverse().ok_or(ModelError::SingularS {
        cond: f64::INFINITY,
        limit: f64::INFINITY,
    })?;
    let shat_t_s = s_hat_s.transpose() * &s_s;
    let s_bar = Matrix3::from_fn(|i, j| shat_t_s[(i, j)]) * inv;
    let m_s = ti * ts.m * ti;
    let rows = kv_inverse.nrows();
    let mut weights = 0.0;
    for (vh, vi) in state
        .v_hat
        .chunks_exact(rows)
        .zip(v_ideal.chunks_exact(rows))
    {
        let d = nalgebra::DVector::from_iterator(rows, vi.iter().zip(vh).map(|(a, b)| a - b));
        weights += d.dot(&(kv_inverse * &d));
    }
    Ok(LyapunovTerms {
        kinetic: 0.5 * xt_dot.dot(&(ts.m * xt_dot)),
        potential: 0.5 * xt.dot(&(gains.kp * xt)),
        cross: -gains.mu * f.dot(&(s_bar * m_s * xt_dot_s)),
        weights: 0.5 * weights,
    })
}
