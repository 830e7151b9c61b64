//! The neural PD law (eqs. 18 and 20) for up to four robots of one kind in SIMD lanes
//! ([`NeuralPdLanes`]): each lane one [`NeuralPd`] (its gains, network and estimated
//! kinematics, in lanes by the kind's [`MechanismLanes`]), evaluated by the scalar law's own
//! kernels (`drive_and_leak`, `diagonal_weight_rate`, the network's activations and output,
//! `S-hat`'s products) with the scalar law's refusals made lane by lane.

use super::neural_pd::{diagonal_weight_rate, drive_and_leak};
use super::{MAX_NEURONS, NeuralPd, RbfLanes};
use crate::robot::{
    BranchMotion, LaneFaults, MAX_BRANCHES, Mechanism, MechanismLanes, ModelError, Real, Robot,
    mul_of, pinv_t_mul_lanes,
};
use nalgebra::{SMatrix, SVector};

/// What a law sees in each lane: the state, the reference, the joint angles (for the neural
/// PD's network), and the branches' motions there (their sines and cosines, the active joints'
/// rates).
#[derive(Debug, Clone, Copy)]
pub struct LaneObservation<'a, T, const D: usize = 2> {
    /// `X`, m (a platform's `psi` in rad).
    pub x: SVector<T, D>,
    /// `X'`, m/s (rad/s).
    pub xdot: SVector<T, D>,
    /// `X_d`, m (rad).
    pub x_d: SVector<T, D>,
    /// `X_d'`, m/s (rad/s).
    pub xd_dot: SVector<T, D>,
    /// `X_d''`, m/s^2 (rad/s^2).
    pub xd_ddot: SVector<T, D>,
    /// `q = [theta_1..theta_N, phi_1..phi_N]` (continuous), rad.
    pub q: &'a [T],
    /// The branches' motions at `(X, X')` (eqs. 4-5).
    pub motions: &'a [BranchMotion<D, T>],
}

/// Up to four neural PD laws on robots of one kind and shape, law `l` in lane `l`.
#[derive(Debug, Clone)]
pub struct NeuralPdLanes<T: Real, R: Mechanism<D> = Robot, const D: usize = 2> {
    m: usize,
    kp: SMatrix<T, D, D>,
    /// `Kd`, row-major `m x m`.
    kd: Vec<T>,
    /// `Kv`'s diagonal.
    kv: Vec<T>,
    kappa: (T, T),
    mu: T,
    scale: SVector<T, D>,
    network: RbfLanes<T>,
    estimated: R::Lanes<T>,
}

impl<T: Real, R: Mechanism<D>, const D: usize> NeuralPdLanes<T, R, D> {
    /// `laws[l]` in lane `l` (the last repeated beyond): `None` unless every `Kv` is diagonal,
    /// the networks share a shape and the estimated robots their number of branches.
    pub fn pack(laws: &[&NeuralPd<R, D>]) -> Option<Self> {
        let first = *laws.first()?;
        let m = first.gains().kd.nrows();
        let at = |l: usize| laws[l.min(laws.len() - 1)];
        let kvs: Vec<&[f64]> = laws
            .iter()
            .map(|l| l.kv_diagonal())
            .collect::<Option<_>>()?;
        let networks: Vec<_> = laws.iter().map(|l| l.network()).collect();
        let estimated: Vec<&R> = laws.iter().map(|l| l.estimated()).collect();
        let lanes = |f: &dyn Fn(&NeuralPd<R, D>) -> f64| T::from_lanes(|l| f(at(l)));
        Some(Self {
            m,
            kp: SMatrix::from_fn(|i, j| lanes(&|law| law.gains().kp[(i, j)])),
            kd: (0..m * m)
                .map(|k| lanes(&|law| law.gains().kd[(k / m, k % m)]))
                .collect(),
            kv: (0..kvs[0].len())
                .map(|j| T::from_lanes(|l| kvs[l.min(kvs.len() - 1)][j]))
                .collect(),
            kappa: (lanes(&|l| l.gains().kappa1), lanes(&|l| l.gains().kappa2)),
            mu: lanes(&|l| l.gains().mu),
            scale: SVector::from_fn(|k, _| lanes(&|l| l.scale()[k])),
            network: RbfLanes::pack(&networks)?,
            estimated: R::Lanes::<T>::pack(&estimated).filter(|e| e.n() == m)?,
        })
    }

    /// Number of actuators m.
    pub fn actuators(&self) -> usize {
        self.m
    }

    /// `S-hat` (eq. 6 on the estimated kinematics) at the measured angles, and `sigma(q)`.
    fn measure(
        &self,
        obs: &LaneObservation<T, D>,
        sigma: &mut [T],
        faults: &mut LaneFaults<ModelError>,
    ) -> [SMatrix<T, 1, D>; MAX_BRANCHES] {
        let mut s_hat = [SMatrix::zeros(); MAX_BRANCHES];
        let m = self.m;
        self.estimated
            .s_rows(&obs.motions[..m], &obs.x, &mut s_hat[..m], faults);
        self.network.activations(&obs.q[..2 * self.m], sigma);
        s_hat
    }

    /// Eq. (18)'s torque into `tau` and eq. (20)'s weight rate into `rate`, at the weights
    /// `v_hat` (as [`NeuralPd`]'s `evaluate`).
    pub fn evaluate(
        &self,
        obs: &LaneObservation<T, D>,
        v_hat: &[T],
        tau: &mut [T],
        rate: &mut [T],
        faults: &mut LaneFaults<ModelError>,
    ) {
        with_lane_scratch(self.network.neurons() + 1, |sigma| {
            self.evaluate_with(obs, v_hat, (tau, rate), sigma, faults)
        })
    }

    fn evaluate_with(
        &self,
        obs: &LaneObservation<T, D>,
        v_hat: &[T],
        (tau, rate): (&mut [T], &mut [T]),
        sigma: &mut [T],
        faults: &mut LaneFaults<ModelError>,
    ) {
        let s_hat = self.measure(obs, sigma, faults);
        let m = self.m;
        let x_tilde = obs.x_d - obs.x;
        let mut proportional = [T::zero(); MAX_BRANCHES];
        pinv_t_mul_lanes(
            &s_hat[..m],
            &(self.kp * x_tilde),
            &mut proportional[..m],
            faults,
        );
        let mut network = [T::zero(); MAX_BRANCHES];
        self.network.output(v_hat, sigma, &mut network[..m]);
        for (i, t) in tau.iter_mut().enumerate().take(m) {
            let damping = (0..m).fold(T::zero(), |acc, j| {
                acc + self.kd[i * m + j] * obs.motions[j].theta_dot
            });
            *t = proportional[i] + (T::zero() - damping) + network[i];
        }
        self.weight_rate_at(obs, v_hat, (&s_hat[..m], sigma), rate);
    }

    /// Eq. (20)'s weight rate alone (as [`NeuralPd`]'s `rate`).
    pub fn rate(
        &self,
        obs: &LaneObservation<T, D>,
        v_hat: &[T],
        rate: &mut [T],
        faults: &mut LaneFaults<ModelError>,
    ) {
        with_lane_scratch(self.network.neurons() + 1, |sigma| {
            let s_hat = self.measure(obs, sigma, faults);
            self.weight_rate_at(obs, v_hat, (&s_hat[..self.m], sigma), rate);
        })
    }

    fn weight_rate_at(
        &self,
        obs: &LaneObservation<T, D>,
        v_hat: &[T],
        (s_hat, sigma): (&[SMatrix<T, 1, D>], &[T]),
        rate: &mut [T],
    ) {
        let x_tilde = obs.x_d - obs.x;
        let (f, leak) = drive_and_leak(&x_tilde, &obs.xdot, &self.scale, self.kappa);
        let mut r = [T::zero(); MAX_BRANCHES];
        mul_of(s_hat, &(obs.xdot - f * self.mu), &mut r[..self.m]);
        diagonal_weight_rate(&self.kv, sigma, &r[..self.m], leak, v_hat, rate);
    }
}

/// `f` on a zeroed scratch of `len` lanes, on the stack and no larger than a small network
/// needs (a full [`MAX_NEURONS`] buffer would be zeroed at every stage).
fn with_lane_scratch<T: Real, R>(len: usize, f: impl FnOnce(&mut [T]) -> R) -> R {
    const TINY: usize = 17;
    const SMALL: usize = 65;
    if len <= TINY {
        f(&mut [T::zero(); TINY][..len])
    } else if len <= SMALL {
        f(&mut [T::zero(); SMALL][..len])
    } else {
        f(&mut [T::zero(); MAX_NEURONS + 1][..len])
    }
}
