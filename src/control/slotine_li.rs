//! Slotine and Li's passivity-based adaptive law (Slotine & Li, "On the adaptive control of
//! robot manipulators", IJRR 1987), in the task space of eq. (8):
//!
//! `X_r' = X_d' + Lambda e`, `X_r'' = X_d'' + Lambda e'`, `s = X_r' - X' = e' + Lambda e`,
//! `F = Y(X, X', X_r', X_r'') theta-hat + K_D s - W-hat^T tau_damping`,
//! `theta-hat' = Gamma Y^T s`,
//!
//! with `e = X_d - X`, the regressor `Y` of [`crate::model::Regressor`] in the
//! estimated kinematics, the known joint damping compensated (as computed torque and the
//! augmented PD do), and `F` resolved through `S-hat^T tau = F` (least norm). The parameter
//! estimate `theta-hat` (the branches' `alpha, beta, delta, gamma_1, gamma_2` and the end
//! effector's: a payload mass, or a platform's `m, m r_x, m r_y, J`) is the law's state; it
//! starts at the estimated model's own. Gains from a [`GainRule`]:
//! `K_D = 2 zeta omega M-hat(X_d)`, `Lambda = omega / (2 zeta) I`. For every kind of robot.

use super::model_based::Estimated;
use super::{AdaptiveLaw, ControlError, GainRule, Observation};
use crate::model::{DynamicParameters, Regressor};
use crate::robot::{Mechanism, Robot};
use nalgebra::{SMatrix, SVector};

/// Slotine-Li adaptive control with the estimated kinematics.
#[derive(Debug, Clone)]
pub struct SlotineLi<R = Robot, const D: usize = 2> {
    pub(super) model: Estimated<R, D>,
    pub(super) k_d: SMatrix<f64, D, D>,
    pub(super) lambda: f64,
    /// `Gamma`'s diagonal, one per parameter.
    pub(super) gamma: Vec<f64>,
    initial: Vec<f64>,
}

impl<R: Mechanism<D>, const D: usize> SlotineLi<R, D> {
    /// The law for the `estimated` robot, gains from `rule` (its inertia at `x_d`), adaptation
    /// gain `Gamma = gamma * diag(theta_0^2)` (each parameter adapting at the scale of its
    /// estimate; `gamma` finite and > 0, 1/(s m^2) in the units of `s Y`).
    pub fn new(
        estimated: R,
        rule: GainRule,
        x_d: &SVector<f64, D>,
        gamma: f64,
    ) -> Result<Self, ControlError> {
        let (_, k_d) = rule.force_gains(&estimated, x_d)?;
        let initial = DynamicParameters::of(&estimated).as_slice().to_vec();
        let gamma = adaptation_gains(&initial, gamma)?;
        Ok(Self {
            model: Estimated::new(estimated)?,
            k_d,
            lambda: rule.omega() / (2.0 * rule.zeta()),
            gamma,
            initial,
        })
    }
}

super::model_based::resolved_by!(SlotineLi);

/// `Gamma`'s diagonal `gamma * theta_0,i^2` (`gamma` finite and > 0): each parameter adapting
/// at the scale of its estimate, one estimated at zero (no payload) at a tenth of the largest.
fn adaptation_gains(initial: &[f64], gamma: f64) -> Result<Vec<f64>, ControlError> {
    if !(gamma.is_finite() && gamma > 0.0) {
        return Err(ControlError::Setting {
            field: "gamma",
            reason: format!("must be finite and > 0, got {gamma}"),
        });
    }
    let floor = initial.iter().fold(0.0f64, |m, v| m.max(v.abs())) * 0.1;
    Ok(initial
        .iter()
        .map(|t| gamma * t.abs().max(floor).powi(2))
        .collect())
}

impl<R: Mechanism<D> + 'static, const D: usize> AdaptiveLaw<D> for SlotineLi<R, D> {
    fn actuators(&self) -> usize {
        self.model.m()
    }
    fn state_dim(&self) -> usize {
        self.initial.len()
    }
    fn initial_state(&self, state: &mut [f64]) {
        state.copy_from_slice(&self.initial);
    }
    fn evaluate(
        &self,
        obs: &Observation<D>,
        theta: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let at = self.model.at(&obs.x, &obs.xdot)?;
        let r = &obs.reference;
        let (e, e_dot) = (r.x - obs.x, r.xdot - obs.xdot);
        let xr_dot = r.xdot + self.lambda * e;
        let xr_ddot = r.xddot + self.lambda * e_dot;
        let s = xr_dot - obs.xdot;
        let n = self.model.m();
        let y = Regressor::at(
            &self.model.robot,
            (&obs.x, &obs.xdot),
            &at.motions[..n],
            (&xr_dot, &xr_ddot),
        );
        // The joint damping is known: compensated as computed torque and the augmented PD do.
        let f = y.times(theta) + self.k_d * s - at.ts.damping_force;
        for ((out, col), g) in rate.iter_mut().zip(y.columns()).zip(&self.gamma) {
            *out = g * col.dot(&s);
        }
        self.model.resolve(&at.s, &f, tau)
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
}
