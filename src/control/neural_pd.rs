//! The paper's neural PD law, eq. (18), with the weight update of eq. (20):
//!
//! `tau_a = (S-hat^T)^+ Kp X~ - Kd q_a' + V-hat^T sigma(q)`
//!
//! `V-hat' = -Kv sigma(q) [X' - mu f(X~)]^T S-hat^T - kappa_1 Kv |X~| |X'| V-hat - kappa_2 Kv |X'| V-hat`
//!
//! with `X~ = X_d - X`, `f(X~) = X~ / (1 + |X~|)`, and `S-hat` the actuation Jacobian of the
//! *estimated* kinematics evaluated at the measured joint angles. The weights are the
//! controller's internal state: the analytic runner integrates them with the robot in the same
//! RK4 step, the engine plugin advances them by one explicit Euler step per control period.
//!
//! Written once for every kind of robot. Where the law needs the size of `X~` or `X'` (`f(X~)`
//! and the leakage of eq. 20) it measures them in the estimated robot's task metric
//! ([`Mechanism::task_norm`]): `|X~|` for a point robot, `|(x, y, L psi)|` in metres for a
//! platform. Gains stay per coordinate (`Kp` in N/m, and N m/rad on a platform's angle row).

use super::gains::{scalar, spd_matrix, spd_task_matrix};
use super::{AdaptiveLaw, ControlError, MAX_NEURONS, Observation, RbfNetwork, subtract_gain_times};
use crate::robot::{ActuationJacobian, MAX_BRANCHES, Mechanism, Real, Robot};
use nalgebra::{
    DMatrix, DMatrixView, DMatrixViewMut, DVectorView, DVectorViewMut, SMatrix, SVector,
};

/// Gains of eqs. (18) and (20), as given; [`NeuralPd::new`] checks them against the robot and
/// the network.
#[derive(Debug, Clone, PartialEq)]
pub struct NeuralPdGains<const D: usize = 2> {
    /// `Kp` (D x D, positive definite).
    pub kp: SMatrix<f64, D, D>,
    /// `Kd` (m x m, positive definite), damping at the joint level.
    pub kd: DMatrix<f64>,
    /// `Kv` ((N2+1) x (N2+1), positive definite), the learning rate.
    pub kv: DMatrix<f64>,
    /// `kappa_1`.
    pub kappa1: f64,
    /// `kappa_2`.
    pub kappa2: f64,
    /// `mu`, bounded by eq. (21).
    pub mu: f64,
}

/// The neural PD controller: gains sized to the robot and positive definite, a network fed
/// with all 2N joint angles and giving N torques, estimated kinematics that are valid.
#[derive(Debug, Clone)]
pub struct NeuralPd<R = Robot, const D: usize = 2> {
    gains: NeuralPdGains<D>,
    network: RbfNetwork,
    estimated: R,
    /// The estimated robot's task metric ([`Mechanism::task_scale`]).
    scale: SVector<f64, D>,
    initial_weights: Vec<f64>,
    /// `Kv`'s diagonal when it is diagonal: eq. (20) then needs no matrix products.
    kv_diagonal: Option<Vec<f64>>,
}

/// Every term of eq. (18) at one state (for reports and tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeuralPdTerms<const D: usize = 2> {
    /// `X~ = X_d - X`.
    pub x_tilde: SVector<f64, D>,
    /// `(S-hat^T)^+ Kp X~`.
    pub proportional: [f64; MAX_BRANCHES],
    /// `-Kd q_a'`.
    pub damping: [f64; MAX_BRANCHES],
    /// `V-hat^T sigma(q)`.
    pub network: [f64; MAX_BRANCHES],
    /// Their sum, eq. (18).
    pub tau: [f64; MAX_BRANCHES],
}

impl<const D: usize> NeuralPdGains<D> {
    /// Checks every gain for a robot of `m` actuators and a network of `neurons` neurons:
    /// `Kp` D x D, `Kd` m x m, `Kv` (N2+1) x (N2+1), each symmetric positive definite;
    /// `kappa_1, kappa_2 >= 0`; `mu > 0`.
    pub fn check(&self, m: usize, neurons: usize) -> Result<(), ControlError> {
        spd_task_matrix("kp", &self.kp)?;
        spd_matrix("kd", &self.kd, m)?;
        spd_matrix("kv", &self.kv, neurons + 1)?;
        scalar("kappa1", self.kappa1, true)?;
        scalar("kappa2", self.kappa2, true)?;
        scalar("mu", self.mu, false)?;
        Ok(())
    }
}

impl<R: Mechanism<D>, const D: usize> NeuralPd<R, D> {
    /// The law with zero initial weights. Fails on an invalid estimated robot, a network that
    /// does not take the 2N joint angles or give N torques, or gains that fail
    /// [`NeuralPdGains::check`].
    pub fn new(
        gains: NeuralPdGains<D>,
        network: RbfNetwork,
        estimated: R,
    ) -> Result<Self, ControlError> {
        let m = estimated.n();
        if network.inputs() != 2 * m || network.outputs() != m {
            return Err(ControlError::Network(super::RbfError::Size {
                inputs: network.inputs(),
                outputs: network.outputs(),
                need_inputs: 2 * m,
                need_outputs: m,
            }));
        }
        gains.check(m, network.neurons())?;
        let initial_weights = vec![0.0; network.weight_count()];
        let kv = &gains.kv;
        let diagonal =
            (0..kv.nrows()).all(|i| (0..kv.ncols()).all(|j| i == j || kv[(i, j)] == 0.0));
        let kv_diagonal = diagonal.then(|| kv.diagonal().iter().copied().collect());
        Ok(Self {
            gains,
            network,
            scale: estimated.task_scale(),
            estimated,
            initial_weights,
            kv_diagonal,
        })
    }

    /// Starts from these weights (column-major `(N2+1) x m`) instead of zero.
    pub fn with_initial_weights(mut self, weights: Vec<f64>) -> Result<Self, ControlError> {
        if weights.len() != self.network.weight_count() || !weights.iter().all(|w| w.is_finite()) {
            return Err(ControlError::Network(super::RbfError::InitialWeights {
                needs: self.network.weight_count(),
                got: weights.len(),
            }));
        }
        self.initial_weights = weights;
        Ok(self)
    }

    /// The gains.
    pub fn gains(&self) -> &NeuralPdGains<D> {
        &self.gains
    }
    /// The network.
    pub fn network(&self) -> &RbfNetwork {
        &self.network
    }
    /// The kinematics the controller believes in (for S-hat).
    pub fn estimated(&self) -> &R {
        &self.estimated
    }

    fn m(&self) -> usize {
        self.estimated.n()
    }

    /// `Kv`'s diagonal when `Kv` is diagonal.
    pub(super) fn kv_diagonal(&self) -> Option<&[f64]> {
        self.kv_diagonal.as_deref()
    }
    /// The task metric's scale ([`Mechanism::task_scale`] of the estimated robot).
    pub(super) fn scale(&self) -> &SVector<f64, D> {
        &self.scale
    }

    /// What both equations need from one observation, computed once: `S-hat(q)`, `X~`, and
    /// `sigma(q)` into `sigma` (length N2 + 1).
    fn measure(
        &self,
        obs: &Observation<D>,
        sigma: &mut [f64],
    ) -> Result<Measured<D>, ControlError> {
        let s_hat = obs.s_matrix(&self.estimated)?;
        self.network.activations(obs.q.as_slice(), sigma);
        Ok(Measured {
            s_hat,
            x_tilde: obs.x_tilde(),
        })
    }

    /// The terms of eq. (18) at an observation with weights `v_hat`.
    pub fn terms(
        &self,
        obs: &Observation<D>,
        v_hat: &[f64],
    ) -> Result<NeuralPdTerms<D>, ControlError> {
        with_scratch(self.network.neurons() + 1, |sigma| {
            let ms = self.measure(obs, sigma)?;
            self.terms_at(obs, v_hat, &ms, sigma)
        })
    }

    fn terms_at(
        &self,
        obs: &Observation<D>,
        v_hat: &[f64],
        ms: &Measured<D>,
        sigma: &[f64],
    ) -> Result<NeuralPdTerms<D>, ControlError> {
        let m = self.m();
        let mut t = NeuralPdTerms {
            x_tilde: ms.x_tilde,
            proportional: [0.0; MAX_BRANCHES],
            damping: [0.0; MAX_BRANCHES],
            network: [0.0; MAX_BRANCHES],
            tau: [0.0; MAX_BRANCHES],
        };
        ms.s_hat
            .pinv_t_mul(&(self.gains.kp * ms.x_tilde), &mut t.proportional[..m])?;
        subtract_gain_times(&self.gains.kd, obs.qdot.active(), &mut t.damping[..m]);
        self.network.output(v_hat, sigma, &mut t.network[..m]);
        for i in 0..m {
            t.tau[i] = t.proportional[i] + t.damping[i] + t.network[i];
        }
        Ok(t)
    }

    /// `V-hat'` of eq. (20) into `rate`.
    pub fn weight_rate(
        &self,
        obs: &Observation<D>,
        v_hat: &[f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        with_scratch(self.network.neurons() + 1, |sigma| {
            let ms = self.measure(obs, sigma)?;
            self.weight_rate_at(obs, v_hat, &ms, sigma, rate);
            Ok(())
        })
    }

    /// Eq. (20) as `V-hat' = -Kv [sigma r^T + leak V-hat]` with `r = S-hat (X' - mu f(X~))`
    /// and `leak = kappa_1 |X~| |X'| + kappa_2 |X'|` (norms in the task metric): one
    /// matrix-vector and one matrix-matrix product with a full `Kv`, none with a diagonal one.
    fn weight_rate_at(
        &self,
        obs: &Observation<D>,
        v_hat: &[f64],
        ms: &Measured<D>,
        sigma: &[f64],
        rate: &mut [f64],
    ) {
        let m = self.m();
        let g = &self.gains;
        let x_tilde = &ms.x_tilde;
        let (f, leak) = drive_and_leak(x_tilde, &obs.xdot, &self.scale, (g.kappa1, g.kappa2));
        let mut r = [0.0; MAX_BRANCHES];
        ms.s_hat.mul(&(obs.xdot - f * g.mu), &mut r[..m]);
        let rows = sigma.len();
        if let Some(kv) = &self.kv_diagonal {
            diagonal_weight_rate(kv, sigma, &r[..m], leak, v_hat, rate);
            return;
        }
        let v = DMatrixView::from_slice(v_hat, rows, m);
        let mut out = DMatrixViewMut::from_slice(rate, rows, m);
        out.gemm(-leak, &g.kv, &v, 0.0);
        with_scratch(rows, |kv_sigma| {
            let mut kv_sigma = DVectorViewMut::from_slice(kv_sigma, rows);
            kv_sigma.gemv(1.0, &g.kv, &DVectorView::from_slice(sigma, rows), 0.0);
            for k in 0..m {
                for j in 0..rows {
                    out[(j, k)] -= kv_sigma[j] * r[k];
                }
            }
        });
    }
}

/// Eq. (20)'s drive `f(X~) = X~ / (1 + |X~|)` and leakage factor
/// `kappa_1 |X~| |X'| + kappa_2 |X'|`, the sizes in the task metric `scale`; for any scalar.
pub(super) fn drive_and_leak<T: Real, const D: usize>(
    x_tilde: &SVector<T, D>,
    xdot: &SVector<T, D>,
    scale: &SVector<T, D>,
    (kappa1, kappa2): (T, T),
) -> (SVector<T, D>, T) {
    let size = x_tilde.component_mul(scale).norm();
    let speed = xdot.component_mul(scale).norm();
    let f = x_tilde / (T::one() + size);
    (f, kappa1 * size * speed + kappa2 * speed)
}

/// Eq. (20) with a diagonal `Kv` (every shipped scene), no products:
/// `V-hat'_jk = -kv_j (sigma_j r_k + leak V-hat_jk)` with `r = S-hat (X' - mu f)`; any scalar.
pub(super) fn diagonal_weight_rate<T: Real>(
    kv: &[T],
    sigma: &[T],
    r: &[T],
    leak: T,
    v_hat: &[T],
    rate: &mut [T],
) {
    let rows = sigma.len();
    let columns = rate.chunks_exact_mut(rows).zip(v_hat.chunks_exact(rows));
    for ((out, v), rk) in columns.zip(r) {
        for (((o, vj), kj), sj) in out.iter_mut().zip(v).zip(kv).zip(sigma) {
            *o = -*kj * (*sj * *rk + leak * *vj);
        }
    }
}

struct Measured<const D: usize> {
    s_hat: ActuationJacobian<D>,
    x_tilde: SVector<f64, D>,
}

/// Runs `f` on a zeroed buffer of `len` values on the stack, the smallest of three sizes that
/// holds it (zeroing the largest would cost more than the paper's 8-neuron network itself).
fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    const TINY: usize = 16;
    const SMALL: usize = 64;
    if len <= TINY {
        let mut buf = [0.0; TINY];
        f(&mut buf[..len])
    } else if len <= SMALL {
        let mut buf = [0.0; SMALL];
        f(&mut buf[..len])
    } else {
        let mut buf = [0.0; MAX_NEURONS + 1];
        f(&mut buf[..len])
    }
}

impl<R: Mechanism<D>, const D: usize> AdaptiveLaw<D> for NeuralPd<R, D> {
    fn actuators(&self) -> usize {
        self.m()
    }
    fn state_dim(&self) -> usize {
        self.network.weight_count()
    }
    fn initial_state(&self, state: &mut [f64]) {
        state.copy_from_slice(&self.initial_weights);
    }
    fn evaluate(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        with_scratch(self.network.neurons() + 1, |sigma| {
            let ms = self.measure(obs, sigma)?;
            let t = self.terms_at(obs, state, &ms, sigma)?;
            tau.copy_from_slice(&t.tau[..self.m()]);
            self.weight_rate_at(obs, state, &ms, sigma, rate);
            Ok(())
        })
    }
    fn rate(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        self.weight_rate(obs, state, rate)
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
}
