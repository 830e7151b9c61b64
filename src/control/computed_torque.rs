//! Computed-torque control in task space with the estimated model (the classic inverse-dynamics
//! law; e.g. Craig, *Introduction to Robotics*, ch. 10, written in the coordinates of eq. 8):
//!
//! `F = M-hat(X) (X_d'' + Kd (X_d' - X') + Kp (X_d - X)) + C-hat(X, X') X' + G-hat(X) -
//! W-hat^T tau_damping`, resolved into torques through `S-hat^T tau = F` (least norm, or a
//! [`crate::model::Resolution`] with limits and a preload).
//!
//! With a perfect model the error obeys `e'' + Kd e' + Kp e = 0`; the gains come from a
//! [`GainRule`] (`Kp = omega^2 I`, `Kd = 2 zeta omega I`).

use super::model_based::Estimated;
use super::{ControlError, GainRule, Observation, StaticLaw};
use crate::robot::{Mechanism, Robot};
use nalgebra::SMatrix;

/// Computed torque with the estimated model.
#[derive(Debug, Clone)]
pub struct ComputedTorque<R = Robot, const D: usize = 2> {
    model: Estimated<R, D>,
    kp: SMatrix<f64, D, D>,
    kd: SMatrix<f64, D, D>,
}

impl<R: Mechanism<D>, const D: usize> ComputedTorque<R, D> {
    /// The law for the `estimated` robot (kinematics and dynamics), gains from `rule`.
    pub fn new(estimated: R, rule: GainRule) -> Result<Self, ControlError> {
        let (kp, kd) = rule.acceleration_gains();
        Ok(Self {
            model: Estimated::new(estimated)?,
            kp,
            kd,
        })
    }
}

super::model_based::resolved_by!(ComputedTorque);

impl<R: Mechanism<D>, const D: usize> StaticLaw<D> for ComputedTorque<R, D> {
    fn actuators(&self) -> usize {
        self.model.m()
    }
    fn torque(&self, obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        let at = self.model.at(&obs.x, &obs.xdot)?;
        let r = &obs.reference;
        let a = r.xddot + self.kd * (r.xdot - obs.xdot) + self.kp * (r.x - obs.x);
        let ts = &at.ts;
        let f = ts.m * a + ts.c * obs.xdot + ts.g - ts.damping_force;
        self.model.resolve(&at.s, &f, tau)
    }
}
