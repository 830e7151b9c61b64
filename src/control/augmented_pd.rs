//! Augmented PD in task space: PD plus the estimated model's feed-forward along the reference
//! (Whitcomb, Rizzi & Koditschek 1993; for parallel manipulators the APD of Shang, Cong & Ge):
//!
//! `F = M-hat(X) X_d'' + C-hat(X, X') X_d' + G-hat(X) - W-hat^T tau_damping + Kp (X_d - X) +
//! Kd (X_d' - X')`, resolved through `S-hat^T tau = F` (least norm).
//!
//! Unlike computed torque the feedback is not scaled by the inertia and `C-hat` acts on the
//! reference velocity; the gains are in force units from a [`GainRule`] (`Kp = omega^2
//! M-hat(X_d)`, `Kd = 2 zeta omega M-hat(X_d)` at the first target).

use super::model_based::Estimated;
use super::{ControlError, GainRule, Observation, StaticLaw};
use crate::robot::{Mechanism, Robot};
use nalgebra::{SMatrix, SVector};

/// Augmented PD with the estimated model.
#[derive(Debug, Clone)]
pub struct AugmentedPd<R = Robot, const D: usize = 2> {
    model: Estimated<R, D>,
    kp: SMatrix<f64, D, D>,
    kd: SMatrix<f64, D, D>,
}

impl<R: Mechanism<D>, const D: usize> AugmentedPd<R, D> {
    /// The law for the `estimated` robot, gains from `rule` scaled by its inertia at `x_d`.
    pub fn new(estimated: R, rule: GainRule, x_d: &SVector<f64, D>) -> Result<Self, ControlError> {
        let (kp, kd) = rule.force_gains(&estimated, x_d)?;
        Ok(Self {
            model: Estimated::new(estimated)?,
            kp,
            kd,
        })
    }
}

super::model_based::resolved_by!(AugmentedPd);

impl<R: Mechanism<D>, const D: usize> StaticLaw<D> for AugmentedPd<R, D> {
    fn actuators(&self) -> usize {
        self.model.m()
    }
    fn torque(&self, obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        let at = self.model.at(&obs.x, &obs.xdot)?;
        let r = &obs.reference;
        let ts = &at.ts;
        let f = ts.m * r.xddot + ts.c * r.xdot + ts.g - ts.damping_force
            + self.kp * (r.x - obs.x)
            + self.kd * (r.xdot - obs.xdot);
        self.model.resolve(&at.s, &f, tau)
    }
}
