//! The controller a scene asks for, its network and gains, and the Theorem 4 report.

use super::build::{control_error, field, positive};
use super::spec::*;
use super::{Prepared, SceneError};
use crate::analysis::Theorem4Report;
use crate::control::{
    ControlLoop, Controller, JointPd, NeuralPd, NeuralPdGains, PdGravity, RbfNetwork, TorqueLimits,
    ZeroTorque,
};
use crate::runner::Trace;
use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

/// A diagonal gain of `n` entries (one number for all, or the list), or an error at `path`.
pub(super) fn diag(d: &Diagonal, n: usize, path: &str) -> Result<Vec<f64>, SceneError> {
    match d {
        Diagonal::Scalar(s) => Ok(vec![*s; n]),
        Diagonal::Entries(e) if e.len() == n => Ok(e.clone()),
        Diagonal::Entries(e) => Err(field(path, format!("needs {n} entries, got {}", e.len()))),
    }
}

/// A diagonal gain as an `n x n` matrix (checked by the law it is given to).
fn diag_matrix(d: &Diagonal, n: usize, path: &str) -> Result<DMatrix<f64>, SceneError> {
    Ok(DMatrix::from_diagonal(&DVector::from_vec(diag(
        d, n, path,
    )?)))
}

fn diag_kp(d: &Diagonal) -> Result<Matrix2<f64>, SceneError> {
    let kp = diag(d, 2, "controller.kp")?;
    Ok(Matrix2::new(kp[0], 0.0, 0.0, kp[1]))
}

/// The law of a scene with its torque limits.
struct Law {
    controller: Controller,
    limits: Option<TorqueLimits>,
}

impl Prepared {
    fn limits_of(&self, d: &Option<Diagonal>) -> Result<Option<TorqueLimits>, SceneError> {
        let Some(d) = d else { return Ok(None) };
        let v = diag(d, self.robot.n(), "controller.torque_limit")?;
        TorqueLimits::new(v).map(Some).map_err(control_error)
    }

    /// The network of a neural PD scene.
    pub fn network(&self, spec: &NetworkSpec) -> Result<RbfNetwork, SceneError> {
        let n1 = 2 * self.robot.n();
        let m = self.robot.n();
        let r = match spec {
            NetworkSpec::Diagonal {
                neurons,
                span,
                width,
            } => RbfNetwork::diagonal(n1, *neurons, *span, *width, m),
            NetworkSpec::Grid {
                per_axis,
                lo,
                hi,
                width,
            } => RbfNetwork::grid(n1, *per_axis, *lo, *hi, *width, m),
            NetworkSpec::Explicit { centres, widths } => {
                if centres.iter().any(|c| c.len() != n1) {
                    return Err(field(
                        "controller.network.centres",
                        format!("every centre needs {n1} coordinates (all joint angles)"),
                    ));
                }
                if widths.len() != centres.len() {
                    return Err(field(
                        "controller.network.widths",
                        format!("needs {} widths, got {}", centres.len(), widths.len()),
                    ));
                }
                let c = DMatrix::from_fn(centres.len(), n1, |j, i| centres[j][i]);
                let w = DMatrix::from_fn(centres.len(), n1, |j, _| widths[j]);
                RbfNetwork::explicit(c, w, m)
            }
        };
        r.map_err(|e| field("controller.network", e.0))
    }

    /// The neural PD gains, network and the constant `c` of eq. (21), if the scene uses that
    /// law.
    pub fn neural_gains(&self) -> Result<Option<(NeuralPdGains, RbfNetwork, f64)>, SceneError> {
        let ControllerSpec::NeuralPd {
            kp,
            kd,
            kv,
            kappa1,
            kappa2,
            mu,
            c,
            network,
            ..
        } = &self.scene.controller
        else {
            return Ok(None);
        };
        let m = self.robot.n();
        let net = self.network(network)?;
        let gains = NeuralPdGains {
            kp: diag_kp(kp)?,
            kd: diag_matrix(kd, m, "controller.kd")?,
            kv: diag_matrix(kv, net.neurons() + 1, "controller.kv")?,
            kappa1: *kappa1,
            kappa2: *kappa2,
            mu: *mu,
        };
        gains.check(m, net.neurons()).map_err(control_error)?;
        Ok(Some((
            gains,
            net,
            positive(c.unwrap_or(1.0), "controller.c", false)?,
        )))
    }

    fn law(&self) -> Result<Law, SceneError> {
        let m = self.robot.n();
        let (controller, limits) = match &self.scene.controller {
            ControllerSpec::NeuralPd { torque_limit, .. } => {
                let Some((gains, net, _)) = self.neural_gains()? else {
                    return Err(field("controller", "not a neural PD law"));
                };
                let law = NeuralPd::new(gains, net, self.estimated.clone());
                (
                    Controller::adaptive(law.map_err(control_error)?),
                    torque_limit,
                )
            }
            ControllerSpec::PdGravity {
                kp,
                kd,
                torque_limit,
            } => {
                let kd = diag_matrix(kd, m, "controller.kd")?;
                let law = PdGravity::new(self.robot.clone(), diag_kp(kp)?, kd);
                (Controller::fixed(law.map_err(control_error)?), torque_limit)
            }
            ControllerSpec::JointPd {
                kq,
                kd,
                torque_limit,
            } => {
                let kq = diag_matrix(kq, m, "controller.kq")?;
                let kd = diag_matrix(kd, m, "controller.kd")?;
                let law = JointPd::new(self.estimated.clone(), kq, kd);
                (Controller::fixed(law.map_err(control_error)?), torque_limit)
            }
            ControllerSpec::ZeroTorque {} => (Controller::fixed(ZeroTorque::new(m)), &None),
        };
        Ok(Law {
            controller,
            limits: self.limits_of(limits)?,
        })
    }

    /// A fresh controller loop (each model run gets its own).
    pub fn controller(&self) -> Result<ControlLoop, SceneError> {
        let law = self.law()?;
        ControlLoop::new(law.controller, self.target.clone(), law.limits).map_err(control_error)
    }

    /// The name of the scene's law, as in scene files (`neural_pd`, `pd_gravity`, ...).
    pub fn law_name(&self) -> &'static str {
        match self.scene.controller {
            ControllerSpec::NeuralPd { .. } => "neural_pd",
            ControllerSpec::PdGravity { .. } => "pd_gravity",
            ControllerSpec::JointPd { .. } => "joint_pd",
            ControllerSpec::ZeroTorque {} => "zero_torque",
        }
    }

    /// Theorem 4 at the (first) target, for neural PD scenes.
    pub fn theorem4(&self) -> Result<Option<Theorem4Report>, SceneError> {
        let Some((gains, _, c)) = self.neural_gains()? else {
            return Ok(None);
        };
        let x_d = self.target.points()[0].1;
        Theorem4Report::at(&self.robot, &self.estimated, &gains, &x_d, c)
            .map(Some)
            .map_err(|e| field("target", e.to_string()))
    }

    /// Theorem 4's worst values over the positions a run visited and the targets, for neural
    /// PD scenes: the smallest lower and the largest upper eigenvalues, the largest `k_Delta`.
    pub fn theorem4_along(&self, trace: &Trace) -> Result<Option<Theorem4Report>, SceneError> {
        let Some((gains, _, c)) = self.neural_gains()? else {
            return Ok(None);
        };
        let positions = trace
            .samples
            .iter()
            .map(|s| Vector2::from(s.x))
            .chain(self.target.points().iter().map(|(_, x)| *x));
        let reports: Vec<Theorem4Report> = positions
            .map(|x| Theorem4Report::at(&self.robot, &self.estimated, &gains, &x, c))
            .collect::<Result<_, _>>()
            .map_err(|e| field("initial", format!("along the run: {e}")))?;
        Ok(Theorem4Report::worst(&reports))
    }
}
