//! The laws the paper compares with: PD plus gravity (eq. 14), the joint-level PD of the
//! paper's ref. [2], and zero torque; each for every kind of robot.

use super::gains::{spd_matrix, spd_task_matrix};
use super::{ControlError, Observation, StaticLaw, subtract_gain_times};
use crate::model::gravity_at;
use crate::robot::{MAX_BRANCHES, Mechanism, Robot, wrap_to_pi};
use nalgebra::{DMatrix, SMatrix};

/// Eq. (14): `tau_a = (S^T)^+ [Kp X~ + G] - Kd q_a'`, with `S` and `G` of `model` at the
/// measured q (and, on a platform, the measured orientation): "exact" gravity when `model` is
/// the true robot, the gravity a user without the network would compute when it is the
/// estimated one. `Kd` damps the actuated joints, as in eqs. (14) and (18).
#[derive(Debug, Clone)]
pub struct PdGravity<R = Robot, const D: usize = 2> {
    model: R,
    kp: SMatrix<f64, D, D>,
    kd: DMatrix<f64>,
}

impl<R: Mechanism<D>, const D: usize> PdGravity<R, D> {
    /// Checks `model`, `Kp` (D x D) and `Kd` (m x m), both symmetric positive definite.
    pub fn new(model: R, kp: SMatrix<f64, D, D>, kd: DMatrix<f64>) -> Result<Self, ControlError> {
        spd_task_matrix("kp", &kp)?;
        spd_matrix("kd", &kd, model.n())?;
        Ok(Self { model, kp, kd })
    }
}

impl<R: Mechanism<D>, const D: usize> StaticLaw<D> for PdGravity<R, D> {
    fn actuators(&self) -> usize {
        self.model.n()
    }
    fn torque(&self, obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        let s = obs.s_matrix(&self.model)?;
        let g = gravity_at(&self.model, &obs.q, &obs.x)?;
        let u = self.kp * obs.x_tilde() + g;
        let m = self.model.n();
        s.pinv_t_mul(&u, &mut tau[..m])?;
        subtract_gain_times(&self.kd, obs.qdot.active(), &mut tau[..m]);
        Ok(())
    }
}

/// Joint-level PD: `tau_a = Kq (q_a,d - q_a) - Kd q_a'`, with `q_a,d` from the inverse
/// kinematics of `X_d` in the controller's (estimated) kinematics. With small gains it is also
/// a weak joint-space spring with light damping.
#[derive(Debug, Clone)]
pub struct JointPd<R = Robot, const D: usize = 2> {
    model: R,
    kq: DMatrix<f64>,
    kd: DMatrix<f64>,
}

impl<R: Mechanism<D>, const D: usize> JointPd<R, D> {
    /// Checks `model`, `Kq` and `Kd` (m x m, symmetric positive definite).
    pub fn new(model: R, kq: DMatrix<f64>, kd: DMatrix<f64>) -> Result<Self, ControlError> {
        spd_matrix("kq", &kq, model.n())?;
        spd_matrix("kd", &kd, model.n())?;
        Ok(Self { model, kq, kd })
    }

    /// A spring of stiffness `k` and damping `d` on every active joint (towards the angles of
    /// whatever target it is given).
    pub fn spring(model: R, k: f64, d: f64) -> Result<Self, ControlError> {
        let m = model.n();
        Self::new(
            model,
            DMatrix::identity(m, m) * k,
            DMatrix::identity(m, m) * d,
        )
    }
}

impl<R: Mechanism<D>, const D: usize> StaticLaw<D> for JointPd<R, D> {
    fn actuators(&self) -> usize {
        self.model.n()
    }
    fn torque(&self, obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        let qd = self.model.ik(&obs.reference.x)?;
        let m = self.model.n();
        // Shortest angular difference: q is continuous, q_a,d a principal value.
        let mut e = [0.0; MAX_BRANCHES];
        for (i, e) in e[..m].iter_mut().enumerate() {
            *e = wrap_to_pi(qd.theta(i) - obs.q.theta(i));
        }
        for (i, t) in tau[..m].iter_mut().enumerate() {
            *t = (0..m).map(|j| self.kq[(i, j)] * e[j]).sum();
        }
        subtract_gain_times(&self.kd, obs.qdot.active(), &mut tau[..m]);
        Ok(())
    }
}

/// No torque at all: the robot falls.
#[derive(Debug, Clone)]
pub struct ZeroTorque {
    m: usize,
}

impl ZeroTorque {
    /// For `m` actuators.
    pub fn new(m: usize) -> Self {
        Self { m }
    }
}

impl<const D: usize> StaticLaw<D> for ZeroTorque {
    fn actuators(&self) -> usize {
        self.m
    }
    fn torque(&self, _obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        tau.iter_mut().for_each(|t| *t = 0.0);
        Ok(())
    }
}
