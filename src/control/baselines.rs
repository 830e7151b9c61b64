//! The laws the paper compares with: PD plus exact gravity (eq. 14), the joint-level PD of the
//! paper's ref. [2], and zero torque.

use super::{ControlError, Controller, Observation, Target, subtract_gain_times};
use crate::model::gravity_at;
use crate::robot::{Configuration, MAX_BRANCHES, Robot, wrap_to_pi};
use nalgebra::{DMatrix, Matrix2, Vector2};

/// Eq. (14): `tau_a = (S^T)^+ [Kp X~ + G] - Kd q_a'`, with `S` and `G` of `model` at the measured q.
#[derive(Debug, Clone)]
pub struct PdGravity {
    /// The model whose S and G are used ("exact" when it is the true robot).
    pub model: Robot,
    /// `Kp`, 2x2.
    pub kp: Matrix2<f64>,
    /// `Kd`, m x m.
    pub kd: DMatrix<f64>,
    /// Set points.
    pub target: Target,
}

impl Controller for PdGravity {
    fn name(&self) -> &'static str {
        "pd_gravity"
    }
    fn actuators(&self) -> usize {
        self.model.n()
    }
    fn target(&self, t: f64) -> Vector2<f64> {
        self.target.at(t)
    }
    fn evaluate(
        &self,
        obs: &Observation,
        _state: &[f64],
        tau: &mut [f64],
        _rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let err = ControlError::model("pd_gravity");
        let q = Configuration::from_slice(obs.q);
        let s = self.model.s_matrix(&q).map_err(err)?;
        let g = gravity_at(&self.model, &q).map_err(err)?;
        let u = self.kp * (self.target.at(obs.t) - obs.x) + g;
        let m = self.model.n();
        s.pinv_t_mul(&u, &mut tau[..m]).map_err(err)?;
        subtract_gain_times(&self.kd, &obs.qdot[..m], &mut tau[..m]);
        Ok(())
    }
}

/// Joint-level PD: `tau_a = Kq (q_a,d - q_a) - Kd q_a'`, with `q_a,d` from the inverse kinematics
/// of `X_d` in the controller's (estimated) kinematics. With small gains it is also a weak
/// joint-space spring with light damping.
#[derive(Debug, Clone)]
pub struct JointPd {
    /// `Kq`, m x m.
    pub kq: DMatrix<f64>,
    /// `Kd`, m x m.
    pub kd: DMatrix<f64>,
    target: Target,
    desired: Vec<[f64; MAX_BRANCHES]>,
    m: usize,
}

impl JointPd {
    /// Solves the inverse kinematics of every set point in `model`.
    pub fn new(
        model: &Robot,
        kq: DMatrix<f64>,
        kd: DMatrix<f64>,
        target: Target,
    ) -> Result<Self, crate::robot::ModelError> {
        let mut desired = Vec::new();
        for (_, x) in target.points() {
            let q = model.ik(x)?;
            let mut d = [0.0; MAX_BRANCHES];
            d[..model.n()].copy_from_slice(q.active());
            desired.push(d);
        }
        Ok(Self {
            kq,
            kd,
            target,
            desired,
            m: model.n(),
        })
    }

    /// A spring holding the active joints at the angles of `x0` (a set point of itself).
    pub fn spring(
        model: &Robot,
        x0: Vector2<f64>,
        k: f64,
        d: f64,
    ) -> Result<Self, crate::robot::ModelError> {
        let m = model.n();
        Self::new(
            model,
            DMatrix::identity(m, m) * k,
            DMatrix::identity(m, m) * d,
            Target::fixed(x0),
        )
    }
}

impl Controller for JointPd {
    fn name(&self) -> &'static str {
        "joint_pd"
    }
    fn actuators(&self) -> usize {
        self.m
    }
    fn target(&self, t: f64) -> Vector2<f64> {
        self.target.at(t)
    }
    fn evaluate(
        &self,
        obs: &Observation,
        _state: &[f64],
        tau: &mut [f64],
        _rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let qd = &self.desired[self.target.index_at(obs.t)];
        let m = self.m;
        // Shortest angular difference: q is continuous, q_a,d a principal value.
        let e: [f64; MAX_BRANCHES] = std::array::from_fn(|i| {
            if i < m {
                wrap_to_pi(qd[i] - obs.q[i])
            } else {
                0.0
            }
        });
        for (i, t) in tau[..m].iter_mut().enumerate() {
            *t = (0..m).map(|j| self.kq[(i, j)] * e[j]).sum();
        }
        subtract_gain_times(&self.kd, &obs.qdot[..m], &mut tau[..m]);
        Ok(())
    }
}

/// No torque at all: the robot falls.
#[derive(Debug, Clone)]
pub struct ZeroTorque {
    /// Number of actuators.
    pub m: usize,
    /// Reported target (for the error).
    pub target: Target,
}

impl Controller for ZeroTorque {
    fn name(&self) -> &'static str {
        "zero_torque"
    }
    fn actuators(&self) -> usize {
        self.m
    }
    fn target(&self, t: f64) -> Vector2<f64> {
        self.target.at(t)
    }
    fn evaluate(
        &self,
        _obs: &Observation,
        _state: &[f64],
        tau: &mut [f64],
        _rate: &mut [f64],
    ) -> Result<(), ControlError> {
        tau.iter_mut().for_each(|t| *t = 0.0);
        Ok(())
    }
}
